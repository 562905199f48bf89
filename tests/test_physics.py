"""The pymunk world (SPEC 6): drive, carpet friction, pushing, walls, contacts, determinism."""

import hashlib
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from robocon.engine.config import (
    ArenaConfig, BodySize, Camera, Drive, Pin, RobotConfig, Start, TokenPlacement,
)
from conftest import box_at as rect_corners, fully_inside as inside_rect
from robocon.engine.arena import zone_rect
from robocon.engine.physics import BodyInfo, World

STEPS_PER_S = 64

ORE = tuple(
    TokenPlacement(32 + i, x, y, 0.0)
    for i, (y, x) in enumerate((y, x) for y in (0.75, 0.0, -0.75) for x in (-0.75, 0.0, 0.75))
)
GOLD = tuple(
    TokenPlacement(code, x, y, 0.0)
    for code, x, y in [
        (42, 1.625, 0), (43, 0.75, 1.625), (44, 0.75, -1.625),
        (45, -1.625, -0.75), (46, 1.625, -0.75), (47, 0, -1.625),
        (48, -1.625, 0), (49, -0.75, 1.625), (50, -0.75, -1.625),
        (51, -1.625, 0.75), (52, 1.625, 0.75), (53, 0, 1.625),
    ]
)
STANDARD_TOKENS = ORE + GOLD


def arena(tokens=()):
    return ArenaConfig(
        size=6.0, token_size=0.11, token_mass=0.05, token_marker=0.10, wall_marker=0.25,
        wall_marker_bottom=0.05, zone_width=2.0, zone_depth=0.5, tokens=tuple(tokens),
    )


def robot(x=0.25, y=0.0, heading=0.0, mass=1.5, length=0.40, width=0.30, axle=0.26):
    return RobotConfig(
        start=Start(x, y, heading),
        body=BodySize(width=width, length=length, height=0.30, mass=mass),
        drive=Drive(axle=axle, base_speed=0.5, motor_noise=0.05),
        camera=Camera(height=0.20, forward=length / 2, pitch=0.0, fov=None, min_pixels=40,
                      pixel_noise=5, motion_blur=True, latency=0.64),
        gpio=tuple(Pin(False, 0.0) for _ in range(4)),
    )


def token(code, x, y, heading=0.0):
    return TokenPlacement(code, x, y, heading)


def run(world, seconds):
    for _ in range(round(seconds * STEPS_PER_S)):
        world.step()


def footprint_extent(world):
    """Largest |x| or |y| reached by any corner of any body's footprint."""
    p = world.poses()
    worst = 0.0
    for (x, y, th), b in zip(p, world.bodies):
        c, s = abs(math.cos(th)), abs(math.sin(th))
        ex = c * b.length / 2 + s * b.width / 2
        ey = s * b.length / 2 + c * b.width / 2
        worst = max(worst, abs(x) + ex, abs(y) + ey)
    return worst


# --- construction ----------------------------------------------------------------------------


def test_bodies_robots_first_then_tokens_in_arena_order():
    w = World(arena([token(45, 1.0, 1.0), token(32, -1.0, 0.5, 30.0)]),
              [(0, robot()), (2, robot(mass=2.0))])
    assert w.bodies == (
        BodyInfo("robot", 0, 0.40, 0.30, 0.30, 1.5),
        BodyInfo("robot", 2, 0.40, 0.30, 0.30, 2.0),
        BodyInfo("token", 45, 0.11, 0.11, 0.11, 0.05),
        BodyInfo("token", 32, 0.11, 0.11, 0.11, 0.05),
    )
    assert World.DT == 1 / 64
    p = w.poses()
    assert p.shape == (4, 3) and p.dtype == np.float64
    assert p == pytest.approx(np.array([
        [-2.75, 0.0, 0.0],
        [2.75, 0.0, math.pi],
        [1.0, 1.0, 0.0],
        [-1.0, 0.5, math.radians(30)],
    ]), abs=1e-12)
    assert w.velocities() == pytest.approx(np.zeros((4, 3)))


def test_poses_is_a_fresh_array():
    w = World(arena([token(32, 0.0, 0.0)]), [(0, robot())])
    p = w.poses()
    p[:] = 99.0
    assert w.poses()[1] == pytest.approx([0.0, 0.0, 0.0])


