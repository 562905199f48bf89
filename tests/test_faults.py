"""Faults are contained (SPEC 6): each is reported and stops only its own robot."""

import pytest

from conftest import events, prints

GOOD = """
import time
import robot
R = robot.Robot()
for i in range(5):
    print("tick", i)
    time.sleep(0.25)
"""

FAULTS = {
    "exception": ("import robot\nR = robot.Robot()\nR.motors[1] = 50\nx = 1 / 0\n",
                  "crashed", "ZeroDivisionError", 4),
    "syntax": ("import robot\nR = robot.Robot()\nif True\n    pass\n", "crashed", "SyntaxError", 3),
    "recursion": ("import robot\nR = robot.Robot()\ndef f(n):\n    return f(n + 1)\nf(0)\n",
                  "crashed", "RecursionError", 4),
    "missing_import": ("import robot\nimport no_such_module_here\n", "crashed", "ModuleNotFoundError", 2),
    "return": ("import robot\nR = robot.Robot()\nR.motors[2] = 30\n", "finished", None, None),
    "sys_exit": ("import sys\nimport robot\nR = robot.Robot()\nsys.exit(3)\n", "finished", None, None),
    "endless": ("import robot\nR = robot.Robot()\nwhile True:\n    pass\n", "running", None, None),
    "swallow_everything": (
        "import robot\nR = robot.Robot()\nwhile True:\n    try:\n        while True:\n            pass\n"
        "    except:\n        pass\n", "running", None, None),
}


@pytest.mark.parametrize("name", sorted(FAULTS))
def test_fault_is_contained(simulate, name):
    source, status, error_type, line = FAULTS[name]
    alone, _ = simulate({"good.py": GOOD}, duration=2)
    log, _ = simulate({"good.py": GOOD, "bad.py": source}, duration=2)

    # The well-behaved robot is unaffected, to the nanosecond.
    assert [(l.t_ns, l.text) for l in log.logs if l.zone == 0] == [(l.t_ns, l.text) for l in alone.logs]
    assert log.result.to_json()["status"] == "complete"
    bad = [r for r in log.result.to_json()["robots"] if r["zone"] == 1][0]
    assert bad["status"] == status
    if error_type:
        err = bad["error"]
        assert (err["type"], err["file"], err["line"]) == (error_type, "bad.py", line)
        assert err["traceback"].rstrip().splitlines()[-1].startswith(error_type)
        assert 'File "/' not in err["traceback"] and "site-packages" not in err["traceback"]
        (crash,) = events(log, "crashed", zone=1)
        assert crash.data["error"] == err
        # The traceback is in the robot's log too.
        assert any(l.stream == "traceback" and error_type in l.text for l in log.logs if l.zone == 1)
    if name == "sys_exit":
        assert bad["exit_code"] == 3
    if name == "return":
        assert bad["exit_code"] == 0


def test_crashed_robot_stops(simulate):
    log, _ = simulate({"bad.py": """
        import time
        import robot
        R = robot.Robot()
        R.motors[1] = R.motors[2] = 100
        time.sleep(1)
        raise RuntimeError("boom")
    """}, duration=3)
    motor = [(e.t_ns, e.data["index"], e.data["value"]) for e in events(log, "motor")]
    # Full power at 20 + 20 us (two API calls after Robot()), then both to 0 when it crashed at ~1 s.
    assert motor[:2] == [(40_000, 1, 100.0), (60_000, 2, 100.0)]
    assert [(i, v) for _, i, v in motor[2:]] == [(1, 0.0), (2, 0.0)]
    assert motor[2][0] == 1_000_060_000
    # The robot moved during its second of driving and then stopped within a few steps.
    x = log.poses[:, 0, 0]
    t = log.pose_times / 1e9
    assert x[t <= 1.0][-1] - x[0] > 0.4
    still = x[t >= 1.5]
    assert still.max() - still.min() < 1e-4


def test_traceback_through_helper_module(simulate):
    log, _ = simulate({"main.py": "import robot\nimport helper\nR = robot.Robot()\nhelper.go()\n"},
                      files={"helper.py": "def go():\n    return {}['missing']\n"}, duration=1)
    err = log.result.to_json()["robots"][0]["error"]
    assert (err["type"], err["file"], err["line"]) == ("KeyError", "helper.py", 2)
    assert 'File "main.py", line 4, in <module>' in err["traceback"]
    assert 'File "helper.py", line 2, in go' in err["traceback"]
    assert "return {}['missing']" in err["traceback"]


def test_recursion_traceback_is_collapsed(simulate):
    log, _ = simulate({"r.py": "import robot\ndef f(n):\n    return f(n + 1)\nf(0)\n"}, duration=1)
    tb = log.result.to_json()["robots"][0]["error"]["traceback"]
    assert "more times]" in tb
    assert len(tb.splitlines()) < 20


def test_input_raises_eof(simulate):
    log, _ = simulate({"i.py": """
        import robot
        R = robot.Robot()
        try:
            input("speed? ")
        except EOFError:
            print("no keyboard")
    """}, duration=1)
    assert prints(log, 0) == ["no keyboard"]
