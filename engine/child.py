"""The simulation process: where robot programs run, supervised by the recording process.

robocon.recorder starts it with multiprocessing's spawn start method (a fresh interpreter, the
same on Linux, macOS and Windows) and sends it jobs; one child can run several jobs in turn.
It holds no descriptor of any match file: it streams the file's writer calls (formats.stream),
the lines robots print and its progress to the recording process, which writes the file, and it
is watched from there (robocon.watchdog):

- a heartbeat in shared memory: [TURNS] counts robot turns, [ZONE] is the zone + 1 of the robot
  whose turn is running (0 between turns), [STOP] is set by the recording process to end the
  match at the next step (Ctrl-C, the command gone);
- faulthandler writes the Python stack into a dump file when the process dies of a fatal signal
  (a segfault or abort in a robot's turn), and when the recording process asks for it, to name
  the line of a robot stuck in one call: with SIGUSR1 where there is one (POSIX); elsewhere
  (Windows) by a timer re-armed every simulated second that fires only if that second takes
  longer than `dump_after` seconds. A dump is taken only while the process is stuck: dumping the
  stack of a thread that is running (switching greenlets) can crash the process;
- the memory cap (an address-space limit where the OS has one): a program that allocates
  without end gets a MemoryError at its own line.

The child ignores the terminal's signals (SIGINT, SIGHUP, SIGTERM): the command line and the
recording process decide how a recording ends. Messages to the recording process, one frame each:

    W<writer calls>   P<JSON lines>   G<JSON [done, total]>   D<JSON result>   E<JSON error>
"""

from __future__ import annotations

import faulthandler
import itertools
import json
import os
import signal
import sys
import traceback
from time import monotonic as _wall    # the real clock: bound before robots' time is patched

TURNS, ZONE, STOP = 0, 1, 2
HEARTBEAT_SLOTS = 3
# =1: use only the supervision every platform has (no address-space cap, no SIGUSR1 stack
# dumps): how the tests check on Linux what Windows relies on.
PORTABLE_ONLY = "ROBOCON_PORTABLE_ONLY"


def dumps_on_signal() -> bool:
    """Whether the stack is dumped on SIGUSR1 (else by a timer: see the module docstring)."""
    return hasattr(signal, "SIGUSR1") and os.environ.get(PORTABLE_ONLY) != "1"


def main(conn, heartbeat, dump_path: str) -> None:
    """Serve jobs from `conn` until it closes or sends None (the spawned process's target)."""
    quiet()
    dump = open(dump_path, "ab", buffering=0)
    faulthandler.enable(file=dump, all_threads=True)
    if dumps_on_signal():
        faulthandler.register(signal.SIGUSR1, file=dump, all_threads=True)

    from robocon.engine.config import from_dict
    from robocon.engine.match import run_match
    from robocon.formats.stream import StreamWriter

    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        try:
            _run(conn, heartbeat, dump, job, from_dict, run_match, StreamWriter)
        except (BrokenPipeError, EOFError, ConnectionError):
            return   # the recording process is gone: nobody wants the rest


def quiet() -> None:
    """For a process robocon.spawn started: leave the terminal to the command line (no Ctrl-C,
    hang-up or SIGTERM from it, nothing written on it: a recording may outlive its command
    line), and unblock the signals it was started with blocked."""
    for name in ("SIGINT", "SIGHUP", "SIGTERM"):    # the recording process may set SIGTERM again
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {getattr(signal, n) for n in ("SIGINT", "SIGHUP", "SIGTERM")
                                                    if hasattr(signal, n)})
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    os.close(devnull)


def _confine(folder: str) -> None:
    """Confine this process to `folder` before any program is loaded (engine.confine: verify's box
    for a stranger's programs), then take what confining imported out of sys.modules again, so
    that the programs find the interpreter as `record` leaves it."""
    before = set(sys.modules)
    from robocon.engine.confine import confine

    confine(folder)
    for name in set(sys.modules) - before:
        del sys.modules[name]


def _run(conn, heartbeat, dump, job: dict, from_dict, run_match, StreamWriter) -> None:
    from pathlib import Path

    send = conn.send_bytes
    timer = not dumps_on_signal()

    def arm():
        if timer:
            faulthandler.dump_traceback_later(job["dump_after"], repeat=True, file=dump)

    # progress_every: wall seconds between two progress messages (a batch's bar needs a few a
    # second, not one per simulated second: each wakes the recording process and the command
    # line); None: every simulated second (record's line every 10 %).
    every, sent = job.get("progress_every"), [float("-inf")]

    def on_progress(done, total):
        arm()
        if every is not None:
            now = _wall()
            if now - sent[0] < every and done < total:
                return
            sent[0] = now
        send(b"G" + json.dumps([done, total]).encode())

    arm()
    try:
        if job.get("confine"):
            _confine(job["confine"])
        match = from_dict(job["config"], Path(job["base_dir"]))
        # Each robot's share of the limit, in its own turns, under a cap of the whole process
        # with a reserve for the simulator (engine/memory.py); portable: the recorder's watch only.
        memory_limit = job.get("memory_limit") if os.environ.get(PORTABLE_ONLY) != "1" else None
        stream = StreamWriter(lambda frame: send(b"W" + frame))
        stop_after = job.get("stop_after")
        steps = itertools.count(1)

        def should_stop():
            return heartbeat[STOP] != 0 or (stop_after is not None and next(steps) > stop_after)

        on_print = None
        if job.get("prints"):
            on_print = lambda lines: send(b"P" + json.dumps(lines).encode())  # noqa: E731
        outcome = run_match(
            match, job["output"], mcap=stream, on_print=on_print,
            on_progress=on_progress,
            should_stop=should_stop, wall_limit=job["wall_limit"], heartbeat=heartbeat,
            pace=job.get("pace"), recorded_files=job.get("recorded_files"),
            memory_limit=int(memory_limit) if memory_limit else None)
    except (BrokenPipeError, EOFError, ConnectionError):
        raise
    except BaseException as exc:   # noqa: BLE001 - a fault of the simulator itself, reported as such
        send(b"E" + json.dumps({"type": type(exc).__name__, "message": str(exc),
                                "traceback": traceback.format_exc()}).encode())
        return
    finally:
        if timer:
            faulthandler.cancel_dump_traceback_later()
    send(b"D" + json.dumps(outcome.result.to_json()).encode())


if __name__ == "__main__":
    sys.exit("robocon.engine.child is started by robocon.recorder, not run by hand")
