"""robocon batch on this machine: N recording processes, each recording one match at a time.

Each worker is a recording process (robocon.recorder), started once, which keeps its simulation
process from one match to the next while that stays healthy: a batch does not pay for two fresh
interpreters per match. Each match is supervised exactly as `robocon record` supervises one (the
same job, the same recording process: the backstop, the memory cap, a crash contained to that
match, the file finished however the match ends), and a recording process that dies is replaced
(its file finished here, as robocon.supervisor does).

The command line drives all the workers from its main thread, so Ctrl-C, hang-up and SIGTERM
reach it alone (robocon.spawn): the first ends the running matches at their next step (finished,
marked interrupted) and starts no more; a second ends their simulations at once.
"""

from __future__ import annotations

from collections import deque
from multiprocessing import get_context
from multiprocessing.connection import wait
from pathlib import Path
from typing import Callable, NamedTuple

from robocon import spawn
from robocon.engine.config import to_dict
from robocon.formats.records import Result


class Outcome(NamedTuple):
    """How one match of a batch ended: its file (None if nothing was recorded) and, if it did
    not record, why (one line)."""

    name: str
    path: Path | None
    error: str | None
    result: Result | None = None


# Wall seconds between two progress messages of a match (engine.child): the bar shows the sum
# over the workers and refreshes some 10 times a second.
PROGRESS_EVERY = 0.2


def job_for(match, output: Path, wall_limit: float, memory_limit: int | None) -> dict:
    """The recording job for `match`: what robocon.supervisor.record sends for `robocon record -q`,
    with progress a few times a second rather than every simulated second."""
    return {"config": to_dict(match), "base_dir": str(match.base_dir), "output": str(output),
            "wall_limit": float(wall_limit), "memory_limit": memory_limit, "prints": False,
            "pace": None, "stop_after": None, "recorded_files": None, "progress_every": PROGRESS_EVERY}


class _Worker:
    """One recording process and the match it is recording."""

    def __init__(self, ctx):
        from robocon.recorder import main as recorder_main

        self.conn, there = ctx.Pipe(duplex=True)
        self.process = spawn.start(ctx, recorder_main, (there,), name="robocon-recorder", daemon=False)
        there.close()
        self.name: str | None = None
        self.output: Path | None = None
        self.sim_pid = None
        self.progress = 0.0

    def give(self, name: str, job: dict) -> None:
        self.name, self.output, self.sim_pid, self.progress = name, Path(job["output"]), None, 0.0
        self.conn.send(("job", job))

    def close(self) -> None:
        self.hang_up()
        self.process.join(10)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()

    def hang_up(self) -> None:
        """Tell the recording process there are no more jobs (it then ends its simulation and exits)."""
        if self.conn.closed:
            return
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.conn.close()


def run_local(jobs: list[tuple[str, dict]], workers: int, on_outcome: Callable[[Outcome], None],
              signals, on_progress: Callable[[float], None] | None = None) -> None:
    """Record `jobs` ((name, job) pairs, see job_for) on `workers` recording processes, calling
    on_outcome for each as it ends (in this thread). `signals`: a robocon.supervisor._Signals
    counting Ctrl-C; after the first no new match starts. on_progress(fraction): the matches
    still running, as the sum of the fraction of each done, for the progress display."""
    from robocon.supervisor import RecordingFailed, _recorder_died

    ctx = get_context("spawn")
    pending = deque(jobs)
    pool = [_Worker(ctx) for _ in range(max(1, min(workers, len(jobs))))]
    busy: dict[int, _Worker] = {}
    asked = 0
    try:
        while pending or busy:
            if signals.count > asked:
                asked = signals.count
                pending.clear()
                for worker in busy.values():
                    try:
                        worker.conn.send(("stop",) if asked == 1 else ("kill",))
                    except OSError:
                        pass
            _give(pool, busy, pending)
            if not busy:
                break
            waiting = {}
            for i, worker in busy.items():
                waiting[worker.conn] = i
                waiting[worker.process.sentinel] = i
            ended: list[Outcome] = []
            for ready in wait(list(waiting), timeout=0.2):
                i = waiting[ready]
                if i not in busy:
                    continue
                worker = busy[i]
                if ready is worker.conn:
                    outcome = _message(worker)
                else:
                    try:
                        got = _recorder_died(worker.process, worker.sim_pid, worker.output, interrupted=asked > 0)
                        outcome = Outcome(worker.name, got.path, None, got.result)
                    except RecordingFailed as exc:
                        outcome = Outcome(worker.name, None, str(exc))
                    worker.close()
                    pool[i] = _Worker(ctx)
                if outcome is not None:
                    ended.append(outcome)
                    del busy[i]
            if ended:
                # The free workers start their next matches before the finished ones are read
                # (each row reads its whole file): no worker waits while this process works.
                _give(pool, busy, pending)
                for outcome in ended:
                    on_outcome(outcome)
            if on_progress is not None:
                on_progress(sum(w.progress for w in busy.values()))
    finally:
        for worker in pool:     # all told first: they end their simulations side by side
            worker.hang_up()
        for worker in pool:
            worker.close()


def _give(pool: list[_Worker], busy: dict[int, _Worker], pending: deque) -> None:
    """Give each idle worker the next pending match."""
    for i, worker in enumerate(pool):
        if i not in busy and pending:
            name, job = pending.popleft()
            worker.give(name, job)
            busy[i] = worker


def _message(worker: _Worker) -> Outcome | None:
    """Handle one message from a worker; its match's Outcome if that has ended."""
    try:
        message = worker.conn.recv()
    except (EOFError, OSError):
        return None         # it died: its sentinel says so next
    kind = message[0]
    if kind == "started":
        worker.sim_pid = message[1:3]
    elif kind == "progress":
        done, total = float(message[1]), float(message[2])
        worker.progress = min(1.0, done / total) if total > 0 else 0.0
    elif kind == "done":
        return Outcome(worker.name, Path(message[1]), None, Result.from_json(message[2]))
    elif kind in ("refused", "failed"):
        return Outcome(worker.name, None, message[1])
    return None
