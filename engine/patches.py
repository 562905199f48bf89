"""Simulated time, seeded randomness and captured output for robot code only.

While a match runs, `patched()` replaces functions of the `time`, `random` and `os` modules and
`sys.stdout`/`sys.stderr` with versions that look up the running robot through the current
greenlet (the one sanctioned lookup). Inside a robot they use its simulated clock, its own
random stream and its log; anywhere else (the engine, the CLI) they call the originals.
"""

from __future__ import annotations

import builtins
import calendar
import contextlib
import datetime as _datetime
import io
import os
import random
import signal
import sys
import threading
import time
import types
from collections.abc import MutableMapping

from robocon.engine.scheduler import ProgramExit
from robocon.formats.records import Stream
from robocon.formats.units import EPOCH_NS, NS
from robocon.robot.context import current_context

_RANDOM_FUNCS = (
    "seed random uniform triangular randint choice randrange sample shuffle choices normalvariate "
    "lognormvariate expovariate vonmisesvariate gammavariate gauss betavariate paretovariate "
    "weibullvariate getstate setstate getrandbits randbytes binomialvariate"
).split()


_ctx = current_context  # the running robot's context, None outside robot code
_PATCHED = "_robocon_patched"  # marks the replacement time.time while patched() is in force


def _make_time_functions(orig):
    """The replacements for the `time` module, given its original functions."""

    def clock_ns(ctx):
        return ctx.read_clock()

    def f_time():
        ctx = _ctx()
        return orig["time"]() if ctx is None else (EPOCH_NS + clock_ns(ctx)) / NS

    def f_time_ns():
        ctx = _ctx()
        return orig["time_ns"]() if ctx is None else EPOCH_NS + clock_ns(ctx)

    def monotonic_like(name):
        def f():
            ctx = _ctx()
            return orig[name]() if ctx is None else clock_ns(ctx) / NS

        def f_ns():
            ctx = _ctx()
            return orig[name + "_ns"]() if ctx is None else clock_ns(ctx)

        f.__name__, f_ns.__name__ = name, name + "_ns"
        return f, f_ns

    def f_sleep(seconds):
        ctx = _ctx()
        if ctx is None:
            return orig["sleep"](seconds)
        ctx.sleep(seconds)

    def f_gmtime(secs=None):
        ctx = _ctx()
        if ctx is not None and secs is None:
            secs = (EPOCH_NS + clock_ns(ctx)) / NS
        return orig["gmtime"](secs)

    def f_localtime(secs=None):
        # A robot's local time zone is UTC, so results never depend on the machine's TZ.
        ctx = _ctx()
        if ctx is None:
            return orig["localtime"](secs)
        return f_gmtime(secs)

    def f_mktime(t):
        ctx = _ctx()
        return orig["mktime"](t) if ctx is None else float(calendar.timegm(t))

    def f_strftime(fmt, t=None):
        ctx = _ctx()
        if ctx is None:
            return orig["strftime"](fmt) if t is None else orig["strftime"](fmt, t)
        return orig["strftime"](fmt, f_localtime() if t is None else t)

    def f_asctime(t=None):
        ctx = _ctx()
        if ctx is None:
            return orig["asctime"]() if t is None else orig["asctime"](t)
        return orig["asctime"](f_localtime() if t is None else t)

    def f_ctime(secs=None):
        ctx = _ctx()
        if ctx is None:
            return orig["ctime"](secs)
        return orig["asctime"](f_localtime(secs))

    funcs = {
        "time": f_time, "time_ns": f_time_ns, "sleep": f_sleep, "gmtime": f_gmtime,
        "localtime": f_localtime, "mktime": f_mktime, "strftime": f_strftime,
        "asctime": f_asctime, "ctime": f_ctime,
    }
    for name in ("monotonic", "perf_counter", "process_time", "thread_time"):
        funcs[name], funcs[name + "_ns"] = monotonic_like(name)
    return funcs


