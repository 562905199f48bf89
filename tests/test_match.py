"""Whole matches: determinism, drive behaviour, scoring end to end, the match file's contents."""

import math
import os
import subprocess
import sys
import textwrap

import numpy as np

from conftest import json_records, prints, write_match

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
# Exact motors, and put down exactly on the configured start (no hand-placement jitter).
NO_NOISE = ('[[robots]]\nprogram = "d.py"\n[robots.drive]\nmotor_noise = 0\n'
            '[robots.start]\njitter_xy = 0\njitter_heading = 0\n')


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
    # Why, with the first sample (0.25 s): every token in zone 0 entered it, 48 is touched by
    # robot 2 (+3; the contact has nudged it 8 cm east by then, over the zone's inner edge), and
    # team 2 has its left-zone point. Nothing changes after that.
    assert [(c.t_ns, c.code, c.after.team, c.after.points, c.why, c.zone, c.by) for c in log.score_changes] == [
        (250_000_000, 32, 0, 5, ("entered zone",), 0, ()),
        (250_000_000, 42, 0, 7, ("entered zone",), 0, ()),
        (250_000_000, 45, 0, -2, ("entered zone",), 0, ()),
        (250_000_000, 48, 2, 3, ("control gained",), None, (2,)),
        (250_000_000, 51, 0, -2, ("entered zone",), 0, ()),
        (250_000_000, None, 2, 1, ("left-zone point",), None, ()),
    ]
    assert all(c.before is None for c in log.score_changes)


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

    import fissix

    assert log.inputs["runtime"] == {"python": platform.python_version(), "pymunk": pymunk.version,
                                     "numpy": np.__version__, "fissix": fissix.__version__}
    assert set(log.sources) == {"main.py", "helper.py"}
    # Poses every step: 3 s at 64 Hz, plus the pose at t = 0.
    assert len(log.pose_times) == 3 * 64 + 1
    assert log.pose_times[1] - log.pose_times[0] == 15_625_000
    assert log.poses.shape == (193, 1 + 21, 3)
    # A state hash every simulated second, and the score every 0.25 s.
    assert [s for _, s, _ in log.hashes] == [1, 2, 3]
    assert len(log.scores) == 12
    assert [e.kind for e in log.events if e.kind in ("started", "finished")] == ["started", "finished"]
    assert log.complete and log.result.to_json()["status"] == "complete" and outcome.result.status == "complete"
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


# -- what match.py hands to scoring and to the records, against hand-worked numbers ----------------


def test_result_record_exact(simulate):
    """Catches a field dropped from (or mis-wired into) the result record, such as the seed: the
    whole record is compared, key by key, with what this match must give."""
    _, outcome = simulate({
        "out.py": """
            import time
            import robot
            R = robot.Robot()
            R.motors[1] = R.motors[2] = 100
            time.sleep(1.5)
        """,
        "crash.py": """
            import time
            import robot
            R = robot.Robot()
            time.sleep(0.5)
            raise ValueError("no gold here")
        """,
        "wait.py": """
            import time
            import robot
            R = robot.Robot()
            while True:
                time.sleep(1)
        """}, duration=2, seed=7)
    (result,) = json_records(outcome.path, "/robocon/result")
    traceback = ('Traceback (most recent call last):\n  File "crash.py", line 6, in <module>\n'
                 '    raise ValueError("no gold here")\nValueError: no gold here\n')
    # Robot 0 drives 1.5 s at about 0.5 m/s: some 0.75 m east, its rear face 0.3 m clear of its
    # zone (x < -2.5) and its front face short of token 48's (x = -1.68). No token is in a zone or
    # touched, so the only point is team 0's for leaving its zone. Robot 1 crashes on line 6 (the
    # programs start with a blank line); robot 2 is still running at the end.
    assert result == {
        "status": "complete",
        "recorded_until": 2.0,
        "duration": 2.0,
        "seed": 7,
        "scores": {"0": 1, "1": 0, "2": 0, "3": 0},
        "breakdown": [{"code": None, "team": 0, "points": 1, "for": "left zone"}],
        "robots": [
            {"zone": 0, "program": "out.py", "status": "finished", "exit_code": 0, "error": None},
            {"zone": 1, "program": "crash.py", "status": "crashed", "exit_code": None,
             "error": {"type": "ValueError", "message": "no gold here", "file": "crash.py", "line": 6,
                       "traceback": traceback}},
            {"zone": 2, "program": "wait.py", "status": "running", "exit_code": None, "error": None},
        ],
        "abort": None,
    }


