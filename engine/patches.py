"""Simulated time, seeded randomness and captured output for robot code only.

While a match runs, `patched()` replaces functions of the `time`, `random` and `os` modules and
`sys.stdout`/`sys.stderr` with versions that look up the running robot through the current
greenlet (the one sanctioned lookup). Inside a robot they use its simulated clock, its own
random stream and its log; anywhere else (the engine, the CLI) they call the originals.

What cannot run in simulated time, or would reach beyond the robot (other processes, threads,
signals, the network, the state of the shared process), is refused at the call for that robot
only: the table REFUSED below is the whole list. Waiting in a selector (asyncio's event loop),
on a lock, an event or a queue (engine/waits.py) passes simulated time. Code a program compiles
itself (exec, eval, compile) is instrumented like its modules, so its loops cost time too.
"""

from __future__ import annotations

import __future__
import ast
import builtins
import calendar
import contextlib
import datetime as _datetime
import functools
import importlib
import io
import operator
import os
import random
import select
import selectors
import signal
import socket
import sys
import threading
import time
import types
from collections.abc import MutableMapping

from robocon.engine.instrument import CHECK, GUARD, ITER, TICK, compile_instrumented
from robocon.engine.process import SysModule
from robocon.engine.scheduler import ProgramExit
from robocon.engine.untrusted import refused
from robocon.engine.waits import patch_waits, wait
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
    return {name: _Builtin(func, orig[name]) for name, func in funcs.items()}


class _Builtin:
    """A replacement that behaves like the built-in function it replaces: it does not become a
    method when stored in a class (logging's `Formatter.converter = time.localtime`)."""

    def __init__(self, func, original):
        self._func = func
        self.__name__, self.__qualname__ = original.__name__, original.__qualname__
        self.__doc__, self.__module__ = original.__doc__, original.__module__

    def __call__(self, *args, **kwargs):
        return self._func(*args, **kwargs)

    def __repr__(self):
        return f"<built-in function {self.__name__}>"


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


def _own_stream(ctx, name, default):
    """The stream a robot's program assigned to sys.<name> (process.SysModule), or `default`."""
    view = ctx.process
    return default if view is None else view.streams.get(name, default)


class _Shared:
    """An object every robot shares (its sys.stdin, stdout and stderr): robot code cannot set
    or delete its attributes (as a real stream's `write` is read-only), so no robot changes
    another's."""

    def _read_only(self, name):
        if _ctx() is not None:
            raise AttributeError(f"{self._what}'s attribute {name!r} is read-only (assign {self._what} "
                                 "itself to a stream of your own: it stays this robot's)")

    def __setattr__(self, name, value):
        self._read_only(name)
        object.__setattr__(self, name, value)

    def __delattr__(self, name):
        self._read_only(name)
        object.__delattr__(self, name)


class _RobotStream(_Shared):
    """sys.stdout / sys.stderr: a robot's writes go to its log (or to the stream its program
    assigned to sys.stdout), everything else passes through."""

    def __init__(self, name, real):
        self._name = name
        self._real = real
        self._what = f"sys.{name}"

    def write(self, text):
        ctx = _ctx()
        if ctx is None:
            return self._real.write(text)
        own = _own_stream(ctx, self._name, self)
        if own is not self:
            # print() finds this object in the real sys module; the program's own stream was
            # assigned on its view of sys.
            return len(text) if own is None else own.write(text)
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


class _RobotStdin(_Shared):
    """sys.stdin: a robot has no keyboard, so it reads end-of-file (or from the stream its
    program assigned to sys.stdin); others read the real stdin."""

    def __init__(self, real):
        self._real = real
        self._what = "sys.stdin"

    def _source(self):
        ctx = _ctx()
        if ctx is None:
            return self._real
        return _own_stream(ctx, "stdin", None)

    def read(self, size=-1):
        source = self._source()
        return "" if source is None or source is self else source.read(size)

    def readline(self, size=-1):
        source = self._source()
        return "" if source is None or source is self else source.readline(size)

    def readlines(self, hint=-1):
        source = self._source()
        return [] if source is None or source is self else source.readlines(hint)

    def __iter__(self):
        source = self._source()
        return iter(()) if source is None or source is self else iter(source)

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


