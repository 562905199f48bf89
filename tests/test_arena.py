"""Arena geometry (SPEC 2): zones, start poses, wall markers, box corners and rectangle tests."""

import math

import numpy as np
import pytest

from conftest import box_at as rect_corners, fully_inside as inside_rect, overlaps as overlaps_rect
from robocon.engine.arena import (WALL_ALLOWANCE, box_corners, start_pose, wall_markers, wrap_angle, zone_frame_rect,
                                zone_rect)
from robocon.engine.config import ArenaConfig, Start

ARENA = ArenaConfig(
    size=6.0, token_size=0.11, token_mass=0.05, token_marker=0.10, wall_marker=0.25,
    wall_marker_bottom=0.05, zone_width=2.0, zone_depth=0.5, tokens=(),
)


def approx(values, abs=1e-12):
    return pytest.approx(values, abs=abs)


# --- zones -----------------------------------------------------------------------------------


def test_zone_rects_by_hand():
    assert zone_rect(ARENA, 0) == approx((-3.0, -1.0, -2.5, 1.0))   # west
    assert zone_rect(ARENA, 1) == approx((-1.0, 2.5, 1.0, 3.0))     # north
    assert zone_rect(ARENA, 2) == approx((2.5, -1.0, 3.0, 1.0))     # east
    assert zone_rect(ARENA, 3) == approx((-1.0, -3.0, 1.0, -2.5))   # south


def test_zone_rect_follows_the_arena_config():
    small = ArenaConfig(**{**ARENA.__dict__, "size": 4.0, "zone_width": 1.0, "zone_depth": 0.3})
    assert zone_rect(small, 0) == approx((-2.0, -0.5, -1.7, 0.5))
    assert zone_rect(small, 3) == approx((-0.5, -2.0, 0.5, -1.7))


def test_zone_frame_rect_by_hand():
    # x into the arena from the wall, y along it: 0.5 m deep, 2 m along, centred.
    assert zone_frame_rect(ARENA) == approx((0.0, -1.0, 0.5, 1.0))
    assert zone_frame_rect(ARENA, 0.05) == approx((-0.05, -1.0, 0.5, 1.0))


@pytest.mark.parametrize("zone", [0, 1, 2, 3])
def test_zone_rect_is_the_zone_frame_rect_at_the_zone(zone):
    # The corners of the zone-frame rectangle, placed as start positions, are the world rectangle's.
    x0, y0, x1, y1 = zone_frame_rect(ARENA, 0.05)
    placed = [start_pose(ARENA, zone, Start(x, y, 0.0))[:2] for x in (x0, x1) for y in (y0, y1)]
    xmin, ymin, xmax, ymax = zone_rect(ARENA, zone, 0.05)
    def corners(points):
        return sorted((round(x, 9) + 0.0, round(y, 9) + 0.0) for x, y in points)

    assert corners(placed) == corners((x, y) for x in (xmin, xmax) for y in (ymin, ymax))


def test_bad_zone_is_refused():
    with pytest.raises(ValueError):
        zone_rect(ARENA, 4)
    with pytest.raises(ValueError):
        start_pose(ARENA, -1, Start(0.25, 0.0, 0.0))


# --- start poses -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "zone, expected",
    [
        (0, (-2.75, 0.0, 0.0)),             # 0.25 m east of the west wall, facing east
        (1, (0.0, 2.75, -math.pi / 2)),     # south of the north wall, facing south
        (2, (2.75, 0.0, math.pi)),          # west of the east wall, facing west
        (3, (0.0, -2.75, math.pi / 2)),     # north of the south wall, facing north
    ],
)
def test_default_start_pose(zone, expected):
    assert start_pose(ARENA, zone, Start(0.25, 0.0, 0.0)) == approx(expected)


@pytest.mark.parametrize(
    "zone, expected",
    [
        # y is "left looking into the arena": north from the west wall, east from the north
        # wall, south from the east wall, west from the south wall.
        (0, (-2.6, 0.3, math.pi / 2)),      # facing east, turned 90 left: north
        (1, (0.3, 2.6, 0.0)),               # facing south, turned left: east
        (2, (2.6, -0.3, -math.pi / 2)),     # facing west, turned left: south
        (3, (-0.3, -2.6, math.pi)),         # facing north, turned left: west
    ],
)
def test_start_pose_offsets_and_heading(zone, expected):
    assert start_pose(ARENA, zone, Start(0.4, 0.3, 90.0)) == approx(expected)


def test_start_heading_turns_anticlockwise_and_wraps():
    # Zone 1 faces south (-90 degrees); turning 90 clockwise faces west, which is +pi.
    assert start_pose(ARENA, 1, Start(0.25, 0.0, -90.0))[2] == pytest.approx(math.pi)
    assert start_pose(ARENA, 0, Start(0.25, 0.0, 30.0))[2] == pytest.approx(math.radians(30))
    assert start_pose(ARENA, 2, Start(0.25, 0.0, 360.0))[2] == pytest.approx(math.pi)


