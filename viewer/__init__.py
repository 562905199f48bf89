"""robocon.viewer: plays a match file in the browser, built on viser (SPEC section 9), or exports
it as one offline HTML page (export.py).

It reads match files through robocon.formats only and never simulates (it does not import
robocon.engine). viser is imported only by what serves a page (server.py, app.py), so that the
model, the geometry and the export load without it.
"""

from .model import MatchView

__all__ = ["LiveViewer", "MatchView", "ViewerError", "serve", "start_live"]
_SERVER_NAMES = ("LiveViewer", "ViewerError", "serve", "start_live")


def __getattr__(name: str):
    if name in _SERVER_NAMES:
        from . import server

        return getattr(server, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
