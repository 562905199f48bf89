"""The camera model (SPEC 4): visibility, rejection reasons and libkoki's numbers, worked by hand.

Unless a test says otherwise the viewer is robot 0 (0.40 x 0.30 x 0.30) at the origin facing +x
(east), its camera on its front face (0.2 m ahead). Facing east, the camera's right is world -y.
Bodies are numbered robots first, then tokens, as in the engine. The camera is exact unless a
test says otherwise: no corner noise, and the library told each marker's real width.

libkoki computes positions from the picture with one focal length, the mean of fx and fy; at
EXACT (fx = fy = 955 px) that is the camera's own, and its numbers are the exact geometry.
"""

import json
import math

import numpy as np
import pytest

from robocon.engine.arena import wall_markers
from robocon.engine.config import ArenaConfig, Camera
from robocon.engine.vision import (
    TOKEN_FACES,
    build_scene,
    camera_intrinsics,
    capture,
    capture_latency,
    stats_times,
)
from robocon.robot.vision import Marker, MarkerInfo, marker_sizes

ARENA = ArenaConfig(
    size=6.0, token_size=0.11, token_mass=0.05, token_marker=0.10, wall_marker=0.25,
    wall_marker_bottom=0.05, zone_width=2.0, zone_depth=0.5, tokens=(),
)
ROBOT = (0.4, 0.3, 0.3)  # length, width, height
BLACK_TOKEN = 0.1 * (10 / 12)  # the black body's side, as the 2019 library computed it
BLACK_WALL = 0.25 * (10 / 12)
N_WALLS = 24
EXACT = (1296, 976)


def camera(**kw):
    values = dict(height=0.2, forward=0.2, pitch=0.0, fov=None, min_pixels=40.0, pixel_noise=0.0,
                  motion_blur=True, latency=0.64)
    values.update(kw)
    return Camera(**values)


def shoot(robots=((0.0, 0.0, 0.0),), tokens=(), viewer=0, cam=None, res=(1920, 1440), zone=0,
          velocities=None, seed=0, timestamp=12.5):
    """Capture with robots at poses ``robots`` and tokens ``(code, x, y, theta)``."""
    scene = build_scene(ARENA, wall_markers(ARENA), [ROBOT] * len(robots), [t[0] for t in tokens])
    poses = np.array([tuple(r) for r in robots] + [tuple(t[1:]) for t in tokens], dtype=float)
    if velocities is None:
        velocities = np.zeros_like(poses)
    rng = np.random.default_rng(seed)
    return capture(scene, poses, np.asarray(velocities, dtype=float), viewer, cam or camera(), res,
                   zone, timestamp, rng)


def seen(cap, code, face=None):
    """The markers with ``code`` seen (and, if given, with that face in the log record)."""
    out = []
    for marker, rec in zip(cap.markers, cap.record["seen"]):
        assert marker.info.code == rec["code"]
        if marker.info.code == code and (face is None or rec["face"] == face):
            out.append(marker)
    return out


def rejected(cap, code, face):
    """The rejection entry of one face, without its "world" position (checked on its own)."""
    hits = [r for r in cap.record["rejected"] if r["code"] == code and r["face"] == face]
    assert len(hits) <= 1
    return {k: v for k, v in hits[0].items() if k != "world"} if hits else None


def listed(cap, code):
    return [r for r in cap.record["seen"] + cap.record["rejected"] if r["code"] == code]


# ------------------------------------------------------------------------------------------------
# SPEC 4's worked example


def test_worked_example_to_the_pixel():
    # SPEC 4: camera 0.055 m above the floor (the token's centre height) at x = 0.2, res (640, 480);
    # the token's -x face squarely 1 m ahead at x = 1.2, centred. (Its black body is 38.6 px wide,
    # under the default min_pixels, so this camera sees smaller markers.)
    cam = camera(height=0.055, min_pixels=10.0)
    cap = shoot(tokens=[(33, 1.255, 0.0, 0.0)], cam=cam, res=(640, 480))
    (m,) = seen(cap, 33)
    assert m.dist == pytest.approx(1.0, abs=1e-12)
    assert m.rot_y == pytest.approx(0.0, abs=1e-9)
    assert tuple(m.orientation) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert tuple(m.centre.image) == pytest.approx((320.0, 240.0), abs=1e-9)
    assert tuple(m.centre.world) == pytest.approx((0.0, 0.0, 1.0), abs=1e-12)
    h = BLACK_TOKEN / 2
    d = 463 * h  # 19.29 px
    expected = [(320 - d, 240 - d), (320 + d, 240 - d), (320 + d, 240 + d), (320 - d, 240 + d)]
    for vertex, (u, v) in zip(m.vertices, expected):
        assert tuple(vertex.image) == pytest.approx((u, v), abs=1e-9)
        assert tuple(vertex.polar) == (0, 0, 0) and type(vertex.polar.length) is int
    # Top-left first, then clockwise: top-right, bottom-right, bottom-left; in metres x right, y up.
    for vertex, xyz in zip(m.vertices, [(-h, h, 1.0), (h, h, 1.0), (h, -h, 1.0), (-h, -h, 1.0)]):
        assert tuple(vertex.world) == pytest.approx(xyz, abs=1e-12)
    assert m.vertices[1].image.x - m.vertices[0].image.x == pytest.approx(463 * 0.08333, abs=0.01)
    assert round(m.vertices[1].image.x - m.vertices[0].image.x, 1) == 38.6
    assert m.info == MarkerInfo(33, "token", "ore", 1, marker_sizes["token"])
    assert m.timestamp == 12.5 and m.res == (640, 480)
    assert isinstance(m, Marker) and m.dist == m.centre.polar.length
    # Only its -x face is seen: the top is above the camera, the sides are edge-on.
    assert [r["face"] for r in listed(cap, 33)] == ["-x"]
    (rec,) = [r for r in cap.record["seen"] if r["code"] == 33]
    # The log keeps 1 um, 0.0001 degree and 0.01 px: plenty to draw and to compare.
    assert rec["body"] == 1 and rec["dist"] == round(m.dist, 6) and rec["rot_y"] == round(m.rot_y, 4)
    assert rec["corners_px"] == [[round(v.image.x, 2), round(v.image.y, 2)] for v in m.vertices]
    # The face's centre in the world frame, for the viewer: the token's -x face at x = 1.2, y = 0,
    # at the token's centre height 0.055.
    assert rec["world"] == [1.2, 0.0, 0.055]

    # With the width the 2019 library assumed (0.1 m for every marker, 1.2 x the token's black
    # body): the same picture, and every length 1.2 times as long, as the 2019 robot said.
    told = shoot(tokens=[(33, 1.255, 0.0, 0.0)], cam=camera(height=0.055, min_pixels=10.0,
                                                              assumed_marker_width=0.1), res=(640, 480))
    (m2,) = seen(told, 33)
    assert m2.dist == pytest.approx(1.2, abs=1e-12)
    assert [tuple(v.image) for v in m2.vertices] == [tuple(v.image) for v in m.vertices]
    assert tuple(m2.centre.world) == pytest.approx((0.0, 0.0, 1.2), abs=1e-12)
    assert tuple(m2.orientation) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert m2.info.size == marker_sizes["token"]      # the library's own table: the real width
    assert [r["world"] for r in told.record["seen"] if r["code"] == 33] == [[1.2, 0.0, 0.055]]  # the truth

    # At (1920, 1440) the vertices are 1393 x 0.0833 = 116 px apart across and 1395 x 0.0833 up and
    # down; libkoki's one focal length is their mean, 1394 px, and it measures the marker's left
    # side (its first and last corners): depth = 1394 x width / (1395 x width) = 0.9993 m.
    (m3,) = seen(shoot(tokens=[(33, 1.255, 0.0, 0.0)], cam=cam), 33)
    assert round(m3.vertices[1].image.x - m3.vertices[0].image.x) == 116
    assert m3.vertices[3].image.y - m3.vertices[0].image.y == pytest.approx(1395 * BLACK_TOKEN, abs=1e-9)
    assert tuple(m3.centre.image) == pytest.approx((960.0, 720.0), abs=1e-9)
    assert round(m3.dist, 4) == 0.9993
    assert m3.dist == pytest.approx(1394 / 1395, abs=1e-12)