def test_default_start_lies_inside_its_zone():
    for zone in range(4):
        x, y, theta = start_pose(ARENA, zone, Start(0.25, 0.0, 0.0))
        # A 0.40 x 0.30 robot 0.25 m from the wall fits inside the 0.5 m deep zone.
        assert inside_rect(rect_corners(x, y, theta, 0.40, 0.30), zone_rect(ARENA, zone))


def test_wrap_angle():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * math.pi)


# --- wall markers ----------------------------------------------------------------------------


def test_wall_marker_spot_checks():
    markers = {m.code: m for m in wall_markers(ARENA)}
    assert markers[0].centre == approx((-3.0, -2.5, 0.175))
    assert markers[5].centre[:2] == approx((-3.0, 2.5))
    assert markers[6].centre[:2] == approx((-2.5, 3.0))
    assert markers[11].centre[:2] == approx((2.5, 3.0))
    assert markers[12].centre[:2] == approx((3.0, 2.5))
    assert markers[17].centre[:2] == approx((3.0, -2.5))
    assert markers[18].centre[:2] == approx((2.5, -3.0))
    assert markers[23].centre[:2] == approx((-2.5, -3.0))


def test_wall_marker_pattern():
    markers = wall_markers(ARENA)
    assert [m.code for m in markers] == list(range(24))
    normals = {0: (1, 0), 1: (0, -1), 2: (-1, 0), 3: (0, 1)}   # west, north, east, south
    for m in markers:
        wall = m.code // 6
        x, y, z = m.centre
        assert m.size == 0.25
        assert z == pytest.approx(0.05 + 0.25 / 2)              # bottom edge 50 mm up
        assert tuple(m.normal) == normals[wall]
        # On the wall's inner surface: the coordinate across the wall is -3 along the normal.
        assert x * m.normal[0] + y * m.normal[1] == pytest.approx(-3.0)
        # Along the wall, 0.5 m + 1 m steps from the wall's starting corner.
        along = abs(x * m.normal[1] - y * m.normal[0])
        assert along == pytest.approx(abs(-2.5 + (m.code % 6)))
    # Clockwise seen from above: each next marker is at a smaller polar angle (mod 2 pi),
    # 1 m further along the wall, or turns a corner (0.5 m + 0.5 m apart in x and y).
    for a, b in zip(markers, markers[1:] + markers[:1]):
        step = np.subtract(b.centre[:2], a.centre[:2])
        cross = a.centre[0] * b.centre[1] - a.centre[1] * b.centre[0]
        assert cross < 0
        if a.code // 6 == b.code // 6:
            assert np.hypot(*step) == pytest.approx(1.0)
        else:
            assert np.abs(step) == approx((0.5, 0.5))


def test_wall_markers_face_into_the_arena():
    for m in wall_markers(ARENA):
        x, y, _ = m.centre
        inward = np.add((x, y), np.multiply(m.normal, 0.1))
        assert max(abs(inward[0]), abs(inward[1])) < 3.0


# --- rectangles ------------------------------------------------------------------------------


def test_rect_corners_axis_aligned():
    corners = rect_corners(1.0, 2.0, 0.0, 0.4, 0.2)
    assert corners.shape == (4, 2)
    # front-right, front-left, rear-left, rear-right: anticlockwise.
    assert corners == approx(np.array([[1.2, 1.9], [1.2, 2.1], [0.8, 2.1], [0.8, 1.9]]))


def test_rect_corners_rotated():
    # Facing north: the front edge is at y + 0.2, the right side is east.
    corners = rect_corners(0.0, 0.0, math.pi / 2, 0.4, 0.2)
    assert corners == approx(np.array([[0.1, 0.2], [-0.1, 0.2], [-0.1, -0.2], [0.1, -0.2]]))
    # 45 degrees: a 0.2 m square's corners lie on the axes, 0.1 * sqrt(2) from the centre.
    square = rect_corners(0.0, 0.0, math.pi / 4, 0.2, 0.2)
    r = 0.1 * math.sqrt(2)
    assert square == approx(np.array([[r, 0.0], [0.0, r], [-r, 0.0], [0.0, -r]]))