def test_state_hash_sees_a_velocity_change_alone(simulate):
    """Catches a state hash that leaves out the velocities: two robots identical but for their top
    speed, both just switched on, stand at the same pose at the end of second 1 but move at
    different speeds; their hashes of second 1 must differ."""
    program = {"go.py": """
        import time
        import robot
        R = robot.Robot()
        time.sleep(0.99)
        R.motors[1] = R.motors[2] = 100   # written in step 64's turn (984.375 .. 1000 ms)
        time.sleep(1)
    """}
    # Both speeds are within what the wheels' traction gives in one step (1.0 * 9.81 N per kg for
    # 1/64 s: 0.153 m/s), so the two bodies really do move at different speeds after step 64. A
    # body moves from the step after it is first driven: at the end of second 1 both still stand
    # at their start.
    logs = []
    for speed in (0.10, 0.12):
        log, _ = simulate(program, duration=2, robots=f"""
            [[robots]]
            program = "go.py"
            [robots.drive]
            motor_noise = 0
            base_speed = {speed}
        """)
        logs.append(log)
    slow, fast = logs
    # Same clocks, same motor values, same poses through step 64; only the velocities differ.
    assert [(e.t_ns, e.data) for e in slow.events] == [(e.t_ns, e.data) for e in fast.events]
    assert np.array_equal(slow.poses[:65], fast.poses[:65])
    assert not np.array_equal(slow.poses[65], fast.poses[65])
    assert [second for _, second, _ in slow.hashes] == [1, 2]
    assert slow.hashes[0][2] != fast.hashes[0][2]


def test_left_zone_point_from_three_steps_outside(simulate):
    """Catches a left-zone check that runs only now and then (say with the 16-step live score):
    a robot entirely outside its zone for steps 53, 54 and 55 alone must earn the point."""
    # Robot 0 starts 0.66 m from the west wall (centre x = -2.34, 0.16 m beyond the zone's edge at
    # x = -2.5) and turns on the spot at 0.5 / 0.26 = 1.923 rad/s for 1 s. Its footprint reaches
    # 0.2 |cos h| + 0.15 |sin h| back along x: under 0.16 m only within
    # asin(0.16 / 0.25) - atan(0.15 / 0.2) = 0.051 rad of h = pi/2.
    log, outcome = simulate({"spin.py": """
        import time
        import robot
        R = robot.Robot()
        R.motors[1] = -50
        R.motors[2] = 50
        time.sleep(1)
        R.motors.stop()
        time.sleep(1)
    """}, duration=2, robots="""
        [[robots]]
        program = "spin.py"
        [robots.start]
        x = 0.66
        jitter_xy = 0
        jitter_heading = 0
        [robots.drive]
        motor_noise = 0
    """)
    x, y, heading = (log.poses[:, 0, k].astype(float) for k in range(3))
    assert np.all(np.abs(x + 2.34) < 1e-6) and np.all(np.abs(y) < 1e-6)   # on the spot
    reach = 0.2 * np.abs(np.cos(heading)) + 0.15 * np.abs(np.sin(heading))
    outside = np.flatnonzero(x - reach > -2.5).tolist()
    assert outside == [53, 54, 55]                 # headings 1.547, 1.577 and 1.607 rad
    assert heading[52] < math.pi / 2 - 0.051 and heading[56] > math.pi / 2 + 0.051
    (result,) = json_records(outcome.path, "/robocon/result")
    assert result["scores"] == {"0": 1, "1": 0, "2": 0, "3": 0}
    assert result["breakdown"] == [{"code": None, "team": 0, "points": 1, "for": "left zone"}]
    # The live score (every 16 steps) has it from the first sample after step 53: 1.0 s.
    scores = [s["scores"]["0"] for s in json_records(outcome.path, "/robocon/score")]
    assert scores == [0, 0, 0, 1, 1, 1, 1, 1]
    # The change is written with that sample, and says why.
    assert json_records(outcome.path, "/robocon/score_change") == [
        {"code": None, "before": None, "after": {"code": None, "team": 0, "points": 1, "for": "left zone"},
         "why": ["left-zone point"], "zone": None, "was_zone": None, "by": [], "was_by": []}]
    assert [c.t_ns for c in log.score_changes] == [1_000_000_000]


