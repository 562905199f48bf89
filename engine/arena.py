"""The Gold Rush arena geometry as plain data (SPEC section 2); no pymunk here.

World frame: metres, origin at the arena centre, +x east (towards zone 2), +y north (zone 1),
+z up; angles in radians, anticlockwise from +x. Zone 0 is on the west wall (yellow), 1 north
(green), 2 east (red), 3 south (blue).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from robocon.formats.units import TEAMS

if TYPE_CHECKING:
    from robocon.engine.config import ArenaConfig, Start

MARKERS_PER_WALL = 6

# Unit vector pointing from each zone's wall into the arena, as exact integers so that
# positions on the axes come out exact (cos(pi/2) is not 0 in floating point).
_INWARD = ((1, 0), (0, -1), (-1, 0), (0, 1))
# The same directions as angles, already in (-pi, pi].
_INWARD_ANGLE = (0.0, -math.pi / 2, math.pi, math.pi / 2)


class WallMarker(NamedTuple):
    """One arena marker: its code, the centre of its face (on the wall's inner surface), the
    horizontal unit normal pointing into the arena, and its side with the white border."""

    code: int
    centre: tuple[float, float, float]
    normal: tuple[float, float]
    size: float


def wrap_angle(theta: float) -> float:
    """``theta`` in radians wrapped into (-pi, pi]."""
    wrapped = math.remainder(theta, math.tau)
    return math.pi if wrapped == -math.pi else wrapped


def zone_rect(arena: ArenaConfig, zone: int) -> tuple[float, float, float, float]:
    """The floor rectangle ``(xmin, ymin, xmax, ymax)`` of ``zone``: ``zone_width`` along its
    wall by ``zone_depth`` deep, centred on the wall."""
    _check_zone(zone)
    half = arena.size / 2
    along = arena.zone_width / 2
    depth = arena.zone_depth
    if zone == 0:
        return (-half, -along, -half + depth, along)
    if zone == 1:
        return (-along, half - depth, along, half)
    if zone == 2:
        return (half - depth, -along, half, along)
    return (-along, -half, along, -half + depth)


def start_pose(arena: ArenaConfig, zone: int, start: Start) -> tuple[float, float, float]:
    """World pose ``(x, y, theta)`` of a robot's centre for a config ``start`` in ``zone``.

    ``start.x`` is metres into the arena from the zone's wall, ``start.y`` metres along the wall
    (left positive, looking into the arena), ``start.heading`` degrees from straight into the
    arena, anticlockwise positive.
    """
    _check_zone(zone)
    ix, iy = _INWARD[zone]
    lx, ly = -iy, ix  # the inward direction turned 90 degrees anticlockwise: "left"
    half = arena.size / 2
    x = -half * ix + start.x * ix + start.y * lx
    y = -half * iy + start.x * iy + start.y * ly
    theta = wrap_angle(_INWARD_ANGLE[zone] + math.radians(start.heading))
    return (x + 0.0, y + 0.0, theta)  # + 0.0 turns -0.0 into 0.0


def wall_markers(arena: ArenaConfig) -> list[WallMarker]:
    """The 24 arena markers, by code.

    Six per wall, ``size / 6`` apart starting ``size / 12`` from each corner (1 m apart from
    0.5 m in the 6 m arena), bottom edge ``wall_marker_bottom`` above the floor. Codes rise
    clockwise seen from above: 0-5 north along the west wall, 6-11 east along the north wall,
    12-17 south along the east wall, 18-23 west along the south wall.
    """
    half = arena.size / 2
    step = arena.size / MARKERS_PER_WALL
    z = arena.wall_marker_bottom + arena.wall_marker / 2
    markers = []
    # Per wall: the corner where its codes start, the direction they run, the inward normal.
    walls = (
        ((-half, -half), (0, 1), (1.0, 0.0)),    # west wall, running north
        ((-half, half), (1, 0), (0.0, -1.0)),    # north wall, running east
        ((half, half), (0, -1), (-1.0, 0.0)),    # east wall, running south
        ((half, -half), (-1, 0), (0.0, 1.0)),    # south wall, running west
    )
    for wall, ((cx, cy), (dx, dy), normal) in enumerate(walls):
        for i in range(MARKERS_PER_WALL):
            along = step * (i + 0.5)
            centre = (cx + dx * along + 0.0, cy + dy * along + 0.0, z)
            markers.append(WallMarker(wall * MARKERS_PER_WALL + i, centre, normal, arena.wall_marker))
    return markers


def rect_corners(x: float, y: float, theta: float, length: float, width: float) -> np.ndarray:
    """Corners ``(4, 2)`` of a ``length`` (along heading ``theta``) by ``width`` rectangle
    centred on (x, y), anticlockwise from front-right: front-right, front-left, rear-left,
    rear-right."""
    c, s = math.cos(theta), math.sin(theta)
    hl, hw = length / 2, width / 2
    fx, fy = hl * c, hl * s      # centre to the middle of the front edge
    lx, ly = -hw * s, hw * c     # centre to the middle of the left edge
    return np.array(
        [
            [x + fx - lx, y + fy - ly],
            [x + fx + lx, y + fy + ly],
            [x - fx + lx, y - fy + ly],
            [x - fx - lx, y - fy - ly],
        ]
    )


def inside_rect(corners: np.ndarray, rect: tuple[float, float, float, float]) -> bool:
    """True if every corner lies in the axis-aligned ``rect`` (boundary included)."""
    xmin, ymin, xmax, ymax = rect
    xs, ys = corners[:, 0], corners[:, 1]
    return bool(
        xs.min() >= xmin and xs.max() <= xmax and ys.min() >= ymin and ys.max() <= ymax
    )


def overlaps_rect(corners: np.ndarray, rect: tuple[float, float, float, float]) -> bool:
    """True if the convex quadrilateral ``corners`` and the axis-aligned ``rect`` share any
    point (boundary included), by the separating-axis test: they are disjoint exactly when
    their projections are disjoint on one of the two world axes or one of the quad's edge
    normals (all four are tried, so any convex quadrilateral works)."""
    xmin, ymin, xmax, ymax = rect
    corners = np.asarray(corners, dtype=float)
    if (
        corners[:, 0].max() < xmin
        or corners[:, 0].min() > xmax
        or corners[:, 1].max() < ymin
        or corners[:, 1].min() > ymax
    ):
        return False
    box = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]])
    edges = np.roll(corners, -1, axis=0) - corners
    for ex, ey in edges:
        axis = np.array([-ey, ex])
        p = corners @ axis
        q = box @ axis
        if p.max() < q.min() or q.max() < p.min():
            return False
    return True


def _check_zone(zone: int) -> None:
    if zone not in TEAMS:
        raise ValueError(f"zone must be 0-3, not {zone!r}")