# ------------------------------------------------------------------------------------------------
# Not seen, and why


def test_token_behind_the_robot_is_not_listed():
    cap = shoot(tokens=[(33, -1.0, 0.0, 0.0)], cam=camera(height=0.055))
    assert listed(cap, 33) == []


def test_token_outside_the_field_of_view_is_not_listed():
    # 56 degrees to the left; the half field of view at 640 px is atan(320/463) = 34.6 degrees.
    cap = shoot(tokens=[(33, 1.2, 1.5, 0.0)], res=(640, 480))
    assert listed(cap, 33) == []


def test_token_partly_outside_the_image():
    # Face centre 1 m ahead and 0.6911 m right: u = 320 + 463 * 0.6911 = 640.0, the image's edge.
    cam = camera(height=0.055, min_pixels=10.0)
    cap = shoot(tokens=[(33, 1.255, -320 / 463, 0.0)], cam=cam, res=(640, 480))
    assert seen(cap, 33, "-x") == []
    assert rejected(cap, 33, "-x")["reason"] == "outside image"
    # Moved 0.1 m left it is wholly inside (its right border edge at u = 640 - 463 * 0.05 = 616.9).
    cap = shoot(tokens=[(33, 1.255, -320 / 463 + 0.1, 0.0)], cam=cam, res=(640, 480))
    assert len(seen(cap, 33, "-x")) == 1


def test_token_behind_another_from_a_low_camera():
    tokens = [(33, 1.255, 0.0, 0.0), (34, 1.555, 0.0, 0.0)]
    cap = shoot(tokens=tokens, cam=camera(height=0.055))
    assert len(seen(cap, 33)) == 1
    assert seen(cap, 34) == []
    assert rejected(cap, 34, "-x") == {"code": 34, "body": 2, "face": "-x", "reason": "occluded", "by": 1}
    # Moved 0.2 m to the side (out of the first token's shadow) it is seen.
    cap = shoot(tokens=[(33, 1.255, 0.0, 0.0), (34, 1.555, 0.2, 0.0)], cam=camera(height=0.055))
    assert len(seen(cap, 34, "-x")) == 1


def test_too_small_for_min_pixels():
    # Squarely facing at depth z the black body spans 463 * (0.1 * 10/12) / z pixels at 640 x 480.
    z = 1.5
    cap = shoot(tokens=[(33, 0.2 + z + 0.055, 0.0, 0.0)], cam=camera(height=0.055), res=(640, 480))
    r = rejected(cap, 33, "-x")
    assert r["reason"] == "too small"
    assert r["pixels"] == round(463 * BLACK_TOKEN / z, 2)  # 25.72 px
    z = 0.9  # 42.87 px
    cap = shoot(tokens=[(33, 0.2 + z + 0.055, 0.0, 0.0)], cam=camera(height=0.055), res=(640, 480))
    assert len(seen(cap, 33, "-x")) == 1


def test_pixel_noise_is_drawn_per_face_in_face_order():
    # Exactly 40 px wide: seen exactly when the threshold 40 + noise is at most 40 (up to rounding).
    z = 463 * BLACK_TOKEN / 40.0
    tokens = [(33, 0.2 + z + 0.055, 0.0, 0.0)]
    n_faces = N_WALLS + len(TOKEN_FACES)
    face = N_WALLS + TOKEN_FACES.index("-x")
    outcomes = []
    for seed in range(40):
        noise = np.random.default_rng(seed).uniform(-2.5, 2.5, size=n_faces)[face]
        cap = shoot(tokens=tokens, cam=camera(height=0.055, pixel_noise=5.0), res=(640, 480), seed=seed)
        got = len(seen(cap, 33)) == 1
        if abs(noise) > 1e-6:
            assert got == (noise < 0), seed
        outcomes.append(got)
    assert 5 < sum(outcomes) < 35