def test_empty_world_steps():
    w = World(arena(), [])
    w.step()
    assert w.poses().shape == (0, 3)
    assert w.touching() == []


def test_set_wheels_rejects_a_bad_robot_index():
    w = World(arena([token(32, 0.0, 0.0)]), [(0, robot())])
    with pytest.raises(IndexError):
        w.set_wheels(1, 0.5, 0.5)


# --- drive -----------------------------------------------------------------------------------

# From rest, the drive reaches its speed at the traction limit (1 g: +0.1533 m/s per step,
# so 0.153, 0.307, 0.460, 0.5 m/s) and Chipmunk moves a body by last step's velocity, so
# the robot lags a robot at full speed from t = 0 by (0.5 + 0.347 + 0.193 + 0.040) / 64
# = 16.9 mm; after that it covers exactly 0.5 m/s.
STARTUP_LAG = (0.5 + (0.5 - 1 * 9.81 / 64) + (0.5 - 2 * 9.81 / 64) + (0.5 - 3 * 9.81 / 64)) / 64


def test_straight_drive_covers_speed_times_time():
    w = World(arena(), [(0, robot())])
    w.set_wheels(0, 0.5, 0.5)
    run(w, 2.0)
    x, y, theta = w.poses()[0]
    assert x - (-2.75) == pytest.approx(1.0 - STARTUP_LAG, abs=0.5e-3)
    assert 1.0 - (x + 2.75) < 0.02
    assert y == pytest.approx(0.0, abs=1e-9)
    assert theta == pytest.approx(0.0, abs=1e-9)
    # At speed: 0.5 m/s exactly, 1.0 m in the next 2 s.
    assert w.velocities()[0] == pytest.approx([0.5, 0.0, 0.0], abs=1e-9)
    run(w, 2.0)
    assert w.poses()[0, 0] - x == pytest.approx(1.0, abs=1e-3)


def test_straight_drive_follows_the_heading():
    # Zone 1 faces south; turned 30 degrees left it faces 60 degrees below east.
    w = World(arena(), [(1, robot(x=2.5, heading=30.0))])       # at (0, 0.5)
    w.set_wheels(0, -0.3, -0.3)          # backwards: towards 120 degrees, north-west
    run(w, 0.5)
    x0, y0, th = w.poses()[0]
    run(w, 2.0)
    x1, y1, th1 = w.poses()[0]
    heading = math.radians(-90 + 30)
    assert th == pytest.approx(heading, abs=1e-9) and th1 == pytest.approx(heading, abs=1e-9)
    assert (x1 - x0, y1 - y0) == pytest.approx(
        (-0.6 * math.cos(heading), -0.6 * math.sin(heading)), abs=1e-3)


def test_right_wheel_faster_turns_anticlockwise_at_the_differential_rate():
    w = World(arena(), [(0, robot(x=2.5))])          # in the middle of the arena
    w.set_wheels(0, 0.2, 0.4)
    run(w, 0.5)
    before = w.poses()[0]
    run(w, 1.0)
    after = w.poses()[0]
    omega = (0.4 - 0.2) / 0.26
    assert after[2] - before[2] == pytest.approx(omega * 1.0, rel=0.02)
    assert w.velocities()[0, 2] == pytest.approx(omega, rel=1e-6)
    # Forward speed is the mean wheel speed: an arc of radius v / omega.
    assert math.hypot(*w.velocities()[0, :2]) == pytest.approx(0.3, rel=1e-6)
    chord = math.hypot(after[0] - before[0], after[1] - before[1])
    assert chord == pytest.approx(2 * (0.3 / omega) * math.sin(omega / 2), rel=0.02)


def test_opposite_wheels_spin_in_place_about_the_centre():
    w = World(arena(), [(0, robot(x=2.5))])
    w.set_wheels(0, 0.3, -0.3)                       # left forward: clockwise
    run(w, 0.25)
    before = w.poses()[0]
    run(w, 0.5)
    after = w.poses()[0]
    turned = math.remainder(after[2] - before[2], math.tau)
    assert turned == pytest.approx(-0.6 / 0.26 * 0.5, rel=0.02)
    assert after[:2] == pytest.approx([-0.5, 0.0], abs=1e-6)


