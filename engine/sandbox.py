"""Loading and running one robot's program, with its own copies of its helper modules.

Each robot gets its own builtins, whose `__import__` serves the program's own modules (from the
program's folder) as fresh per-robot copies, hands out the robot's own copy of the simulator's
`robot` library whatever sits beside the program (see isolation.py), and gives a `datetime`
that reads simulated time. Every source read is
reported, so the match file can carry all of them. Only this robot's files are instrumented and
appear in its tracebacks, by paths relative to the match's base folder; code the program compiles
itself (its exec, eval and compile: patches.CODE_BUILTINS) is instrumented too.
"""

from __future__ import annotations

import ast
import builtins
import functools
import gc
import importlib.resources
import importlib.util
import linecache
import os
import sys
import traceback
import types
from pathlib import Path, PurePosixPath

from greenlet import GreenletExit

from robocon.engine import python2
from robocon.engine.instrument import CHECK, GUARD, ITER, TICK, compile_tree
from robocon.engine.isolation import PrivateModules, is_private
from robocon.engine.patches import CODE_BUILTINS, make_datetime_module, robot_open
from robocon.engine.process import DataFiles, ProcessView
from robocon.engine.scheduler import ProgramExit
from robocon.engine.untrusted import Guard, check_module, guard
from robocon.formats.records import ErrorRecord, EventKind, RobotStatus, Stream

_real_import = builtins.__import__
_real_print = builtins.print
# Served by the simulator whatever sits beside the program: our `robot`, and `RobotClient` (the 2019
# student simulator's library, whose own RobotClient.py spoke XML-RPC to a server that is gone).
_NEVER_LOCAL = frozenset({"robot", "RobotClient"}) | frozenset(sys.builtin_module_names)


def _no_input(prompt=""):
    raise EOFError("EOF when reading a line (a robot has no keyboard)")


def _no_breakpoint(*args, **kwargs):
    return None