def test_hidden_by_another_robot():
    # Robot 1 turned north (0.3 wide along x: x 0.65..0.95, 0.3 high) between the camera and the token.
    robots = [(0.0, 0.0, 0.0), (0.8, 0.0, math.pi / 2)]
    cap = shoot(robots=robots, tokens=[(33, 1.5, 0.0, 0.0)])
    assert seen(cap, 33) == []
    assert rejected(cap, 33, "-x") == {"code": 33, "body": 2, "face": "-x", "reason": "occluded", "by": 1}
    # The east wall's marker 15 (centred at y = -0.5, 12.6 degrees right) is hidden by it too.
    assert rejected(cap, 15, "wall")["by"] == 1


def test_the_viewers_own_body_never_hides_anything():
    # Camera 0.1 m behind the front face, inside the viewer's own box: still sees.
    cap = shoot(tokens=[(33, 1.255, 0.0, 0.0)], cam=camera(height=0.055, forward=0.1), res=EXACT)
    (m,) = seen(cap, 33)
    assert m.dist == pytest.approx(1.1)


def test_high_camera_sees_over_a_token():
    # Camera 0.3 m up, pitched 28 degrees down. Token A (-x face at 0.545) hides the bottom of token
    # B's -x face (0.745) but a ray to B's top face (0.75..0.85 at z 0.11) passes over A: at A's far
    # edge x = 0.655 it is at z = 0.3 - 0.19 * 0.455 / 0.55 = 0.143 > 0.11.
    tokens = [(33, 0.6, 0.0, 0.0), (34, 0.8, 0.0, 0.0)]
    cap = shoot(tokens=tokens, cam=camera(height=0.3, pitch=-28.0, min_pixels=10.0))
    assert sorted(r["face"] for r in cap.record["seen"] if r["code"] == 33) == ["-x", "top"]
    assert [r["face"] for r in cap.record["seen"] if r["code"] == 34] == ["top"]
    assert rejected(cap, 34, "-x") == {"code": 34, "body": 2, "face": "-x", "reason": "occluded", "by": 1}
    # From a camera at token height neither top is seen: they face away (the camera is below them).
    cap = shoot(tokens=tokens, cam=camera(height=0.055, min_pixels=10.0))
    assert [r["face"] for r in listed(cap, 33)] == ["-x"]
    assert [r["face"] for r in listed(cap, 34)] == ["-x"]


# ------------------------------------------------------------------------------------------------
# Motion blur


def test_motion_blur_moving_viewer():
    tokens = [(33, 1.255, 0.0, 0.0)]
    cam = camera(height=0.055)
    moving = np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 0.0]])
    cap = shoot(tokens=tokens, cam=cam, velocities=moving)
    assert cap.markers == []
    assert rejected(cap, 33, "-x")["reason"] == "blurred"
    assert rejected(cap, 15, "wall")["reason"] == "blurred"  # wall markers blur too
    turning = np.array([[0.0, 0.0, 0.05], [0.0, 0.0, 0.0]])  # the 0.05 rad/s threshold
    assert seen(shoot(tokens=tokens, cam=cam, velocities=turning), 33) == []
    slow = np.array([[0.012, 0.015, 0.049], [0.0, 0.0, 0.0]])  # 0.0192 m/s, under 0.02
    assert len(seen(shoot(tokens=tokens, cam=cam, velocities=slow), 33)) == 1
    off = camera(height=0.055, motion_blur=False)
    assert len(seen(shoot(tokens=tokens, cam=off, velocities=moving), 33)) == 1


def test_motion_blur_moving_token_still_occludes():
    tokens = [(33, 1.255, 0.0, 0.0), (34, 1.555, 0.0, 0.0), (35, 1.255, 0.3, 0.0)]
    vel = np.zeros((4, 3))
    vel[1] = (0.0, 0.03, 0.0)  # token 33 sliding sideways
    cap = shoot(tokens=tokens, cam=camera(height=0.055), velocities=vel)
    assert rejected(cap, 33, "-x")["reason"] == "blurred"
    assert rejected(cap, 34, "-x") == {"code": 34, "body": 2, "face": "-x", "reason": "occluded", "by": 1}
    assert len(seen(cap, 35, "-x")) == 1  # a still token next to it is sharp
    off = shoot(tokens=tokens, cam=camera(height=0.055, motion_blur=False), velocities=vel)
    assert len(seen(off, 33, "-x")) == 1


# ------------------------------------------------------------------------------------------------
# Wall markers and marker info


def test_wall_marker_geometry():
    # Facing west from the origin: camera at (-0.2, 0, 0.2), its right is north (+y). Marker 3 is
    # centred at (-3, 0.5, 0.175): x = 0.5, y = -0.025, z = 2.8 in the camera frame.
    cap = shoot(robots=[(0.0, 0.0, math.pi)], res=EXACT)
    (m,) = seen(cap, 3)
    assert m.info == MarkerInfo(3, "arena", "none", 3, marker_sizes["arena"])
    assert tuple(m.centre.world) == pytest.approx((0.5, -0.025, 2.8), abs=1e-12)
    dist = math.sqrt(0.5**2 + 0.025**2 + 2.8**2)  # 2.8445
    assert m.dist == pytest.approx(dist, rel=1e-12)
    assert m.rot_y == pytest.approx(math.degrees(math.atan2(0.5, 2.8)), rel=1e-12)  # 10.125
    assert m.centre.polar.rot_x == pytest.approx(math.degrees(math.asin(-0.025 / dist)), rel=1e-9)
    assert m.centre.polar.rot_x < 0  # below the camera
    assert tuple(m.orientation) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)  # parallel to the image
    h = BLACK_WALL / 2
    assert tuple(m.vertices[0].world) == pytest.approx((0.5 - h, -0.025 + h, 2.8), abs=1e-12)
    assert tuple(m.vertices[2].world) == pytest.approx((0.5 + h, -0.025 - h, 2.8), abs=1e-12)
    assert tuple(m.centre.image) == pytest.approx((648 + 955 * 0.5 / 2.8, 488 + 955 * 0.025 / 2.8))
    # Markers 0-5 read left to right along the west wall; 2 is left of 3.
    (m2,) = seen(cap, 2)
    assert m2.centre.image.x < m.centre.image.x and m2.rot_y < 0
    # A camera 0.1 m up is below the marker centre (0.175): y > 0 and rot_x > 0.
    (low,) = seen(shoot(robots=[(0.0, 0.0, math.pi)], cam=camera(height=0.1), res=EXACT), 3)
    assert low.centre.world.y == pytest.approx(0.075) and low.centre.polar.rot_x > 0
    assert low.centre.polar.rot_x == pytest.approx(math.degrees(math.asin(0.075 / math.sqrt(0.25 + 0.075**2 + 7.84))))