def test_undriven_robot_stops_within_a_tenth_of_a_second():
    w = World(arena(), [(0, robot(x=1.0))])
    w.set_wheels(0, 0.5, 0.5)
    run(w, 1.0)
    w.set_wheels(0, 0.0, 0.0)
    x0 = w.poses()[0, 0]
    run(w, 0.1)
    assert np.abs(w.velocities()[0]).max() < 1e-9
    # Braking at 1 g from 0.5 m/s takes 0.051 s and 12.7 mm (plus the one step of lag).
    assert w.poses()[0, 0] - x0 < 0.025
    x1 = w.poses()[0, 0]
    run(w, 1.0)
    assert w.poses()[0, 0] == x1


def test_pushed_token_stops_within_a_tenth_of_a_second():
    w = World(arena([token(32, 0.0, 0.0)]), [])
    body = w._bodies[0]
    body.velocity = (0.5, 0.0)
    body.angular_velocity = 3.0
    run(w, 0.1)
    assert np.abs(w.velocities()[0]).max() < 1e-9
    # Carpet friction 0.8 g: 0.5 m/s stops in 0.064 s over 16 mm (plus one step at 0.5 m/s).
    assert 0.0 < w.poses()[0, 0] < 0.03


def test_robot_pushes_a_token():
    # The robot's front face is at -2.55; the token's rear face 1 cm ahead of it.
    w = World(arena([token(32, -2.55 + 0.01 + 0.055, 0.0)]), [(0, robot())])
    w.set_wheels(0, 0.5, 0.5)
    run(w, 3.0)
    (rx, ry, rth), (tx, ty, tth) = w.poses()
    # The robot kept (nearly) its speed: a 50 g token hardly slows a 1.5 kg robot.
    assert rx - (-2.75) == pytest.approx(1.5 - STARTUP_LAG, abs=0.01)
    # The token stays against the robot's front face, carried straight ahead.
    assert tx - 0.055 - (rx + 0.2) == pytest.approx(0.0, abs=0.002)
    assert abs(ty) < 0.01
    assert w.velocities()[1, 0] == pytest.approx(0.5, abs=0.01)
    assert w.touching() == [(0, 1)]
    # Once the robot stops, so does the token (nothing glides on carpet).
    w.set_wheels(0, 0.0, 0.0)
    run(w, 0.2)
    assert np.abs(w.velocities()).max() < 1e-9


def test_heavier_robot_pushes_a_braked_one_equal_robots_stall():
    facing = dict(x=2.0)                        # zone 0 at x = -1.0, zone 2 at x = 1.0
    w = World(arena(), [(0, robot(**facing)), (2, robot(**facing))])
    w.set_wheels(0, 0.5, 0.5)
    w.set_wheels(1, 0.5, 0.5)
    run(w, 2.0)
    (x0, *_), (x2, *_) = w.poses()
    # Head on with equal traction: they meet in the middle and stay there, not overlapping.
    assert x0 == pytest.approx(-0.2, abs=0.005) and x2 == pytest.approx(0.2, abs=0.005)

    # A 3 kg robot at x = -1.0 drives into a braked 1.5 kg one at x = 0 (fronts 0.6 m apart).
    w = World(arena(), [(0, robot(mass=3.0, **facing)), (2, robot(x=3.0))])
    w.set_wheels(0, 0.5, 0.5)
    run(w, 3.0)
    (x0, *_), (x2, *_) = w.poses()
    # Contact after 1.2 s; then the net 29.4 - 14.7 N shoves both on at (almost) 0.5 m/s.
    assert x2 > 0.6
    assert x2 - x0 == pytest.approx(0.4, abs=0.005)
    assert w.velocities()[1, 0] == pytest.approx(0.5, abs=0.01)


# --- walls -----------------------------------------------------------------------------------


def test_robot_driving_into_a_wall_is_stopped():
    w = World(arena(), [(0, robot(x=1.0, heading=180.0))])       # facing the west wall
    w.set_wheels(0, 0.5, 0.5)
    worst = 0.0
    for _ in range(10 * STEPS_PER_S):
        w.step()
        worst = max(worst, footprint_extent(w))
    assert worst < 3.0 + 0.01                   # at most a transient 1 cm on impact
    assert footprint_extent(w) == pytest.approx(3.0, abs=1e-3)   # at rest on the wall
    assert w.poses()[0, 0] == pytest.approx(-3.0 + 0.2, abs=1e-3)