def _robot_aware(inst, name, own):
    """inst.<name> outside robots; inside one, the same method of own(ctx), the robot's stream."""
    default = getattr(inst, name)

    def f(*args, **kwargs):
        ctx = _ctx()
        return default(*args, **kwargs) if ctx is None else getattr(own(ctx), name)(*args, **kwargs)

    f.__name__, f.__doc__ = name, default.__doc__
    return f


def _make_random_functions(inst):
    own = lambda ctx: ctx.random  # noqa: E731
    return {name: _robot_aware(inst, name, own) for name in _RANDOM_FUNCS if hasattr(inst, name)}


def _patch_numpy_random(replace):
    """numpy.random's global functions and an unseeded default_rng() draw, in robot code, from
    streams of the robot's own, seeded from the match seed (numpy otherwise seeds from the OS)."""
    npr = sys.modules.get("numpy.random")
    if npr is None:
        return
    inst = npr.mtrand._rand

    def own_state(ctx):
        if ctx.numpy_state is None:
            ctx.numpy_state = npr.RandomState(npr.SeedSequence(ctx.numpy_seed).generate_state(4))
        return ctx.numpy_state

    for name in dir(inst):
        if not name.startswith("_") and callable(getattr(inst, name)) and hasattr(npr, name):
            replace(npr, name, _robot_aware(inst, name, own_state))
    real_default_rng = npr.default_rng

    def default_rng(seed=None):
        ctx = _ctx()
        if ctx is None or seed is not None:
            return real_default_rng(seed)
        ctx.numpy_generators += 1
        return real_default_rng(npr.SeedSequence([*ctx.numpy_seed, ctx.numpy_generators]))

    replace(npr, "default_rng", default_rng)


class _SeededRandom(random.Random):
    """`random.Random()` without a seed draws its seed from the robot's own stream."""

    def seed(self, a=None, version=2):
        ctx = _ctx()
        if a is None and ctx is not None:
            a = ctx.random.getrandbits(128)
        super().seed(a, version)


class _RobotStream:
    """sys.stdout / sys.stderr: a robot's writes go to its log, everything else passes through."""

    def __init__(self, name, real):
        self._name = name
        self._real = real

    def write(self, text):
        ctx = _ctx()
        if ctx is None:
            return self._real.write(text)
        if not isinstance(text, str):
            raise TypeError(f"write() argument must be str, not {type(text).__name__}")
        ctx.write(self._name, text)
        return len(text)

    def flush(self):
        if _ctx() is None:
            self._real.flush()

    def isatty(self):
        return False if _ctx() is not None else self._real.isatty()

    def fileno(self):
        return self._real.fileno()

    @property
    def encoding(self):
        return "utf-8"

    def writable(self):
        return True

    def __getattr__(self, name):
        return getattr(self._real, name)


class _RobotStdin:
    """sys.stdin: a robot has no keyboard, so it reads end-of-file; others read the real stdin."""

    def __init__(self, real):
        self._real = real

    def read(self, size=-1):
        return "" if _ctx() is not None else self._real.read(size)

    def readline(self, size=-1):
        return "" if _ctx() is not None else self._real.readline(size)

    def readlines(self, hint=-1):
        return [] if _ctx() is not None else self._real.readlines(hint)

    def __iter__(self):
        return iter(()) if _ctx() is not None else iter(self._real)

    def isatty(self):
        return False if _ctx() is not None else self._real.isatty()

    def __getattr__(self, name):
        return getattr(self._real, name)


def _view():
    """The running robot's ProcessView, or None outside robots."""
    ctx = _ctx()
    return None if ctx is None else ctx.process


def _in_folder(real, method_name, default_path=None):
    """real(path, ...) outside robots and for paths elsewhere on the machine; inside a robot, for a
    path in its folder, the same operation of its Folder."""

    def f(path=default_path, *args, **kwargs):
        view = _view()
        if view is None:
            return real(*(() if path is None else (path,)), *args, **kwargs)
        rel = view.folder.locate("." if path is None else path)
        if rel is None:
            return real(path, *args, **kwargs)
        return getattr(view.folder, method_name)(rel, path)

    f.__name__, f.__doc__ = real.__name__, real.__doc__
    return f