def test_pitch_up_reads_as_leaning_away():
    # Pitched up 10 degrees, the upright wall marker's top is further away: rot_x = +10, rot_y = 0.
    # Height 0.175 puts the camera level with the marker centre (at 2.8 * tan 10 = 0.49 below the axis).
    cap = shoot(robots=[(0.0, -0.5, math.pi)], cam=camera(height=0.175, pitch=10.0), res=EXACT)
    (m,) = seen(cap, 2)  # centred at (-3, -0.5, 0.175), dead ahead
    assert tuple(m.orientation) == pytest.approx((10.0, 0.0, 0.0), abs=1e-9)
    assert m.centre.polar.rot_x == pytest.approx(-10.0)


def test_token_type_is_relative_to_the_zone():
    tokens = [(42, 1.255, 0.0, 0.0)]  # team 0's gold
    cam = camera(height=0.055)
    for zone, kind in ((0, "gold"), (1, "fools-gold"), (2, "fools-gold"), (3, "fools-gold")):
        (m,) = seen(shoot(tokens=tokens, cam=cam, zone=zone), 42)
        assert m.info == MarkerInfo(42, "token", kind, 10, marker_sizes["token"])
    (m,) = seen(shoot(tokens=[(49, 1.255, 0.0, 0.0)], cam=cam, zone=2), 49)  # team 2's
    assert m.info.token_type == "gold"
    (m,) = seen(shoot(tokens=[(40, 1.255, 0.0, 0.0)], cam=cam, zone=3), 40)
    assert (m.info.token_type, m.info.offset) == ("ore", 8)


# ------------------------------------------------------------------------------------------------
# Orientation (libkoki's rotation.c)


def test_marker_turned_clockwise_from_above_has_positive_rot_y():
    # Token 1 m ahead turned 20 degrees clockwise seen from above (heading -20 degrees): its -x face
    # normal is (-cos 20, sin 20), i.e. (-sin 20, 0, -cos 20) in the camera frame.
    for angle in (20.0, -35.0):
        cap = shoot(tokens=[(33, 1.255, 0.0, math.radians(-angle))], cam=camera(height=0.055), res=EXACT)
        (m,) = seen(cap, 33, "-x")
        assert tuple(m.orientation) == pytest.approx((0.0, angle, 0.0), abs=1e-9)
        # Its centre is 0.055 m along that normal from the token centre.
        a = math.radians(angle)
        assert tuple(m.centre.world) == pytest.approx((-0.055 * math.sin(a), 0.0, 1.055 - 0.055 * math.cos(a)))


def _koki_by_hand(corners, image):
    """rotation.c, by the libkoki route: corners (x, y, z) in the camera frame listed from the
    principal corner clockwise; ``image`` their pixels. Reorders them as libkoki finds them (from
    the corner that is top-left in the image) and adds back the rotation offset."""
    k = min(range(4), key=lambda i: (image[i][0] + image[i][1], i))  # the image's top-left corner
    pts = corners[k:] + corners[:k]
    offset = (4 - k) % 4 * 90.0  # quarter turns (clockwise in the image) from there to the principal
    c = [sum(p[i] for p in pts) / 4 for i in range(3)]
    a = [pts[0][i] - c[i] for i in range(3)]
    b = [pts[1][i] - c[i] for i in range(3)]
    n = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    ln = math.sqrt(sum(v * v for v in n))
    n = [v / ln for v in n]
    rx = math.asin(n[1])
    ry = math.pi - math.atan2(n[0], n[2])
    if ry >= math.pi:
        ry -= 2 * math.pi
    ry = -ry
    sx, sy, cx, cy = math.sin(-rx), math.sin(-ry), math.cos(-rx), math.cos(-ry)
    m = [(a[i] + b[i]) / 2 for i in range(3)]
    bx = cy * m[0] + sy * m[2]
    by = (-sx * -sy) * m[0] + cx * m[1] + (-sx * cy) * m[2]
    rz = math.degrees(math.atan2(bx, by)) + offset
    if rz >= 360:
        rz -= 360
    if rz > 180:
        rz -= 360
    return math.degrees(rx), math.degrees(ry), -rz


def _to_camera(p, cam, theta, pitch):
    """World point -> camera frame (x right, y up, z forward) for a camera heading theta, pitch."""
    d = [p[i] - cam[i] for i in range(3)]
    c, s, cp, sp = math.cos(theta), math.sin(theta), math.cos(pitch), math.sin(pitch)
    return (d[0] * s - d[1] * c,
            -d[0] * c * sp - d[1] * s * sp + d[2] * cp,
            d[0] * c * cp + d[1] * s * cp + d[2] * sp)