def test_zone_points_at_each_zones_inner_edge(tmp_path):
    """Catches zone rectangles mis-wired from match.py into scoring (e.g. one zone's wall allowance
    put on its inner edge): in every zone an ore token 1 mm inside the inner edge scores 5, one
    straddling that edge by 3 cm scores nothing."""
    # Zone 0 is x -3 .. -2.5, zone 1 y 2.5 .. 3, zone 2 x 2.5 .. 3, zone 3 y -3 .. -2.5 (2 m long,
    # centred on its wall). A token's footprint reaches 0.055 from its centre.
    inside, over = 2.5 + 0.056, 2.5 + 0.055 - 0.03
    tokens = {32: (-inside, 0.5), 33: (-over, -0.5), 34: (0.5, inside), 35: (-0.5, over),
              36: (inside, -0.5), 37: (over, 0.5), 38: (-0.5, -inside), 39: (0.5, -over)}
    (tmp_path / "arena.toml").write_text(
        "".join(f"[[tokens]]\ncode = {code}\nx = {x}\ny = {y}\n" for code, (x, y) in tokens.items()))
    match = write_match(tmp_path, {"still.py": "import robot\nR = robot.Robot()\n"},
                        extra='arena = "arena.toml"\n', duration=1)
    from robocon.engine.config import load_match
    from robocon.engine.match import run_match

    outcome = run_match(load_match(match), tmp_path / "m.mcap")
    (result,) = json_records(outcome.path, "/robocon/result")
    assert result["scores"] == {"0": 5, "1": 5, "2": 5, "3": 5}
    assert result["breakdown"] == [{"code": code, "team": team, "points": 5, "for": "zone"}
                                   for team, code in enumerate((32, 34, 36, 38))]


EYES = """
    import robot
    R = robot.Robot()
    print([(m.info.code, m.dist, m.rot_y) for m in R.see()])
"""


def test_start_jitter_and_camera_noise_are_each_robots_own(simulate):
    # Put down by hand: off the configured start (-2.75, 0, 0) by at most 5 mm and 0.5 degrees,
    # differently for another seed; and neither that nor robot 0's camera noise changes when
    # another robot joins the match (robot 1, north, is outside robot 0's picture).
    alone, _ = simulate({"eyes.py": EYES}, duration=1, seed=4)
    pair, _ = simulate({"eyes.py": EYES, "other.py": EYES}, duration=1, seed=4)
    other_seed, _ = simulate({"eyes.py": EYES}, duration=1, seed=5)
    x, y, theta = (float(v) for v in alone.poses[0, 0])
    assert 0 < math.hypot(x + 2.75, y) <= 0.005 * math.sqrt(2) and 0 < abs(math.degrees(theta)) <= 0.5
    assert tuple(pair.poses[0, 0]) == tuple(alone.poses[0, 0])
    assert tuple(other_seed.poses[0, 0]) != tuple(alone.poses[0, 0])
    assert prints(pair, 0) == prints(alone, 0) != prints(other_seed, 0)
    assert prints(alone, 0)[0].startswith("[(48, ")


def test_the_score_is_given_again_only_when_nothing_it_depends_on_changed():
    """Catches a reused score that misses a change: with every token at rest, a robot that comes
    to touch a token (control gained), leaves it again, and a team that leaves its zone must each
    change the score; only the samples between, where nothing changed, give the same result."""
    from robocon import examples
    from robocon.engine import arena as arena_geometry
    from robocon.engine.config import load_match
    from robocon.engine.match import _Scorer
    from robocon.engine.physics import World
    from robocon.formats.units import TEAMS

    match = load_match(examples.path("demo.toml"))
    world = World(match.arena, [(r.zone, r.config) for r in match.robots])
    rects = [arena_geometry.zone_rect(match.arena, z, arena_geometry.WALL_ALLOWANCE) for z in TEAMS]
    left: set[int] = set()
    score = _Scorer(world, match.arena.token_size, rects, left)
    n_robots = len(match.robots)
    token = next(k for k, b in enumerate(world.bodies) if b.kind == "token")
    tx, ty, _ = world.poses()[token]
    start = world.poses()[0]
    tokens_at_rest = world.poses()[n_robots:]

    first = score()
    assert first.tokens[world.bodies[token].ident].by == ()
    assert score() is first                                   # nothing changed
    length = world.bodies[0].length
    world.teleport(0, tx - length / 2 - match.arena.token_size / 2 - 0.001, ty, 0.0)  # 1 mm short of it
    touching = score()
    assert touching is not first and touching.tokens[world.bodies[token].ident].by == (0,)
    assert np.array_equal(world.poses()[n_robots:], tokens_at_rest)     # only the contact changed
    assert score() is touching
    world.teleport(0, *start)
    away = score()
    assert away is not touching and away.scores == first.scores and away.breakdown == first.breakdown
    left.add(0)
    gone = score()
    assert gone is not away and gone.scores[0] == first.scores[0] + 1