def _make_open(real_open):
    def open(file, mode="r", buffering=-1, encoding=None, errors=None, newline=None, closefd=True, opener=None):
        view = _view()
        rel = None if view is None else view.folder.locate(file)
        if rel is None:
            return real_open(file, mode, buffering, encoding, errors, newline, closefd, opener)
        return view.folder.open(rel, file, mode, buffering, encoding, errors, newline)

    open.__doc__ = real_open.__doc__
    return open


real_open = builtins.open
robot_open = _make_open(real_open)   # a robot's `open` builtin (the sandbox hands it out)


def _make_two_path(real, what):
    def f(src, dst, *args, **kwargs):
        view = _view()
        if view is None:
            return real(src, dst, *args, **kwargs)
        a, b = view.folder.locate(src), view.folder.locate(dst)
        if a is None and b is None:
            return real(src, dst, *args, **kwargs)
        if a is None or b is None:
            raise PermissionError(f"{what}: {os.fspath(src)!r} -> {os.fspath(dst)!r}: a robot program moves "
                                  "files within its own folder only")
        return view.folder.rename(a, src, b, dst)

    f.__name__ = real.__name__
    return f


class _Environ(MutableMapping):
    """os.environ: inside a robot its own fixed environment, elsewhere the real one."""

    def __init__(self, real):
        self._real = real

    def _env(self):
        view = _view()
        return self._real if view is None else view.environ

    def __getitem__(self, key):
        return self._env()[key]

    def __setitem__(self, key, value):
        if not isinstance(key, str) or not isinstance(value, str):
            raise TypeError(f"str expected, not {type(value if isinstance(key, str) else key).__name__}")
        self._env()[key] = value

    def __delitem__(self, key):
        del self._env()[key]

    def __iter__(self):
        return iter(list(self._env()))

    def __len__(self):
        return len(self._env())

    def __contains__(self, key):
        return key in self._env()

    def __repr__(self):
        return f"environ({dict(self._env())!r})"

    def copy(self):
        return dict(self._env())

    def __getattr__(self, name):
        return getattr(self._real, name)


def _patch_process(replace):
    """The process a robot program sees (engine/process.py): its argv, folder, environment and
    pid, and its folder's files through open(), os and os.path (which call os.stat & co)."""
    replace(os, "environ", _Environ(os.environ))
    replace(sys, "argv", ["main.py"])   # what library code (argparse) reads inside a robot
    real = {name: getattr(os, name) for name in ("getcwd", "getcwdb", "getpid", "getppid")}

    def getcwd():
        view = _view()
        return real["getcwd"]() if view is None else view.folder.virtual("")

    def getcwdb():
        view = _view()
        return real["getcwdb"]() if view is None else os.fsencode(view.folder.virtual(""))

    def getpid():
        view = _view()
        return real["getpid"]() if view is None else view.pid

    def getppid():
        view = _view()
        return real["getppid"]() if view is None else 1

    for func in (getcwd, getcwdb, getpid, getppid):
        func.__doc__ = real[func.__name__].__doc__
        replace(os, func.__name__, func)
    for name, method, default in (("stat", "stat", None), ("lstat", "stat", None), ("listdir", "listdir", "."),
                                  ("scandir", "scandir", "."), ("remove", "remove", None),
                                  ("unlink", "remove", None), ("mkdir", "mkdir", None), ("rmdir", "rmdir", None)):
        replace(os, name, _in_folder(getattr(os, name), method, default))
    for name in ("rename", "replace"):
        replace(os, name, _make_two_path(getattr(os, name), f"os.{name}()"))
    real_os_open = os.open

    def os_open(path, flags, mode=0o777, *, dir_fd=None):
        view = _view()
        if view is None or view.folder.locate(path) is None:
            return real_os_open(path, flags, mode, dir_fd=dir_fd)
        raise PermissionError(f"os.open({os.fspath(path)!r}): not supported for the program's folder in "
                              "the simulator; use open()")

    replace(os, "open", os_open)
    replace(builtins, "open", robot_open)
    replace(io, "open", robot_open)


