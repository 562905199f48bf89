"""Each robot's share of memory, enforced in its own turns.

The robots of a match share one process, so a cap on the process alone lets one robot that
hoards starve the others, or the engine itself. Instead the match's memory limit is split
equally among the robots, and each robot's turn runs under its own cap: the process's address
space (RLIMIT_AS) may grow in that turn only by what is left of that robot's share. A robot over
its share gets the MemoryError at its own allocation, at its own line; the others never feel it.
Outside the robots' turns (and while the engine works for a robot inside one: logging its
prints, taking its pictures, recording its crash) the cap is the whole match's plus a reserve
for the engine, so the engine never runs out first.

A robot is charged what the process grew by in its turns, and credited what it shrank by (an
object freed, a module dictionary cleared after a crash). It is an account of growth, not of
every byte: memory one robot frees and another reuses before the allocator gives it back is
still charged to the first. The sum over all robots is what they hold together, so the reserve
stays the engine's.

Python's garbage collector frees cyclic garbage whenever it runs: mostly in the engine's own
code between turns, or in another robot's turn, rarely in the turn of the robot whose garbage
it is. What a collection frees is therefore credited to the robots in proportion to what they
are charged (no robot below zero), wherever it runs: a robot that keeps making and dropping
cyclic structures is not charged again and again for memory that was given back, and what
robots are charged together still never exceeds what they hold.

Linux only (it reads /proc/self/statm); elsewhere there is no limit, as before.
"""

from __future__ import annotations

import gc
import os

try:
    import resource
except ImportError:                  # not a POSIX system
    resource = None

# Bound at import, before patches.py refuses resource.setrlimit to robot code: the account is
# kept from inside a robot's turn too.
_setrlimit = resource.setrlimit if resource is not None else None
_open, _pread, _close = os.open, os.pread, os.close

RESERVE = 256 * 1024**2   # bytes the engine keeps for itself beyond the robots' shares
_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


class MemoryShares:
    """The memory account of one match: `limit` bytes split equally among `zones`.

    Use as a context manager around the match (it sets the process's cap and restores it);
    the scheduler calls enter(ctx) when a robot's turn starts or resumes, leave(ctx) when it
    pauses or ends, and engine code working for a robot inside its turn runs in `with
    account.engine:`. With limit None it keeps no account and caps nothing."""

    def __init__(self, limit: int, zones):
        zones = list(zones)
        self.limit = int(limit or 0)
        self.robots = len(zones)
        self.share = self.limit // max(1, self.robots)
        self.used = {zone: 0 for zone in zones}       # bytes charged to each robot so far
        self._statm = None
        self._saved = None           # the process's (soft, hard) RLIMIT_AS before the match
        self._outer = None           # the cap outside the robots' turns
        self._turn = None            # [zone, address space when the turn started, cap of the turn]
        self._lifted = 0
        self._collecting = None      # the address space when the running garbage collection began
        self.engine = _Engine(self)  # `with account.engine:` runs engine code under the engine's cap

    # -- the match ---------------------------------------------------------------------------
    def __enter__(self):
        if resource is None or not self.robots or not self.limit:
            return self
        try:
            self._statm = _open("/proc/self/statm", os.O_RDONLY)
        except OSError:
            return self
        soft, hard = self._saved = resource.getrlimit(resource.RLIMIT_AS)
        outer = self.size() + self.limit + RESERVE
        for cap in (soft, hard):          # a cap set from outside still holds
            if cap != resource.RLIM_INFINITY:
                outer = min(outer, cap)
        self._outer = outer
        _setrlimit(resource.RLIMIT_AS, (outer, hard))
        gc.callbacks.append(self._collected)
        return self

    def __exit__(self, *exc):
        if self._statm is not None:
            gc.callbacks.remove(self._collected)
            _setrlimit(resource.RLIMIT_AS, self._saved)
            _close(self._statm)
            self._statm = None
        return False

    @property
    def active(self) -> bool:
        return self._statm is not None

    def size(self) -> int:
        """The process's address space now, in bytes (what RLIMIT_AS caps)."""
        return int(_pread(self._statm, 64, 0).split(None, 1)[0]) * _PAGE

    def _cap(self, value: int) -> None:
        _setrlimit(resource.RLIMIT_AS, (value, self._saved[1]))

    # -- a robot's turn ----------------------------------------------------------------------
    def enter(self, ctx) -> None:
        """A robot's turn starts or resumes: from now on the process may grow by what is left
        of its share."""
        if self._statm is None:
            return
        start = self.size()
        cap = min(self._outer, start + max(0, self.share - self.used[ctx.zone]))
        self._turn = [ctx.zone, start, cap]
        if not self._lifted:
            self._cap(cap)

    def leave(self, ctx) -> None:
        """The robot's turn pauses or ends: charge it what the process grew by, back to the
        engine's cap."""
        turn, self._turn = self._turn, None
        if turn is None:
            return
        # never below zero: what it freed that was not its own (another's cached objects) gives
        # it no room beyond its share
        self.used[turn[0]] = max(0, self.used[turn[0]] + self.size() - turn[1])
        if not self._lifted:
            self._cap(self._outer)

    def _collected(self, phase, info) -> None:
        """gc.callbacks: credit what a garbage collection gave back to the robots, in proportion
        to what each is charged (see the module docstring)."""
        if phase == "start":
            self._collecting = self.size()
            return
        before, self._collecting = self._collecting, None
        if before is None:
            return
        freed = before - self.size()
        charged = {zone: used for zone, used in self.used.items() if used > 0}
        total = sum(charged.values())
        if freed <= 0 or not total:
            return
        freed = min(freed, total)
        for zone, used in charged.items():
            self.used[zone] -= freed * used // total
        turn = self._turn
        if turn is not None:
            # Credited above, so the turn's own account must not count it again; and the robot
            # whose turn it is may now grow by its own part of it only.
            zone, start, cap = turn
            turn[1] = start - freed
            turn[2] = min(self._outer, turn[1] + max(0, self.share - self.used[zone]))
            if not self._lifted:
                self._cap(turn[2])

    def lift(self) -> None:
        """Engine code inside a robot's turn (its log, its camera, its crash record) runs between
        lift() and drop() (or in `with account.engine:`), under the engine's cap: a robot at the
        end of its share cannot break the engine's state half-way. What the engine allocates
        there and keeps is still charged to the robot."""
        self._lifted += 1
        if self._lifted == 1 and self._turn is not None:
            self._cap(self._outer)

    def drop(self) -> None:
        self._lifted -= 1
        if not self._lifted and self._turn is not None:
            self._cap(self._turn[2])

    def describe(self, zone: int) -> str:
        """What a robot out of memory is told (the message of its MemoryError)."""
        mb = 1024**2
        shared = f"the memory limit of {self.limit // mb} MB shared by {self.robots} robots" if self.robots > 1 \
            else f"the memory limit of {self.limit // mb} MB"
        return (f"robot {zone} ran out of its share of memory: {self.share // mb} MB ({shared}; "
                f"robocon record --memory-limit sets it)")


class _Engine:
    """`with account.engine:`: lift() and drop() as a context manager (reusable, nestable)."""

    __slots__ = ("_account",)

    def __init__(self, account):
        self._account = account

    def __enter__(self):
        self._account.lift()

    def __exit__(self, *exc):
        self._account.drop()
        return False