def test_off_axis_marker_against_libkoki_by_hand():
    # Token at (1.5, -0.4) turned 25 degrees anticlockwise; camera 0.2 up pitched 10 degrees down.
    x, y, t = 1.5, -0.4, math.radians(25)
    cap = shoot(tokens=[(33, x, y, t)], cam=camera(pitch=-10.0, min_pixels=10.0), res=EXACT)
    (m,) = seen(cap, 33, "-x")
    h = BLACK_TOKEN / 2
    # Its -x face: centre 0.055 behind the token centre; seen from outside, right is local -y.
    fx, fy = x - 0.055 * math.cos(t), y - 0.055 * math.sin(t)
    rx_, ry_ = math.sin(t), -math.cos(t)  # local -y in the world
    world = [(fx - h * rx_, fy - h * ry_, 0.055 + h), (fx + h * rx_, fy + h * ry_, 0.055 + h),
             (fx + h * rx_, fy + h * ry_, 0.055 - h), (fx - h * rx_, fy - h * ry_, 0.055 - h)]
    corners = [_to_camera(p, (0.2, 0.0, 0.2), 0.0, math.radians(-10)) for p in world]
    image = [(648 + 955 * p[0] / p[2], 488 - 955 * p[1] / p[2]) for p in corners]
    for vertex, p, uv in zip(m.vertices, corners, image):
        assert tuple(vertex.world) == pytest.approx(p, abs=1e-12)
        assert tuple(vertex.image) == pytest.approx(uv, abs=1e-9)
    expected = _koki_by_hand(corners, image)
    assert tuple(m.orientation) == pytest.approx(expected, abs=1e-9)
    # All three are non-trivial here: looking down, the upright face leans towards the camera
    # (rot_x < 0); turned anticlockwise from above, rot_y < 0.
    assert expected[0] < -1 and expected[1] < -10 and abs(expected[2]) > 0.1
    centre = [sum(p[i] for p in corners) / 4 for i in range(3)]
    length = math.sqrt(sum(v * v for v in centre))
    assert m.dist == pytest.approx(length, rel=1e-12)
    assert m.rot_y == pytest.approx(math.degrees(math.atan2(centre[0], centre[2])), rel=1e-12)
    assert m.centre.polar.rot_x == pytest.approx(math.degrees(math.asin(centre[1] / length)), rel=1e-12)
    assert tuple(m.centre.image) == pytest.approx(
        (sum(u for u, _ in image) / 4, sum(v for _, v in image) / 4), abs=1e-9)


def test_top_face_orientation_and_vertex_order():
    # Camera 0.5 up pitched 45 degrees down: its axis meets the token tops (z 0.11) at x = 0.59.
    cap = shoot(tokens=[(33, 0.59, 0.0, 0.0)], cam=camera(height=0.5, pitch=-45.0, min_pixels=10.0), res=EXACT)
    (m,) = seen(cap, 33, "top")
    assert m.dist == pytest.approx(0.39 * math.sqrt(2), rel=1e-12)
    assert tuple(m.centre.world) == pytest.approx((0.0, 0.0, 0.39 * math.sqrt(2)), abs=1e-12)
    # The centre's image point is the mean of the vertices' (not the projected centre, 648, 488).
    assert tuple(m.centre.image) == pytest.approx(
        (sum(v.image.x for v in m.vertices) / 4, sum(v.image.y for v in m.vertices) / 4), abs=1e-9)
    assert m.centre.image.y > 488  # the near half of the face looks bigger
    # The principal corner is the token's local (-x, +y) corner: near (bottom of the image) and left.
    # Clockwise from there: (+x, +y) far left, (+x, -y) far right, (-x, -y) near right.
    (u0, v0), (u1, v1), (u2, v2), (u3, v3) = [tuple(v.image) for v in m.vertices]
    assert u0 < 648 and v0 > 488 and u1 < 648 and v1 < 488
    assert u2 > 648 and v2 < 488 and u3 > 648 and v3 > 488
    # Its normal (world up) is (0, cos 45, -sin 45) in the camera frame: leaning away by 45 degrees,
    # and its principal edge runs up the left of the image: turned 90 degrees anticlockwise.
    assert tuple(m.orientation) == pytest.approx((45.0, 0.0, 90.0), abs=1e-9)
    # Turning the token anticlockwise (seen from above, and so from this camera) turns its top
    # marker the same way: +45 degrees reads 135, -90 reads 0 (upright).
    for heading, rot_z in ((math.pi / 4, 135.0), (-math.pi / 2, 0.0)):
        cap = shoot(tokens=[(33, 0.59, 0.0, heading)], cam=camera(height=0.5, pitch=-45.0, min_pixels=10.0), res=EXACT)
        (m,) = seen(cap, 33, "top")
        assert tuple(m.orientation) == pytest.approx((45.0, 0.0, rot_z), abs=1e-9)
    # And against the libkoki route worked by hand, for an awkward pose.
    cap = shoot(tokens=[(33, 0.7, 0.15, 0.4)], cam=camera(height=0.5, pitch=-40.0, min_pixels=10.0), res=EXACT)
    (m,) = seen(cap, 33, "top")
    corners = [tuple(v.world) for v in m.vertices]
    image = [tuple(v.image) for v in m.vertices]
    assert tuple(m.orientation) == pytest.approx(_koki_by_hand(corners, image), abs=1e-9)


def test_markers_come_in_libkokis_raster_scan_order():
    # libkoki meets markers as its scan of the image goes: by the image row of their top-most
    # corner, then its column. From the robot's camera (0.2 m up, above the tokens) a far token's
    # top edge is nearer the horizon, higher in the image, than a near one's, so the far token
    # comes first; two tokens equally far, mirror images, share their top row: the left one (33,
    # on the camera's left at +y) first. The wall markers behind, higher still, come before them all.
    tokens = [(35, 1.255, -0.3, 0.0), (36, 1.755, 0.0, 0.0), (33, 1.255, 0.3, 0.0)]
    cap = shoot(tokens=tokens, cam=camera(min_pixels=10.0))
    fronts = [m.info.code for m, r in zip(cap.markers, cap.record["seen"]) if r["face"] == "-x"]
    assert fronts == [36, 33, 35]
    kinds = [m.info.marker_type for m in cap.markers]
    assert kinds == sorted(kinds)          # every "arena" marker before every "token"
    tops = [min((v.image.y, v.image.x) for v in m.vertices) for m in cap.markers]
    assert tops == sorted(tops)
    # Not the nearest first: a program acting on markers[0] gets a far wall marker.
    assert cap.markers[0].dist > 2.5 and min(m.dist for m in cap.markers) < 1.1


