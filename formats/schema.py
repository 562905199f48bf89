"""Layout of the robocon match file (MCAP): channel list, JSON schemas, binary pose records.

Everything the writer and the reader must agree on lives here, so that the two can never drift apart.
Adding a JSON channel is one `ChannelSpec` line in `CHANNELS`; the reader then returns its messages in
`MatchLog.other[topic]` without further changes.
"""

from __future__ import annotations

import json
import struct
from importlib import resources
from typing import Any, NamedTuple

import numpy as np

from .records import BodyKind, RobotStatus, Status
from .units import STEPS_PER_SECOND, TEAMS

PROFILE = ""
LIBRARY = "robocon.formats/1"

# Topics
INPUTS = "/robocon/inputs"
SOURCE = "/robocon/source"
SCENE = "/robocon/scene"
POSES = "/robocon/poses"
EVENTS = "/robocon/events"
SCORE = "/robocon/score"
HASH = "/robocon/hash"
RESULT = "/robocon/result"
SEE = "/robocon/see"
FILE = "/robocon/file"
SCORE_CHANGE = "/robocon/score_change"
FOX_LOG = "/log"
FOX_TF = "/tf"
FOX_SCENE = "/scene"

JSON_ENCODING = "json"
POSES_ENCODING = "robocon.poses.v1"

# Pose stream: keyframes every KEYFRAME_STEPS steps; /tf every TF_STEPS steps, all bodies every
# TF_FULL_STEPS steps (both one simulated second).
KEYFRAME_STEPS = STEPS_PER_SECOND
TF_STEPS = 4
TF_FULL_STEPS = STEPS_PER_SECOND
FLAG_KEYFRAME = 1

POSE_HEADER = struct.Struct("<IBH")  # step, flags, count
POSE_RECORD = np.dtype([("i", "<u2"), ("p", "<f4", (3,))])  # body index, (x, y, theta); 14 bytes

ARENA_FRAME = "arena"


def _plain(obj: Any) -> Any:
    """JSON fallback for numpy values that reach a record (scalars, arrays)."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")


def dumps(obj: Any) -> bytes:
    """Canonical JSON bytes: sorted keys, no spaces, ASCII with escapes (so any str, even one with
    lone surrogates from undecodable output, can be stored); the same bytes for the same data."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_plain).encode("ascii")


def encode_poses(step: int, keyframe: bool, records: np.ndarray) -> bytes:
    """One /robocon/poses message from a POSE_RECORD array."""
    return POSE_HEADER.pack(step, FLAG_KEYFRAME if keyframe else 0, len(records)) + records.tobytes()


def decode_pose_header(data: bytes) -> tuple[int, bool, int]:
    """(step, keyframe, count) of a /robocon/poses message; ValueError if its length is inconsistent."""
    if len(data) < POSE_HEADER.size:
        raise ValueError(f"pose message of {len(data)} bytes is shorter than its header")
    step, flags, count = POSE_HEADER.unpack_from(data)
    if len(data) != POSE_HEADER.size + count * POSE_RECORD.itemsize:
        raise ValueError(f"pose message for step {step} declares {count} bodies but has {len(data)} bytes")
    return step, bool(flags & FLAG_KEYFRAME), count


# ----------------------------------------------------------------------------------------------
# JSON schemas
#
# The Foxglove channels use Foxglove's published schemas (foxglove_schemas/, vendored unmodified).
# robocon's own channels are described so that Foxglove Studio and Lichtblick read them too: their
# JSON-schema reader (mcap-support's parseJsonSchema) turns a schema into message datatypes and
# gives up on the whole channel unless every object lists "properties" and every property has one
# type (boolean, string, number, integer, an object, an array of one of those) or is a oneOf of
# numeric constants. So free-form objects list no properties, arrays name their items, and a field
# that may be null is declared under patternProperties ("^name$"), which JSON Schema validates and
# that reader does not look at.


def _foxglove_schema(name: str) -> dict:
    """One of Foxglove's JSON schemas, as vendored in foxglove_schemas/NAME.json."""
    text = resources.files(__package__).joinpath("foxglove_schemas", f"{name}.json").read_text("utf-8")
    return json.loads(text)


FOXGLOVE_LOG_SCHEMA = _foxglove_schema("Log")
FOXGLOVE_FRAME_TRANSFORMS_SCHEMA = _foxglove_schema("FrameTransforms")
FOXGLOVE_SCENE_UPDATE_SCHEMA = _foxglove_schema("SceneUpdate")
# The primitive lists of a foxglove.SceneEntity (arrows, cubes, ...): required, even when empty.
_ENTITY_ARRAYS = [name for name, prop in
                  FOXGLOVE_SCENE_UPDATE_SCHEMA["properties"]["entities"]["items"]["properties"].items()
                  if prop.get("type") == "array" and name != "metadata"]


