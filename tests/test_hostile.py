"""Hostile or careless programs are contained and reported; the match and the others go on."""

from conftest import events, prints

GOOD = """
import time
import robot
R = robot.Robot()
for i in range(4):
    print("tick", i)
    time.sleep(0.5)
"""


def contained(simulate, bad, duration=2, **kwargs):
    alone, _ = simulate({"good.py": GOOD}, duration=duration)
    log, _ = simulate({"good.py": GOOD, "bad.py": bad}, duration=duration, **kwargs)
    assert [(l.t_ns, l.text) for l in log.logs if l.zone == 0] == [(l.t_ns, l.text) for l in alone.logs]
    assert log.result.to_json()["status"] == "complete"
    return log, log.result.to_json()["robots"][1]


def test_print_flood_is_capped_and_counted(simulate, monkeypatch):
    # With the cap lowered to 1,000 lines (the real one is 1,000,000), the lines past it are
    # counted, not kept, and the log says how many.
    from robocon.engine import scheduler

    monkeypatch.setattr(scheduler, "LINE_CAP", 1000)
    log, bad = contained(simulate, "import robot\nR = robot.Robot()\nwhile True:\n    print('spam')\n")
    kept = [l for l in log.logs if l.zone == 1 and l.stream == "stdout"]
    assert len(kept) == 1000
    (dropped,) = events(log, "dropped", zone=1)
    # Each line costs a loop iteration (2 us) and a print (50 us): 2 s / 52 us = 38,461 lines
    # in 2 s, minus Robot() (20 us).
    assert dropped.data["lines"] == (2_000_000_000 - 20_000) // 52_000 + 1 - 1000
    notice = [l.text for l in log.logs if l.zone == 1 and l.stream == "stderr"]
    assert notice and str(dropped.data["lines"]) in notice[-1]


def test_huge_single_line_is_cut(simulate):
    log, bad = contained(simulate, "import sys\nimport robot\nR = robot.Robot()\nsys.stdout.write('x' * 25_000)\n"
                                   "print('done')\n")
    lines = [l.text for l in log.logs if l.zone == 1 and l.stream == "stdout"]
    assert lines[0] == "x" * 10_000 + " [robocon: line cut at 10000 characters]"
    assert lines[1] == lines[0]
    assert lines[2] == "x" * 5_000 + "done"


def test_signal_handler_is_ignored_with_a_warning(simulate):
    log, bad = contained(simulate, "import signal\nimport robot\nR = robot.Robot()\n"
                                   "signal.signal(signal.SIGINT, lambda *a: None)\nprint('still here')\n")
    assert bad["status"] == "finished"
    (warning,) = events(log, "warning", zone=1)
    assert "signal.signal" in warning.data["message"] and warning.data["line"] == 4
    import signal
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_threads_are_refused(simulate):
    log, bad = contained(simulate, "import threading\nimport robot\nR = robot.Robot()\n"
                                   "threading.Thread(target=print).start()\n")
    assert bad["status"] == "crashed" and bad["error"]["type"] == "RuntimeError"
    assert "threads cannot run" in bad["error"]["message"] and bad["error"]["line"] == 4


def test_stdin_reads_end_of_file(simulate):
    log, bad = contained(simulate, "import sys\nimport robot\nR = robot.Robot()\n"
                                   "print(repr(sys.stdin.read()), repr(sys.stdin.readline()))\n")
    assert prints(log, 1) == ["'' ''"]


def test_chdir_is_refused(simulate, tmp_path):
    import os

    before = os.getcwd()
    log, bad = contained(simulate, "import os\nimport robot\nR = robot.Robot()\nos.chdir('/')\n")
    assert os.getcwd() == before
    assert bad["status"] == "crashed" and bad["error"]["type"] == "PermissionError"


def test_missing_module(simulate):
    log, bad = contained(simulate, "import robot\nimport numpyy\n")
    assert bad["status"] == "crashed" and bad["error"]["type"] == "ModuleNotFoundError"
    assert "numpyy" in bad["error"]["message"]


def test_print_flood_byte_cap(simulate, monkeypatch):
    # 'spam' is 4 bytes: a 40,000-byte cap keeps exactly 10,000 lines.
    from robocon.engine import scheduler

    monkeypatch.setattr(scheduler, "BYTE_CAP", 40_000)
    log, bad = contained(simulate, "import robot\nR = robot.Robot()\nwhile True:\n    print('spam')\n")
    assert len([l for l in log.logs if l.zone == 1 and l.stream == "stdout"]) == 10_000
    assert events(log, "dropped", zone=1)[0].data["lines"] > 0