class Program:
    """One robot's program: its builtins, import hook and private module table."""

    def __init__(self, ctx, base_dir: Path, main: str, code_cache: dict | None = None,
                 files: DataFiles | None = None):
        """`main`: the program's path relative to `base_dir`, in POSIX form (as logged).
        code_cache: compiled code by (path, source), shared by the robots of a match so that
        four robots running one program compile it once (code objects hold no robot state).
        files: the match's DataFiles (the program folders' files as the match sees them)."""
        self.ctx = ctx
        self.process = ctx.process = ProcessView(ctx, files or DataFiles(base_dir, ctx.sink), main)
        self.base_dir = Path(base_dir)
        self.main = main
        self.folder = str(PurePosixPath(main).parent)
        self.modules: dict[str, types.ModuleType] = {}
        self.sources: dict[str, str] = {}
        self._local: dict[str, tuple[str, bool] | None] = {}
        self._datetime = make_datetime_module()
        b = dict(vars(builtins))
        b.update(__import__=self._import, print=self._print, input=_no_input, breakpoint=_no_breakpoint,
                 open=robot_open, **CODE_BUILTINS)
        self.builtins = b
        # The hooks the instrumentation calls are closures, not the context's bound methods, so
        # that `__self__` leads nowhere (and no program may name them: engine/instrument.py).
        self._tick, self._check = _make_tick(ctx), _make_check(ctx)
        self._iter = _make_tick_iter(self._tick)
        untrusted = getattr(ctx, "untrusted", False)
        # The private copies (engine/isolation.py) are the library's code: with --untrusted they
        # import as the simulator does, and the program gets them through its guard.
        library = dict(b, __import__=self._library_import) if untrusted else b
        self.private = ctx.private_modules = PrivateModules(library, ctx.free)
        ctx.import_module = self.import_module
        # --untrusted (engine/untrusted.py): its builtins checked, its imports copies of its own
        self.guard = ctx.guard = Guard(self.process.sys, b) if untrusted else None
        self._code_cache = {} if code_cache is None else code_cache
        self.python = getattr(ctx.config, "python", "auto")   # the robot config's `python` key
        self._python2_modules: dict[str, frozenset] = {}      # module name -> its __future__ features
        self._runtime: dict | None = None                     # python2_runtime.py, run for this robot

    # -- sources --------------------------------------------------------------------------
    def _rel(self, *parts) -> str:
        return os.path.normpath(os.path.join(self.folder, *parts)).replace(os.sep, "/")

    def _read(self, rel: str) -> str:
        data = (self.base_dir / rel).read_bytes()
        text = importlib.util.decode_source(data)
        self.sources[rel] = text
        self.ctx.files.add(rel)
        # traceback.print_exc() in a program reads its lines through linecache: from here, never
        # from a disk path that would depend on the folder robocon runs in.
        linecache.cache[rel] = (len(text), None, text.splitlines(True), rel)
        return text

    def _find(self, dotted: str):
        """(relative path, is_package) of a module of the program's own, or None."""
        if dotted in self._local:
            return self._local[dotted]
        parts = dotted.split(".")
        found = None
        if parts[0] not in _NEVER_LOCAL:
            pkg = self._rel(*parts, "__init__.py")
            mod = self._rel(*parts[:-1], parts[-1] + ".py")
            if (self.base_dir / pkg).is_file():
                found = (pkg, True)
            elif (self.base_dir / mod).is_file():
                found = (mod, False)
        self._local[dotted] = found
        return found

    def _globals(self, name, rel, package):
        return {
            "__name__": name,
            "__file__": self.process.file_of(rel),
            "__package__": package,
            "__builtins__": self.builtins,
            "__spec__": None,
            "__loader__": None,
            TICK: self._tick,
            ITER: self._iter,
            CHECK: self._check,
            **({} if self.guard is None else {GUARD: guard}),
        }

    def _load(self, dotted: str) -> types.ModuleType:
        """This robot's copy of its own module `dotted`, loading parents first."""
        if dotted in self.modules:
            return self.modules[dotted]
        parent, _, child = dotted.rpartition(".")
        if parent:
            self._load(parent)
        found = self._find(dotted)
        if found is None:
            raise ModuleNotFoundError(f"No module named {dotted!r}", name=dotted)
        rel, is_package = found
        code, module = self._module(dotted, rel, dotted if is_package else parent)
        if is_package:
            module.__path__ = [str(PurePosixPath(rel).parent)]
        try:
            exec(code, module.__dict__)
        except BaseException:
            del self.modules[dotted]
            raise
        if parent:
            setattr(self.modules[parent], child, module)
        return module

    def _module(self, name: str, rel: str, package):
        """Compile the module at `rel` and make its (empty) module `name`: (code, module)."""
        code, version, features = self._compile(rel)
        module = types.ModuleType(name)
        module.__dict__.update(self._globals(name, rel, package))
        if version == 2:
            runtime = self._python2_runtime()
            module.__dict__.update(runtime["HELPERS"])
            module.__dict__["__builtins__"] = runtime["BUILTINS"]
            self._python2_modules[name] = features
        self.modules[name] = module
        return code, module

    def _compile(self, rel: str):
        """(code, 2 or 3, __future__ features) of a module; its source goes to the match file
        first, noting when it is read as Python 2."""
        text = self._read(rel)
        guarded = self.guard is not None
        key = (rel, text, self.python, "__main__" in self._python2_modules, guarded)
        entry = self._code_cache.get(key)
        try:
            if entry is None:
                prefer = 2 if "__main__" in self._python2_modules else 3
                version, tree, features = python2.choose(text, rel, self.python, prefer)
                entry = self._code_cache[key] = (compile_tree(tree, rel, guard=guarded), version, features)
        except python2.Python2Error:
            self.ctx.sink.source(self.ctx.clock, self.ctx.zone, rel, text, python=2)
            raise
        except SyntaxError:
            self.ctx.sink.source(self.ctx.clock, self.ctx.zone, rel, text)
            raise
        self.ctx.sink.source(self.ctx.clock, self.ctx.zone, rel, text, python=entry[1] if entry[1] == 2 else None)
        return entry

    def _python2_runtime(self) -> dict:
        """python2_runtime.py's names, run in this robot's space (made on first use)."""
        if self._runtime is None:
            # The runtime is the simulator's code: what it imports itself is not the program's
            # import (--untrusted holds the program's imports to engine/untrusted.py, not its).
            own = {name: self.builtins[name] for name in _GUARDED_BUILTINS}
            builtins_ = dict(self.builtins, __import__=self._library_import,
                             **{name: getattr(builtins, name) for name in _GUARDED_BUILTINS if name != "__import__"})
            namespace = {"__name__": "python2_runtime", "__builtins__": builtins_, TICK: self._tick,
                         ITER: self._iter, CHECK: self._check}
            exec(_runtime_code(), namespace)
            namespace["BUILTINS"].update(own)   # what Python 2 modules get: the program's own
            self._runtime = namespace
        return self._runtime

    def _library_import(self, name, globals=None, locals=None, fromlist=(), level=0):
        """The import of the simulator's own code run in the robot (its private copies, the
        Python 2 runtime): the program's import without --untrusted's checks."""
        guard, self.guard = self.guard, None
        try:
            return self._import(name, globals, locals, fromlist, level)
        finally:
            self.guard = guard

    # -- builtins ---------------------------------------------------------------------------
    def _import(self, name, globals=None, locals=None, fromlist=(), level=0):
        features = self._python2_modules.get((globals or {}).get("__name__"))
        if features is not None and not level:
            module = self._python2_import(name, globals, fromlist, features)
            if module is not None:
                return module
        if level:
            package = (globals or {}).get("__package__")
            if package and is_private(package):
                return self._guarded(self.private.import_(importlib.util.resolve_name("." * level + name, package),
                                                          fromlist))
            if not package or package.partition(".")[0] not in self.modules:
                return self._library(name, globals, locals, fromlist, level)
            name = importlib.util.resolve_name("." * level + name, package)
            if not fromlist:
                self._load(name)
                return self.modules[name.partition(".")[0]]
        top = name.partition(".")[0]
        if top in ("greenlet", "_greenlet"):
            # It would run the program's code outside its coroutine, where nothing knows its robot.
            raise RuntimeError("greenlet: a program's own coroutines cannot run in the simulator (they would "
                               "run outside its robot's turn); use asyncio or generators instead")
        if is_private(name) and (top in _NEVER_LOCAL or self._find(top) is None):
            return self._guarded(self.private.import_(name, fromlist))
        if top == "datetime":
            return self._datetime
        if top == "sys":
            return self.process.sys if self.guard is None else self.guard.sys
        if self._find(top) is None:
            return self._library(name, globals, locals, fromlist, level)
        module = self._load(name)
        if not fromlist:
            return self.modules[top]
        if hasattr(module, "__path__"):
            for item in fromlist:
                if item != "*" and not hasattr(module, item) and self._find(f"{name}.{item}"):
                    self._load(f"{name}.{item}")
        return module

    def _library(self, name, globals, locals, fromlist, level):
        """A module not of the program's own: Python's import, or with --untrusted, the robot's
        checked copy of it (engine/untrusted.py)."""
        if self.guard is None:
            return _real_import(name, globals, locals, fromlist, level)
        if not level:
            check_module(name)
        return self.guard.module(_real_import(name, globals, locals, fromlist, level))

    def _guarded(self, module):
        return module if self.guard is None else self.guard.module(module)

    def _python2_import(self, name, globals, fromlist, features):
        """What `import name` meant in a Python 2 module, where it differs: first the program's
        own module beside it in its package (an implicit relative import), then Python 2's view
        of a standard module that changed (string, time, sys, Queue...). None: as in Python 3."""
        top = name.partition(".")[0]
        package = globals.get("__package__")
        if package and "absolute_import" not in features and self._find(f"{package}.{top}"):
            module = self._load(f"{package}.{name}")
            return module if fromlist else self.modules[f"{package}.{top}"]
        if name == top and self._find(top) is None:
            module = self._python2_runtime()["module"](top)
            return None if module is None else self._guarded(module)
        return None

    def import_module(self, name, package=None):
        """`importlib.import_module` in this robot: the same modules its `import` gives."""
        if name.startswith("."):
            if not package:
                raise TypeError(f"the 'package' argument is required to perform a relative import for {name!r}")
            name = importlib.util.resolve_name(name, package)
        return self._import(name, {"__package__": package}, None, ("__name__",), 0)

    def _print(self, *args, **kwargs):
        ctx = self.ctx
        ctx.in_print = True
        try:
            _real_print(*args, **kwargs)
        finally:
            ctx.in_print = False
        ctx.charge(ctx.costs.print)

    # -- running ------------------------------------------------------------------------------
    def run(self):
        """The robot's whole life: load and run the program, then record how it ended."""
        ctx = self.ctx
        ctx.event(EventKind.STARTED, program=ctx.program)
        try:
            code, module = self._module("__main__", self.main, None)
            exec(code, module.__dict__)
            self._at_exit()
            self._finished(0)
        except ProgramExit as exc:
            self._finished(exc.code)
        except SystemExit as exc:
            code = exc.code
            if code is None:
                code = 0
            elif not isinstance(code, int) or isinstance(code, bool):
                ctx.write(Stream.STDERR, f"{code}\n")
                code = 1
            self._at_exit()
            self._finished(code)
        except GreenletExit:
            if not ctx.killed:
                self._crashed(RuntimeError("the program was stopped from outside"))
        except BaseException as exc:
            with ctx.memory.engine:   # the robot may be at the end of its memory share
                if isinstance(exc, MemoryError) and not exc.args and ctx.memory.active:
                    exc.args = (ctx.memory.describe(ctx.zone),)
                self._crashed(exc)
                # A crashed program's objects (its globals, its frames via the traceback) would
                # stay alive with the module table: after a MemoryError they hold the memory the
                # rest of the match needs.
                exc.__traceback__ = None
                for module in self.modules.values():
                    module.__dict__.clear()
                gc.collect()
        finally:
            ctx.flush_output()

    def close(self):
        """The match is over: forget this program's lines (a later match may reuse its paths)."""
        for rel in self.sources:
            linecache.cache.pop(rel, None)

    def _finished(self, code):
        ctx = self.ctx
        ctx.status, ctx.exit_code = RobotStatus.FINISHED, code
        self._stop_motors()
        ctx.event(EventKind.FINISHED, exit_code=code)

    def _crashed(self, exc):
        ctx = self.ctx
        ctx.status = RobotStatus.CRASHED
        error = ctx.error = describe_error(exc, self.sources)
        for line in error.traceback.rstrip("\n").split("\n"):
            ctx.sink.log(ctx.clock, ctx.zone, Stream.TRACEBACK, line, error.file, error.line)
        try:
            self._at_exit()
        finally:
            self._stop_motors()
            ctx.event(EventKind.CRASHED, error=error.to_json())

    def _at_exit(self):
        """What the program registered with atexit runs as its process would end (not after
        os._exit, nor when the match ends first)."""
        def report(text, exc):
            self.ctx.write(Stream.STDERR, text + "\n" + describe_error(exc, self.sources).traceback)

        self.private.run_exit_functions(report)

    def _stop_motors(self):
        # As on the real robot when its program's process ends: the motor board stops.
        ctx = self.ctx
        with ctx.uncapped():  # whatever the program flipped, the viewer must see them stop
            ctx.set_motor(1, 0.0)
            ctx.set_motor(2, 0.0)