def _obj(props: dict, required: list | None = None, title: str | None = None, *, nullable: dict | None = None,
         **extra) -> dict:
    """An object schema: `props` by name (all required unless `required` says which), and the
    fields in `nullable` ({name: schema}) that may also be null."""
    out = {"type": "object", "properties": props,
           "required": sorted({**props, **(nullable or {})}) if required is None else required}
    if nullable:
        out["patternProperties"] = {f"^{name}$": {"anyOf": [schema, {"type": "null"}]}
                                    for name, schema in nullable.items()}
    if title:
        out["title"] = title
    out.update(extra)
    return out


def _free(description: str, **extra) -> dict:
    """An object whose keys the schema does not list."""
    return {"type": "object", "properties": {}, "description": description, **extra}


def _list(items: dict, **extra) -> dict:
    return {"type": "array", "items": items, **extra}


_NUM = {"type": "number"}
_INT = {"type": "integer"}
_STR = {"type": "string"}
_ZONE = {"type": "integer", "minimum": min(TEAMS), "maximum": max(TEAMS)}
_TEAM_SCORES = _obj({str(team): _INT for team in TEAMS}, title="robocon.TeamScores",
                    description="Points per team (zone), by team number")
_OPEN = {"additionalProperties": True}

INPUTS_SCHEMA = _obj(
    {"version": _STR, "seed": _INT,
     "config": _free("The resolved match config (engine.config.to_dict): arena, robots, cpu, seed, duration"),
     "files": _free("The config files read, by path relative to the match file: their TOML text",
                    additionalProperties=_STR),
     "runtime": _obj({"python": _STR, "pymunk": _STR, "numpy": _STR}, ["python", "pymunk", "numpy"],
                     description="The versions that decide the numbers", additionalProperties=True)},
    ["version", "seed", "config", "files"], "robocon.Inputs",
    description="Everything needed to re-simulate the match (with the sources)")
SOURCE_SCHEMA = _obj({"zone": _ZONE, "path": _STR, "text": _STR, "python": {"type": "integer", "enum": [2]}},
                     ["zone", "path", "text"], title="robocon.Source",
                     description="A program or helper module as it was loaded (python: 2 when it was read "
                                 "as Python 2 and translated)")
_ARENA = _obj(
    {"size": _NUM, "token_marker": _NUM,
     "zones": _list(_obj({"zone": _ZONE, "rect": _list(_NUM, minItems=4, maxItems=4), "colour": _STR})),
     "wall_markers": _list(_obj({"code": _INT, "centre": _list(_NUM, minItems=3, maxItems=3),
                                 "normal": _list(_NUM, minItems=2, maxItems=2), "size": _NUM}))},
    ["size"], description="Floor side, zone rectangles (xmin, ymin, xmax, ymax), wall markers (metres)")
SCENE_SCHEMA = _obj(
    {"arena": _ARENA,
     "bodies": _list(_obj({"kind": {"type": "string", "enum": [k.value for k in BodyKind]}, "ident": _INT, "length": _NUM,
                           "width": _NUM, "height": _NUM})),
     "robots": _list(_obj({"zone": _ZONE, "program": _STR,
                           "camera": _obj({"height": _NUM, "forward": _NUM, "pitch": _NUM})}, ["zone", "program"]))},
    ["arena", "bodies"], "robocon.Scene",
    description="Static description of the arena and bodies; body order is the pose index order")
POSES_SCHEMA_TEXT = (
    "robocon.poses.v1, little-endian: u32 step, u8 flags (bit 0 keyframe), u16 count, then count x "
    "(u16 body index, f32 x, f32 y, f32 theta). Body index = position in /robocon/scene bodies. "
    "Keyframes hold every body; other steps hold the bodies whose pose changed."
)
EVENTS_SCHEMA = _obj(
    {"kind": _STR}, title="robocon.Event", nullable={"zone": _ZONE},
    description="Robot lifecycle and actuator event (zone null: the match's own); further fields depend on kind",
    **_OPEN)
SCORE_SCHEMA = _obj({"scores": _TEAM_SCORES}, title="robocon.Score")
HASH_SCHEMA = _obj({"second": _INT, "sha256": {"type": "string", "pattern": "^[0-9a-f]{64}$"}},
                   title="robocon.StateHash")
_BREAKDOWN_ITEM = _obj({"points": _INT, "for": _STR}, title="robocon.BreakdownItem",
                       nullable={"code": _INT, "team": _ZONE},
                       description="Points to a team (null: nobody) for a token (code null: the robot)")
_ERROR = _obj({"type": _STR, "message": _STR, "traceback": _STR}, title="robocon.Error",
              nullable={"file": _STR, "line": _INT})
_ROBOT_OUTCOME = _obj({"zone": _ZONE, "program": _STR, "status": {"type": "string",
                                                                  "enum": [s.value for s in RobotStatus]}},
                      ["zone", "program"], "robocon.RobotOutcome", nullable={"exit_code": _INT, "error": _ERROR})
