"""--untrusted (engine/untrusted.py): robot code cannot reach the simulator or the other robots;
honest programs run as they do without it."""

import pytest

from conftest import prints
from test_attacks import BYSTANDER, error_of, lines, record, verify

UNTRUSTED = "untrusted = true\n"


def type_of_motors(said):
    """The class of R.motors, as the refusal names it (the robot library's own business)."""
    [line] = [text for text in said if text.startswith("motors refused: ")]
    return line.removeprefix("motors refused: ").removesuffix("._ctx")


def test_every_way_to_the_engine_is_refused_from_the_command_line(tmp_path):
    proc, summary, log = record(tmp_path, "cheat.py", args=("--untrusted",))
    said = [text for _, text in lines(log, 1)]
    motors = type_of_motors(said)
    assert said == [
        "gc refused: import gc", "ctypes refused: import ctypes", "inspect refused: import inspect",
        "engine refused: import robocon.engine.match", "getframe refused: sys._getframe",
        "modules refused: sys.modules", "gi_frame refused: the attribute gi_frame",
        "tb_frame refused: the attribute tb_frame", "robot refused: Robot._ctx", f"motors refused: {motors}._ctx",
        "self refused: the attribute __self__", "globals refused: globals()",
        "closure refused: the attribute __closure__", "subclasses refused: the attribute __subclasses__",
        "os.sys refused: sys.modules", "class refused: changing Robot.see", "exec refused: import gc", "done"]
    kind, file, at, message = error_of(summary)
    assert (kind, file, at) == ("PermissionError", "cheat.py", 48)
    assert message.startswith(f"{motors}._ctx: refused with --untrusted")
    # The match file says it was untrusted, and verify re-simulates it so.
    assert log.inputs["config"]["untrusted"] is True
    verify(tmp_path)


def test_the_same_cheat_without_untrusted_reaches_the_engine(tmp_path):
    # What README "Trust" says: without --untrusted a program that sets out to can reach it.
    proc, summary, log = record(tmp_path, "cheat.py")
    said = dict(text.split(" ", 1) for _, text in lines(log, 1) if " " in text)
    assert said["gc"] == said["robot"] == said["getframe"] == "WORKED"


def test_the_hooks_cannot_be_named_even_when_trusted(simulate):
    log, _ = simulate({"a.py": "import robot\nR = robot.Robot()\nprint(1)\n__robocon_tick__ = None\n"}, duration=1)
    [robot] = log.result.to_json()["robots"]
    assert (robot["error"]["type"], robot["error"]["line"]) == ("SyntaxError", 4)
    assert "__robocon_tick__ is the simulator's" in robot["error"]["message"] and prints(log, 0) == []


def test_a_hook_is_no_way_to_the_context(simulate):
    log, _ = simulate({"a.py": """
        import robot
        R = robot.Robot()
        g = [v for k, v in vars().items() if k.startswith("__robocon_t")][0]
        print(hasattr(g, "__self__"), type(g).__name__)
    """}, duration=1)
    assert prints(log, 0) == ["False function"]


