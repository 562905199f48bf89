"""The backstop's accounting (robocon.watchdog), worked by hand from samples of the simulation
process; the portable paths (what Windows reports) included. The same cases from the command
line are in test_supervisor.py."""

from robocon import watchdog
from robocon.watchdog import Sample, TurnWatch, dumps, fatal_dump, robot_frame

RUN, SLEEP, STOP = "running", "sleeping", "stopped"


def watch_over(limit, looks):
    """Feed TurnWatch looks (t, turns, zone + 1, cpu, status); the first Stuck and when, or None."""
    watch = TurnWatch(limit)
    for t, turns, zone, cpu, status in looks:
        stuck = watch.observe(t, turns, zone, Sample(cpu, status, 0))
        if stuck is not None:
            return t, stuck
    return None


# Looks every 1/8 s (exact in binary, so the sums below are exact too).


def test_cpu_in_one_turn_over_the_limit_is_stuck():
    # Robot 2 (zone + 1 = 3), turn 7, burns CPU from t=0: 1/8 s of CPU between two looks.
    looks = [(i / 8, 7, 3, i / 8, RUN) for i in range(40)]
    t, stuck = watch_over(2.0, looks)
    assert t == 2.0 and stuck.zone == 2
    assert stuck.cpu == 2.0 and stuck.blocked == 0


def test_a_new_turn_or_no_turn_starts_afresh():
    # 1.875 s of CPU in turn 1, then turn 2 (another robot) as much: neither is over 2 s.
    looks = [(i / 8, 1, 1, i / 8, RUN) for i in range(16)]
    looks += [(2 + i / 8, 2, 2, 2 + i / 8, RUN) for i in range(16)]
    looks += [(4 + i / 8, 2, 0, 4 + i / 8, RUN) for i in range(30)]   # the engine, between turns
    assert watch_over(2.0, looks) is None


def test_blocked_without_cpu_counts_its_wall_time():
    looks = [(i / 8, 4, 1, 0.5, SLEEP) for i in range(40)]
    t, stuck = watch_over(1.0, looks)
    assert t == 1.0 and stuck.blocked == 1.0 and stuck.cpu == 0
    assert "waited over 1 s" in stuck.describe(" at x.py:3", 1.0)


def test_cpu_and_blocked_time_add_up():
    # 5/8 s burning, then blocked: at the limit at 1 s (5/8 s of CPU + 3/8 s blocked).
    looks = [(i / 8, 4, 1, min(i, 5) / 8, RUN if i <= 5 else SLEEP) for i in range(30)]
    t, stuck = watch_over(1.0, looks)
    assert t == 1.0 and (stuck.cpu, stuck.blocked) == (0.625, 0.375)


def test_suspended_or_waiting_for_a_cpu_is_never_stuck():
    # Stopped (Ctrl-Z) for 100 s, then runnable but given no CPU for 100 s: nothing counts.
    looks = [(i / 8, 4, 1, 0.25, STOP) for i in range(800)]
    looks += [(100 + i / 8, 4, 1, 0.25, RUN) for i in range(800)]
    assert watch_over(1.0, looks) is None


def test_a_gap_in_the_looks_counts_only_cpu():
    # The recording process itself was suspended for 50 s (one gap between two looks): the
    # simulation's state then tells nothing about those 50 s, and it used no CPU in them.
    looks = [(0.0, 4, 1, 0.25, SLEEP), (0.125, 4, 1, 0.25, SLEEP), (50.125, 4, 1, 0.25, SLEEP),
             (50.25, 4, 1, 0.25, SLEEP)]
    assert watch_over(1.0, looks) is None


def test_where_the_state_tells_nothing_no_cpu_counts_as_blocked(monkeypatch):
    # Windows reports every live process as "running": there a turn that uses no CPU at all over
    # an interval counts as blocked for it (and a stopped one still does not).
    monkeypatch.setattr(watchdog, "_STATE_IS_INFORMATIVE", False)
    t, stuck = watch_over(1.0, [(i / 8, 4, 1, 0.5, RUN) for i in range(20)])
    assert t == 1.0 and stuck.blocked == 1.0
    assert watch_over(1.0, [(i / 8, 4, 1, 0.5, STOP) for i in range(20)]) is None
    # ...and a turn that keeps using CPU, however little, is only charged that CPU.
    assert watch_over(1.0, [(i / 8, 4, 1, i / 1024, RUN) for i in range(800)]) is None


TIMEOUT_DUMP = """\
Timeout (0:00:01)!
Thread 0x00007f3a1c5ff740 (most recent call first):
  File "/usr/lib/python3.11/re/__init__.py", line 166 in match
  File "helpers/maths.py", line 12 in slow
  File "main.py", line 30 in <module>
  File "/site-packages/robocon/engine/sandbox.py", line 211 in run
"""

FATAL_DUMP = """\
Fatal Python error: Segmentation fault

Current thread 0x00007f3a1c5ff740 (most recent call first):
  File "/usr/lib/python3.11/ctypes/__init__.py", line 519 in string_at
  File "segfault.py", line 7 in <module>
  File "<frozen importlib._bootstrap>", line 241 in _call_with_frames_removed

Extension modules: numpy.core._multiarray_umath, pymunk._chipmunk (total: 2)
"""


def test_the_robot_frame_is_the_innermost_of_its_own_code():
    assert robot_frame(TIMEOUT_DUMP) == ("helpers/maths.py", 12)
    assert robot_frame(TIMEOUT_DUMP.replace("helpers/maths.py", "C:\\\\robocon\\\\x.py")) == ("main.py", 30)
    assert robot_frame("Timeout (0:00:01)!\n  File \"/abs.py\", line 3 in f\n") == (None, None)
    # faulthandler writes non-ASCII as escapes
    assert robot_frame('  File "pr\\xf6gramm.py", line 4 in <module>\n') == ("pr\u00f6gramm.py", 4)


def test_dumps_and_the_fatal_one_are_told_apart():
    text = "a cut-off tail\n" + TIMEOUT_DUMP + FATAL_DUMP + TIMEOUT_DUMP
    assert [d.split("\n")[0] for d in dumps(text)] == ["Timeout (0:00:01)!", "Fatal Python error: Segmentation fault",
                                                      "Timeout (0:00:01)!"]
    reason, dump = fatal_dump(text)
    assert reason == "Segmentation fault" and robot_frame(dump) == ("segfault.py", 7)
    assert fatal_dump(TIMEOUT_DUMP) is None
    reason, _ = fatal_dump("Windows fatal exception: access violation\n\nCurrent thread 0x1:\n")
    assert reason == "access violation"
