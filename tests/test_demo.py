"""The bundled demo (examples/): robots that really play Gold Rush with R.see().

The whole demo match is simulated once (about a second) and judged by the rules of SPEC 2; the
example helper modules are checked against the spec's numbers and the simulator's own camera.
"""

import dataclasses
import importlib
import math
import shutil
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from robocon import examples
from robocon.engine.arena import start_pose, wall_markers
from robocon.engine.config import Camera, Start, load_arena, load_match
from robocon.engine.match import run_match
from robocon.engine.vision import build_scene, capture
from robocon.formats.reader import read_match
from robocon.formats.summary import summarize

EXAMPLES = Path(examples.path("demo.toml")).parent
HELPERS = ("arena_map", "position", "motion")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The summary and log of the demo match exactly as `robocon record` runs it (seed 0, 180 s)."""
    match = load_match(examples.path("demo.toml"))
    assert match.seed == 0 and match.duration == 180
    outcome = run_match(match, tmp_path_factory.mktemp("demo") / "demo.mcap")
    log = read_match(outcome.path)
    return summarize(log), log


@pytest.fixture
def helpers(monkeypatch):
    """The example helper modules, imported the way a robot program imports them."""
    monkeypatch.syspath_prepend(str(EXAMPLES))
    for name in HELPERS:
        monkeypatch.delitem(sys.modules, name, raising=False)
    yield {name: importlib.import_module(name) for name in HELPERS}
    for name in HELPERS:
        sys.modules.pop(name, None)


# -- the demo match ---------------------------------------------------------------------------------

def test_demo_has_a_robot_in_every_zone(demo):
    summary, _ = demo
    assert [r["zone"] for r in summary["robots"]] == [0, 1, 2, 3]
    assert summary["duration"] == 180.0 and summary["status"] == "complete"


def test_nobody_crashes_and_everyone_plays_to_the_end(demo):
    summary, log = demo
    for robot in summary["robots"]:
        # The programs loop until the match ends: "finished" would mean one gave up early.
        assert robot["status"] == "running" and robot["error"] is None, robot
    assert not [line for line in log.logs if line.stream == "traceback"]


def test_every_robot_leaves_its_zone(demo):
    summary, _ = demo
    left = sorted(b["team"] for b in summary["breakdown"] if b["for"] == "left zone")
    assert left == [0, 1, 2, 3]


def test_at_least_three_teams_bring_tokens_home(demo):
    summary, _ = demo
    zone = [b for b in summary["breakdown"] if b["for"] == "zone"]
    scoring = {b["team"] for b in zone if b["points"] > 0}
    assert len(scoring) >= 3, zone
    # Only ore (+5) and a team's own gold (+7) score positively in its zone (SPEC 2) ...
    for b in zone:
        if b["points"] > 0:
            assert 32 <= b["code"] <= 41 or (b["code"] - 42) // 3 == b["team"], b
    # ... and fool's gold (-2) must not undo it: those teams come out ahead on their zone.
    net = {team: sum(b["points"] for b in zone if b["team"] == team) for team in scoring}
    assert sum(points > 0 for points in net.values()) >= 3, net


def test_scores_add_up_from_the_breakdown(demo):
    summary, _ = demo
    for team in range(4):
        total = sum(b["points"] for b in summary["breakdown"] if b["team"] == team)
        assert summary["scores"][str(team)] == total


def test_no_robot_stands_thinking_for_half_a_minute(tmp_path):
    # Seed 5 is where a robot once stood still for 149 s: push_home planned the token's route
    # again straight after rounding a gate, which sent it back to the gate, and so on for ever
    # (each round only charging the loop cost). Every robot must keep driving or looking.
    match = dataclasses.replace(load_match(examples.path("demo.toml")), seed=5)
    log = read_match(run_match(match, tmp_path / "seed5.mcap").path)
    for zone in range(4):
        moments = sorted([0, int(180e9)] + [e.t_ns for e in log.events if e.zone == zone and e.kind == "motor"]
                         + [s.t_capture for s in log.sees if s.zone == zone])
        longest = max(b - a for a, b in zip(moments, moments[1:])) / 1e9
        assert longest < 30, f"robot {zone} neither drove nor looked for {longest:.1f} s"


def test_each_robot_runs_its_own_copy_of_the_helpers(demo):
    _, log = demo
    assert set(log.sources) == {"prospector.py", "arena_map.py", "position.py", "motion.py"}
    # Every robot learns its own motor trim: four different motors, four different numbers.
    trims = {line.zone: line.text for line in log.logs if line.text.startswith("motors:")}
    assert sorted(trims) == [0, 1, 2, 3] and len(set(trims.values())) == 4


# -- arena_map --------------------------------------------------------------------------------------

def test_wall_markers_where_the_spec_puts_them(helpers):
    arena_map = helpers["arena_map"]
    # SPEC 2: code 0 at the south end of the west wall, codes rising clockwise, 1 m apart.
    assert arena_map.wall_marker(0) == ((-3.0, -2.5), 0.0)
    assert arena_map.wall_marker(5) == ((-3.0, 2.5), 0.0)
    assert arena_map.wall_marker(6) == ((-2.5, 3.0), -90.0)
    assert arena_map.wall_marker(12) == ((3.0, 2.5), 180.0)
    assert arena_map.wall_marker(18) == ((2.5, -3.0), 90.0)
    assert arena_map.wall_marker(23) == ((-2.5, -3.0), 90.0)
    # And as the simulator builds them: position and facing of all 24.
    for wm in wall_markers(load_arena(None)):
        (x, y), facing = arena_map.wall_marker(wm.code)
        assert (x, y) == pytest.approx(wm.centre[:2], abs=1e-12)
        assert arena_map.direction(facing) == pytest.approx(wm.normal, abs=1e-12)


def test_zone_points_and_the_start_pose(helpers):
    arena_map = helpers["arena_map"]
    arena = load_arena(None)
    for zone in range(4):
        # The default start (SPEC 5): 0.25 m into the arena from the middle of the zone's wall.
        x, y, theta = start_pose(arena, zone, Start(x=0.25, y=0.3, heading=0.0))
        assert arena_map.zone_point(zone, 0.25, 0.3) == pytest.approx((x, y), abs=1e-12)
        assert arena_map.direction(arena_map.INTO_ARENA[zone]) == pytest.approx(
            (math.cos(theta), math.sin(theta)), abs=1e-12)
        assert arena_map.zone_coords(zone, x, y) == pytest.approx((0.25, 0.3), abs=1e-12)


def test_token_in_zone_means_its_whole_footprint(helpers):
    arena_map = helpers["arena_map"]
    # Zone 0 is x in [-3, -2.5], y in [-1, 1]; a token is 0.11 m square.
    assert arena_map.token_in_zone(0, -2.9, 0.0)
    assert arena_map.token_in_zone(0, -2.56, 0.94)
    assert not arena_map.token_in_zone(0, -2.5, 0.0)      # straddles the zone's front edge
    assert not arena_map.token_in_zone(0, -2.8, 0.95)     # pokes 5 mm out of its side
    assert not arena_map.token_in_zone(1, -2.9, 0.0)
    assert arena_map.token_in_zone(2, 2.8, -0.5) and arena_map.token_in_zone(3, 0.5, -2.8)
    assert arena_map.in_any_zone(0.0, 2.7) == 1 and arena_map.in_any_zone(0.0, 0.0) is None


# -- position: the camera's numbers turned back into positions ----------------------------------------

def camera(corner_noise=0.0):
    """The 2019 robot's camera, with the library's 0.1 m marker width (position.py scales back)."""
    return Camera(height=0.2, forward=0.2, pitch=0.0, fov=None, min_pixels=40.0, pixel_noise=0.0,
                  motion_blur=True, latency=0.64, assumed_marker_width=0.1, corner_noise=corner_noise)


@pytest.mark.parametrize("robot_pose", [(-2.75, 0.0, 0.0), (-0.4, 1.1, -131.0), (1.2, -0.6, 200.0),
                                        (0.3, -2.2, 75.5)])
def test_robot_and_token_positions_from_a_capture(helpers, robot_pose):
    position = helpers["position"]
    arena = load_arena(None)
    tokens = [(32, 0.5, 0.2, 0.3), (45, -1.0, 1.0, 1.0), (50, 1.4, -1.2, -0.7), (36, 0.0, 0.0, 0.0),
              (47, -1.5, -1.5, 2.0), (41, -0.2, -1.2, 0.1), (42, -1.0, 0.3, 0.5)]
    scene = build_scene(arena, wall_markers(arena), [(0.4, 0.3, 0.3)], [t[0] for t in tokens])
    x, y, heading = robot_pose
    poses = np.array([(x, y, math.radians(heading))] + [t[1:] for t in tokens], dtype=float)
    # A camera with fx = fy = 1394 px (the mean of the Pi camera's at 1920 x 1440, which libkoki
    # is told) gives exact numbers; position.py undoes the 2019 library's marker width, so exact
    # numbers give exact positions.
    exact = dataclasses.replace(camera(), fov=math.degrees(2 * math.atan(960 / 1394)))
    markers = capture(scene, poses, np.zeros_like(poses), 0, exact, (1920, 1440), 0, 0.0,
                      np.random.default_rng(0)).markers
    assert any(m.info.marker_type == "arena" for m in markers)

    pose = position.robot_pose(markers)
    assert (pose.x, pose.y) == pytest.approx((x, y), abs=1e-6)
    assert position.wrap(pose.heading - heading) == pytest.approx(0.0, abs=1e-6)

    seen = position.token_sightings(markers, pose, 12.5)
    assert seen, "the test poses all have tokens in view"
    where = {code: (tx, ty) for code, tx, ty, _ in tokens}
    for code, s in seen.items():
        assert (s.x, s.y) == pytest.approx(where[code], abs=1e-6), code
        assert s.kind == ("ore" if code < 42 else "gold" if code in (42, 43, 44) else "fools-gold")
        assert s.time == 12.5


def test_no_wall_marker_no_pose(helpers):
    assert helpers["position"].robot_pose([]) is None


# -- motion: learning the motors ----------------------------------------------------------------------

class FakeMotors(dict):
    def stop(self):
        self[1] = self[2] = 0.0


class FakeRobot:
    def __init__(self):
        self.motors = FakeMotors()


def test_learning_the_drift_evens_the_wheels(helpers):
    motion = helpers["motion"]
    wheels = motion.Wheels(FakeRobot())
    # Left motor 3 % fast, right 2 % slow: driving 0.6 m straight turns the robot right by
    # (0.98 - 1.03) * 0.6 / 0.26 radians.
    left, right = 1.03, 0.98
    drift = math.degrees((right - left) * 0.6 / motion.AXLE)
    wheels.learn_drift(drift, 0.6)
    assert wheels.trim == pytest.approx((right - left) / 2)
    wheels.set_powers(60, 60)
    speed_left, speed_right = wheels.R.motors[1] * left, wheels.R.motors[2] * right
    assert speed_left == pytest.approx(speed_right, rel=2e-3)    # was 5 % apart


def test_learning_speed_and_turn_rate(helpers):
    motion = helpers["motion"]
    wheels = motion.Wheels(FakeRobot())
    # Spinning at 40 % each wheel runs at 0.2 m/s round a circle of diameter 0.26 m.
    assert wheels.turn_rate == pytest.approx(math.degrees(0.2 / 0.13))
    wheels.learn_speed(0.6, 0.57)
    assert wheels.speed == pytest.approx(0.5 * 0.95)
    rate = wheels.turn_rate
    wheels.learn_turn(90, 85.5)         # a quarter of the way (the camera's headings wobble)
    assert wheels.turn_rate == pytest.approx(rate * 0.95 ** 0.25)
    wheels.learn_turn(90, -30)          # the wrong way round: a collision, not a lesson
    wheels.learn_turn(90, 45)           # far short: a bump, not a lesson
    assert wheels.turn_rate == pytest.approx(rate * 0.95 ** 0.25)


DRIVE_STRAIGHT = """
    import time
    import robot
    import position
    from motion import Wheels

    R = robot.Robot()
    wheels = Wheels(R)
    start = position.robot_pose(R.see(res=(1920, 1440)))
    if LEARN:
        wheels.forward(0.6)
        after = position.robot_pose(R.see(res=(1920, 1440)))
        wheels.learn_drift(position.wrap(after.heading - start.heading), 0.6)
        start = after
    wheels.forward(1.5)
    end = position.robot_pose(R.see(res=(1920, 1440)))
    print(round(position.wrap(end.heading - start.heading), 3))