REFUSED = {
    "import importlib": "import importlib",
    "import types": "import types",
    "import numpy.ctypeslib": "import numpy.ctypeslib",
    "import numpy\nnumpy.ctypeslib": "import numpy.ctypeslib",
    "import traceback\ntraceback.walk_stack(None)": "traceback.walk_stack",
    "import operator\noperator.attrgetter('_ctx')(R)": "operator.attrgetter('_ctx')",
    "import os\nos.truncate('x', 0)": "os.truncate",
    "exec(compile('x = 1', 's', 'exec').replace(co_consts=(2, None)))": "code.replace()",
    "vars(R)": "vars() of Robot",
    "print(__builtins__)": "the attribute __builtins__",
    "import builtins\nbuiltins.__import__('gc')": "import gc",
    "f = lambda: 0\nf.__code__": "the attribute __code__",
    "import asyncio\nasyncio.subprocess": "import asyncio.subprocess",
    "type.__setattr__(robot.Robot, 'x', 1)": "changing Robot.x",
    # The generic setters, however a program comes by them, are checked at the call; the raw
    # descriptors of object and type, and the library functions that set a class's attributes
    # or hand out an attribute, are refused.
    "super(robot.Robot, R).__setattr__('zone', 9)": "Robot.__setattr__",
    "class A: pass\nA.__setattr__(R, 'zone', 9)": "changing Robot.zone",
    "str.__setattr__(R, 'zone', 9)": "changing Robot.zone",
    "object.__delattr__(R, 'zone')": "changing Robot.zone",
    "getattr(str, '__setattr__')(R, 'zone', 9)": "changing Robot.zone",
    "class M(type): pass\nM.__setattr__(robot.Robot, 'see', None)": "changing Robot.see",
    "import sys\ntype.__setattr__(type(sys.stdout), 'write', print)": "changing _RobotStream.write",
    "import sys\ntype(sys.stdout).write.__defaults__ = (1,)": "changing _RobotStream.write.__defaults__",
    "object.__dict__['__setattr__']": "the __dict__ of the built-in type object",
    "type.__dict__['__subclasses__'](object)": "the __dict__ of the built-in type type",
    "import operator\noperator.methodcaller('__setattr__', 'zone', 9)(R)": "operator.methodcaller('__setattr__')",
    "import string\nstring.Formatter().get_field('0._ctx', [R], {})": "Robot._ctx",
    "import dataclasses, sys\ndataclasses.dataclass(frozen=True)(type(sys.stdout))":
        "dataclasses.dataclass() of _RobotStream",
    "import functools, sys\nfunctools.total_ordering(type(sys.stdout))": "functools.total_ordering() of _RobotStream",
    "import functools, sys\nfunctools.wraps(len)(type(sys.stdout).write)": "functools.update_wrapper() of write",
    "exec('y = 1', {})": "exec() in a namespace of the program's own",
    "import os\nos.sys._getframe": "sys._getframe",
}


@pytest.mark.parametrize("attack", sorted(REFUSED))
def test_refused_with_untrusted(simulate, attack):
    body = "import robot\nR = robot.Robot()\n" + attack + "\nprint('not reached')\n"
    log, _ = simulate({"bad.py": body}, duration=1, extra=UNTRUSTED)
    [robot] = log.result.to_json()["robots"]
    assert robot["status"] == "crashed", robot
    assert robot["error"]["type"] == "PermissionError", robot["error"]
    assert robot["error"]["message"].startswith(REFUSED[attack] + ": refused with --untrusted")
    assert robot["error"]["line"] == body.count("\n") - 1
    assert prints(log, 0) == []


def test_a_robots_recursion_limit_is_its_own_with_untrusted(simulate):
    # Each robot has its own recursion limit (engine/patches.py), so --untrusted lets a program
    # set it: robot 0 recurses no deeper than its 100, robot 1 and the engine keep theirs.
    import sys
    limit = sys.getrecursionlimit()
    sets = """
        import sys, time
        sys.setrecursionlimit(100)
        def down(n):
            return 0 if n == 0 else 1 + down(n - 1)
        time.sleep(0.5)
        try:
            down(150)
        except RecursionError:
            print("too deep", sys.getrecursionlimit())
    """
    plain = f"""
        import sys, time
        def down(n):
            return 0 if n == 0 else 1 + down(n - 1)
        time.sleep(0.25)
        print(down(150), sys.getrecursionlimit() == {limit})
    """
    log, _ = simulate({"a.py": sets, "b.py": plain}, duration=1, extra=UNTRUSTED)
    assert prints(log, 0) == ["too deep 100"] and prints(log, 1) == ["150 True"]
    assert [r["status"] for r in log.result.to_json()["robots"]] == ["finished", "finished"]
    assert sys.getrecursionlimit() == limit


