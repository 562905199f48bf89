"""What a robot program may reach when a match is recorded with --untrusted (`untrusted = true`).

The robots share one Python process with the engine. Without --untrusted they are contained
against faults and accidents, but a program that sets out to can reach the engine's objects
(gc.get_objects(), frames, robocon's own modules) and change the other robots, the tokens and
the score. With --untrusted, a program's own code (its modules, and what it runs through exec,
eval and compile) is held to the rules below, kept in this one place:

- IMPORTS: only the modules of ALLOWED_MODULES, besides its own modules, `robot` and
  `RobotClient`. It gets each as a copy of its own (what it sets on one stays its own), whose
  submodules are checked as they are reached: `os.sys` is its own `sys`, `numpy.ctypeslib` is
  refused.
- ATTRIBUTES: none of FORBIDDEN_ATTRIBUTES of anything (frames, code, closures, the owner of a
  bound method, a function's globals, a class's subclasses); no private attribute (`_name`,
  `__dict__`; SAFE_DUNDERS are readable) of the engine's objects (its Robot and what it
  returns, its streams and files); no changing the engine's classes, objects or functions, and
  no module's `__dict__` nor a built-in type's (object's and type's hold the raw setters). The
  same through getattr(), setattr(), delattr(), hasattr(), vars(), operator.attrgetter() and
  methodcaller() and string.Formatter; the generic setters (`object.__setattr__`,
  `type.__setattr__`, `super().__setattr__`, however a program comes by them) check at the
  call what they are asked to set, and the library functions that set a class's attributes
  (dataclasses.dataclass, functools.total_ordering & co.) refuse the engine's.
- NAMES: `globals()`, and `vars()` and `locals()` of a module's namespace, which hold the
  simulator's time-charging hooks; `__builtins__`. (No program may name the hooks themselves,
  `__robocon_*`, with or without --untrusted: engine/instrument.py refuses them.)
- FUNCTIONS that hand out frames or the module table: sys._getframe, sys.modules & co.
  (SYS_REFUSED), traceback.walk_stack and walk_tb, logging.currentframe (MODULE_REFUSED); exec()
  and eval() of a code object the program's own compile() did not make, or in a namespace of
  its own (it could change the hooks there).

Each refusal is a PermissionError at the program's line, naming what it tried. This raises the
bar for a program that sets out to cheat; it is not a security boundary (CPython cannot confine
code that runs inside it): for code nobody can vouch for, run it in a machine of its own.
"""

from __future__ import annotations

import _string
import abc
import builtins
import dataclasses
import functools
import operator
import string
import sys
import types

# The modules a program may import with --untrusted: top-level names, with their submodules
# unless REFUSED_SUBMODULES names them. Left out on purpose: gc, ctypes, inspect, robocon,
# greenlet, importlib, types, weakref, ast, pickle and marshal (code and objects from bytes),
# threading, _thread, subprocess and multiprocessing (refused in any case: engine/patches.py).
ALLOWED_MODULES = frozenset("""
    robot RobotClient atexit __future__ abc argparse array asyncio base64 binascii bisect builtins calendar cmath codecs
    collections colorsys contextlib copy csv dataclasses datetime decimal difflib enum errno fnmatch
    fractions functools hashlib heapq hmac io itertools json keyword locale logging math numbers
    numpy operator os posixpath pprint queue random re reprlib select selectors shlex signal socket
    stat statistics string struct sys textwrap time timeit traceback typing unicodedata uuid
    warnings zlib Queue
    """.split())
REFUSED_SUBMODULES = frozenset({"numpy.ctypeslib", "numpy.f2py", "numpy.distutils", "numpy.testing",
                                "asyncio.subprocess", "asyncio.base_subprocess", "logging.config"})