def _patch_interpreter(replace):
    """sys.setrecursionlimit() and sys.set_int_max_str_digits() in a robot set its own: they
    take effect at once, as in a process of its own, and stay in force in its turns only
    (scheduler.INTERPRETER_SETTINGS), so no robot changes how deep another may recurse or how
    long an int it may print, nor the engine's."""
    real_limit, real_digits = sys.setrecursionlimit, sys.set_int_max_str_digits

    def setrecursionlimit(limit, /):
        real_limit(limit)      # refuses what Python refuses (a limit below the current depth)
        ctx = _ctx()
        if ctx is not None:
            ctx.interpreter["recursionlimit"] = sys.getrecursionlimit()

    def set_int_max_str_digits(maxdigits):
        real_digits(maxdigits)
        ctx = _ctx()
        if ctx is not None:
            ctx.interpreter["int_max_str_digits"] = sys.get_int_max_str_digits()

    replace(sys, "setrecursionlimit", _Builtin(setrecursionlimit, real_limit))
    replace(sys, "set_int_max_str_digits", _Builtin(set_int_max_str_digits, real_digits))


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


# --------------------------------------------------------------------------------------------------
# What a robot program may not do

_PROCESSES = ("a robot program cannot start other processes in the simulator; they would run beside the "
              "match on the real clock, and os.fork() would copy the whole simulator")
_THREADS = ("threads cannot run in the simulator: they would make the match non-deterministic; use a loop "
            "with time.sleep() instead")
_SIGNALS = ("a robot program cannot send or schedule signals in the simulator; they would reach the whole "
            "match, on the real clock (time things with time.time() and time.sleep())")
_NETWORK = "a robot program has no network in the simulator; nothing outside the match may change its result"
_SHARED = "a robot program cannot change the process it shares with the other robots"

# Refused in robot code, at the call (for that robot only; the engine and everything outside robot
# code get the real function). Each row: where the functions live (modules, a C module beside
# the module that re-exports it, or "module:Class" for methods), their names, what the program
# is told it called, the error and why.
REFUSED = (
    ("os posix", "fork forkpty system popen posix_spawn posix_spawnp execv execve execl execle execlp "
     "execlpe execvp execvpe spawnv spawnve spawnl spawnle spawnlp spawnlpe spawnvp spawnvpe",
     "os.{}()", PermissionError, _PROCESSES),
    ("_posixsubprocess", "fork_exec", "subprocess", PermissionError, _PROCESSES),
    ("subprocess:Popen", "__init__", "subprocess", PermissionError, _PROCESSES),
    ("multiprocessing.process:BaseProcess", "start", "multiprocessing", PermissionError, _PROCESSES),
    ("_thread", "start_new_thread start_new", "_thread.{}()", RuntimeError, _THREADS),
    ("threading", "_start_new_thread", "threading", RuntimeError, _THREADS),
    ("threading:Thread", "start", "threading.Thread.start()", RuntimeError, _THREADS),
    ("signal _signal", "alarm setitimer pthread_kill raise_signal pthread_sigmask sigwait sigwaitinfo "
     "sigtimedwait pause", "signal.{}()", PermissionError, _SIGNALS),
    ("os posix", "kill killpg", "os.{}()", PermissionError, _SIGNALS),
    ("socket _socket", "create_connection create_server fromfd getaddrinfo getnameinfo gethostbyname "
     "gethostbyname_ex gethostbyaddr", "socket.{}()", PermissionError, _NETWORK),
    ("resource", "setrlimit prlimit", "resource.{}()", PermissionError, _SHARED),
    ("sys", "settrace setprofile", "sys.{}()", PermissionError, _SHARED),
    ("faulthandler", "enable disable register unregister dump_traceback_later cancel_dump_traceback_later",
     "faulthandler.{}()", PermissionError, _SHARED + " (the simulator reports a crash itself, naming the robot)"),
)


def _refusal(real, what, error, why):
    def refused(*args, **kwargs):
        if _ctx() is None:
            return real(*args, **kwargs)
        raise error(f"{what}: {why}")

    refused.__name__, refused.__doc__ = getattr(real, "__name__", "refused"), getattr(real, "__doc__", None)
    return refused


def _refuse(replace):
    """Install the refusals of REFUSED (a module this platform lacks is skipped)."""
    for where, names, what, error, why in REFUSED:
        modules, _, cls = where.partition(":")
        for module_name in modules.split():
            try:
                owner = importlib.import_module(module_name)
            except ImportError:
                continue
            if cls:
                owner = getattr(owner, cls)
            for name in names.split():
                if name in vars(owner):
                    replace(owner, name, _refusal(getattr(owner, name), what.format(name), error, why))


