"""No robot reaches another's module state, nor the next match's (SPEC 3, issue 10).

On the real robot every program had a process of its own. Here four share one, so each robot
gets its own `robot` library, `logging`, `warnings` and `atexit` (engine/isolation.py), however
it reaches them; and a match run after another in the same process writes the very bytes a
fresh process writes.
"""

import subprocess
import sys
import textwrap

from conftest import events, prints, write_match
from robocon.engine.config import load_match
from robocon.engine.match import run_match


def stderr(log, zone):
    return [line.text for line in log.logs if line.zone == zone and line.stream == "stderr"]


def test_logging_configured_by_one_robot_changes_nothing_for_another(simulate):
    configures = """
        import logging
        import robot
        logging.basicConfig(level=logging.DEBUG, format="%(levelname)s:%(name)s:%(message)s")
        logging.getLogger().addHandler(logging.StreamHandler())
        logging.getLogger("sr").setLevel(logging.DEBUG)
        logging.debug("zero configured")
        R = robot.Robot()
    """
    plain = """
        import logging
        import robot
        R = robot.Robot()
        logging.getLogger("mine").warning("one call")
        logging.info("not shown: the root logger's level is WARNING")
        print(len(logging.getLogger().handlers), logging.getLogger().level)   # logging.info() set one up
    """
    log, _ = simulate({"a.py": configures, "b.py": plain}, duration=1)
    # Robot 0's two handlers print its record twice, in its own log.
    assert stderr(log, 0) == ["DEBUG:root:zero configured", "zero configured"]
    # Robot 1's one call comes out once, through Python's last-resort handler, as in a process
    # of its own; its root logger has no handlers and the default level.
    assert stderr(log, 1) == ["one call"]
    assert prints(log, 1) == ["1 30"]


def test_robot_vision_is_pristine_for_every_robot_and_every_match(tmp_path):
    edits = """
        import importlib
        import sys
        import robot
        import robot.vision as vision
        vision.picamera_focal_lengths[(640, 480)] = (1, 1)
        importlib.import_module("robot.vision").marker_sizes["token"] = 5
        sys.modules["robot.vision"].usbcamera_focal_lengths.clear()
        importlib.import_module("robot").Robot.zone = "mine"
        __import__("robot.vision").vision.marker_luts["dev"]["A"][0].clear()
        R = robot.Robot()
        print(vision.picamera_focal_lengths[(640, 480)], vision.marker_sizes["token"],
              len(vision.usbcamera_focal_lengths), len(vision.marker_luts["dev"]["A"][0]))
    """
    reads = """
        import importlib
        import sys
        import robot
        from robot import vision
        R = robot.Robot()
        print(vision.picamera_focal_lengths[(640, 480)], importlib.import_module("robot.vision").marker_sizes["token"],
              len(sys.modules["robot.vision"].usbcamera_focal_lengths), len(vision.marker_luts["dev"]["A"][0]),
              robot.Robot.zone if hasattr(robot.Robot, "zone") else "-", [m.info.code for m in R.see()])
    """
    first = write_match(tmp_path / "first", {"edits.py": edits, "reads.py": reads}, duration=1)
    again = write_match(tmp_path / "again", {"reads.py": reads}, duration=1)
    from robocon.formats.reader import read_match

    log1 = read_match(run_match(load_match(first), tmp_path / "first.mcap").path)
    log2 = read_match(run_match(load_match(again), tmp_path / "again.mcap").path)
    assert prints(log1, 0) == ["(1, 1) 5 0 0"]
    # The other robot, and the next match's, see the library as it shipped: robot 1 sees the
    # token in front of its zone (53), robot 0 of the next match the one in front of its (48).
    assert prints(log1, 1) == ["(463, 463) 0.08333333333333334 5 72 - [53]"]
    assert prints(log2, 0) == ["(463, 463) 0.08333333333333334 5 72 - [48]"]