# ------------------------------------------------------------------------------------------------
# Intrinsics, latency, the record


@pytest.mark.parametrize("res,expected", [
    ((640, 480), (463, 463)), ((1296, 736), (962, 962)), ((1296, 976), (955, 955)),
    ((1920, 1088), (2431, 2431)), ((1920, 1440), (1393, 1395)),
])
def test_intrinsics_per_resolution(res, expected):
    assert camera_intrinsics(camera(), res) == expected


def test_fov_override():
    assert camera_intrinsics(camera(fov=90.0), (1296, 976)) == pytest.approx((648, 648))
    f = 320 / math.tan(math.radians(31.1))  # 62.2 degrees at 640 px: 530.2
    assert camera_intrinsics(camera(fov=62.2), (640, 480)) == pytest.approx((f, f))
    # With fov 90 at 1920 px, a marker 1 m ahead spans 960 * 0.0833 px.
    cap = shoot(tokens=[(33, 1.255, 0.0, 0.0)], cam=camera(height=0.055, fov=90.0))
    (m,) = seen(cap, 33)
    assert m.vertices[1].image.x - m.vertices[0].image.x == pytest.approx(960 * BLACK_TOKEN)
    assert cap.record["camera"]["fx"] == pytest.approx(960.0)


def test_capture_asserts_a_known_resolution():
    with pytest.raises(AssertionError):
        shoot(res=(800, 600))


def test_latency_and_stats_times():
    cam = camera(latency=0.64)
    assert capture_latency(cam, (640, 480)) == pytest.approx(0.64)
    assert capture_latency(cam, (1920, 1440)) == pytest.approx(1.92)
    assert capture_latency(camera(latency=0.5), (1296, 736)) == pytest.approx(0.5 * 1296 / 640)
    times = stats_times(cam, (1296, 976))
    assert set(times) == {"cam", "manipulation", "find_markers"}
    assert sum(times.values()) == pytest.approx(0.64 * 1296 / 640)
    assert all(v > 0 for v in times.values())


def test_record_is_json_and_deterministic():
    tokens = [(33, 1.255, 0.0, 0.0), (34, 1.555, 0.0, 0.0), (42, 0.9, 0.5, 0.3)]
    a = shoot(tokens=tokens, cam=camera(pixel_noise=5.0), seed=7)
    b = shoot(tokens=tokens, cam=camera(pixel_noise=5.0), seed=7)
    text = json.dumps(a.record, sort_keys=True, allow_nan=False)
    assert text == json.dumps(b.record, sort_keys=True, allow_nan=False)
    assert a.markers == b.markers
    cam = a.record["camera"]
    assert cam == {"position": [0.2, 0.0, 0.2], "heading": 0.0, "pitch": 0.0, "fx": 1393.0,
                   "fy": 1395.0, "width": 1920, "height": 1440}
    for r in a.record["rejected"]:
        assert r["reason"] in ("outside image", "occluded", "too small", "blurred")
        assert ("by" in r) == (r["reason"] == "occluded")
        assert ("pixels" in r) == (r["reason"] == "too small")
    for r in a.record["seen"] + a.record["rejected"]:
        assert (r["body"] is None) == (r["face"] == "wall")


def test_camera_record_follows_the_viewer():
    robots = [(0.0, 0.0, 0.0), (1.0, -1.0, math.pi / 2)]
    cap = shoot(robots=robots, viewer=1, cam=camera(pitch=5.0), zone=1, res=EXACT)
    assert cap.record["camera"]["position"] == pytest.approx([1.0, -0.8, 0.2])
    assert cap.record["camera"]["heading"] == pytest.approx(math.pi / 2)
    assert cap.record["camera"]["pitch"] == 5.0
    # Facing north from (1, -0.8, 0.2), pitched up 5 degrees: marker 8, centred at (-0.5, 3, 0.175),
    # is 1.5 m left, and 3.8 m ahead and 0.025 m down in the world.
    (m,) = seen(cap, 8)
    p = math.radians(5)
    expected = (-1.5, -3.8 * math.sin(p) - 0.025 * math.cos(p), 3.8 * math.cos(p) - 0.025 * math.sin(p))
    assert tuple(m.centre.world) == pytest.approx(expected, abs=1e-12)
    assert m.info.token_type == "none"


def test_one_reason_in_spec_order():
    # At 640 px a token 2.3 m away is 16.8 px wide: too small. Behind another it is occluded
    # (occluded comes first); too small also beats blurred, and outside image beats everything.
    cam = camera(height=0.055, motion_blur=True)
    moving = np.zeros((3, 3))
    moving[0] = (0.5, 0.0, 0.0)
    far = [(33, 2.555, 0.0, 0.0), (34, 2.555, 0.4, 0.0)]
    cap = shoot(tokens=far, cam=cam, res=(640, 480), velocities=moving)
    assert rejected(cap, 33, "-x")["reason"] == "too small"
    assert rejected(cap, 33, "-x")["pixels"] == pytest.approx(463 * BLACK_TOKEN / 2.3, abs=0.005)
    both = [(33, 2.555, 0.0, 0.0), (34, 1.555, 0.0, 0.0)]
    cap = shoot(tokens=both, cam=cam, res=(640, 480), velocities=moving)
    assert rejected(cap, 33, "-x") == {"code": 33, "body": 1, "face": "-x", "reason": "occluded", "by": 2}
    assert rejected(cap, 34, "-x")["reason"] == "too small"  # 463 * 0.0833 / 1.3 = 29.7 px
    # Big enough (1920 px: 89 px) but moving: blurred. Half out of the image: outside image.
    cap = shoot(tokens=both, cam=cam, velocities=moving)
    assert rejected(cap, 34, "-x")["reason"] == "blurred"
    edge = [(33, 2.555, -2.3 * 960 / 1393, 0.0), (34, 1.555, 0.0, 0.0)]
    cap = shoot(tokens=edge, cam=camera(height=0.055, min_pixels=200.0), velocities=moving)
    assert rejected(cap, 33, "-x")["reason"] == "outside image"
    assert rejected(cap, 34, "-x")["reason"] == "too small"


