"""robocon.viewer: plays a match file in the browser, built on viser (SPEC section 9), or exports
it as one offline HTML page.

model     MatchView: a match file's records indexed by time (frames, events, consoles, scores)
geometry  the scene as numpy boxes, colours, camera frusta and vision beams
panels    what the panels offer and show, shared by the live viewer and the export
links     the page script that makes times, the event strip and the score plot clickable
compare   MatchPair: two matches on one timeline, the bodies they share, their divergence
app       ViewerApp: the 3D arena, timeline, beams, consoles and scoreboard on a viser server
server    serve() and start_live(): the web server of `robocon replay` and `robocon run`
export    export_html(): one self-contained page that plays the match offline

It imports robocon.formats only: it reads match files and never simulates. viser is imported
only by what serves a page (server.py, app.py), so that the model, the geometry and the export
load without it.
"""

from .model import MatchView

__all__ = ["LiveViewer", "MatchView", "ViewerError", "serve", "start_live"]
_SERVER_NAMES = ("LiveViewer", "ViewerError", "serve", "start_live")


def __getattr__(name: str):
    if name in _SERVER_NAMES:
        from . import server

        return getattr(server, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