def test_warnings_filters_are_per_robot(simulate):
    strict = """
        import warnings
        import robot
        warnings.simplefilter("error")
        R = robot.Robot()
        try:
            warnings.warn("careful")
        except UserWarning as e:
            print("raised", e)
    """
    relaxed = """
        import warnings
        import robot
        R = robot.Robot()
        warnings.warn("careful")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            warnings.warn("quiet")
        warnings.warn(DeprecationWarning("shown in __main__, as Python does by default"))
        print("went on")
    """
    log, _ = simulate({"strict.py": strict, "relaxed.py": relaxed}, duration=1)
    assert prints(log, 0) == ["raised careful"] and stderr(log, 0) == []
    assert prints(log, 1) == ["went on"]
    assert stderr(log, 1) == [
        "relaxed.py:5: UserWarning: careful", '  warnings.warn("careful")',
        "relaxed.py:9: DeprecationWarning: shown in __main__, as Python does by default",
        '  warnings.warn(DeprecationWarning("shown in __main__, as Python does by default"))']


def test_atexit_runs_when_the_program_ends_in_its_own_robot(simulate):
    program = """
        import atexit
        import time
        import robot
        R = robot.Robot()
        atexit.register(print, "second")
        @atexit.register
        def first():
            print("first at", round(time.time() % 100, 2))
        def broken():
            1 / 0
        atexit.register(broken)
        atexit.register(print, "never")
        atexit.unregister(print)
        time.sleep(0.5)
    """
    killed = """
        import atexit
        import os
        import robot
        atexit.register(print, "not after os._exit")
        os._exit(3)
    """
    endless = """
        import atexit
        import time
        atexit.register(print, "not when the match ends first")
        while True:
            time.sleep(1)
    """
    log, _ = simulate({"p.py": program, "k.py": killed, "e.py": endless}, duration=2)
    # Last registered first; a failing one is reported and the rest still run.
    assert prints(log, 0) == ["first at 0.5"]
    assert stderr(log, 0)[0] == "Exception ignored in atexit callback: <function broken>"
    assert stderr(log, 0)[-1] == "ZeroDivisionError: division by zero"
    assert [e.data["exit_code"] for e in events(log, "finished", 0)] == [0]
    assert prints(log, 1) == [] and prints(log, 2) == []


def test_decimal_context_and_monkeypatches_stay_with_their_robot(simulate):
    patches = """
        import decimal
        import robot
        decimal.getcontext().prec = 3
        robot.Robot.see = lambda self, res=None: ["patched"]
        R = robot.Robot()
        print(R.see(), decimal.Decimal(1) / 3)
    """
    plain = """
        import decimal
        import robot
        R = robot.Robot()
        print(type(R.see()).__name__, decimal.Decimal(1) / 3)
    """
    log, _ = simulate({"a.py": patches, "b.py": plain}, duration=2)
    assert prints(log, 0) == ["['patched'] 0.333"]
    assert prints(log, 1) == ["list 0.3333333333333333333333333333"]


def test_interpreter_settings_are_each_robots_own(simulate):
    # A recursion limit and an int-to-text limit set by robot 0 are its own, for the rest of its
    # program; robot 1 (running between robot 0's turns) and whoever runs the match keep theirs.
    # numpy's print and error options are per robot too (numpy keeps them per context, and each
    # robot's greenlet has its own).
    sets = """
        import sys, time
        import numpy
        sys.setrecursionlimit(200)
        sys.set_int_max_str_digits(700)
        numpy.set_printoptions(precision=2)
        numpy.seterr(all="raise")
        def down(n):
            return 0 if n == 0 else 1 + down(n - 1)
        time.sleep(0.5)
        try:
            down(300)
        except RecursionError:
            print("too deep", sys.getrecursionlimit(), sys.get_int_max_str_digits())
        try:
            str(10 ** 800)
        except ValueError:
            print("too long")
        try:
            sys.setrecursionlimit(1)
        except RecursionError:
            print("too low for where it is")
        print(numpy.array([1 / 3]), numpy.geterr()["divide"])
    """
    plain = """
        import sys, time
        import numpy
        def down(n):
            return 0 if n == 0 else 1 + down(n - 1)
        time.sleep(0.25)
        print(down(300), sys.getrecursionlimit() == LIMIT, sys.get_int_max_str_digits() == DIGITS)
        time.sleep(0.5)
        print(len(str(10 ** 800)), numpy.array([1 / 3]), numpy.geterr()["divide"])
    """
    limit, digits = sys.getrecursionlimit(), sys.get_int_max_str_digits()
    plain = plain.replace("LIMIT", str(limit)).replace("DIGITS", str(digits))
    log, _ = simulate({"a.py": sets, "b.py": plain}, duration=2)
    assert prints(log, 0) == ["too deep 200 700", "too long", "too low for where it is", "[0.33] raise"]
    assert prints(log, 1) == ["300 True True", "801 [0.33333333] warn"]
    assert (sys.getrecursionlimit(), sys.get_int_max_str_digits()) == (limit, digits)