# ------------------------------------------------------------------------------------------------
# Vertex order of every face kind, from several viewpoints


def _black_corners(code, face, tokens):
    """The four black-body corners (world, metres) of one face, from SPEC 2 and 4 alone: the
    principal corner first, then clockwise as seen from outside the face."""
    if face == "wall":
        side, k = divmod(code, 6)             # 6 markers a wall, 1 m apart from 0.5 m in
        along = -2.5 + k
        (x, y), (nx, ny) = [((-3.0, along), (1, 0)), ((along, 3.0), (0, -1)),
                            ((3.0, -along), (-1, 0)), ((-along, -3.0), (0, 1))][side]
        centre, h = (x, y, 0.05 + 0.125), BLACK_WALL / 2
    else:
        (tx, ty, t), h = [tok[1:] for tok in tokens if tok[0] == code][0], BLACK_TOKEN / 2
        ex, ey = (math.cos(t), math.sin(t)), (-math.sin(t), math.cos(t))   # local +x, +y
        if face == "top":
            # Principal corner at local (-x, +y), then clockwise seen from above.
            return [(tx + h * (a * ex[0] + b * ey[0]), ty + h * (a * ex[1] + b * ey[1]), 0.11)
                    for a, b in ((-1, 1), (1, 1), (1, -1), (-1, -1))]
        sign, axis = (1 if face[0] == "+" else -1), (ex if face[1] == "x" else ey)
        nx, ny = sign * axis[0], sign * axis[1]
        centre = (tx + 0.055 * nx, ty + 0.055 * ny, 0.055)
    # Upright: up is world +z; seen from outside (looking along -n), right is up x n = (-ny, nx).
    rx, ry = -ny, nx
    return [(centre[0] + a * h * rx, centre[1] + a * h * ry, centre[2] + b * h)
            for a, b in ((-1, 1), (1, 1), (1, -1), (-1, -1))]


VIEWS = [  # (viewer pose, camera height, pitch, tokens (code, x, y, heading))
    ((0.0, 0.0, 0.0), 0.4, -25.0,
     [(33, 0.9, 0.0, 0.0), (34, 1.0, 0.45, math.radians(30)), (35, 1.1, -0.45, math.radians(-60)),
      (36, 1.6, 0.1, math.radians(135))]),
    ((0.5, -0.5, 3 * math.pi / 4), 0.2, 0.0,
     [(37, -0.3, 0.4, math.radians(20)), (38, 0.0, 0.6, math.radians(-100)), (39, -0.5, -0.1, math.radians(200))]),
    ((-1.0, 1.0, -math.pi / 2), 0.3, -15.0,
     [(40, -1.0, 0.2, 0.7), (42, -0.7, -0.1, 2.0), (43, -1.4, 0.0, -2.5)]),
    ((1.0, 0.5, math.radians(10)), 0.15, 5.0, []),
]


def test_vertex_order_of_every_face_kind():
    """Catches a face whose vertices come in the wrong order (reversed, mirrored or started from
    another corner): every marker seen from four viewpoints, walls, token sides and token tops, has
    its vertices' image points exactly where SPEC 4 puts the principal corner and its clockwise
    successors."""
    kinds = {}
    for pose, height, pitch, tokens in VIEWS:
        cap = shoot(robots=[pose], tokens=tokens, cam=camera(height=height, pitch=pitch, min_pixels=10.0))
        cam = (pose[0] + 0.2 * math.cos(pose[2]), pose[1] + 0.2 * math.sin(pose[2]), height)
        for marker, rec in zip(cap.markers, cap.record["seen"]):
            corners = [_to_camera(p, cam, pose[2], math.radians(pitch))
                       for p in _black_corners(rec["code"], rec["face"], tokens)]
            expected = [(960 + 1393 * x / z, 720 - 1395 * y / z) for x, y, z in corners]
            image = [tuple(v.image) for v in marker.vertices]
            for got, want in zip(image, expected):
                assert got == pytest.approx(want, abs=1e-6), (pose, rec["code"], rec["face"])
            # Clockwise in the image (y down): the shoelace sum is positive.
            assert sum(u0 * v1 - u1 * v0 for (u0, v0), (u1, v1) in zip(image, image[1:] + image[:1])) > 0
            if rec["face"] != "top":
                # Upright and seen without roll: top-left, top-right, bottom-right, bottom-left.
                (u0, v0), (u1, v1), (u2, v2), (u3, v3) = image
                assert u0 < u1 and u3 < u2 and max(v0, v1) < min(v2, v3)
            kinds.setdefault(rec["face"], set()).add(pose)
    # Every kind of face was seen, each from at least two of the viewpoints.
    assert set(kinds) == {"wall", "top", "+x", "+y", "-x", "-y"}
    assert all(len(views) >= 2 for views in kinds.values()), kinds


# ------------------------------------------------------------------------------------------------
# What the 2019 library made of the picture: assumed width, its focal length, corner noise


def test_assumed_width_scales_every_length_not_the_angles():
    # Facing west from the origin, as in test_wall_marker_geometry: marker 3 at (0.5, -0.025, 2.8).
    # Told 0.1 m, not the wall marker's 0.2083 m: 0.48 times every length (SPEC 4), same angles.
    exact = seen(shoot(robots=[(0.0, 0.0, math.pi)], res=EXACT), 3)[0]
    told = seen(shoot(robots=[(0.0, 0.0, math.pi)], res=EXACT, cam=camera(assumed_marker_width=0.1)), 3)[0]
    assert 0.1 / BLACK_WALL == pytest.approx(0.48)
    assert told.dist == pytest.approx(exact.dist * 0.48, rel=1e-12)
    assert tuple(told.centre.world) == pytest.approx((0.5 * 0.48, -0.025 * 0.48, 2.8 * 0.48), abs=1e-12)
    for v, w in zip(told.vertices, exact.vertices):
        assert tuple(v.world) == pytest.approx(tuple(c * 0.48 for c in w.world), abs=1e-12)
        assert v.image == w.image
    assert told.rot_y == pytest.approx(exact.rot_y, abs=1e-12)
    assert told.centre.polar.rot_x == pytest.approx(exact.centre.polar.rot_x, abs=1e-12)
    assert tuple(told.orientation) == pytest.approx(tuple(exact.orientation), abs=1e-9)
    assert told.info == exact.info and told.info.size == marker_sizes["arena"]