# Refused of every object: what leads to frames, code, closures' cells, the owner of a bound
# method, a function's globals (the engine's, for the engine's functions), descriptors' raw
# access, or every class of the process (from which a program could change the engine's).
FORBIDDEN_ATTRIBUTES = frozenset("""
    gi_frame gi_code cr_frame cr_code ag_frame ag_code tb_frame f_back f_globals f_locals f_builtins
    f_code cell_contents get_stack __self__ __globals__ __closure__ __code__ __func__ __subclasses__
    __getattribute__ __builtins__ __reduce__ __reduce_ex__ __get__ __set__ __delete__ __objclass__
    """.split())

# What a program may still read of the engine's objects (and their classes): their names, their
# operators and protocols; no other dunder, no `_private` name.
SAFE_DUNDERS = frozenset("""
    __name__ __qualname__ __doc__ __module__ __class__ __mro__ __repr__ __str__ __format__ __eq__ __ne__
    __lt__ __le__ __gt__ __ge__ __hash__ __bool__ __len__ __iter__ __next__ __contains__ __getitem__
    __enter__ __exit__ __call__ __index__ __int__ __float__
    """.split())

# The robot's `sys`: names refused (the module table, the import system, frames, tracing).
SYS_REFUSED = frozenset({"modules", "meta_path", "path_hooks", "path_importer_cache", "settrace",
                         "setprofile", "gettrace", "getprofile", "monitoring", "getrefcount", "getobjects",
                         "call_tracing"})
# Names refused in the robot's copies of standard modules.
MODULE_REFUSED = {
    "traceback": frozenset({"walk_stack", "walk_tb"}),
    "logging": frozenset({"currentframe"}),
    # what os would do to the disk outside the robot's folder (open, stat, remove & co. are kept
    # to its folder in any case: engine/process.py)
    "os": frozenset({"register_at_fork", "truncate", "ftruncate", "chmod", "lchmod", "fchmod", "chown", "lchown",
                     "fchown", "link", "symlink", "utime", "mkfifo", "mknod", "chroot", "chflags", "lchflags"}),
    "io": frozenset({"FileIO"}),
}

# Objects of types from these modules are the engine's (the robot's `robot` module and what it
# hands out are robocon.robot's).
ENGINE_MODULES = frozenset({"robocon", "greenlet", "robot", "RobotClient"})

_WHY = "refused with --untrusted: a robot program may not reach the simulator or the other robots"


def refused(what: str) -> PermissionError:
    return PermissionError(f"{what}: {_WHY} (engine/untrusted.py lists what it may use)")


def _engine_module(module) -> bool:
    return isinstance(module, str) and module.partition(".")[0] in ENGINE_MODULES


# An ordinary type -> whether its instances are the engine's: a cache for the check every
# attribute set goes through (bounded: a program may make classes without end).
_INSTANCES_OWNED: dict[type, bool] = {}
_CACHED_TYPES = 10_000
_FUNCTION = types.FunctionType   # never cached: whose a function is, is its own __module__


def _engine_owned(obj) -> bool:
    """Whether `obj` is the engine's: a module of robocon's (or the program's `robot`), or an
    instance or class of a type defined there."""
    cls = type(obj)
    owned = _INSTANCES_OWNED.get(cls)
    if owned is not None:
        return owned
    if cls is _FUNCTION:   # the engine's functions (their defaults, their __dict__): each its own
        return _engine_module(obj.__module__)
    if isinstance(obj, types.ModuleType):
        return _engine_module(getattr(obj, "__name__", None))
    if isinstance(obj, type):
        return _engine_module(getattr(obj, "__module__", None))
    if len(_INSTANCES_OWNED) >= _CACHED_TYPES:
        _INSTANCES_OWNED.clear()
    owned = _INSTANCES_OWNED[cls] = _engine_module(getattr(cls, "__module__", None))
    return owned