def _patch_sockets(replace):
    """No socket reaches outside the robot: socket.socket() is refused; socket.socketpair(), two
    ends that only talk to each other (asyncio's event loop makes one), is not."""
    real_init, real_pair = socket.socket.__init__, socket.socketpair
    pairing = []

    def __init__(self, family=-1, type=-1, proto=-1, fileno=None):
        if not pairing and _ctx() is not None:
            raise PermissionError(f"socket.socket(): {_NETWORK}")
        real_init(self, family, type, proto, fileno)

    def socketpair(*args, **kwargs):
        pairing.append(True)
        try:
            return real_pair(*args, **kwargs)
        finally:
            pairing.pop()

    replace(socket.socket, "__init__", __init__)
    replace(socket, "socketpair", socketpair)


def _patch_signals(replace):
    """signal.signal & co. in a robot: its own table of handlers, as a process of its own would
    have, installed nowhere (the simulator handles the real process's signals) and never called.
    A program that sets a handler itself is told so; a library doing it (asyncio.run) is not."""
    real = {name: getattr(signal, name) for name in ("signal", "getsignal", "set_wakeup_fd", "siginterrupt")}
    defaults = {signal.SIGINT: signal.default_int_handler}
    defaults.update({getattr(signal, name): signal.SIG_IGN for name in ("SIGPIPE", "SIGXFSZ") if hasattr(signal, name)})

    def number(signalnum):
        n = operator.index(signalnum)
        if not 1 <= n < signal.NSIG:
            raise ValueError("signal number out of range")
        return n

    def f_getsignal(signalnum):
        view = _view()
        if view is None:
            return real["getsignal"](signalnum)
        n = number(signalnum)
        return view.signals.get(n, defaults.get(n, signal.SIG_DFL))

    def f_signal(signalnum, handler):
        view = _view()
        if view is None:
            return real["signal"](signalnum, handler)
        n = number(signalnum)
        if not callable(handler) and handler not in (signal.SIG_IGN, signal.SIG_DFL):
            raise TypeError("signal handler must be signal.SIG_IGN, signal.SIG_DFL, or a callable object")
        if n in (getattr(signal, "SIGKILL", None), getattr(signal, "SIGSTOP", None)):
            raise OSError(22, "Invalid argument")
        previous = f_getsignal(n)
        view.signals[n] = handler
        ctx = _ctx()
        if sys._getframe(1).f_code.co_filename in ctx.files:
            ctx.warn(f"signal.signal({n}, ...) ignored: the simulator handles signals (Ctrl-C ends the match)")
        return previous

    def f_set_wakeup_fd(fd, /, *, warn_on_full_buffer=True):
        view = _view()
        if view is None:
            return real["set_wakeup_fd"](fd, warn_on_full_buffer=warn_on_full_buffer)
        previous, view.wakeup_fd = view.wakeup_fd, operator.index(fd)
        return previous

    def f_siginterrupt(signalnum, flag):
        view = _view()
        if view is None:
            return real["siginterrupt"](signalnum, flag)
        number(signalnum)

    for module_name in ("signal", "_signal"):
        module = sys.modules.get(module_name)
        for func in (f_signal, f_getsignal, f_set_wakeup_fd, f_siginterrupt):
            name = func.__name__[2:]
            if module is not None and name in vars(module):
                func.__doc__ = real[name].__doc__
                replace(module, name, func)