# The builtins a program's own differ in (its import; with --untrusted, engine/untrusted.py's).
_GUARDED_BUILTINS = ("__import__", "getattr", "hasattr", "setattr", "delattr", "vars", "locals", "globals")


@functools.lru_cache(maxsize=1)
def _runtime_code():
    """python2_runtime.py compiled as robot code: its loops charge time, calls to it do not."""
    text = importlib.resources.files("robocon.engine").joinpath("python2_runtime.py").read_text("utf-8")
    return compile_tree(ast.parse(text), "<python2 runtime>", calls=False)


def _make_tick(ctx):
    """__robocon_tick__: one loop iteration or call of the program's: charge() of the loop's
    cost, as a closure (it runs at every loop iteration)."""
    loop = ctx.costs.loop

    def tick():
        ctx.clock += loop
        if ctx.clock >= ctx.deadline:
            ctx.pause()

    return tick


def _make_check(ctx):
    """__robocon_check__: the first thing of every `except` handler (RobotContext.check)."""
    def check():
        ctx.check()

    return check


def _make_tick_iter(tick):

    class TickIter:
        """Wraps a comprehension's iterable: each item charges one loop iteration."""

        __slots__ = ("_it",)

        def __init__(self, iterable):
            self._it = iter(iterable)

        def __iter__(self):
            return self

        def __next__(self):
            item = next(self._it)
            tick()
            return item

    return TickIter