def test_token_pinned_against_a_wall_by_a_robot_stays_inside():
    w = World(arena([token(32, -2.5, 0.0)]), [(0, robot(x=1.0, heading=180.0))])
    w.set_wheels(0, 0.5, 0.5)
    worst = 0.0
    for _ in range(10 * STEPS_PER_S):
        w.step()
        worst = max(worst, footprint_extent(w))
    (rx, *_), (tx, *_) = w.poses()
    assert worst < 3.0 + 0.015                  # the impact dent, see physics.ITERATIONS
    assert tx == pytest.approx(-3.0 + 0.055, abs=1e-3)
    assert rx == pytest.approx(-3.0 + 0.11 + 0.2, abs=2e-3)
    # Pressed for 10 s: at rest against the wall and inside the floor, so a token pushed
    # against a zone's back wall is fully in that zone.
    assert 3.0 - 1e-3 < footprint_extent(w) <= 3.0
    assert np.abs(w.velocities()).max() < 1e-6


def test_token_pushed_against_a_zone_back_wall_is_fully_in_the_zone():
    # Robot 0 at (1.5, 0.3) facing east pushes a turned token into zone 2 (x 2.5 to 3.0).
    a = arena([token(42, 2.3, 0.3, 20.0)])
    w = World(a, [(0, robot(x=4.5, y=0.3))])
    w.set_wheels(0, 0.5, 0.5)
    run(w, 4.0)
    x, y, theta = w.poses()[1]
    assert x == pytest.approx(3.0 - 0.055, abs=1e-3)         # squared up against the wall
    assert inside_rect(rect_corners(x, y, theta, 0.11, 0.11), zone_rect(a, 2))