def test_box_corners_of_many_boxes_at_once():
    # Three boxes of their own sizes in one call: each as if alone, by hand.
    poses = [(1.0, 2.0, 0.0), (0.0, 0.0, math.pi / 2), (-1.0, 0.5, math.pi)]
    corners = box_corners(poses, [0.4, 0.4, 0.2], [0.2, 0.2, 0.1])
    assert corners.shape == (3, 4, 2)
    assert corners[0] == approx(np.array([[1.2, 1.9], [1.2, 2.1], [0.8, 2.1], [0.8, 1.9]]))
    assert corners[1] == approx(np.array([[0.1, 0.2], [-0.1, 0.2], [-0.1, -0.2], [0.1, -0.2]]))
    assert corners[2] == approx(np.array([[-1.1, 0.55], [-1.1, 0.45], [-0.9, 0.45], [-0.9, 0.55]]))
    # One size for all: the same as each alone, to the bit.
    same = box_corners(poses, 0.11, 0.11)
    for pose, c in zip(poses, same):
        assert np.array_equal(c, box_corners([pose], 0.11, 0.11)[0])


def test_zone_rect_beyond_the_wall():
    # The token rectangle reaches WALL_ALLOWANCE past each zone's wall and nowhere else.
    assert WALL_ALLOWANCE == 0.05
    assert zone_rect(ARENA, 0, WALL_ALLOWANCE) == approx((-3.05, -1.0, -2.5, 1.0))
    assert zone_rect(ARENA, 1, WALL_ALLOWANCE) == approx((-1.0, 2.5, 1.0, 3.05))
    assert zone_rect(ARENA, 2, WALL_ALLOWANCE) == approx((2.5, -1.0, 3.05, 1.0))
    assert zone_rect(ARENA, 3, WALL_ALLOWANCE) == approx((-1.0, -3.05, 1.0, -2.5))


ZONE = (0.0, 0.0, 1.0, 1.0)


def test_inside_rect():
    assert inside_rect(rect_corners(0.5, 0.5, 0.0, 0.2, 0.2), ZONE)
    # Touching the boundary from inside still counts (closed rectangle).
    assert inside_rect(rect_corners(0.1, 0.9, 0.0, 0.2, 0.2), ZONE)
    assert not inside_rect(rect_corners(0.1 - 1e-6, 0.5, 0.0, 0.2, 0.2), ZONE)
    # Fits axis-aligned, not turned by 45 degrees (half-diagonal 0.141 > 0.1 to the edge).
    assert inside_rect(rect_corners(0.1, 0.5, 0.0, 0.2, 0.2), ZONE)
    assert not inside_rect(rect_corners(0.1, 0.5, math.pi / 4, 0.2, 0.2), ZONE)
    assert not inside_rect(rect_corners(2.0, 2.0, 0.0, 0.2, 0.2), ZONE)


def test_overlaps_rect():
    assert overlaps_rect(rect_corners(0.5, 0.5, 0.3, 0.2, 0.2), ZONE)          # inside
    assert overlaps_rect(rect_corners(0.5, 0.5, 0.0, 3.0, 3.0), ZONE)          # contains it
    assert overlaps_rect(rect_corners(1.05, 0.5, 0.0, 0.2, 0.2), ZONE)         # straddles x = 1
    assert overlaps_rect(rect_corners(1.1, 0.5, 0.0, 0.2, 0.2), ZONE)          # edges touch
    assert not overlaps_rect(rect_corners(1.1 + 1e-6, 0.5, 0.0, 0.2, 0.2), ZONE)
    assert not overlaps_rect(rect_corners(-3.0, 0.5, 1.0, 0.2, 0.2), ZONE)     # far away


def test_overlaps_rect_needs_the_oriented_axes():
    # A long thin bar at 45 degrees passing beside the zone's corner (1, 1): its bounding
    # box covers the corner but the bar itself does not. Its centre line x + y = 2.3 stays
    # 0.3 / sqrt(2) = 0.212 from the corner, more than its half width 0.1.
    bar = rect_corners(1.15, 1.15, -math.pi / 4, 2.0, 0.2)
    assert bar[:, 0].min() < 1.0 and bar[:, 1].min() < 1.0
    assert not overlaps_rect(bar, ZONE)
    # Moved 0.15 m nearer (centre line x + y = 2.0 through the corner), it overlaps.
    assert overlaps_rect(rect_corners(1.0, 1.0, -math.pi / 4, 2.0, 0.2), ZONE)


def test_overlaps_and_inside_agree_for_a_robot_leaving_its_zone():
    zone = zone_rect(ARENA, 0)
    # Zone 0 spans x -3 to -2.5; a 0.40 m long robot facing east has its rear at x - 0.2.
    for x, inside, overlaps in [(-2.75, True, True), (-2.4, False, True), (-2.31, False, True),
                                (-2.29, False, False), (-2.0, False, False)]:
        corners = rect_corners(x, 0.0, 0.0, 0.40, 0.30)
        assert inside_rect(corners, zone) is inside
        assert overlaps_rect(corners, zone) is overlaps
