"""Each robot's own copies of the modules a program can change, so that no robot reaches another's.

On the real robot every program had a process of its own; here four share one. So a robot
gets fresh copies, made on its first import, of every module whose state a program can
configure and another program would feel:

- `robot` and its submodules (the 2019 library), and `RobotClient` (the 2019 student
  simulator's library, over it): its focal-length tables, its classes (a program may
  monkeypatch `robot.Robot`), its loggers;
- `logging` (and `logging.handlers`, `logging.config`): handlers, levels, `basicConfig`,
  `disable`, the logger classes and the record factory are all module state;
- `warnings`: the filters (`simplefilter`, `catch_warnings`), `showwarning` and the once-registry,
  for warnings from the program and from C code alike;
- `atexit`: the functions a program registers run when that program ends, in its own robot,
  never in the process after the match.

The copies run the modules' own code (compiled once per process; code holds no state) in a
fresh namespace whose imports go through the robot's import hook, so a copy's own imports
(`from . import vision`, `import logging`) are the robot's copies too. The names stay private
however a program reaches them: through `import`, `importlib.import_module`, `__import__` or
`sys.modules` (see `match_state`).

Other standard-library state a program can set is already per robot: `random` and
`numpy.random` draw from the robot's own seeded streams (patches.py), and `decimal`'s context is
per greenlet, so per robot.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import os
import sys
import types

from robocon.robot.context import current_context

_REAL_IMPORT = __import__

# The private top-level names whose code is run afresh, and where the code lives.
_REAL = {"robot": "robocon.robot", "RobotClient": "robocon.robot.client", "logging": "logging",
         "warnings": "warnings"}
# The private top-level names the simulator provides itself.
_OWN = ("atexit",)
# The private modules that stand in sys.modules during a match (see match_state).
STAND_INS = ("robot", "robot.vision", "robot.wrapper", "robot.greengiant", "robot.cytron", "robot.log",
             "warnings")

_code_cache: dict[str, tuple] = {}   # real module name -> (code, __path__ or None), or (None, None)


def _code(real_name: str):
    found = _code_cache.get(real_name)
    if found is None:
        try:
            spec = importlib.util.find_spec(real_name)
        except ModuleNotFoundError:
            spec = None
        if spec is None or spec.loader is None or not hasattr(spec.loader, "get_code"):
            found = (None, None)
        else:
            locations = spec.submodule_search_locations
            # A package's __path__: the standard library's own (logging reads it); the library's
            # is no path on this machine (a program may print it).
            path = None if locations is None else [] if real_name.startswith("robocon.") else list(locations)
            found = (spec.loader.get_code(real_name), path)
        _code_cache[real_name] = found
    return found


def _real_name(name: str) -> str:
    top, dot, rest = name.partition(".")
    return _REAL[top] + dot + rest


def is_private(name: str) -> bool:
    """True if module `name` (dotted) is one a robot gets its own copy of."""
    top = name.partition(".")[0]
    return top in _REAL or top in _OWN


class PrivateModules:
    """One robot's copies of the private modules, made on first import.

    `builtins` is the robot's builtins (its `__import__` is the robot's import hook), given to
    every copy, so that the copies import each other and not the process's shared modules.
    """

    def __init__(self, builtins: dict, free=contextlib.nullcontext):
        """free(): a context in which the copies load without charging the robot CPU time."""
        self.builtins = builtins
        self.free = free
        self.modules: dict[str, types.ModuleType] = {}
        self.exit_functions: list = []       # what the program registered with its atexit

    def load(self, name: str) -> types.ModuleType:
        """This robot's copy of module `name`, loading its parents first."""
        module = self.modules.get(name)
        if module is not None:
            return module
        parent, _, child = name.rpartition(".")
        if parent:
            self.load(parent)
        if name in _OWN:
            module = self.modules[name] = _atexit_module(self.exit_functions)
            return module
        code, path = _code(_real_name(name))
        is_package = path is not None
        if code is None:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        module = types.ModuleType(name)
        builtins = self.builtins
        if name.partition(".")[0] in ("robot", "RobotClient"):
            builtins = _with_the_simulator(builtins)
        elif name == "warnings":
            builtins = _without_c_warnings(builtins)
        elif name.partition(".")[0] == "logging":
            builtins = _without_fork_hooks(builtins)
        module.__dict__.update(__builtins__=builtins, __package__=name if is_package else parent,
                               __spec__=None, __loader__=None)
        if is_package:
            module.__path__ = list(path)
        self.modules[name] = module
        try:
            with self.free():
                exec(code, module.__dict__)
                if name == "warnings":
                    _default_filters(module)
        except BaseException:
            del self.modules[name]
            raise
        if parent:
            setattr(self.modules[parent], child, module)
        return module

    def import_(self, name: str, fromlist) -> types.ModuleType:
        """`__import__(name, fromlist=fromlist)` for a private module."""
        module = self.load(name)
        if not fromlist:
            return self.modules[name.partition(".")[0]]
        if hasattr(module, "__path__"):
            for item in fromlist:
                if item != "*" and not hasattr(module, item) and _code(_real_name(f"{name}.{item}"))[0]:
                    self.load(f"{name}.{item}")
        return module

    def run_exit_functions(self, report):
        """Call what the program registered with atexit, last first, as Python does when a
        program ends; `report(text, exc)` is told of each that raises (the rest still run)."""
        while self.exit_functions:
            func, args, kwargs = self.exit_functions.pop()
            try:
                func(*args, **kwargs)
            except (Exception, SystemExit) as exc:
                name = getattr(func, "__qualname__", None) or type(func).__name__
                report(f"Exception ignored in atexit callback: <function {name}>", exc)