def _patch_selectors(replace):
    """A selector's wait (asyncio's event loop waits in one), select.select(), and poll() of
    select.poll() and select.epoll() objects pass simulated time in a robot:
    nothing but the robot itself can make one of its descriptors ready (it has no threads, no
    other processes and no network), so waiting up to `timeout` is sleeping that long, and
    waiting without one is sleeping for the rest of the match."""

    def simulated(real):
        def select(self, timeout=None):
            ctx = _ctx()
            if ctx is None:
                return real(self, timeout)
            ready = real(self, 0)
            if ready or (timeout is not None and timeout <= 0):
                return ready
            if timeout is not None:
                ctx.sleep(timeout)
                return real(self, 0)
            while not ready:
                ctx.sleep(1.0)
                ready = real(self, 0)
            return ready

        select.__doc__ = real.__doc__
        return select

    for name in ("SelectSelector", "PollSelector", "EpollSelector", "DevpollSelector", "KqueueSelector"):
        cls = getattr(selectors, name, None)
        if cls is not None and "select" in vars(cls):
            replace(cls, "select", simulated(vars(cls)["select"]))

    # select.select() itself, the same way (SelectSelector asks it with a timeout of 0).
    real_select = select.select

    def f_select(rlist, wlist, xlist, timeout=None):
        ctx = _ctx()
        if ctx is None:
            return real_select(rlist, wlist, xlist, timeout)
        ready = real_select(rlist, wlist, xlist, 0)
        if any(ready) or (timeout is not None and timeout <= 0):
            return ready
        if timeout is not None:
            ctx.sleep(timeout)
            return real_select(rlist, wlist, xlist, 0)
        while not any(ready):
            ctx.sleep(1.0)
            ready = real_select(rlist, wlist, xlist, 0)
        return ready

    f_select.__doc__ = real_select.__doc__
    replace(select, "select", f_select)

    # select.poll() and select.epoll() objects made in a robot, the same way.
    for name, unit in (("poll", 1e-3), ("epoll", 1.0), ("devpoll", 1e-3)):   # their timeouts' units
        real_poller = getattr(select, name, None)
        if real_poller is not None:
            replace(select, name, _robot_poller(real_poller, unit))


class _Poller:
    """A select.poll() or select.epoll() object made in robot code: its poll(timeout) waits in
    the robot's simulated time (tried once a turn: engine/waits.py), everything else is the
    real one's."""

    __slots__ = ("_real", "_unit")

    def __init__(self, real, unit):
        self._real, self._unit = real, unit

    def poll(self, timeout=None, *more):
        ctx = _ctx()
        if ctx is None:
            return self._real.poll(timeout, *more)
        seconds = None if timeout is None or timeout < 0 else timeout * self._unit
        found = [self._real.poll(0, *more)]
        if found[0] or seconds == 0:
            return found[0]

        def ready():
            found[0] = self._real.poll(0, *more)
            return bool(found[0])

        wait(ctx, ready, seconds)
        return found[0]

    def __enter__(self):
        self._real.__enter__()
        return self

    def __exit__(self, *exc):
        return self._real.__exit__(*exc)

    def __getattr__(self, name):
        return getattr(self._real, name)


def _robot_poller(real, unit):
    def make(*args, **kwargs):
        poller = real(*args, **kwargs)
        return poller if _ctx() is None else _Poller(poller, unit)

    make.__name__, make.__doc__ = real.__name__, real.__doc__
    return make


# --------------------------------------------------------------------------------------------------
# Code a program compiles itself

_FUTURE_FLAGS = functools.reduce(operator.or_, (getattr(__future__, name).compiler_flag
                                                for name in __future__.all_feature_names))


def _hooks(frame):
    """The hooks of the robot code running in `frame` (the time-charging ones, and the guard of
    --untrusted or None), or None if it is not robot code (the engine, the import system, the
    standard library)."""
    found = frame.f_globals
    return (found[TICK], found[ITER], found[CHECK], found.get(GUARD)) if TICK in found else None


def _guard_of(hooks):
    """The robot's engine.untrusted.Guard, if its match is --untrusted."""
    return None if hooks is None or hooks[3] is None else _ctx().guard


