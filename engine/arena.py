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


# A token pushed hard against a wall sinks a few millimetres into it for a moment (the solver
# resolves the squeeze over a few steps); it is still in the zone, so the zone rectangle used
# for tokens reaches this far past its wall. Nothing can really be beyond the wall.
WALL_ALLOWANCE = 0.05


def zone_frame_rect(arena: ArenaConfig, beyond_wall: float = 0.0) -> tuple[float, float, float, float]:
    """A zone's floor rectangle ``(xmin, ymin, xmax, ymax)`` in the zone's own frame (x metres into
    the arena from its wall, y along the wall, as a robot's start): ``zone_depth`` deep by
    ``zone_width`` along the wall, centred on it, reaching ``beyond_wall`` metres past the wall."""
    along = arena.zone_width / 2
    return (-beyond_wall, -along, arena.zone_depth, along)


def zone_rect(arena: ArenaConfig, zone: int, beyond_wall: float = 0.0) -> tuple[float, float, float, float]:
    """The floor rectangle ``(xmin, ymin, xmax, ymax)`` of ``zone`` in the world frame: its
    zone_frame_rect turned to the zone's wall (WALL_ALLOWANCE past the wall for the tokens in
    it)."""
    _check_zone(zone)
    half = arena.size / 2
    x0, y0, x1, y1 = zone_frame_rect(arena, beyond_wall)
    if zone == 0:
        return (-half + x0, y0, -half + x1, y1)
    if zone == 1:
        return (y0, half - x1, y1, half - x0)
    if zone == 2:
        return (half - x1, y0, half - x0, y1)
    return (y0, -half + x0, y1, -half + x1)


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


_ALONG = np.array([1.0, 1.0, -1.0, -1.0])    # box_corners' corner order: front-right, front-left,
_ACROSS = np.array([-1.0, 1.0, 1.0, -1.0])   # rear-left, rear-right


def box_corners(poses, length, width) -> np.ndarray:
    """Corners ``(n, 4, 2)`` of boxes ``length`` along their heading by ``width`` across, at
    ``poses`` ``(n, 3)`` (x, y, theta), anticlockwise from front-right: front-right, front-left,
    rear-left, rear-right. ``length`` and ``width`` are one size for all or one per box.

    The one footprint rule: robots, tokens, start poses and contacts all use it. Sines and
    cosines go through libm (the math module), which is the same on every machine.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    theta = poses[:, 2].tolist()
    cos = np.array([math.cos(t) for t in theta])[:, None]
    sin = np.array([math.sin(t) for t in theta])[:, None]
    lx = (np.asarray(length, dtype=float) / 2).reshape(-1, 1) * _ALONG   # in the box's frame: x along
    ly = (np.asarray(width, dtype=float) / 2).reshape(-1, 1) * _ACROSS   # the heading, y to its left
    out = np.empty((len(poses), 4, 2))
    out[:, :, 0] = poses[:, :1] + cos * lx - sin * ly
    out[:, :, 1] = poses[:, 1:2] + sin * lx + cos * ly
    return out


def _check_zone(zone: int) -> None:
    if zone not in TEAMS:
        raise ValueError(f"zone must be {TEAMS[0]}-{TEAMS[-1]}, not {zone!r}")