def _atexit_module(functions: list) -> types.ModuleType:
    """A robot's `atexit`: the same functions, keeping the robot's list of what to call at its end."""
    module = types.ModuleType("atexit", "Register functions to be called when the robot's program ends.")

    def register(func, *args, **kwargs):
        if not callable(func):
            raise TypeError("the first argument must be callable")
        functions.append((func, args, kwargs))
        return func

    def unregister(func):
        functions[:] = [entry for entry in functions if entry[0] != func]

    def _clear():
        functions.clear()

    def _ncallbacks():
        return len(functions)

    def _run_exitfuncs():
        while functions:
            func, args, kwargs = functions.pop()
            func(*args, **kwargs)

    for f in (register, unregister, _clear, _ncallbacks, _run_exitfuncs):
        f.__module__ = "atexit"
        setattr(module, f.__name__, f)
    return module


def _with_the_simulator(builtins: dict) -> dict:
    """Builtins whose import of `robocon` is always the simulator's: the library talks to it
    (robocon.robot.context), whatever the program keeps beside it (even a robocon.py)."""
    real = builtins["__import__"]

    def __import__(name, globals=None, locals=None, fromlist=(), level=0):
        if not level and name.partition(".")[0] == "robocon":
            return _REAL_IMPORT(name, globals, locals, fromlist, level)
        return real(name, globals, locals, fromlist, level)

    return {**builtins, "__import__": __import__}


def _without_c_warnings(builtins: dict) -> dict:
    """Builtins whose import of `_warnings` fails, so a copy of `warnings` keeps its own state (the
    C module's filters are the process's)."""
    real = builtins["__import__"]

    def __import__(name, globals=None, locals=None, fromlist=(), level=0):
        if name == "_warnings" and not level:
            raise ImportError("No module named '_warnings'", name=name)
        return real(name, globals, locals, fromlist, level)

    return {**builtins, "__import__": __import__}


def _without_fork_hooks(builtins: dict) -> dict:
    """Builtins whose `os` has no `register_at_fork`: `logging` registers fork hooks, which the
    process would keep (and with them the copy, its robot and the match) until it exits. A robot
    cannot fork, so the copy takes the path Python takes where there are none."""
    real = builtins["__import__"]

    def __import__(name, globals=None, locals=None, fromlist=(), level=0):
        if name == "os" and not level:
            return _OS_WITHOUT_FORK_HOOKS
        return real(name, globals, locals, fromlist, level)

    return {**builtins, "__import__": __import__}


def _os_without_fork_hooks():
    view = types.ModuleType("os", os.__doc__)

    def __getattr__(name):
        if name == "register_at_fork":
            raise AttributeError(name)
        return getattr(os, name)

    view.__getattr__ = __getattr__
    return view


_OS_WITHOUT_FORK_HOOKS = _os_without_fork_hooks()


def _default_filters(module) -> None:
    """A `warnings` copy's filters as Python starts with them (whatever -W options this process
    was started with), and the names Python's C machinery reads its state by."""
    module._defaultaction = module.defaultaction
    module._onceregistry = module.onceregistry
    module.resetwarnings()
    module.filterwarnings("default", category=DeprecationWarning, module="__main__", append=True)
    for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
        module.simplefilter("ignore", category=category, append=True)


class _PerRobot(types.ModuleType):
    """Stands in `sys.modules` for a private module during a match: every attribute read, write
    and delete goes to the running robot's own copy (outside robots, to the process's module)."""

    def __init__(self, name, shared):
        super().__init__(name)
        object.__setattr__(self, "_robocon_private", (name, shared))

    def _target(self):
        name, shared = object.__getattribute__(self, "_robocon_private")
        private = getattr(current_context(), "private_modules", None)
        return shared if private is None else private.load(name)

    def __getattribute__(self, attr):
        return getattr(_PerRobot._target(self), attr)

    def __setattr__(self, attr, value):
        setattr(_PerRobot._target(self), attr, value)

    def __delattr__(self, attr):
        delattr(_PerRobot._target(self), attr)

    def __dir__(self):
        return dir(_PerRobot._target(self))


@contextlib.contextmanager
def match_state():
    """For the duration of a match: the names in `STAND_INS` stand in `sys.modules` for the
    running robot's copies (outside robots, for the process's modules), and
    `importlib.import_module` in a robot goes through its import hook.

    `warnings` is among them because Python's own machinery finds the filters through
    `sys.modules["warnings"]`: a warning from C code (numpy's, say) or from a shared module
    meets the filters of the robot whose turn it is, as in a process of its own (and so never
    those of whoever runs the match: a test runner's filters do not reach the match file)."""
    saved_modules = {name: sys.modules.get(name) for name in STAND_INS}
    real_import_module = importlib.import_module
    for name in STAND_INS:
        _code(_real_name(name))   # found now: finding a module looks in sys.modules first
        sys.modules[name] = _PerRobot(name, real_import_module(_real_name(name)))

    def import_module(name, package=None):
        hook = getattr(current_context(), "import_module", None)
        if hook is None:
            return real_import_module(name, package)
        return hook(name, package)

    import_module.__doc__ = real_import_module.__doc__
    importlib.import_module = import_module
    try:
        yield
    finally:
        importlib.import_module = real_import_module
        for name, module in saved_modules.items():
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module
