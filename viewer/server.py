"""serve() and start_live(): the viewer's web server for `robocon replay` and `robocon run`.

The port is checked with a plain socket bind before viser starts, because viser would otherwise
move silently to the next free port; the URL handed to `ready` is always the one listening.

Only the viewer's own page may connect to its WebSocket (which carries the whole match): a
browser sends every page's origin with the handshake, so a connection whose Origin is not the
address it came to (another web site the mentor has open, or one that re-binds its name to this
machine) is closed before anything is sent. Clients that are not browsers send no Origin.
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import socket
import threading
from pathlib import Path
from typing import Callable
from urllib.parse import urlsplit

import viser

from robocon.formats.errors import RoboconError
from robocon.formats.reader import MatchFileError, read_match
from robocon.formats.units import NS

from .app import ViewerApp
from .compare import MatchPair
from .model import MatchView

POLL_SECONDS = 0.5


class ViewerError(RoboconError):
    """The viewer cannot start; str() is one line (a port in use, a bad match file...)."""


def _in_use(host: str, port: int) -> ViewerError:
    return ViewerError(f"port {port} on {host} is in use; choose another with --port "
                       f"(or --port 0 for any free port)")


def check_port(host: str, port: int) -> None:
    """Raise ViewerError unless `port` on `host` can be listened on now. Port 0 (any free port)
    is checked too: the host must name an address of this machine, or the server would never
    start listening."""
    if not 0 <= int(port) <= 65535:
        raise ViewerError(f"port {port} is not a port number (0-65535)")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise ViewerError(f"cannot listen on {host}: {exc.strerror or exc}") from None
    for k, (family, kind, proto, _, address) in enumerate(infos):
        with socket.socket(family, kind, proto) as sock:
            # The same option asyncio's server sets, so that a port in TIME_WAIT counts as free.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                sock.bind(address)
            except OSError as exc:
                if exc.errno == errno.EADDRINUSE:
                    raise _in_use(host, port) from None
                if k == 0:
                    where = f"{host} port {port}" if port else host
                    raise ViewerError(f"cannot listen on {where}: {exc.strerror or exc}") from None


def _url(host: str, port: int) -> str:
    return f"http://[{host}]:{port}" if ":" in host else f"http://{host}:{port}"


def _start_viser(host: str, port: int) -> viser.ViserServer:
    """A started ViserServer on exactly (host, port); viser's own banner is not printed."""
    check_port(host, port)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            server = viser.ViserServer(host=host, port=port, verbose=False)
    except OSError as exc:
        raise ViewerError(f"cannot listen on {host} port {port}: {exc.strerror or exc}") from None
    if port and server.get_port() != port:  # taken between our check and viser's bind
        _stop_viser(server)
        raise _in_use(host, port)
    _same_origin_only(server, host)
    return server


_LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")


def origin_allowed(origin: str | None, host_header: str | None, listen_host: str) -> bool:
    """Whether a WebSocket handshake may proceed: no Origin (not a browser), or an Origin that
    is the address the request came to (the page this server served), under a name of this
    machine when it listens on loopback only (a foreign name re-bound to 127.0.0.1 is refused)."""
    if origin is None:
        return True
    if not host_header:
        return False
    parts = urlsplit(origin)
    if parts.scheme != "http" or parts.netloc.lower() != host_header.lower():
        return False
    loopback = listen_host in _LOOPBACK_NAMES or listen_host.startswith("127.")
    name = (parts.hostname or "").lower()
    return not loopback or name in _LOOPBACK_NAMES or name.startswith("127.")


def _same_origin_only(server: viser.ViserServer, listen_host: str) -> None:
    """Close, before anything is sent, every WebSocket connection origin_allowed refuses."""
    websock = server._websock_server

    async def check(client) -> None:
        connection = websock._live_connections.get(client.client_id)
        if connection is None or connection.request is None:
            return
        headers = connection.request.headers
        if not origin_allowed(headers.get("Origin"), headers.get("Host"), listen_host):
            await connection.close(1008, "cross-origin connections are refused")

    # First, so that no other callback sees the connection; producers start only after these.
    websock._client_connect_cb.insert(0, check)


def _stop_viser(server: viser.ViserServer) -> None:
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


def load_view(path) -> MatchView:
    """The MatchView of a match file; ViewerError (one line) if it cannot be read."""
    try:
        return MatchView(read_match(path))
    except MatchFileError as exc:
        raise ViewerError(str(exc)) from None