"""


def drift_over_a_straight_drive(folder, learn):
    """Degrees a robot in zone 0 (seed 0's motors) turns while driving 1.5 m "straight"."""
    folder.mkdir()
    for name in ("position.py", "arena_map.py", "motion.py"):
        shutil.copy(EXAMPLES / name, folder / name)
    (folder / "drive.py").write_text(textwrap.dedent(DRIVE_STRAIGHT).replace("LEARN", str(learn)))
    # An exact camera: this is about learning from what it says, not about how well it says it.
    (folder / "match.toml").write_text('seed = 0\nduration = 20\n[[robots]]\nprogram = "drive.py"\n'
                                       '[robots.camera]\ncorner_noise = 0\n')
    log = read_match(run_match(load_match(folder / "match.toml"), folder / "m.mcap").path)
    (line,) = [l.text for l in log.logs if l.stream == "stdout"]
    return float(line)


def test_a_learnt_trim_drives_straight(tmp_path):
    untrimmed = drift_over_a_straight_drive(tmp_path / "raw", learn=False)
    trimmed = drift_over_a_straight_drive(tmp_path / "learnt", learn=True)
    assert abs(untrimmed) > 5         # this robot's motors differ noticeably ...
    assert abs(trimmed) < abs(untrimmed) / 10    # ... and one straight drive teaches it to go straight


@pytest.mark.parametrize("robot_pose", [(-2.75, 0.0, 0.0), (-0.4, 1.1, -131.0), (1.2, -0.6, 200.0),
                                        (0.3, -2.2, 75.5)])
def test_positions_through_the_2019_cameras_wobble(helpers, robot_pose):
    # Through the 2019 camera as it was (corners wobbling by 0.3 px) the helpers still place the
    # robot to a few centimetres and a degree, or say they cannot (and the robot looks again).
    position = helpers["position"]
    arena = load_arena(None)
    scene = build_scene(arena, wall_markers(arena), [(0.4, 0.3, 0.3)], [])
    x, y, heading = robot_pose
    poses = np.array([(x, y, math.radians(heading))])
    placed = 0
    for seed in range(20):
        markers = capture(scene, poses, np.zeros_like(poses), 0, camera(corner_noise=0.3), (1920, 1440), 0,
                          0.0, np.random.default_rng(seed)).markers
        pose = position.robot_pose(markers)
        if pose is None:
            continue
        placed += 1
        assert math.hypot(pose.x - x, pose.y - y) < 0.08, seed
        assert abs(position.wrap(pose.heading - heading)) < 1.5, seed
    assert placed >= 10
