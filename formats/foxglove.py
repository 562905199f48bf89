"""The Foxglove presentation of a match: what the file adds so that it also opens in Foxglove
Studio (SPEC 7). The writer decides when; this module says what.

- /scene, once: a foxglove.SceneUpdate with a cube per body in its own frame, and the floor,
  walls and zones (from the scene's own zone rectangles) in the arena frame;
- /tf, thinned: foxglove.FrameTransforms placing each body's frame in the arena frame.

(/log, foxglove.Log, is where the match file keeps printed lines: see records.LogLine.)
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

from . import schema as S
from .records import Body, BodyKind, Scene, stamp
from .units import NS, team_colour, token_colour

FLOOR_COLOUR = (0.35, 0.35, 0.38)
WALL_COLOUR = (0.8, 0.8, 0.8)
LABEL_COLOUR = (1.0, 1.0, 1.0)
WALL_THICKNESS, WALL_HEIGHT = 0.05, 0.3   # as drawn (metres)


def _rgba(rgb: tuple[float, float, float], a: float = 1.0) -> dict:
    return {"r": rgb[0], "g": rgb[1], "b": rgb[2], "a": a}


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> dict:
    return {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _cube(size: tuple[float, float, float], rgb, a: float = 1.0, at=(0.0, 0.0, 0.0)) -> dict:
    return {"pose": _pose(*at), "size": {"x": size[0], "y": size[1], "z": size[2]}, "color": _rgba(rgb, a)}


def _entity(frame: str, ident: str, cubes: list, texts: list = (), locked: bool = False) -> dict:
    out = {name: [] for name in S._ENTITY_ARRAYS}
    out.update(timestamp=stamp(0), frame_id=frame, id=ident, lifetime={"sec": 0, "nsec": 0},
               frame_locked=locked, metadata=[], cubes=list(cubes), texts=list(texts))
    return out


def body_colour(body: Body) -> tuple[float, float, float]:
    """Display colour of a body: robots in team colours, ore grey, gold gold."""
    return team_colour(body.ident) if body.kind == BodyKind.ROBOT else token_colour(body.ident)


def scene_update(scene: Scene) -> dict:
    """The foxglove.SceneUpdate of a scene (for /scene at t = 0)."""
    size = float(scene.arena.size)
    half, t, h = size / 2, WALL_THICKNESS, WALL_HEIGHT
    cubes = [_cube((size, size, 0.01), FLOOR_COLOUR, at=(0.0, 0.0, -0.005))]
    for x, y, sx, sy in ((-half - t / 2, 0, t, size + 2 * t), (half + t / 2, 0, t, size + 2 * t),
                         (0, half + t / 2, size, t), (0, -half - t / 2, size, t)):
        cubes.append(_cube((sx, sy, h), WALL_COLOUR, at=(x, y, h / 2)))
    for zone in scene.arena.zones:
        x0, y0, x1, y1 = zone.rect
        cubes.append(_cube((x1 - x0, y1 - y0, 0.002), team_colour(zone.zone), 0.8,
                           at=((x0 + x1) / 2, (y0 + y1) / 2, 0.001)))
    entities = [_entity(S.ARENA_FRAME, "arena", cubes)]
    for body in scene.bodies:
        dims = (float(body.length), float(body.width), float(body.height))
        label = {"pose": _pose(0.0, 0.0, dims[2] / 2 + 0.05), "billboard": True, "font_size": 14.0,
                 "scale_invariant": True, "color": _rgba(LABEL_COLOUR),
                 "text": str(body.ident) if body.kind == BodyKind.TOKEN else body.frame}
        entities.append(_entity(body.frame, body.frame, [_cube(dims, body_colour(body))], [label], locked=True))
    return {"deletions": [], "entities": entities}


class FrameTransforms:
    """Encodes /tf messages (foxglove.FrameTransforms) for a scene's bodies: each body's frame at
    (x, y, height / 2) in the arena frame, turned by its heading. Built once per match; encode()
    runs on the recording's hot path, so it formats text directly (keys in sorted order, as
    schema.dumps would write them)."""

    def __init__(self, bodies: Sequence[Body]):
        self._parts = [
            '{"child_frame_id":"%s","parent_frame_id":"%s","rotation":{"w":%%.6f,"x":0.0,"y":0.0,'
            '"z":%%.6f},"timestamp":%%s,"translation":{"x":%%.6f,"y":%%.6f,"z":%s}}'
            % (body.frame, S.ARENA_FRAME, json.dumps(float(body.height) / 2))
            for body in bodies
        ]

    def encode(self, t_ns: int, indices, rows: list) -> bytes:
        """The /tf message at t_ns for the bodies `indices` at poses `rows` ([x, y, theta] each)."""
        sec, nsec = divmod(int(t_ns), NS)
        when = '{"nsec":%d,"sec":%d}' % (nsec, sec)
        parts = self._parts
        cos, sin = math.cos, math.sin
        text = ",".join([parts[i] % (cos(r[2] * 0.5), sin(r[2] * 0.5), when, r[0], r[1])
                         for i, r in zip(indices, rows)])
        return ('{"transforms":[' + text + "]}").encode()