def serve(path, host: str = "127.0.0.1", port: int = 8080, *, ready: Callable[[str], object] = print,
          stop: threading.Event | None = None, other=None) -> None:
    """Serve the viewer of the match file `path` on host:port (0 = any free port), call
    ready(url) once it listens, and block until Ctrl-C (KeyboardInterrupt) or stop.set(); then
    shut down and return. With `other`, a second match file played on the first's timeline,
    compared with it (viewer/compare.py)."""
    view = load_view(path)
    title, pair = Path(str(path)).name, None
    if other is not None:
        names = (Path(str(path)).name, Path(str(other)).name)
        if names[0] == names[1]:
            names = (str(path), str(other))
        pair = MatchPair.of(view, load_view(other), names)
        title = f"a: {names[0]} \u00b7 b: {names[1]}"
    server = _start_viser(host, port)
    app = None
    try:
        app = ViewerApp(server, title, view, pair=pair)
        try:  # Ctrl-C may come as soon as the URL is out, before _block() is entered
            ready(_url(host, server.get_port()))
            _block(stop)
        except KeyboardInterrupt:
            pass
    finally:
        if app is not None:
            app.close()
        _stop_viser(server)


def _block(stop: threading.Event | None) -> None:
    """Wait until stop is set or Ctrl-C is pressed (waking often, so Ctrl-C is seen at once)."""
    stop = stop if stop is not None else threading.Event()
    try:
        while not stop.wait(0.25):
            pass
    except KeyboardInterrupt:
        pass


def _identity(path: Path):
    try:
        st = path.stat()
    except OSError:
        return None
    return (st.st_ino, st.st_mtime_ns, st.st_size)


class LiveViewer:
    """A viewer following a match file while it is recorded (see start_live)."""

    def __init__(self, path, server: viser.ViserServer, app: ViewerApp, url: str):
        self.path = Path(str(path))
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.server = server
        self.app = app
        self.url = url
        # A file of the final name from an earlier run is not this match until it is replaced.
        self._stale = _identity(self.path)
        self._seen = None
        self._done = threading.Event()
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._follow, name="robocon-viewer-live", daemon=True)
        self._thread.start()

    def poll(self) -> bool:
        """Read the file again if it changed; True once the final (renamed) file has been read."""
        final_id = _identity(self.path)
        if self.partial.exists():
            target, final = self.partial, False
        elif final_id is not None and final_id != self._stale:
            target, final = self.path, True
        else:
            return False
        ident = _identity(target)
        if ident is None or (target, ident) == self._seen:
            return False
        try:
            view = MatchView(read_match(target))
        except MatchFileError as exc:
            if final:
                self.app.set_status(f"cannot read the finished file: {exc.problem}")
                self._seen = (target, ident)
            return False  # a .partial before its first whole second, or mid-rename
        self._seen = (target, ident)
        self.app.set_view(view, final=final)
        if final:
            self.app.set_status("recording finished")
        else:
            self.app.set_status(f"recording\u2026 {view.end_ns / NS:.0f} s of {view.duration:g} s")
        return final

    def _follow(self) -> None:
        while not self._closed.is_set():
            try:
                if self.poll():
                    self._done.set()
                    return
            except Exception as exc:  # keep following: a read can race the writer
                self.app.set_status(f"could not read the match file: {type(exc).__name__}: {exc}")
            self._closed.wait(POLL_SECONDS)

    def wait(self, stop: threading.Event | None = None) -> None:
        """Block until Ctrl-C (KeyboardInterrupt) or stop.set(), then close (as serve() does)."""
        try:
            _block(stop)
        finally:
            self.close()

    def close(self) -> None:
        """Stop following and shut the server down."""
        if self._closed.is_set():
            return
        self._closed.set()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)
        self.app.close()
        _stop_viser(self.server)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def start_live(path, host: str = "127.0.0.1", port: int = 8080, *,
               ready: Callable[[str], object] = print) -> LiveViewer:
    """Start a viewer that follows the match file `path` while it is being recorded (it reads
    NAME.partial, then NAME once the recording renames it) and return at once; call .close()."""
    server = _start_viser(host, port)
    try:
        app = ViewerApp(server, os.path.basename(str(path)), None, live=True)
        url = _url(host, server.get_port())
        live = LiveViewer(path, server, app, url)
    except BaseException:
        _stop_viser(server)
        raise
    ready(url)
    return live