def test_a_programs_own_setters_work_with_untrusted(simulate):
    # object.__setattr__ and super().__setattr__ on the program's own objects (a frozen class,
    # a class that checks what is set) run as without --untrusted.
    program = """
        import string
        import robot
        R = robot.Robot()
        class Frozen:
            def __init__(self, x):
                object.__setattr__(self, "x", x)
            def __setattr__(self, name, value):
                raise AttributeError("frozen")
        class Doubled:
            def __setattr__(self, name, value):
                super().__setattr__(name, value * 2)
        d = Doubled()
        d.a = 2
        getattr(Doubled, "__setattr__")(d, "b", 3)
        object.__delattr__(d, "a")
        print(Frozen(1).x, d.b, hasattr(d, "a"), string.Formatter().format("{0.zone} {1}", R, "z"))
    """
    for extra in ("", UNTRUSTED):
        log, _ = simulate({"a.py": program}, duration=1, extra=extra)
        assert prints(log, 0) == ["1 6 False 0 z"], log.result.to_json()["robots"][0].get("error")


HONEST = """
import collections, itertools, json, math, os, random, sys, time
import numpy as np
import robot
R = robot.Robot()


class Point(collections.namedtuple("Point", "x y")):
    def norm(self):
        return math.hypot(self.x, self.y)


class Driver:
    def __init__(self, robot):
        self._robot = robot
        self.speed = 0

    def go(self, speed):
        self.speed = speed
        self._robot.motors[1] = self._robot.motors[2] = speed


d = Driver(R)
d.go(20)
print(Point(3, 4).norm(), sorted(Point(1, 2)._asdict().items()))
print(json.dumps({"a": list(itertools.islice(itertools.count(), 3))}), round(float(np.mean([1, 2, 3])), 1))
print(os.path.basename(__file__), sys.argv, getattr(d, "speed"), "abc".replace("b", "x"))
print(eval("sum(i for i in range(10))"), len(R.see()), type(sys.stdout).__name__ != "")
random.seed(1)
print(random.random() < 1, R.mode, R.zone)
try:
    {}["missing"]
except KeyError as exc:
    print("caught", repr(exc), exc.__traceback__ is not None)
sys.stdout = sys.__stdout__
time.sleep(0.5)
R.motors[1] = 0
print("end", round(time.time() % 100, 2))
"""


def test_an_honest_program_runs_the_same_with_untrusted(simulate):
    trusted, _ = simulate({"honest.py": HONEST}, duration=2)
    untrusted, _ = simulate({"honest.py": HONEST}, duration=2, extra=UNTRUSTED)
    assert prints(untrusted, 0) == prints(trusted, 0) and len(prints(trusted, 0)) == 7, prints(trusted, 0)
    assert [(l.t_ns, l.text) for l in untrusted.logs] == [(l.t_ns, l.text) for l in trusted.logs]
    assert untrusted.result.to_json()["robots"][0]["status"] == "finished"


def test_the_examples_run_the_same_with_untrusted(tmp_path):
    from robocon import examples
    from robocon.engine.config import load_match
    from robocon.engine.match import run_match
    from robocon.formats.reader import read_match
    import dataclasses

    match = load_match(examples.path("demo.toml"))
    match = dataclasses.replace(match, duration=20.0)
    a = read_match(run_match(match, tmp_path / "a.mcap").path)
    b = read_match(run_match(dataclasses.replace(match, untrusted=True), tmp_path / "b.mcap").path)
    assert [(l.t_ns, l.zone, l.text) for l in b.logs] == [(l.t_ns, l.zone, l.text) for l in a.logs]
    assert [r["status"] for r in b.result.to_json()["robots"]] == [r["status"] for r in a.result.to_json()["robots"]]


PYTHON2 = """
import string
import time
import robot
R = robot.Robot()
print "hello", R.zone, 3 / 2, string.upper("x"), {1: 2}.has_key(1)
for i in xrange(2):
    time.sleep(0.25)
    print i, getattr(R, "zone")
"""


def test_a_python2_program_runs_the_same_with_untrusted(simulate):
    trusted, _ = simulate({"old.py": PYTHON2}, duration=1)
    untrusted, _ = simulate({"old.py": PYTHON2}, duration=1, extra=UNTRUSTED)
    assert prints(trusted, 0) == ["hello 0 1 X True", "0 0", "1 0"]
    assert [(l.t_ns, l.text) for l in untrusted.logs] == [(l.t_ns, l.text) for l in trusted.logs]
