"""Simulated time and the CPU-cost charging of SPEC 5/6, worked out by hand."""

import math

import numpy as np
import pytest

from conftest import events, prints, see_records

EPOCH = 1_552_730_400  # time.time() at match start: 2019-03-16 10:00:00 UTC


def test_busy_wait_iterations_and_end_time(simulate):
    # Each iteration reads the clock (10 us) and runs the loop body (2 us): 12 us.
    # t0 = time.time() reads c0 and costs 10 us, so the k-th condition reads c0 + 10 + 12k and is
    # true while 10 + 12k < 1_000_000: k = 0 .. 83332, that is 83333 iterations. The read that
    # ends the loop happens at c0 + 10 + 12 * 83333 = c0 + 1_000_006 us: within one clock read
    # (10 us) of t0 + 1 s.
    log, _ = simulate({"busy.py": """
        import time
        import robot
        R = robot.Robot()
        t0 = time.time()
        n = 0
        while time.time() < t0 + 1:
            n += 1
        end = time.time_ns()
        print(n, end)
        start = time.time_ns()
        print(start)
    """}, duration=3)
    n, end_ns = map(int, prints(log, 0)[0].split())
    assert n == 83333
    # Robot() costs one API call (20 us): t0 is read at 20 us. The ending read is at 1_000_026 us;
    # the time_ns() after it reads 1_000_036 us.
    assert end_ns == EPOCH * 10**9 + 1_000_036_000


def test_print_line_time_and_location(simulate):
    log, _ = simulate({"main.py": """
        import time
        import robot
        R = robot.Robot()
        time.sleep(0.5)
        print("hello")
        time.sleep(0)
        print("again")
    """}, duration=2)
    hello, again = [line for line in log.logs if line.stream == "stdout"]
    # Robot() 20 us, sleep 0.5 s: "hello" is written at 0.500020 s, then the print costs 50 us;
    # sleep(0) is the shortest sleep, 1 ms: "again" at 0.501070 s.
    assert (hello.text, hello.t_ns, hello.file, hello.line) == ("hello", 500_020_000, "main.py", 6)
    assert (again.text, again.t_ns, again.line) == ("again", 501_070_000, 8)


def test_endless_loop_only_burns_its_own_time(simulate):
    good = """
        import time
        import robot
        R = robot.Robot()
        for i in range(4):
            time.sleep(0.5)
            print(i, time.monotonic())
    """
    alone, _ = simulate({"good.py": good}, duration=3)
    both, _ = simulate({"good.py": good, "spin.py": "import robot\nR = robot.Robot()\nwhile True:\n    pass\n"},
                       duration=3)
    assert prints(both, 0) == prints(alone, 0)
    assert [l.t_ns for l in both.logs if l.zone == 0] == [l.t_ns for l in alone.logs if l.zone == 0]
    spinner = [r for r in both.result.to_json()["robots"] if r["zone"] == 1][0]
    assert spinner["status"] == "running"


def test_function_calls_cost_time(simulate):
    # 1000 calls of a function of the program's own: each call 2 us, each loop iteration 2 us,
    # plus the two clock reads around them (the first read's 10 us counts): 4010 us.
    log, _ = simulate({"calls.py": """
        import time
        import robot
        R = robot.Robot()
        def f():
            return 1
        a = time.perf_counter_ns()
        for i in range(1000):
            f()
        b = time.perf_counter_ns()
        print(b - a)
    """}, duration=1)
    assert prints(log, 0) == ["4010000"]


def test_comprehension_items_cost_time(simulate):
    log, _ = simulate({"comp.py": """
        import time
        import robot
        R = robot.Robot()
        a = time.monotonic_ns()
        xs = [i * i for i in range(500)]
        b = time.monotonic_ns()
        print(b - a)
    """}, duration=1)
    assert prints(log, 0) == [str(10_000 + 500 * 2_000)]


