"""Waits on locks, events, conditions and queues pass simulated time in a robot, as time.sleep does.

A robot program has one thread and may start no other (engine/patches.py refuses them), so a
lock it cannot take now, an event it has not set or a queue it has not filled stays that way
while it waits: only another robot, in its own turn, could change it. A blocking wait in robot
code therefore tries again at each of the robot's turns, in simulated time, until its timeout has
passed: `threading.Event().wait(0.5)` is a sleep of 0.5 s, charged to that robot as a sleep, and
the match never waits in real time. A wait without a timeout waits for the rest of the match,
with a warning at the program's line (on the robot it would hang for good).

What is patched: the lock factories (`threading.Lock`, and `_thread.allocate_lock`, through
which `threading.Condition`, `Event`, `Semaphore`, `Barrier` and `queue.Queue` wait),
`queue.SimpleQueue`, and the clocks the standard library bound before the match (`threading`'s
and `queue`'s monotonic, `sched`'s and `timeit`'s defaults), so their timeouts count the
robot's time. A lock made in robot code behaves as a real one anywhere else (the engine).
"""

from __future__ import annotations

import _queue
import _thread
import sys

from robocon.formats.units import NS
from robocon.robot.context import current_context as _ctx

_allocate = _thread.allocate_lock   # bound before any patching
_REAL_SIMPLE_QUEUE = _queue.SimpleQueue

FOREVER = ("waits for good on a lock, event, condition, queue or descriptor that nothing can release "
           "or make ready: a robot has no other thread, so it waits for the rest of the match")


def wait(ctx, ready, timeout) -> bool:
    """Wait in `ctx`'s simulated time until ready() is true (tried once per turn) or `timeout`
    seconds have passed (None: to the end of the match). Returns whether ready() came true.
    A wait that times out costs what time.sleep(timeout) costs."""
    if timeout is None:
        ctx.warn_once("wait-forever", FOREVER)
        end = None
    else:
        end = ctx.clock + max(round(timeout * NS), ctx.costs.sleep)
    while True:
        ctx.charge((ctx.deadline if end is None else min(end, ctx.deadline)) - ctx.clock)
        if ready():
            return True
        if end is not None and ctx.clock >= end:
            return False


class RobotLock:
    """What `threading.Lock()` makes in robot code: a real lock whose blocking acquire waits in
    the robot's simulated time."""

    __slots__ = ("_real", "__weakref__")

    def __init__(self):
        self._real = _allocate()

    def acquire(self, blocking=True, timeout=-1):
        ctx = _ctx()
        if ctx is None or not blocking:
            return self._real.acquire(blocking, timeout)
        if timeout != -1 and timeout < 0:
            raise ValueError("timeout value must be a non-negative number")
        try_now = self._real.acquire
        return try_now(False) or wait(ctx, lambda: try_now(False), None if timeout == -1 else timeout)

    def release(self):
        self._real.release()

    def locked(self):
        return self._real.locked()

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self._real.release()

    def _at_fork_reinit(self):
        self._real._at_fork_reinit()

    def __repr__(self):
        return repr(self._real).replace("_thread.lock", "lock", 1)

    acquire_lock, release_lock, locked_lock = acquire, release, locked


def allocate_lock():
    """threading.Lock(): a RobotLock in robot code, the real lock anywhere else."""
    return _allocate() if _ctx() is None else RobotLock()


class SimpleQueue(_REAL_SIMPLE_QUEUE):
    """queue.SimpleQueue, whose blocking get() waits in a robot's simulated time."""

    __slots__ = ()

    def get(self, block=True, timeout=None):
        ctx = _ctx()
        if ctx is None or not block:
            return super().get(block, timeout)
        if timeout is not None and timeout < 0:
            raise ValueError("'timeout' must be a non-negative number")
        got = []
        take = super().get

        def ready():
            try:
                got.append(take(False))
            except _queue.Empty:
                return False
            return True

        if ready() or wait(ctx, ready, timeout):
            return got[0]
        raise _queue.Empty


SimpleQueue.__module__, SimpleQueue.__qualname__ = "queue", "SimpleQueue"
SimpleQueue.get.__doc__ = _REAL_SIMPLE_QUEUE.get.__doc__

# Clocks the standard library bound at import: (module, name) -> the time function it holds,
# and the functions whose default arguments hold one.
BOUND_CLOCKS = {("threading", "_time"): "monotonic", ("queue", "time"): "monotonic",
                ("timeit", "default_timer"): "perf_counter"}
BOUND_DEFAULTS = (("sched", "scheduler"), ("timeit", "Timer"))


def patch_waits(replace, time_originals, time_patched):
    """Install the above while a match runs (`replace` records what to restore). time_originals
    and time_patched: the time module's functions before patching and their replacements."""
    threading = sys.modules.get("threading")
    for module, name in ((_thread, "allocate_lock"), (_thread, "allocate"), (threading, "Lock"),
                         (threading, "_allocate_lock")):
        if module is not None and getattr(module, name, None) is _allocate:
            replace(module, name, allocate_lock)
    for module in (_queue, sys.modules.get("queue")):   # `queue` imported later takes _queue's
        if module is not None:
            replace(module, "SimpleQueue", SimpleQueue)
    # A module imported later, in a robot, binds the replacements itself.
    for (module_name, name), clock in BOUND_CLOCKS.items():
        module = sys.modules.get(module_name)
        if module is not None and getattr(module, name, None) is time_originals[clock]:
            replace(module, name, time_patched[clock])
    patched = {id(time_originals[name]): func for name, func in time_patched.items()}
    for module_name, cls in BOUND_DEFAULTS:
        init = getattr(getattr(sys.modules.get(module_name), cls, None), "__init__", None)
        defaults = getattr(init, "__defaults__", None)
        if defaults:
            replace(init, "__defaults__", tuple(patched.get(id(value), value) for value in defaults))