def check_attribute(obj, name: str, store: bool = False) -> None:
    """Raise the refusal if robot code may not get (store: set or delete) `obj.<name>`."""
    if name in FORBIDDEN_ATTRIBUTES or name.startswith("__robocon"):
        raise refused(f"the attribute {name}")
    if (store or (name[:1] == "_" and name not in SAFE_DUNDERS)) and _engine_owned(
            # super(C, x) reaches x's attributes (and its class's): it is x's for these rules
            target := obj.__self__ if type(obj) is super and obj.__self__ is not None else obj):
        owner = (target.__qualname__ if isinstance(target, types.FunctionType) else target.__name__
                 if isinstance(target, (type, types.ModuleType)) else type(target).__name__)
        raise refused(f"{'changing ' if store else ''}{owner}.{name}")
    if name in _BY_TYPE:
        _BY_TYPE[name](obj, name, store)
    elif store and (obj is type or obj is object):
        raise refused(f"changing {obj.__name__}.{name}")


def _code_replace(obj, name, store):
    if isinstance(obj, types.CodeType):
        raise refused("code.replace()")


_HEAPTYPE = 1 << 9   # Py_TPFLAGS_HEAPTYPE: a class made by a class statement, not built into Python


def _raw_dict(obj, name, store):
    """A module's namespace, and the raw descriptors of Python's built-in types (object's and
    type's hold __setattr__, __getattribute__, __reduce_ex__ and __subclasses__ unchecked)."""
    if isinstance(obj, types.ModuleType):
        raise refused(f"the __dict__ of module {obj.__name__}")
    if isinstance(obj, type) and not obj.__flags__ & _HEAPTYPE:
        raise refused(f"the __dict__ of the built-in type {obj.__name__}")


# Names refused of some objects only.
_BY_TYPE = {"replace": _code_replace, "__dict__": _raw_dict}

# The generic setters (object.__setattr__, type.__setattr__ and what any class or super()
# hands out of them) change whatever they are given: robot code gets them checked.
SETTERS = frozenset({"__setattr__", "__delattr__"})


def checked_setter(obj, name):
    """`obj.<name>` (a SETTERS name) as robot code gets it: refusing, at the call, to set or
    delete what a robot may not (an attribute of the engine's classes or objects, of type or
    object), and doing anything else as the real one does: `object.__setattr__(self, ...)` in a
    program's own class works."""
    real = getattr(obj, name)
    bound = isinstance(real, (types.MethodWrapperType, types.MethodType))
    target = real.__self__ if bound else None

    def setter(*args):
        given = (target, *args) if bound else args
        if len(given) > 1 and isinstance(given[1], str):
            check_attribute(given[0], given[1], store=True)
        return real(*args)

    setter.__name__ = setter.__qualname__ = name
    setter.__doc__ = getattr(real, "__doc__", None)
    return setter


class _Setter:
    """What guard() hands robot code in place of an object whose SETTERS name it reads: its one
    attribute (whatever name the code reads it by, which is that name) is the checked setter."""

    __slots__ = ("_setter",)

    def __init__(self, setter):
        object.__setattr__(self, "_setter", setter)

    def __getattribute__(self, name):
        return object.__getattribute__(self, "_setter")


def guard(obj, name, store=False):
    """What the instrumentation calls before a watched attribute (`__robocon_guard__`): `obj`,
    if robot code may have its attribute `name` (a stand-in, for a setter it reads)."""
    check_attribute(obj, name, store)
    if not store and name in SETTERS:
        return _Setter(checked_setter(obj, name))
    return obj


def watched(name: str, store: bool) -> bool:
    """Whether the instrumentation guards an attribute of this name (a load of a public name no
    rule refuses runs as it is, at full speed)."""
    return store or name.startswith("_") or name in FORBIDDEN_ATTRIBUTES or name == "replace"


def check_module(name: str) -> None:
    """Raise the refusal if a robot program may not import the module `name` (dotted)."""
    if name.partition(".")[0] not in ALLOWED_MODULES or any(
            name == refused_name or name.startswith(refused_name + ".") for refused_name in REFUSED_SUBMODULES):
        raise refused(f"import {name}")