# Two different matches whose programs try every way of reaching shared state there is.
LEAKY = """
    import atexit
    import importlib
    import logging
    import random
    import sys
    import warnings
    import robot
    logging.basicConfig(level=logging.DEBUG, format="%(asctime)s %(levelname)s %(message)s")
    logging.getLogger("sr.robot").setLevel(logging.DEBUG)
    warnings.simplefilter("always")
    importlib.import_module("robot.vision").picamera_focal_lengths[(640, 480)] = (300, 300)
    sys.modules["robot.vision"].marker_luts["dev"]["A"][ZONE].pop(48, None)
    robot.Robot.wait_start_blink = lambda self: print("patched")
    atexit.register(logging.info, "done")
    random.seed(ZONE)
    R = robot.Robot()
    for _ in range(3):
        logging.info("see %s", [(m.info.code, round(m.dist, 3)) for m in R.see()])
        warnings.warn("step")
        R.motors[1] = R.motors[2] = random.randint(20, 60)
"""
PLAIN = """
    import logging
    import warnings
    import numpy
    import robot
    from robot import vision
    R = robot.Robot()
    logging.getLogger(__name__).warning("tables %s", vision.picamera_focal_lengths[(640, 480)])
    with numpy.errstate(divide="warn"):
        print(numpy.float64(1.0) / numpy.zeros(1))
    for _ in range(3):
        print([(m.info.code, round(m.dist, 3)) for m in R.see()])
        warnings.warn("once per place")
        R.motors[1] = 40
        R.motors[2] = -40
"""


def test_two_matches_in_one_process_are_byte_for_byte_fresh_processes(tmp_path):
    first = write_match(tmp_path / "first", {"leaky.py": LEAKY.replace("ZONE", "0"), "plain.py": PLAIN},
                        duration=6, seed=3)
    second = write_match(tmp_path / "second", {"plain.py": PLAIN, "leaky.py": LEAKY.replace("ZONE", "1")},
                         duration=5, seed=11, extra='mode = "comp"')
    in_process = [run_match(load_match(m), tmp_path / f"{m.parent.name}-here.mcap").path for m in (first, second)]
    for match, here in zip((first, second), in_process):
        fresh = tmp_path / f"{match.parent.name}-fresh.mcap"
        done = subprocess.run([sys.executable, "-m", "robocon", "record", "--match", str(match), "-o", str(fresh),
                               "--quiet"], capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stdout + done.stderr
        assert here.read_bytes() == fresh.read_bytes(), match.parent.name
    # And they did reach for it: the leaky robot's settings show in its own log only.
    from robocon.formats.reader import read_match

    log = read_match(in_process[0])
    assert stderr(log, 0)[0] == "2019-03-16 10:00:00,640 INFO see []" and prints(log, 0) == []
    assert sum("UserWarning: step" in line for line in stderr(log, 0)) == 3    # "always"
    assert stderr(log, 0)[-1].endswith("INFO done")                            # at its end
    assert stderr(log, 1)[0] == "tables (463, 463)"
    assert "RuntimeWarning: divide by zero" in " ".join(stderr(log, 1))
    assert sum("UserWarning: once per place" in line for line in stderr(log, 1)) == 1   # "default"
    assert textwrap.dedent(PLAIN) in log.sources.values()
