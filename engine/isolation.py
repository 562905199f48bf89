"""Each robot's own copy of the `robot` library, so that no robot reaches another's.

On the real robot every program had a process of its own; here four share one. So a robot
gets a fresh copy, made on its first import, of the library (`robot` and its submodules, and
`RobotClient`, the 2019 student simulator's library over it): its focal-length tables, its
marker tables and its classes (a program may monkeypatch `robot.Robot`) are its own.

The copies run the modules' own code (compiled once per process; code holds no state) in a
fresh namespace whose imports go through the robot's import hook, so a copy's own imports
(`from . import vision`) are the robot's copies too. The names stay private however a program
reaches them: through `import`, `__import__`, `importlib` or `sys.modules` (see `match_state`).
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import sys
import types

from robocon.robot.context import current_context

_REAL_IMPORT = __import__

# The private top-level names whose code is run afresh, and where the code lives.
_REAL = {"robot": "robocon.robot", "RobotClient": "robocon.robot.client"}
# The private modules that stand in sys.modules during a match (see match_state).
STAND_INS = ("robot", "robot.vision", "robot.wrapper", "robot.greengiant", "robot.cytron", "robot.log")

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
            # A package's __path__: the library's is no path on this machine (a program may print it).
            path = None if locations is None else []
            found = (spec.loader.get_code(real_name), path)
        _code_cache[real_name] = found
    return found


def _real_name(name: str) -> str:
    top, dot, rest = name.partition(".")
    return _REAL[top] + dot + rest


def is_private(name: str) -> bool:
    """True if module `name` (dotted) is one a robot gets its own copy of."""
    return name.partition(".")[0] in _REAL


class PrivateModules:
    """One robot's copies of the private modules, made on first import.

    `builtins` is the robot's builtins (its `__import__` is the robot's import hook), given to
    every copy, so that the copies import each other and not the process's shared modules.
    """

    def __init__(self, builtins: dict):
        self.builtins = builtins
        self.modules: dict[str, types.ModuleType] = {}

    def load(self, name: str) -> types.ModuleType:
        """This robot's copy of module `name`, loading its parents first."""
        module = self.modules.get(name)
        if module is not None:
            return module
        parent, _, child = name.rpartition(".")
        if parent:
            self.load(parent)
        code, path = _code(_real_name(name))
        is_package = path is not None
        if code is None:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        module = types.ModuleType(name)
        module.__dict__.update(__builtins__=_with_the_simulator(self.builtins), __package__=name if is_package else parent,
                               __spec__=None, __loader__=None)
        if is_package:
            module.__path__ = list(path)
        self.modules[name] = module
        try:
            exec(code, module.__dict__)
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

def _with_the_simulator(builtins: dict) -> dict:
    """Builtins whose import of `robocon` is always the simulator's: the library talks to it
    (robocon.robot.context), whatever the program keeps beside it (even a robocon.py)."""
    real = builtins["__import__"]

    def __import__(name, globals=None, locals=None, fromlist=(), level=0):
        if not level and name.partition(".")[0] == "robocon":
            return _REAL_IMPORT(name, globals, locals, fromlist, level)
        return real(name, globals, locals, fromlist, level)

    return {**builtins, "__import__": __import__}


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
    running robot's copies (outside robots, for the process's modules)."""
    saved_modules = {name: sys.modules.get(name) for name in STAND_INS}
    for name in STAND_INS:
        _code(_real_name(name))   # found now: finding a module looks in sys.modules first
        sys.modules[name] = _PerRobot(name, importlib.import_module(_real_name(name)))
    try:
        yield
    finally:
        for name, module in saved_modules.items():
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module