def test_print_costs(simulate):
    log, _ = simulate({"p.py": """
        import time
        import robot
        R = robot.Robot()
        while True:
            print(time.monotonic_ns())
    """}, duration=0.5)
    values = [int(v) for v in prints(log, 0)]
    # Each line: the loop iteration 2 us, the clock read 10 us, the print 50 us: 62 us.
    assert {b - a for a, b in zip(values, values[1:])} == {62_000}
    # Robot() 20 us, then the first iteration 2 us: the first read is at 22 us.
    assert values[0] == 22_000


class _Sink:
    def log(self, *a): pass
    def event(self, *a, **k): pass
    def source(self, *a): pass


def test_clock_never_more_than_a_step_ahead():
    import random

    from robocon.engine.scheduler import Costs, RobotContext, Scheduler

    costs = Costs.from_microseconds(2, 10, 50, 20, 1000)
    ctx = RobotContext(0, "p.py", None, "dev", costs, random.Random(0), None, _Sink())
    scheduler = Scheduler([ctx])

    def program():
        while True:
            ctx.charge(7_000_000)      # 7 ms of work at a time
            ctx.charge(costs.loop)   # a loop iteration

    scheduler.start(ctx, program)
    step = 15_625_000
    for k in range(1, 200):
        scheduler.run_until(k * step)
        # It ran up to the end of the step and stopped at the first charge past it.
        assert k * step <= ctx.clock < k * step + 7_000_000 + 2_000
    scheduler.stop_all()
    assert ctx.greenlet.dead


def test_time_functions_agree(simulate):
    log, _ = simulate({"t.py": """
        import time, datetime
        import robot
        R = robot.Robot()
        time.sleep(2)
        print(time.strftime("%Y-%m-%d %H:%M:%S"))
        print(datetime.datetime.now().isoformat(timespec="seconds"))
        print(time.localtime().tm_hour, time.gmtime().tm_min)
        print(datetime.date.today())
    """}, duration=3)
    assert prints(log, 0) == ["2019-03-16 10:00:02", "2019-03-16T10:00:02", "10 0", "2019-03-16"]


def test_seeded_random_per_robot(simulate):
    program = """
        import random, os
        import robot
        R = robot.Robot()
        print(random.random(), random.randint(1, 1000), os.urandom(4).hex(), random.Random().random())
    """
    one, _ = simulate({"a.py": program}, duration=1, seed=7)
    again, _ = simulate({"a.py": program}, duration=1, seed=7)
    other_seed, _ = simulate({"a.py": program}, duration=1, seed=8)
    # Adding robots must not change robot 0's stream; each robot has its own.
    four, _ = simulate({"a.py": program, "b.py": program, "c.py": program, "d.py": program}, duration=1, seed=7)
    assert prints(one, 0) == prints(again, 0) == prints(four, 0)
    assert prints(one, 0) != prints(other_seed, 0)
    assert len({prints(four, z)[0] for z in range(4)}) == 4


def test_sleep_rejects_negative(simulate):
    log, _ = simulate({"s.py": "import time\nimport robot\nR = robot.Robot()\ntime.sleep(-1)\n"}, duration=1)
    (crash,) = events(log, "crashed")
    assert crash.data["error"]["type"] == "ValueError"


def test_numpy_random_is_seeded_per_robot(simulate):
    program = """
        import numpy as np
        import robot
        R = robot.Robot()
        print(np.random.random(), np.random.randint(0, 10**6), np.random.default_rng().random(),
              np.random.default_rng().random(), np.random.default_rng(5).random())
    """
    one, _ = simulate({"a.py": program}, duration=1, seed=3)
    again, _ = simulate({"a.py": program}, duration=1, seed=3)
    two, _ = simulate({"a.py": program, "b.py": program}, duration=1, seed=3)
    other, _ = simulate({"a.py": program}, duration=1, seed=4)
    assert prints(one, 0) == prints(again, 0) == prints(two, 0)
    assert prints(one, 0) != prints(other, 0) and prints(two, 0) != prints(two, 1)
    values = prints(one, 0)[0].split()
    assert values[2] != values[3]                     # each unseeded generator is a new stream
    import numpy as np
    assert float(values[4]) == np.random.default_rng(5).random()   # a seeded one is numpy's own