RESULT_SCHEMA = _obj(
    {"status": {"type": "string", "enum": [s.value for s in Status]}, "recorded_until": _NUM,
     "duration": _NUM, "seed": _INT, "scores": _TEAM_SCORES, "breakdown": _list(_BREAKDOWN_ITEM),
     "robots": _list(_ROBOT_OUTCOME)},
    ["status", "recorded_until", "scores", "breakdown", "robots"], "robocon.Result",
    nullable={"abort": _obj({"message": _STR}, nullable={"zone": _ZONE, "file": _STR, "line": _INT})})


_MARKER_ENTRY = _obj(
    {"code": _INT, "face": _STR, "world": _list(_NUM, minItems=3, maxItems=3)},
    ["code", "body", "face", "world"], nullable={"body": _INT},
    description="A marker: its code, the body it is on (null: a wall), its face and centre; further "
                "fields say how it was seen or why not", **_OPEN)
SEE_SCHEMA = _obj(
    {"zone": _ZONE, "t_capture": _INT, "t_return": _INT, "res": _list(_INT, minItems=2, maxItems=2),
     "camera": _obj({"position": _list(_NUM, minItems=3, maxItems=3), "heading": _NUM, "pitch": _NUM, "fx": _NUM,
                     "fy": _NUM, "width": _INT, "height": _INT}),
     "seen": _list(_MARKER_ENTRY), "rejected": _list(_MARKER_ENTRY)},
    title="robocon.See",
    description="One R.see(): the camera at capture, the markers returned (seen) and every other marker "
                "facing the camera within the field of view with the reason it was not returned")


_TEAMS = _list(_ZONE)
SCORE_CHANGE_SCHEMA = _obj(
    {"why": _list(_STR), "by": _TEAMS, "was_by": _TEAMS},
    title="robocon.ScoreChange",
    nullable={"code": _INT, "before": _BREAKDOWN_ITEM, "after": _BREAKDOWN_ITEM, "zone": _ZONE, "was_zone": _ZONE},
    description="Why the score sample of the same time changed: a token's breakdown item before and after "
                "(null: nothing scored), why, and its zone and controlling teams now and before (code null: a "
                "left-zone point)")


FILE_SCHEMA = {
    "type": "object", "title": "robocon.File",
    "description": "A data file (its bytes, base64) or a folder (its names) of a program's folder, as the "
                   "program first found it; path relative to the match file",
    "properties": {"zone": _ZONE, "path": _STR, "data": {"type": "string", "contentEncoding": "base64"},
                   "names": _list(_STR)},
    "required": ["path", "zone"],
    "oneOf": [{"required": ["data"]}, {"required": ["names"]}],
}


class ChannelSpec(NamedTuple):
    """One MCAP channel: topic, schema name/encoding/text and message encoding."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str


def _json_channel(topic: str, schema: dict) -> ChannelSpec:
    return ChannelSpec(topic, schema["title"], "jsonschema", dumps(schema), JSON_ENCODING)


def _foxglove_channel(topic: str, schema: dict) -> ChannelSpec:
    """A channel of one of Foxglove's schemas, stored as published but without the white space."""
    return ChannelSpec(topic, schema["title"], "jsonschema", json.dumps(schema, separators=(",", ":")).encode(),
                       JSON_ENCODING)


# Registration order is part of the byte-identical output; append new channels at the end.
CHANNELS: tuple[ChannelSpec, ...] = (
    _json_channel(INPUTS, INPUTS_SCHEMA),
    _json_channel(SOURCE, SOURCE_SCHEMA),
    _json_channel(SCENE, SCENE_SCHEMA),
    ChannelSpec(POSES, "robocon.poses.v1", "text/plain", POSES_SCHEMA_TEXT.encode(), POSES_ENCODING),
    _foxglove_channel(FOX_LOG, FOXGLOVE_LOG_SCHEMA),
    _foxglove_channel(FOX_TF, FOXGLOVE_FRAME_TRANSFORMS_SCHEMA),
    _foxglove_channel(FOX_SCENE, FOXGLOVE_SCENE_UPDATE_SCHEMA),
    _json_channel(EVENTS, EVENTS_SCHEMA),
    _json_channel(SCORE, SCORE_SCHEMA),
    _json_channel(HASH, HASH_SCHEMA),
    _json_channel(RESULT, RESULT_SCHEMA),
    _json_channel(SEE, SEE_SCHEMA),
    _json_channel(FILE, FILE_SCHEMA),
    _json_channel(SCORE_CHANGE, SCORE_CHANGE_SCHEMA),
)

# Channels the reader does not need to decode (Foxglove copies of data it has in its own form).
FOXGLOVE_ONLY = frozenset({FOX_TF, FOX_SCENE})