def test_robot_driving_into_a_corner_with_tokens_spinning():
    tokens = [token(32 + i, -2.7 + 0.12 * (i % 3), -2.7 + 0.12 * (i // 3), 15.0 * i)
              for i in range(6)]
    # From zone 3 at (-1.0, -2.6), turned 90 degrees left from north: heading west, into
    # the tokens in the south-west corner.
    w = World(arena(tokens), [(3, robot(x=0.4, y=1.0, heading=90.0))])
    assert w.poses()[0] == pytest.approx([-1.0, -2.6, math.pi])
    worst = 0.0
    for second in range(10):
        w.set_wheels(0, 0.5, 0.5) if second % 2 == 0 else w.set_wheels(0, 0.5, -0.5)
        for _ in range(STEPS_PER_S):
            w.step()
            worst = max(worst, footprint_extent(w))
    assert worst < 3.0 + 0.02
    assert np.abs(w.poses()[:, :2]).max() < 3.0


def test_nothing_leaves_the_arena_in_a_random_scrum():
    rng = np.random.default_rng(7)
    choices = [(0.5, 0.5), (0.5, -0.5), (0.5, 0.3), (-0.5, -0.5), (0.1, 0.5), (0.0, 0.0)]
    w = World(arena(STANDARD_TOKENS), [(z, robot()) for z in range(4)])
    worst = 0.0
    for step in range(60 * STEPS_PER_S):
        if step % 32 == 0:
            for r in range(4):
                w.set_wheels(r, *choices[rng.integers(len(choices))])
        w.step()
        worst = max(worst, footprint_extent(w))
    assert worst < 3.0 + 0.02
    assert np.isfinite(w.poses()).all()


# --- touching --------------------------------------------------------------------------------


def place_token_ahead(gap, lateral=0.0, heading=0.0):
    """A robot at the origin facing east and a token whose near face is ``gap`` past the
    robot's front face (x = 0.2)."""
    w = World(arena([token(40, 0.2 + gap + 0.055, lateral, heading)]), [(0, robot(x=3.0))])
    w.teleport(0, 0.0, 0.0, 0.0)
    return w


def test_touching_finds_a_token_3mm_away_but_not_8mm():
    assert place_token_ahead(0.003).touching() == [(0, 1)]
    assert place_token_ahead(0.008).touching() == []
    assert place_token_ahead(0.0049).touching() == [(0, 1)]
    assert place_token_ahead(0.0051).touching() == []
    assert place_token_ahead(-0.001).touching() == [(0, 1)]     # overlapping


def test_touching_measures_the_true_gap_at_corners():
    # Token diagonally off the robot's front-left corner (0.2, 0.15), its nearest corner
    # (d, d) away in x and y: the gap is d * sqrt(2).
    def off_corner(d):
        w = World(arena([token(40, 0.2 + d + 0.055, 0.15 + d + 0.055)]), [(0, robot(x=3.0))])
        w.teleport(0, 0.0, 0.0, 0.0)
        return w.touching()
    assert off_corner(0.0033) == [(0, 1)]      # 4.7 mm
    assert off_corner(0.0037) == []            # 5.2 mm, though 3.7 mm in x and in y


def test_touching_with_a_turned_token():
    # Turned 45 degrees, the token's corner points at the robot: 0.0778 m from its centre.
    half_diag = 0.055 * math.sqrt(2)
    w = World(arena([token(40, 0.2 + 0.004 + half_diag, 0.0, 45.0)]), [(0, robot(x=3.0))])
    w.teleport(0, 0.0, 0.0, 0.0)
    assert w.touching() == [(0, 1)]
    w.teleport(1, 0.2 + 0.006 + half_diag, 0.0, math.radians(45))
    assert w.touching() == []


def test_touching_lists_sorted_robot_token_pairs_only():
    w = World(arena([token(50, 0.0, 2.0), token(41, 0.0, 0.0), token(33, 0.0, -2.0)]),
              [(0, robot()), (1, robot())])
    w.teleport(0, 0.0, 0.2 + 0.055 + 0.001, math.pi / 2)     # rear face touching token 41
    w.teleport(1, 0.0, -0.2 - 0.055 - 0.002, math.pi / 2)    # front face touching token 41
    w.teleport(4, 0.0, -0.5, 0.0)                              # token 33 at robot 1's rear
    assert w.touching() == [(0, 3), (1, 3), (1, 4)]
    # Robots touching each other are not reported.
    w2 = World(arena(), [(0, robot()), (1, robot())])
    w2.teleport(0, 0.0, 0.0, 0.0)
    w2.teleport(1, 0.401, 0.0, 0.0)
    assert w2.touching() == []


def test_touching_does_not_change_the_physics():
    def final(check):
        w = World(arena([token(32, -2.0, 0.0)]), [(0, robot())])
        w.set_wheels(0, 0.5, 0.45)
        for _ in range(200):
            w.step()
            if check:
                w.touching()
                w.poses()
                w.velocities()
        return w.poses().tobytes()
    assert final(True) == final(False)


# --- teleport --------------------------------------------------------------------------------


def test_teleport_places_a_body_at_rest():
    w = World(arena([token(32, 0.0, 0.0)]), [(0, robot())])
    w._bodies[1].velocity = (0.4, 0.0)
    w.teleport(1, 1.0, -1.0, 0.5)
    assert w.poses()[1] == pytest.approx([1.0, -1.0, 0.5])
    assert w.velocities()[1] == pytest.approx([0.0, 0.0, 0.0])
    w.step()
    assert w.poses()[1] == pytest.approx([1.0, -1.0, 0.5])


def test_poses_wrap_theta():
    w = World(arena(), [(0, robot(x=2.5))])
    w.set_wheels(0, -0.5, 0.5)
    for _ in range(5 * STEPS_PER_S):
        w.step()
        th = w.poses()[0, 2]
        assert -math.pi < th <= math.pi


# --- determinism and speed -------------------------------------------------------------------


def scrum_digest(seconds=20):
    w = World(arena(STANDARD_TOKENS), [(z, robot()) for z in range(4)])
    speeds = [(0.5, 0.5), (0.5, -0.2), (0.3, 0.5), (-0.5, -0.4)]
    h = hashlib.sha256()
    for step in range(seconds * STEPS_PER_S):
        if step % 40 == 0:
            for r in range(4):
                w.set_wheels(r, *speeds[(r + step // 40) % 4])
        w.step()
        h.update(w.poses().tobytes())
    return h.hexdigest()


def test_two_identical_worlds_are_bit_identical():
    assert scrum_digest() == scrum_digest()


def test_identical_across_processes_and_hash_seeds():
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        from test_physics import scrum_digest
        print(scrum_digest(5))
    """)
    outs = set()
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        outs.add(subprocess.run([sys.executable, "-c", script], env=env, check=True,
                                capture_output=True, text=True).stdout.strip())
    outs.add(scrum_digest(5))
    assert len(outs) == 1