# -- exactly on a step boundary ---------------------------------------------------------------------
# time.sleep() lands a robot's clock exactly on the end of a physics step all the time. That moment
# belongs to the next step: the robot must hand over there, so that the world is stepped to that
# instant before the robot does anything at it.

STEP = 15_625_000  # ns: 1/64 s


def test_see_exactly_on_a_step_boundary_sees_that_steps_world(simulate):
    """Catches a scheduler that lets a robot run on at clock == deadline (`>` for `>=` in charge,
    in tick or in run_until's skip): see() would capture the world one step old."""
    log, _ = simulate({"eye.py": """
        import time
        import robot
        R = robot.Robot()                 # 20 us
        R.motors[1] = R.motors[2] = 100   # 2 x 20 us: the clock reads 60 us
        time.sleep(0.25)                  # 250.06 ms, inside step 17 (250 .. 265.625 ms)
        time.sleep(0.015565)              # exactly 265.625 ms, the end of step 17: on the deadline
        R.see()                           # returns 0.64 s later, at 905.625 ms
        time.sleep(0.094375)              # exactly 1 s (step 64), over several steps at once
        R.see()                           # returns at 1.64 s
        time.sleep(0.0155)                # 1.6555 s, inside step 106 (1640.625 .. 1656.25 ms)
        for i in range(375):              # 2 us an iteration: exactly 1.65625 s, step 106's end
            pass
        R.see()
    """}, duration=2)
    records = [r for _, r in see_records(log)]
    assert [r["t_capture"] for r in records] == [17 * STEP, 64 * STEP, 106 * STEP]
    for record in records:
        step = record["t_capture"] // STEP
        assert log.pose_steps[step] == step
        x, y, theta = (float(v) for v in log.poses[step, 0])
        # The camera sits 0.2 m ahead of the robot's centre (its front face), 0.2 m up.
        expected = [x + 0.2 * math.cos(theta), y + 0.2 * math.sin(theta), 0.2]
        assert record["camera"]["position"] == pytest.approx(expected, abs=1e-5)
        assert record["camera"]["heading"] == pytest.approx(theta, abs=1e-6)
        # The robot is driving (about 7.8 mm a step), so the step before is clearly another pose.
        assert math.dist(log.poses[step - 1, 0, :2], log.poses[step, 0, :2]) > 0.005


def test_motor_write_exactly_on_a_step_boundary_acts_from_the_next_step(simulate):
    """Catches `>` for `>=` in charge: a motor write at exactly the end of step 16 would drive the
    robot during step 16 instead of from step 17, a step early, like a write before the boundary."""
    program = """
        import time
        import robot
        R = robot.Robot()                 # 20 us
        time.sleep({sleep})
        R.motors[1] = R.motors[2] = 100   # the left motor is written after one more 20 us call
        time.sleep(1)
    """
    # The left motor is written at 20 us + sleep + 20 us: exactly 0.25 s (the end of step 16),
    # 20 us after it, and 20 us before it.
    runs = {}
    for name, sleep in (("on", 0.24996), ("after", 0.24998), ("before", 0.24994)):
        log, _ = simulate({"go.py": program.format(sleep=sleep)}, duration=1)
        runs[name] = log
    left = [e.t_ns for e in events(runs["on"], "motor") if e.data["index"] == 1]
    assert left == [250_000_000]
    # On the boundary is the same as just after it; just before it is a step earlier.
    assert np.array_equal(runs["on"].poses, runs["after"].poses)
    assert not np.array_equal(runs["on"].poses, runs["before"].poses)
    # Nothing moved before the motors were written.
    assert np.array_equal(runs["on"].poses[16], runs["on"].poses[0])
