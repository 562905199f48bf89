"""robocon.viewer: plays a match file in the browser, built on viser (SPEC section 9).

It reads match files through robocon.formats only and never simulates (it does not import
robocon.engine).
"""

from .model import MatchView
from .server import LiveViewer, ViewerError, serve, start_live

__all__ = ["LiveViewer", "MatchView", "ViewerError", "serve", "start_live"]