def _make_code_functions(real_compile, real_exec, real_eval):
    """compile, exec and eval as robot code gets them (its builtins, and the `builtins` module
    while a match runs). Called from a robot's own code they instrument what they compile, as
    its modules are (engine/instrument.py), and give it the caller's time-charging hooks, so
    an exec'd loop costs simulated time like any other; from anywhere else they are the real
    ones. Either way they behave as Python's own: the caller's __future__ features are
    inherited, and exec/eval without a namespace use the caller's."""

    def _compile(source, filename, mode, flags, optimize, feature_version, hooks):
        if hooks is not None and not flags & ast.PyCF_ONLY_AST:
            guard = _guard_of(hooks)
            code = compile_instrumented(source, filename, mode, flags, optimize, feature_version,
                                        guard=guard is not None)
            return code if guard is None else guard.note_compiled(code)
        return real_compile(source, filename, mode, flags, True, optimize, _feature_version=feature_version)

    def compile(source, filename, mode, flags=0, dont_inherit=False, optimize=-1, *, _feature_version=-1):
        frame = sys._getframe(1)
        if not dont_inherit:
            flags |= frame.f_code.co_flags & _FUTURE_FLAGS
        return _compile(source, filename, mode, flags, optimize, _feature_version, _hooks(frame))

    def code_of(source, mode, frame, hooks):
        if isinstance(source, types.CodeType):
            guard = _guard_of(hooks)
            if guard is not None and not guard.may_run(source):
                raise refused(f"{mode}() of a code object the program's compile() did not make")
            return source
        if mode == "eval":
            if isinstance(source, str):
                source = source.lstrip(" \t")
            elif isinstance(source, (bytes, bytearray)):
                source = bytes(source).lstrip(b" \t")
        return _compile(source, "<string>", mode, frame.f_code.co_flags & _FUTURE_FLAGS, -1, -1, hooks)

    def namespace(frame, globals, locals, hooks):
        if globals is not None and globals is not frame.f_globals and _guard_of(hooks) is not None:
            # It could change the hooks in a namespace of its own (engine/untrusted.py).
            raise refused(f"{sys._getframe(1).f_code.co_name}() in a namespace of the program's own")
        if globals is None:
            globals = frame.f_globals
            if locals is None:
                locals = frame.f_locals
        if isinstance(globals, dict):
            globals.setdefault("__builtins__", frame.f_builtins)
            if hooks is not None:
                globals[TICK], globals[ITER], globals[CHECK] = hooks[:3]
                if hooks[3] is not None:
                    globals[GUARD] = hooks[3]
        return globals, locals

    def exec(source, globals=None, locals=None, /, *, closure=None):
        frame = sys._getframe(1)
        hooks = _hooks(frame)
        source = code_of(source, "exec", frame, hooks)
        globals, locals = namespace(frame, globals, locals, hooks)
        if closure is not None:
            return real_exec(source, globals, locals, closure=closure)
        return real_exec(source, globals, locals)

    def eval(source, globals=None, locals=None, /):
        frame = sys._getframe(1)
        hooks = _hooks(frame)
        source = code_of(source, "eval", frame, hooks)
        globals, locals = namespace(frame, globals, locals, hooks)
        return real_eval(source, globals, locals)

    for func, real in ((compile, real_compile), (exec, real_exec), (eval, real_eval)):
        func.__doc__ = real.__doc__
    return {"compile": compile, "exec": exec, "eval": eval}


CODE_BUILTINS = _make_code_functions(builtins.compile, builtins.exec, builtins.eval)   # the sandbox hands them out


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

    # Each robot's sys.stdin, stdout and stderr are its own, on the real module too (process.py).
    replace(sys, "__class__", SysModule)
    time_orig = {name: getattr(time, name) for name in dir(time) if not name.startswith("_")}
    time_funcs = _make_time_functions(time_orig)
    for name, func in time_funcs.items():
        replace(time, name, func)
    setattr(time.time, _PATCHED, True)
    patch_waits(replace, time_orig, time_funcs)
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
    # kept to that robot, and the match goes on.
    real_chdir, real_fchdir = os.chdir, os.fchdir

    def f_chdir(path):
        ctx = _ctx()
        if ctx is None:
            return real_chdir(path)
        raise PermissionError("os.chdir() is not allowed in the simulator: every robot shares one working "
                              "folder; open files by their path instead")

    def f_fchdir(fd):
        ctx = _ctx()
        if ctx is None:
            return real_fchdir(fd)
        raise PermissionError("os.fchdir() is not allowed in the simulator: every robot shares one working "
                              "folder; open files by their path instead")

    _patch_process(replace)
    _patch_interpreter(replace)
    _refuse(replace)
    _patch_sockets(replace)
    _patch_signals(replace)
    _patch_selectors(replace)
    for name, func in CODE_BUILTINS.items():
        replace(builtins, name, func)
    replace(os, "chdir", f_chdir)
    replace(os, "fchdir", f_fchdir)
    replace(sys, "stdin", _RobotStdin(sys.stdin))
    replace(sys, "stdout", _RobotStream(Stream.STDOUT, sys.stdout))
    replace(sys, "stderr", _RobotStream(Stream.STDERR, sys.stderr))
    try:
        yield
    finally:
        for obj, name, value in reversed(saved):
            setattr(obj, name, value)