def describe_error(exc: BaseException, sources: dict[str, str]) -> ErrorRecord:
    """The error record of SPEC 8: type, message, file, line and a traceback of the robot's own
    frames only (paths relative to the base folder; never the simulator's or absolute paths)."""
    if isinstance(exc, python2.Python2Error):
        # One line: the file, the line and what cannot be translated (the robot never started).
        return ErrorRecord(type(exc).__name__, exc.what, exc.filename, exc.lineno, f"{exc}\n")
    lines_of = {path: text.splitlines() for path, text in sources.items()}
    frames = [
        (f.f_code.co_filename, lineno, f.f_code.co_name)
        for f, lineno in traceback.walk_tb(exc.__traceback__)
        if f.f_code.co_filename in sources
    ]
    out = ["Traceback (most recent call last):\n"] if frames else []
    previous, repeats = None, 0
    for frame in frames:
        if frame == previous:
            repeats += 1
            if repeats >= 3:
                continue
        else:
            if repeats >= 3:
                out.append(f"  [Previous line repeated {repeats - 2} more times]\n")
            previous, repeats = frame, 0
        path, lineno, name = frame
        out.append(f'  File "{path}", line {lineno}, in {name}\n')
        src = lines_of[path]
        if 0 < lineno <= len(src) and src[lineno - 1].strip():
            out.append(f"    {src[lineno - 1].strip()}\n")
    if repeats >= 3:
        out.append(f"  [Previous line repeated {repeats - 2} more times]\n")
    out.extend(traceback.format_exception_only(type(exc), exc))
    file, line = (frames[-1][0], frames[-1][1]) if frames else (None, None)
    if isinstance(exc, SyntaxError) and exc.filename in sources:
        file, line = exc.filename, exc.lineno
    return ErrorRecord(type(exc).__name__, str(exc), file, line, "".join(out))
