"""The backstop (SPEC 6), seen from the recording process: is a robot's turn stuck, and where?

A turn's time is what the simulation process really spent in it: its CPU time, plus the time it
sat blocked in one call (asleep in the kernel: select(), a lock, a pipe that never delivers).
Time it was suspended (Ctrl-Z, SIGSTOP), waited for a CPU on a busy machine, or any stretch when
this process itself did not run (so it cannot know) is not counted. A recording that was
suspended or descheduled therefore never aborts and never blames a robot, while a call that
burns CPU or blocks for good still ends the match within the limit.

The process's CPU time and scheduler state come from psutil (Linux, macOS, Windows). Where the
scheduler state says nothing useful (Windows reports every live process as running), a turn
whose process used no CPU at all over an interval counts as blocked for it.

`robot_frame()` reads the stack faulthandler wrote (engine.child) to name the robot's file:line.
"""

from __future__ import annotations

import ntpath
import posixpath
import re
import sys
import dataclasses
from dataclasses import dataclass

import psutil

POLL = 0.1          # seconds between two looks at the simulation process
GAP = 1.0           # an interval longer than this: the recording process itself did not run

_BLOCKED = frozenset({psutil.STATUS_SLEEPING, psutil.STATUS_DISK_SLEEP, "waiting", "locked"})
_SUSPENDED = frozenset({psutil.STATUS_STOPPED, psutil.STATUS_TRACING_STOP})
_STATE_IS_INFORMATIVE = sys.platform != "win32"


@dataclass(frozen=True)
class Sample:
    """One look at the simulation process: its CPU seconds, scheduler state and resident bytes."""

    cpu: float
    status: str
    rss: int


@dataclass(frozen=True)
class Stuck:
    """A turn over the limit: whose, and how its time was spent (seconds)."""

    zone: int | None   # None: the heartbeat and the stack disagree on whose (blamed_zone)
    cpu: float
    blocked: float

    def blaming(self, zone: int | None) -> Stuck:
        return dataclasses.replace(self, zone=zone)

    def describe(self, where: str, limit: float) -> str:
        if self.blocked > self.cpu:
            how = f"waited over {limit:g} s"
        else:
            how = f"ran over {limit:g} s of CPU time"
        whose = f"robot {self.zone}'s turn" if self.zone is not None else "a robot's turn"
        return f"{whose} {how}{where} in one call that never returned (the limit is {limit:g} s a turn)"


class Probe:
    """Samples another process (the simulation child) through psutil."""

    def __init__(self, pid: int):
        self._process = psutil.Process(pid)
        self.created = self._process.create_time()     # with the pid, names this process

    def sample(self) -> Sample | None:
        """None once the process is gone."""
        try:
            with self._process.oneshot():
                times = self._process.cpu_times()
                return Sample(times.user + times.system, self._process.status(),
                              self._process.memory_info().rss)
        except (psutil.NoSuchProcess, psutil.ZombieProcess, psutil.AccessDenied):
            return None


class TurnWatch:
    """Accounts the time of the turn in progress from successive looks at the heartbeat and
    the process; `observe` says when a turn has gone over `limit` seconds."""

    def __init__(self, limit: float):
        self.limit = limit
        self._turn = None           # (turn count, zone + 1) of the turn being timed
        self._cpu = self._blocked = 0.0
        self._last = None           # (when, cpu) of the previous look

    def observe(self, now: float, turns: int, zone_plus_one: int, sample: Sample) -> Stuck | None:
        turn = (turns, zone_plus_one)
        if zone_plus_one == 0 or turn != self._turn:
            # Between turns, or a new one: start timing afresh from this look.
            self._turn = turn if zone_plus_one else None
            self._cpu = self._blocked = 0.0
            self._last = (now, sample.cpu)
            return None
        when, cpu = self._last
        self._last = (now, sample.cpu)
        dt, used = now - when, max(0.0, sample.cpu - cpu)
        self._cpu += used
        if dt <= GAP and used == 0.0 and self._blocked_state(sample.status):
            self._blocked += dt
        if self._cpu + self._blocked >= self.limit:
            return Stuck(zone_plus_one - 1, self._cpu, self._blocked)
        return None

    @staticmethod
    def _blocked_state(status: str) -> bool:
        if status in _SUSPENDED:
            return False
        return status in _BLOCKED or not _STATE_IS_INFORMATIVE


# -- faulthandler's stack dumps ---------------------------------------------------------------------

_HEADER = re.compile(r"^(Timeout \(|Fatal Python error: |Windows fatal exception: )", re.M)
_FRAME = re.compile(r'^\s+File "(.*)", line (\d+) in ', re.M)


def is_program_file(name: str) -> bool:
    """Robot code is compiled under its path relative to the match's folder; the simulator's and
    the standard library's files have absolute paths, and generated code a <name>."""
    return bool(name) and not name.startswith("<") and not posixpath.isabs(name) and not ntpath.isabs(name)


def robot_frame(dump: str) -> tuple[str | None, int | None]:
    """The innermost frame of robot code in one faulthandler dump: (file, line) or (None, None)."""
    for match in _FRAME.finditer(dump):
        name = match.group(1)
        if is_program_file(name):
            if "\\x" in name or "\\u" in name or "\\U" in name:   # faulthandler escapes non-ASCII
                try:
                    name = name.encode("ascii").decode("unicode_escape")
                except UnicodeError:
                    pass
            return name, int(match.group(2))
    return None, None


def blamed_zone(heartbeat_zone: int | None, file: str | None, programs: dict[int, str],
                untrusted: bool) -> int | None:
    """The robot to blame for a turn stuck or a crash at `file` (robot code's innermost frame in
    faulthandler's dump), whose turn the heartbeat says is `heartbeat_zone`. programs: zone ->
    its program's path, relative to the match's folder (as the dump names robot code).

    With --untrusted no robot can reach the heartbeat, so it decides. Without, a program that
    sets out to can write it (it is shared memory in the robots' own process) to have another
    robot blamed: then the stack decides where it contradicts the heartbeat, that is where the
    file is some robots' program and not the heartbeat robot's. Those robots, if one; None
    (nobody named) if several. A program can forge its stack too (code it compiles under
    another's file name), which is why this only raises the bar: README "Trust"."""
    if untrusted or file is None:
        return heartbeat_zone
    running = [zone for zone, program in programs.items() if program == file]
    if not running or heartbeat_zone in running:
        return heartbeat_zone
    return running[0] if len(running) == 1 else None


def dumps(text: str) -> list[str]:
    """The dumps in a dump file's text, oldest first; each starts at its header line."""
    starts = [m.start() for m in _HEADER.finditer(text)]
    return [text[a:b] for a, b in zip(starts, starts[1:] + [len(text)])]


def fatal_dump(text: str) -> tuple[str, str] | None:
    """The last fatal-error dump in a dump file (a segfault, abort...): (reason, dump), or None."""
    for dump in reversed(dumps(text)):
        first = dump.split("\n", 1)[0]
        for prefix in ("Fatal Python error: ", "Windows fatal exception: "):
            if first.startswith(prefix):
                return first[len(prefix):].strip(), dump
    return None