class Guard:
    """One robot's rules under --untrusted: the checked builtins it gets, the copies of the
    modules it imports (one per module: `import os` twice gives the same object) and the code
    objects its compile() made (the only ones its exec and eval may run)."""

    def __init__(self, robot_sys: types.ModuleType, robot_builtins: dict):
        # The program's `sys`: the robot's (its argv, path, streams: engine/process.py), without
        # SYS_REFUSED. The robot's library keeps the robot's own.
        self.sys = type(robot_sys)("sys", robot_sys.__doc__)
        self.robot_sys = robot_sys

        def sys_getattr(name):
            if name in SYS_REFUSED or name.startswith("_"):
                raise refused(f"sys.{name}")
            return getattr(robot_sys, name)

        self.sys.__getattr__ = sys_getattr
        self.copies: dict[int, types.ModuleType] = {}
        self.compiled: dict[int, types.CodeType] = {}
        robot_builtins.update(self._builtins())
        self.builtins_module = types.ModuleType("builtins", "Built-in functions, types and other objects.")
        self.builtins_module.__dict__.update(robot_builtins)

    def note_compiled(self, code):
        self.compiled[id(code)] = code
        return code

    def may_run(self, code) -> bool:
        return self.compiled.get(id(code)) is code

    # -- modules --------------------------------------------------------------------------
    def module(self, real):
        """The robot's copy of the module `real` (anything else is returned as it is)."""
        if not isinstance(real, types.ModuleType):
            return real
        name = getattr(real, "__name__", "")
        if name == "sys" or real is self.sys or real is self.robot_sys:
            return self.sys
        if name == "builtins":
            return self.builtins_module
        copy = self.copies.get(id(real))
        if copy is not None:
            return copy
        check_module(name)
        copy = types.ModuleType(name, getattr(real, "__doc__", None))
        refused_names = MODULE_REFUSED.get(name, frozenset())
        overrides = _OVERRIDES.get(name, {})
        # the library's modules (robot): none of their private names, however they are reached
        # (`from robot import _x` reads the module without an attribute the guard sees)
        private = _engine_module(name)
        submodules = {}
        for key, value in vars(real).items():
            if isinstance(value, types.ModuleType):
                submodules[key] = value
            elif key not in refused_names and key != "__getattr__" and not (
                    private and key[:1] == "_" and key not in SAFE_DUNDERS and key != "__all__"):
                copy.__dict__[key] = overrides.get(key, value)

        def __getattr__(attr):
            if attr in refused_names or (private and attr[:1] == "_" and attr not in SAFE_DUNDERS):
                raise refused(f"{name}.{attr}")
            value = submodules[attr] if attr in submodules else getattr(real, attr)
            value = self.module(value)
            copy.__dict__[attr] = value
            return value

        copy.__getattr__ = __getattr__
        self.copies[id(real)] = copy
        return copy

    # -- builtins -------------------------------------------------------------------------
    def _builtins(self) -> dict:
        """getattr, setattr, delattr, hasattr, vars, locals and globals as the robot gets them."""
        missing = object()

        def getattr_(obj, name, default=missing):
            if isinstance(name, str):
                check_attribute(obj, name)
                if name in SETTERS and hasattr(obj, name):
                    return checked_setter(obj, name)
            return getattr(obj, name) if default is missing else getattr(obj, name, default)

        def hasattr_(obj, name):
            if isinstance(name, str):
                check_attribute(obj, name)
            return hasattr(obj, name)

        def setattr_(obj, name, value):
            if isinstance(name, str):
                check_attribute(obj, name, store=True)
            setattr(obj, name, value)

        def delattr_(obj, name):
            if isinstance(name, str):
                check_attribute(obj, name, store=True)
            delattr(obj, name)

        def own_locals(what):
            frame = sys._getframe(2)
            if frame.f_locals is frame.f_globals:
                raise refused(f"{what} of a module's namespace")
            return frame.f_locals

        def vars_(*args):
            if not args:
                return own_locals("vars()")
            obj, = args
            if isinstance(obj, (type, types.ModuleType)) or _engine_owned(obj):
                raise refused(f"vars() of {type(obj).__name__} {getattr(obj, '__name__', '')}".rstrip())
            return vars(obj)

        def locals_():
            return own_locals("locals()")

        def globals_():
            raise refused("globals()")

        made = {"getattr": getattr_, "hasattr": hasattr_, "setattr": setattr_, "delattr": delattr_, "vars": vars_,
                "locals": locals_, "globals": globals_}
        for name, func in made.items():
            real = getattr(builtins, name)
            func.__name__ = func.__qualname__ = name
            func.__doc__ = real.__doc__
        return made


