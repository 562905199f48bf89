"""Starting robocon's own processes: multiprocessing's spawn start method, the same everywhere.

Each process starts as a fresh interpreter that imports only robocon (never the program that
started it: a pytest run, a notebook, a batch script without a `__main__` guard) and is immune
from birth to the terminal's Ctrl-C and hang-up: those reach the command line alone, which
decides what happens to the recording. The target then calls engine.child.quiet().
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import types

_TERMINAL_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGHUP") if hasattr(signal, name))
_BLOCKED = tuple(getattr(signal, name) for name in ("SIGINT", "SIGHUP", "SIGTERM") if hasattr(signal, name))


def start(ctx, target, args, *, name: str, daemon: bool):
    """Start `target(*args)` in a new process of context `ctx` (spawn); return the Process."""
    process = ctx.Process(target=target, args=args, name=name, daemon=daemon)
    with _for_spawning():
        process.start()
    return process


@contextlib.contextmanager
def _for_spawning():
    main_thread = _in_main_thread()
    if os.name == "posix":
        # Started now, outside the window below: multiprocessing starts its resource tracker at
        # the first process start, and unblocks SIGINT and SIGTERM when it has, so a Ctrl-C
        # waiting in the window would come in while ignored, and be lost.
        from multiprocessing import resource_tracker

        resource_tracker.ensure_running()
    mask = early = None
    if main_thread and hasattr(signal, "pthread_sigmask"):
        # Blocked, a signal that arrives now waits for us instead of being lost; the child
        # starts with these ignored (dispositions set to SIG_IGN survive exec). One already
        # waiting would be discarded by SIG_IGN: it is raised again when the window closes.
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, _BLOCKED)
        early = signal.sigpending() & set(_TERMINAL_SIGNALS)
    handlers = {}
    if main_thread:
        handlers = {s: signal.signal(s, signal.SIG_IGN) for s in _TERMINAL_SIGNALS}
    if sys.platform == "win32":
        _windows_ignore_ctrl_c(True)   # inherited by the child: Ctrl-C reaches only the console's owner
    saved_main = sys.modules.get("__main__")
    saved_path = list(sys.path)
    saved_safe = os.environ.get("PYTHONSAFEPATH")
    sys.modules["__main__"] = types.ModuleType("__main__")   # nothing to re-import in the child
    sys.path[:] = [p for p in sys.path if p != ""]
    os.environ["PYTHONSAFEPATH"] = "1"        # the child's `-c` bootstrap does not put the cwd first
    try:
        yield
    finally:
        if saved_safe is None:
            os.environ.pop("PYTHONSAFEPATH", None)
        else:
            os.environ["PYTHONSAFEPATH"] = saved_safe
        sys.path[:] = saved_path
        if saved_main is not None:
            sys.modules["__main__"] = saved_main
        if sys.platform == "win32":
            _windows_ignore_ctrl_c(False)
        for s, handler in handlers.items():
            signal.signal(s, handler)
        for s in early or ():
            signal.raise_signal(s)      # blocked: it waits for the unblocking below
        if mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)


@contextlib.contextmanager
def ctrl_c_to_the_main_thread():
    """Threads started inside (numpy's BLAS threads, a viewer's server, its playback) inherit the
    terminal's signals blocked, so that a Ctrl-C always comes to the main thread. The kernel gives
    a signal to any thread that does not block it, and one that came to another thread while
    start() ignores Ctrl-C would be lost."""
    if not (hasattr(signal, "pthread_sigmask") and _in_main_thread()):
        yield
        return
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, _BLOCKED)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _windows_ignore_ctrl_c(ignore: bool) -> None:
    import ctypes

    ctypes.windll.kernel32.SetConsoleCtrlHandler(None, bool(ignore))

