"""Whole matches: determinism, drive behaviour, scoring end to end, the match file's contents."""

import math
import os
import subprocess
import sys
import textwrap

import numpy as np

from conftest import prints, write_match

DRIVE = """
import time
import robot
R = robot.Robot()
R.motors[1] = {left}
R.motors[2] = {right}
time.sleep({seconds})
R.motors.stop()
time.sleep(1)
"""
NO_NOISE = '[[robots]]\nprogram = "d.py"\n[robots.drive]\nmotor_noise = 0\n'


def test_straight_at_base_speed(simulate):
    # 100 % for 2 s at base_speed 0.5 m/s: 1.0 m straight ahead, from zone 0's start (-2.75, 0) east.
    log, _ = simulate({"d.py": DRIVE.format(left=100, right=100, seconds=2)}, duration=4, robots=NO_NOISE)
    x, y, theta = log.poses[-1, 0]
    assert abs((x - (-2.75)) - 1.0) < 0.02
    assert abs(y) < 1e-3 and abs(theta) < 1e-3
    # Half power goes half as far.
    log, _ = simulate({"d.py": DRIVE.format(left=50, right=50, seconds=2)}, duration=4, robots=NO_NOISE)
    assert abs((log.poses[-1, 0, 0] + 2.75) - 0.5) < 0.02


def test_turning_direction_and_rate(simulate):
    # Right wheel forwards, left backwards at 50 %: 0.25 m/s each way on a 0.26 m axle turns
    # anticlockwise at 0.5 / 0.26 = 1.923 rad/s; over 1 s that is 1.923 rad (110 degrees).
    log, _ = simulate({"d.py": DRIVE.format(left=-50, right=50, seconds=1)}, duration=3, robots=NO_NOISE)
    theta = float(np.unwrap(log.poses[:, 0, 2])[-1])
    assert abs(theta - 0.5 / 0.26) < 0.1
    x, y = log.poses[-1, 0, :2]
    assert math.hypot(x + 2.75, y) < 0.01     # on the spot
    # The mirror image turns clockwise.
    log, _ = simulate({"d.py": DRIVE.format(left=50, right=-50, seconds=1)}, duration=3, robots=NO_NOISE)
    assert abs(float(np.unwrap(log.poses[:, 0, 2])[-1]) + 0.5 / 0.26) < 0.1


def test_motor_noise_is_seeded_per_motor(simulate):
    # With the default 5 % noise the two wheels differ, so full power curves a little, the same
    # way for the same seed, and differently for another seed.
    src = {"d.py": DRIVE.format(left=100, right=100, seconds=3)}
    a, _ = simulate(src, duration=4, seed=1)
    b, _ = simulate(src, duration=4, seed=1)
    c, _ = simulate(src, duration=4, seed=2)
    assert np.array_equal(a.poses, b.poses)
    assert not np.array_equal(a.poses, c.poses)
    assert abs(a.poses[-1, 0, 2]) > 1e-3
    travelled = a.poses[-1, 0, 0] + 2.75
    assert 1.5 * 0.95 - 0.05 < travelled < 1.5 * 1.05 + 0.05


def test_worked_scoring_example(tmp_path):
    # SPEC 2: one robot, robot 2, starting outside its own zone. Zone 0 (x -3..-2.5, y -1..1)
    # holds ore 32 and gold 42, 45 and 51 fully inside; gold 48 is fully inside zone 0 too and
    # touched by robot 2 alone. Team 0: 5 + 7 - 2 - 2 = 8; team 2: 3 + 1 = 4.
    from robocon.engine.config import load_match
    from robocon.engine.match import run_match
    from robocon.formats.reader import read_match
    from robocon.formats.summary import summarize

    arena = textwrap.dedent("""
        [[tokens]]
        code = 32
        x = -2.75
        y = 0.6
        [[tokens]]
        code = 42
        x = -2.75
        y = 0.3
        [[tokens]]
        code = 45
        x = -2.75
        y = -0.3
        [[tokens]]
        code = 51
        x = -2.75
        y = -0.6
        [[tokens]]
        code = 48
        x = -2.6
        y = 0.0
        [[tokens]]
        code = 40
        x = 1.5
        y = 1.5
    """)
    (tmp_path / "arena.toml").write_text(arena)
    # Robot 2 faces west (heading 0 = into the arena from the east wall), its centre x metres
    # into the arena from the east wall: its rear face... front face at world x = 3 - x - 0.2.
    # Token 48 spans x -2.655..-2.545, so put the robot's front face 2 mm east of it: -2.543.
    start_x = 3 - (-2.543 - 0.2)
    match = write_match(tmp_path, {"still.py": "import robot\nR = robot.Robot()\n"},
                        extra='arena = "arena.toml"\n', duration=1,
                        robots=f'[[robots]]\nprogram = "still.py"\nzone = 2\n[robots.start]\nx = {start_x}\n')
    log = read_match(run_match(load_match(match), tmp_path / "m.mcap").path)
    summary = summarize(log)
    assert summary["scores"] == {"0": 8, "1": 0, "2": 4, "3": 0}
    got = {(b["code"], b["team"], b["points"], b["for"]) for b in summary["breakdown"]}
    assert got == {(32, 0, 5, "zone"), (42, 0, 7, "zone"), (45, 0, -2, "zone"), (51, 0, -2, "zone"),
                   (48, 2, 3, "control"), (None, 2, 1, "left zone")}
    # The live score was sampled every 0.25 s: 4 samples in 1 s, each already 8/0/4/0.
    assert [s for _, s in log.scores] == [{0: 8, 1: 0, 2: 4, 3: 0}] * 4