def _attrgetter(attr, *attrs):
    """operator.attrgetter, refusing the names a robot may not get."""
    for dotted in (attr, *attrs):
        if isinstance(dotted, str):
            for name in dotted.split("."):
                if name.startswith("_") or name in FORBIDDEN_ATTRIBUTES or name == "replace":
                    raise refused(f"operator.attrgetter({dotted!r})")
    return operator.attrgetter(attr, *attrs)


_attrgetter.__doc__ = operator.attrgetter.__doc__


def _methodcaller(name, /, *args, **kwargs):
    """operator.methodcaller, refusing the names a robot may not call by name (`__setattr__`)."""
    if isinstance(name, str) and (name.startswith("_") or name in FORBIDDEN_ATTRIBUTES):
        raise refused(f"operator.methodcaller({name!r})")
    return operator.methodcaller(name, *args, **kwargs)


_methodcaller.__doc__ = operator.methodcaller.__doc__


class _Formatter(string.Formatter):
    """string.Formatter, whose get_field (which hands out the object a field names, where
    str.format only formats it) gets each attribute as robot code would."""

    def get_field(self, field_name, args, kwargs):
        first, rest = _string.formatter_field_name_split(field_name)
        obj = self.get_value(first, args, kwargs)
        for is_attribute, key in rest:
            if is_attribute:
                check_attribute(obj, key)
                obj = getattr(obj, key)
            else:
                obj = obj[key]
        return obj, first


_Formatter.__module__, _Formatter.__qualname__ = "string", "Formatter"


def _not_of_the_engine(what, func, decorator=False):
    """`func` (a library function that sets attributes of the class it is given), refusing the
    engine's classes; decorator: called without the class, it returns the decorator to check."""

    def checked(*args, **kwargs):
        if args and _engine_owned(args[0]):
            raise refused(f"{what}() of {getattr(args[0], '__name__', type(args[0]).__name__)}")
        result = func(*args, **kwargs)
        return _not_of_the_engine(what, result) if decorator and not args else result

    checked.__name__, checked.__qualname__, checked.__doc__ = func.__name__, func.__qualname__, func.__doc__
    return checked


_UPDATE_WRAPPER = _not_of_the_engine("functools.update_wrapper", functools.update_wrapper)

# The robot's copies of allowed modules get these in place of the real names (what would
# reach past the rules above from inside the standard library's own code).
_OVERRIDES = {
    "operator": {"attrgetter": _attrgetter, "methodcaller": _methodcaller},
    "string": {"Formatter": _Formatter},
    "dataclasses": {"dataclass": _not_of_the_engine("dataclasses.dataclass", dataclasses.dataclass, True)},
    "functools": {"total_ordering": _not_of_the_engine("functools.total_ordering", functools.total_ordering),
                  "update_wrapper": _UPDATE_WRAPPER,
                  "wraps": lambda wrapped, assigned=functools.WRAPPER_ASSIGNMENTS, updated=functools.WRAPPER_UPDATES:
                  functools.partial(_UPDATE_WRAPPER, wrapped=wrapped, assigned=assigned, updated=updated)},
    "abc": {"update_abstractmethods": _not_of_the_engine("abc.update_abstractmethods", abc.update_abstractmethods)},
}