def test_the_librarys_focal_length_is_not_the_cameras():
    # Told half the focal length, libkoki puts a squarely facing marker at half the depth, as far to
    # the side as before; the picture (and so what is seen) does not change.
    robots = [(0.0, 0.0, math.pi)]
    exact = shoot(robots=robots, res=EXACT)
    told = capture(build_scene(ARENA, wall_markers(ARENA), [ROBOT], []), np.array(robots), np.zeros((1, 3)),
                   0, camera(), EXACT, 0, 12.5, np.random.default_rng(0), focal=955 / 2)
    assert [m.info.code for m in told.markers] == [m.info.code for m in exact.markers]
    m = seen(told, 3)[0]
    assert tuple(m.centre.world) == pytest.approx((0.5, -0.025, 1.4), abs=1e-12)
    assert [tuple(v.image) for v in m.vertices] == [tuple(v.image) for v in seen(exact, 3)[0].vertices]
    assert told.record["camera"]["fx"] == 955.0       # the record keeps the camera's optics


def test_corner_noise_is_seeded_and_comes_before_everything():
    tokens = [(33, 1.255, 0.0, 0.0)]
    cam = camera(height=0.055, corner_noise=0.3)
    exact = seen(shoot(tokens=tokens, cam=camera(height=0.055), res=EXACT), 33)[0]
    a = seen(shoot(tokens=tokens, cam=cam, res=EXACT, seed=3), 33)[0]
    assert a == seen(shoot(tokens=tokens, cam=cam, res=EXACT, seed=3), 33)[0]    # the same seed
    assert a != seen(shoot(tokens=tokens, cam=cam, res=EXACT, seed=4), 33)[0]
    # After the pixel noise (one value per face), eight normal values per face, in face order:
    # u then v of its four corners, times corner_noise (drawn for every face, seen or not, so
    # that a marker's wobble does not depend on what else is in the picture).
    rng = np.random.default_rng(3)
    n_faces = N_WALLS + len(TOKEN_FACES)
    rng.uniform(size=n_faces)
    wobble = rng.standard_normal((n_faces, 2, 4))[N_WALLS + TOKEN_FACES.index("-x")] * 0.3
    for i, (v, w) in enumerate(zip(a.vertices, exact.vertices)):
        assert v.image.x == pytest.approx(w.image.x + wobble[0, i], abs=1e-9)
        assert v.image.y == pytest.approx(w.image.y + wobble[1, i], abs=1e-9)
    # Everything else is computed from the wobbled corners: near, never exactly the symmetric zeros.
    assert tuple(a.centre.image) == pytest.approx(
        (sum(v.image.x for v in a.vertices) / 4, sum(v.image.y for v in a.vertices) / 4), abs=1e-12)
    assert a.dist == pytest.approx(1.0, rel=0.05) and a.dist != exact.dist
    assert a.rot_y != 0.0 and abs(a.rot_y) < 0.5
    assert all(r != 0.0 for r in a.orientation)


def test_the_librarys_table_and_types_build_the_markers():
    # The library looks each code up in its table for the robot's zone and leaves out the codes
    # the table does not list; it builds the markers with its own types and says the res it was asked.
    from collections import namedtuple

    scene = build_scene(ARENA, wall_markers(ARENA), [ROBOT], [33, 34])
    poses = np.array([(0.0, 0.0, 0.0), (1.255, 0.0, 0.0), (1.255, 0.3, 0.0)])
    mine = MarkerInfo(33, "token", "gold", 99, 0.5)
    types = tuple(namedtuple(name, fields) for name, fields in (
        ("Marker", "info timestamp res vertices centre orientation"), ("Point", "image world polar"),
        ("ImageCoord", "x y"), ("WorldCoord", "x y z"), ("PolarCoord", "length rot_x rot_y"),
        ("Orientation", "rot_x rot_y rot_z")))
    cap = capture(scene, poses, np.zeros_like(poses), 0, camera(height=0.055), EXACT, 0, 1.0,
                  np.random.default_rng(0), lut={33: mine}, types=types, reported_res=None)
    (m,) = cap.markers        # 34 and the wall markers are not in that table
    assert m.info is mine and m.res is None
    assert type(m) is types[0] and type(m.centre) is types[1] and type(m.centre.world) is types[3]
    assert type(m.vertices[0].polar) is types[4] and tuple(m.vertices[0].polar) == (0, 0, 0)
    assert [r["code"] for r in cap.record["seen"]] == [33]


def test_koki_pose_solves_a_tilted_square_exactly():
    # A square of side 0.2 tilted 30 degrees about the vertical, 2 m ahead and to the left: project
    # its corners with f = 800, and libkoki's estimate gives them back.
    from robocon.engine.vision import koki_pose

    f, h, a = 800.0, 0.1, math.radians(30)
    centre = (-0.3, 0.1, 2.0)
    right = (math.cos(a), 0.0, math.sin(a))
    corners = [tuple(centre[i] + sx * h * right[i] + (sy * h if i == 1 else 0.0) for i in range(3))
               for sx, sy in ((-1, 1), (1, 1), (1, -1), (-1, -1))]
    points = [(f * x / z, f * y / z) for x, y, z in corners]
    for got, want in zip(koki_pose(points, f, 2 * h), corners):
        assert got == pytest.approx(want, abs=1e-12)
    # Told twice the width, twice as far; a degenerate quad gives nothing.
    for got, want in zip(koki_pose(points, f, 4 * h), corners):
        assert got == pytest.approx(tuple(2 * c for c in want), abs=1e-12)
    assert koki_pose([(0.0, 0.0)] * 4, f, 0.1) is None