def test_match_file_contents(simulate):
    log, outcome = simulate({"main.py": """
        import time
        import robot
        import helper
        R = robot.Robot()
        R.motors[1] = R.motors[2] = 40
        print(helper.greeting())
        time.sleep(2.5)
    """}, files={"helper.py": "def greeting():\n    return 'hi'\n"}, duration=3)
    # Inputs embedded: config, seed, version, and every source read.
    assert log.inputs["seed"] == 0 and log.inputs["config"]["duration"] == 3
    import platform

    import pymunk

    assert log.inputs["runtime"] == {"python": platform.python_version(), "pymunk": pymunk.version,
                                     "numpy": np.__version__}
    assert set(log.sources) == {"main.py", "helper.py"}
    # Poses every step: 3 s at 64 Hz, plus the pose at t = 0.
    assert len(log.pose_times) == 3 * 64 + 1
    assert log.pose_times[1] - log.pose_times[0] == 15_625_000
    assert log.poses.shape == (193, 1 + 21, 3)
    # A state hash every simulated second, and the score every 0.25 s.
    assert [s for _, s, _ in log.hashes] == [1, 2, 3]
    assert len(log.scores) == 12
    assert [e.kind for e in log.events if e.kind in ("started", "finished")] == ["started", "finished"]
    assert log.complete and log.result["status"] == "complete" and outcome.status == "complete"
    assert prints(log, 0) == ["hi"]


def _record(cwd, *args):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONHASHSEED"}
    return subprocess.run([sys.executable, "-m", "robocon", "record", "-q", *args], cwd=cwd,
                          capture_output=True, text=True, env=env, timeout=300)


def test_byte_identical_across_processes(tmp_path):
    program = textwrap.dedent("""
        import random, time
        import robot
        R = robot.Robot()
        print({"a", "b", "c", "d", "e"}, {str(i): i for i in range(3)})
        while True:
            R.motors[1] = random.uniform(-100, 100)
            R.motors[2] = random.uniform(-100, 100)
            time.sleep(0.4)
    """)
    (tmp_path / "bot.py").write_text(program)
    for name in ("a", "b"):
        done = _record(tmp_path, "bot.py", "bot.py", "--duration", "20", "-o", f"{name}.mcap")
        assert done.returncode == 0, done.stderr
    done = _record(tmp_path, "bot.py", "bot.py", "--duration", "20", "--seed", "1", "-o", "c.mcap")
    assert done.returncode == 0, done.stderr
    a, b, c = ((tmp_path / f"{n}.mcap").read_bytes() for n in "abc")
    assert a == b
    assert a != c
    assert str(tmp_path).encode() not in a


def test_token_corners_all_at_once_equal_rect_corners():
    from robocon.engine.arena import rect_corners
    from robocon.engine.match import _square_corners

    rng = np.random.default_rng(1)
    poses = np.column_stack([rng.uniform(-3, 3, 50), rng.uniform(-3, 3, 50), rng.uniform(-7, 7, 50)])
    together = _square_corners(poses, 0.11)
    for pose, corners in zip(poses, together):
        assert np.array_equal(corners, rect_corners(*pose, 0.11, 0.11))
