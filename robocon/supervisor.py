"""Supervised recording, from the command line's side: record() and what it does when things go wrong.

A recording runs in three processes, all started with multiprocessing's spawn start method, so
it works the same on Linux, macOS and Windows:

    the command line  --jobs, Ctrl-C-->  the recording process  --jobs, stop-->  the simulation
    (this module)    <--prints, result--  (robocon.recorder)   <--file records--  (engine.child)
                                           owns the match file                     runs the robots

The robots run only in the simulation process, which holds no descriptor of the match file: the
recording process, which no robot code ever reaches, writes the file from the records streamed
to it and finishes it however the recording ends. The command line only shows what happens, so
it can be interrupted, hung up or killed (even `kill -9`) at any moment: the recording process
then ends the match at the next step and finishes the file, marked interrupted. If instead the
recording process dies, this side finishes the file (formats.repair) and ends the simulation.

Ctrl-C (or a hang-up, or SIGTERM) asks for the match to end at the next step; a second one ends
the simulation at once. Either way the file is finished up to then.
"""

from __future__ import annotations

import os
import signal
from multiprocessing import get_context
from multiprocessing.connection import wait
from pathlib import Path
from typing import Callable

from robocon import spawn
from robocon.formats.errors import RoboconError
from robocon.formats.records import Abort, Recording, Result, Status

_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGHUP", "SIGTERM") if hasattr(signal, name))


class OutputRefused(RoboconError):
    """The match file cannot be recorded where asked (NAME.partial in the way): bad input."""

    exit_status = 2


class RecordingFailed(RoboconError):
    """Nothing usable was recorded, or the file could not be finished."""

    exit_status = 1


def record(match, output: str | Path, *, on_print=None, on_progress=None, wall_limit: float = 10.0,
           memory_limit: int | None = 2 * 1024**3, pace: float | None = None, stop_after: int | None = None,
           recorded_files: dict | None = None, on_signal: Callable[[int], None] | None = None,
           on_warning: Callable[[str], None] | None = None, confine: str | Path | None = None) -> Recording:
    """Record `match` into `output` in supervised processes (see the module docstring).

    on_print(lines) and on_progress(done, total) as for run_match, called in this process;
    wall_limit: seconds one robot turn may take (CPU time, or blocked in one call: the backstop);
    memory_limit: bytes the match may allocate beyond what the simulator uses; pace: as for
    run_match; stop_after: end the match (interrupted) after this many physics steps (verify);
    recorded_files: the data files a re-simulation reads (as for run_match). on_signal(signum)
    is told of each Ctrl-C, hang-up or SIGTERM while recording (in the main thread; they end the
    match). on_warning(text): what went wrong without ending the recording (the match file
    changed by another program). confine: a folder to confine the simulation to before it loads
    the programs (engine.confine: verify's, for a stranger's programs). Raises OutputRefused or
    RecordingFailed.
    """
    from robocon.engine.config import to_dict
    from robocon.formats.partial import partial_path
    from robocon.recorder import main as recorder_main, refusal

    output = Path(output).absolute()
    partial = partial_path(output)
    if os.path.lexists(partial):
        # Refused at once, before any process starts (the recording process's exclusive
        # creation of NAME.partial is what makes it certain).
        raise OutputRefused(refusal(output, partial, FileExistsError(partial)))
    job = {"config": to_dict(match), "base_dir": str(match.base_dir), "output": str(output),
           "wall_limit": float(wall_limit), "memory_limit": memory_limit, "prints": on_print is not None,
           "pace": pace, "stop_after": stop_after, "recorded_files": recorded_files,
           "confine": None if confine is None else str(confine)}
    ctx = get_context("spawn")
    with _Signals(on_signal) as signals:
        conn, there = ctx.Pipe(duplex=True)
        recorder = spawn.start(ctx, recorder_main, (there,), name="robocon-recorder", daemon=False)
        there.close()
        try:
            conn.send(("job", job))
            return _follow(conn, recorder, signals, output, on_print, on_progress, on_warning)
        finally:
            try:
                conn.send(None)
            except OSError:
                pass
            conn.close()
            recorder.join(10)
            if recorder.is_alive():
                recorder.kill()
                recorder.join()


class _Signals:
    """While recording: Ctrl-C, hang-up and SIGTERM are counted, not raised."""

    def __init__(self, on_signal):
        self.on_signal = on_signal
        self.count = 0
        self._previous = {}

    def __enter__(self):
        for s in _SIGNALS:
            try:
                self._previous[s] = signal.signal(s, self._handle)
            except ValueError:          # not the main thread: the caller handles signals
                break
        return self

    def _handle(self, signum, frame):
        self.count += 1
        if self.on_signal is not None:
            self.on_signal(signum)

    def __exit__(self, *exc):
        for s, handler in self._previous.items():
            signal.signal(s, handler)


def _follow(conn, recorder, signals: _Signals, output: Path, on_print, on_progress, on_warning) -> Recording:
    """Relay the recording process's messages until it is done; finish the file if it dies."""
    asked, sim_pid = 0, None
    while True:
        if signals.count > asked:
            asked = signals.count
            try:
                conn.send(("stop",) if asked == 1 else ("kill",))
            except OSError:
                pass
        ready = wait([conn, recorder.sentinel], timeout=0.2)
        if conn in ready:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                break
            kind = message[0]
            if kind == "prints":
                if on_print is not None:
                    on_print(message[1])
            elif kind == "progress":
                if on_progress is not None:
                    on_progress(message[1], message[2])
            elif kind == "warning":
                if on_warning is not None:
                    on_warning(message[1])
            elif kind == "started":
                sim_pid = message[1:3]
            elif kind == "done":
                return Recording(Path(message[1]), Result.from_json(message[2]))
            elif kind == "refused":
                raise OutputRefused(message[1])
            elif kind == "failed":
                raise RecordingFailed(message[1])
        elif recorder.sentinel in ready:
            break
    return _recorder_died(recorder, sim_pid, output, interrupted=signals.count > 0)


def _recorder_died(recorder, sim_pid, output: Path, interrupted: bool) -> Recording:
    """The recording process died (killed): end its simulation, finish the file here."""
    from robocon.formats.reader import MatchFileError
    from robocon.formats.repair import finish_partial
    from robocon.formats.partial import partial_path

    recorder.join(5)
    if sim_pid is not None:
        _end_orphan(*sim_pid)
    code = recorder.exitcode
    how = f"was killed by signal {-code}" if code is not None and code < 0 else f"exited with status {code}"
    abort = None if interrupted else Abort(None, None, None, f"the recording process {how}")
    status = Status.INTERRUPTED if interrupted else Status.ABORTED
    partial = partial_path(output)
    if not partial.exists():
        raise RecordingFailed(f"the recording process {how} before it recorded anything")
    try:
        return finish_partial(partial, output, status, abort)
    except (MatchFileError, OSError) as exc:
        raise RecordingFailed(f"the recording process {how}; nothing was recorded ({exc})") from None


def _end_orphan(pid: int, created: float) -> None:
    """Kill the simulation process the dead recording process left, if it is still that one."""
    import psutil

    try:
        process = psutil.Process(pid)
        if process.create_time() != created:
            return      # that pid is another process now
        process.kill()
        process.wait(5)
    except (psutil.Error, OSError):
        pass