def make_datetime_module():
    """A `datetime` module for robot code, whose now() and today() read simulated time."""

    class datetime(_datetime.datetime):
        @classmethod
        def now(cls, tz=None):
            ctx = _ctx()
            if ctx is None:
                return _datetime.datetime.now(tz)
            t = (EPOCH_NS + ctx.read_clock()) / NS
            if tz is None:
                return cls.fromtimestamp(t, _datetime.timezone.utc).replace(tzinfo=None)
            return cls.fromtimestamp(t, tz)

        @classmethod
        def today(cls):
            return cls.now()

        @classmethod
        def utcnow(cls):
            return cls.now()

    class date(_datetime.date):
        @classmethod
        def today(cls):
            d = datetime.now()
            return cls(d.year, d.month, d.day)

    module = types.ModuleType("datetime", _datetime.__doc__)
    module.__dict__.update({k: v for k, v in vars(_datetime).items() if not k.startswith("__")})
    module.datetime = datetime
    module.date = date
    return module


@contextlib.contextmanager
def patched():
    """Install the robot-aware replacements for the duration of a match, then restore.

    They replace process-wide functions, so they cannot nest: a second patched() while one is
    in force (a match inside a match) raises RuntimeError rather than saving the replacements
    as the originals."""
    if getattr(time.time, _PATCHED, False):
        raise RuntimeError("robocon's robot-aware patches are already in force: one match runs at a time "
                           "in a process, never one inside another")
    saved = []

    def replace(obj, name, value):
        saved.append((obj, name, getattr(obj, name)))
        setattr(obj, name, value)

    time_orig = {name: getattr(time, name) for name in dir(time) if not name.startswith("_")}
    for name, func in _make_time_functions(time_orig).items():
        replace(time, name, func)
    setattr(time.time, _PATCHED, True)
    for name, func in _make_random_functions(random._inst).items():
        replace(random, name, func)
    replace(random, "Random", _SeededRandom)
    _patch_numpy_random(replace)
    urandom = os.urandom

    def f_urandom(n):
        ctx = _ctx()
        return urandom(n) if ctx is None else ctx.random.randbytes(n)

    replace(os, "urandom", f_urandom)
    real_exit = os._exit

    def f_exit(code):
        ctx = _ctx()
        if ctx is None:
            real_exit(code)
        ctx.exiting = int(code)
        raise ProgramExit(ctx.exiting)

    replace(os, "_exit", f_exit)

    # What a program may not do to the process it shares with three others: each is refused or
    # ignored for that robot, with a line in its log, and the match goes on.
    real_signal, real_chdir, real_start = signal.signal, os.chdir, threading.Thread.start

    def f_signal(signum, handler):
        ctx = _ctx()
        if ctx is None:
            return real_signal(signum, handler)
        ctx.warn(f"signal.signal({signum}, ...) ignored: the simulator handles signals (Ctrl-C ends the match)")
        return signal.getsignal(signum)

    def f_chdir(path):
        ctx = _ctx()
        if ctx is None:
            return real_chdir(path)
        raise PermissionError("os.chdir() is not allowed in the simulator: every robot shares one working "
                              "folder; open files by their path instead")

    def f_start(thread):
        ctx = _ctx()
        if ctx is None:
            return real_start(thread)
        raise RuntimeError("threads cannot run in the simulator: they would make the match "
                           "non-deterministic; use a loop with time.sleep() instead")

    _patch_process(replace)
    replace(signal, "signal", f_signal)
    replace(os, "chdir", f_chdir)
    replace(threading.Thread, "start", f_start)
    replace(sys, "stdin", _RobotStdin(sys.stdin))
    replace(sys, "stdout", _RobotStream(Stream.STDOUT, sys.stdout))
    replace(sys, "stderr", _RobotStream(Stream.STDERR, sys.stderr))
    try:
        yield
    finally:
        for obj, name, value in reversed(saved):
            setattr(obj, name, value)
