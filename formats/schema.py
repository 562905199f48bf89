"""Layout of the robocon match file (MCAP): channel list, JSON schemas, binary pose records.

Everything the writer and the reader must agree on lives here, so that the two can never drift apart.
Adding a JSON channel is one `ChannelSpec` line in `CHANNELS`; the reader then returns its messages in
`MatchLog.other[topic]` without further changes.
"""

from __future__ import annotations

import json
import struct
from typing import Any, NamedTuple

import numpy as np

from .records import BodyKind, Status
from .units import STEPS_PER_SECOND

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


def _obj(props: dict, required: list | None = None, title: str | None = None, **extra) -> dict:
    out = {"type": "object", "properties": props, "required": sorted(props) if required is None else required}
    if title:
        out["title"] = title
    out.update(extra)
    return out


_NUM = {"type": "number"}
_INT = {"type": "integer"}
_STR = {"type": "string"}
_BOOL = {"type": "boolean"}
_TIME = _obj({"sec": {"type": "integer", "minimum": 0},
              "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}, title="time")
_DURATION = _obj({"sec": _INT, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
                 title="duration")
_VEC3 = _obj({"x": _NUM, "y": _NUM, "z": _NUM}, ["x", "y", "z"], "foxglove.Vector3")
_QUAT = _obj({"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM}, ["x", "y", "z", "w"], "foxglove.Quaternion")
_POSE = _obj({"position": _VEC3, "orientation": _QUAT}, ["position", "orientation"], "foxglove.Pose")
_COLOR = _obj({"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM}, ["r", "g", "b", "a"], "foxglove.Color")
_ARRAY = {"type": "array"}

FOXGLOVE_LOG_SCHEMA = _obj(
    {
        "timestamp": _TIME,
        "level": {"title": "foxglove.LogLevel", "oneOf": [
            {"title": name, "const": i}
            for i, name in enumerate(["UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"])]},
        "message": _STR,
        "name": _STR,
        "file": _STR,
        "line": {"type": "integer", "minimum": 0},
    },
    ["timestamp", "level", "message", "name", "file", "line"],
    "foxglove.Log",
    description="A log message",
)

FOXGLOVE_FRAME_TRANSFORMS_SCHEMA = _obj(
    {"transforms": {"type": "array", "items": _obj(
        {"timestamp": _TIME, "parent_frame_id": _STR, "child_frame_id": _STR,
         "translation": _VEC3, "rotation": _QUAT},
        ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
        "foxglove.FrameTransform")}},
    ["transforms"],
    "foxglove.FrameTransforms",
    description="An array of FrameTransform messages",
)

_CUBE = _obj({"pose": _POSE, "size": _VEC3, "color": _COLOR}, ["pose", "size", "color"],
             "foxglove.CubePrimitive")
_TEXT = _obj({"pose": _POSE, "billboard": _BOOL, "font_size": _NUM, "scale_invariant": _BOOL,
              "color": _COLOR, "text": _STR},
             ["pose", "billboard", "font_size", "scale_invariant", "color", "text"],
             "foxglove.TextPrimitive")
_ENTITY_ARRAYS = ["arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"]
FOXGLOVE_SCENE_UPDATE_SCHEMA = _obj(
    {
        "deletions": {"type": "array", "items": _obj(
            {"timestamp": _TIME, "type": {"title": "foxglove.SceneEntityDeletionType", "oneOf": [
                {"title": "MATCHING_ID", "const": 0}, {"title": "ALL", "const": 1}]}, "id": _STR},
            ["timestamp", "type", "id"], "foxglove.SceneEntityDeletion")},
        "entities": {"type": "array", "items": _obj(
            {"timestamp": _TIME, "frame_id": _STR, "id": _STR, "lifetime": _DURATION,
             "frame_locked": _BOOL,
             "metadata": {"type": "array", "items": _obj({"key": _STR, "value": _STR}, ["key", "value"],
                                                          "foxglove.KeyValuePair")},
             **{name: _ARRAY for name in _ENTITY_ARRAYS},
             "cubes": {"type": "array", "items": _CUBE},
             "texts": {"type": "array", "items": _TEXT}},
            ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", *_ENTITY_ARRAYS],
            "foxglove.SceneEntity")},
    },
    ["deletions", "entities"],
    "foxglove.SceneUpdate",
    description="An update to the entities displayed in a 3D scene",
)

_ZONE = {"type": "integer", "minimum": 0, "maximum": 3}
INPUTS_SCHEMA = _obj(
    {"version": _STR, "seed": _INT, "config": {"type": "object"},
     "files": {"type": "object", "additionalProperties": _STR}},
    title="robocon.Inputs", description="Everything needed to re-simulate the match (with the sources)")
SOURCE_SCHEMA = _obj({"zone": _ZONE, "path": _STR, "text": _STR, "python": {"enum": [2]}},
                     ["zone", "path", "text"], title="robocon.Source",
                     description="A program or helper module as it was loaded (python: 2 when it was read "
                                 "as Python 2 and translated)")
SCENE_SCHEMA = _obj(
    {"arena": {"type": "object"},
     "bodies": {"type": "array", "items": _obj(
         {"kind": {"enum": [k.value for k in BodyKind]}, "ident": _INT, "length": _NUM, "width": _NUM,
          "height": _NUM})},
     "robots": {"type": "array", "items": _obj({"zone": _ZONE, "program": _STR})}},
    ["arena", "bodies"], "robocon.Scene",
    description="Static description of the arena and bodies; body order is the pose index order")
POSES_SCHEMA_TEXT = (
    "robocon.poses.v1, little-endian: u32 step, u8 flags (bit 0 keyframe), u16 count, then count x "
    "(u16 body index, f32 x, f32 y, f32 theta). Body index = position in /robocon/scene bodies. "
    "Keyframes hold every body; other steps hold the bodies whose pose changed."
)
EVENTS_SCHEMA = _obj(
    {"zone": {"type": ["integer", "null"]}, "kind": _STR}, ["zone", "kind"], "robocon.Event",
    description="Robot lifecycle and actuator event; further fields depend on kind",
    additionalProperties=True)
SCORE_SCHEMA = _obj({"scores": {"type": "object", "additionalProperties": _INT}}, title="robocon.Score")
HASH_SCHEMA = _obj({"second": _INT, "sha256": {"type": "string", "pattern": "^[0-9a-f]{64}$"}},
                   title="robocon.StateHash")
RESULT_SCHEMA = _obj(
    {"status": {"enum": [s.value for s in Status]}, "recorded_until": _NUM,
     "scores": {"type": "object", "additionalProperties": _INT}, "breakdown": _ARRAY, "robots": _ARRAY,
     "abort": {"type": ["object", "null"]}},
    ["status", "recorded_until", "scores", "breakdown", "robots"], "robocon.Result")


_MARKER_ENTRY = _obj(
    {"code": _INT, "body": {"type": ["integer", "null"]}, "face": _STR,
     "world": {"type": "array", "items": _NUM, "minItems": 3, "maxItems": 3}},
    ["code", "body", "face", "world"], additionalProperties=True)
SEE_SCHEMA = _obj(
    {"zone": _ZONE, "t_capture": _INT, "t_return": _INT,
     "res": {"type": "array", "items": _INT, "minItems": 2, "maxItems": 2},
     "camera": _obj({"position": _ARRAY, "heading": _NUM, "pitch": _NUM, "fx": _NUM, "fy": _NUM,
                     "width": _INT, "height": _INT}),
     "seen": {"type": "array", "items": _MARKER_ENTRY},
     "rejected": {"type": "array", "items": _MARKER_ENTRY}},
    title="robocon.See",
    description="One R.see(): the camera at capture, the markers returned (seen) and every other marker "
                "facing the camera within the field of view with the reason it was not returned")


_ITEM = {"type": ["object", "null"]}  # a result's breakdown item, or null: nothing scored
_TEAMS = {"type": "array", "items": _ZONE}
SCORE_CHANGE_SCHEMA = _obj(
    {"code": {"type": ["integer", "null"]}, "before": _ITEM, "after": _ITEM, "why": {"type": "array", "items": _STR},
     "zone": {"type": ["integer", "null"]}, "was_zone": {"type": ["integer", "null"]}, "by": _TEAMS, "was_by": _TEAMS},
    title="robocon.ScoreChange",
    description="Why the score sample of the same time changed: a token's breakdown item before and after, "
                "why, and its zone and controlling teams now and before (code null: a left-zone point)")


FILE_SCHEMA = {
    "type": "object", "title": "robocon.File",
    "description": "A data file (its bytes, base64) or a folder (its names) of a program's folder, as the "
                   "program first found it; path relative to the match file",
    "properties": {"zone": _ZONE, "path": _STR, "data": {"type": "string", "contentEncoding": "base64"},
                   "names": {"type": "array", "items": _STR}},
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


# Registration order is part of the byte-identical output; append new channels at the end.
CHANNELS: tuple[ChannelSpec, ...] = (
    _json_channel(INPUTS, INPUTS_SCHEMA),
    _json_channel(SOURCE, SOURCE_SCHEMA),
    _json_channel(SCENE, SCENE_SCHEMA),
    ChannelSpec(POSES, "robocon.poses.v1", "text/plain", POSES_SCHEMA_TEXT.encode(), POSES_ENCODING),
    _json_channel(FOX_LOG, FOXGLOVE_LOG_SCHEMA),
    _json_channel(FOX_TF, FOXGLOVE_FRAME_TRANSFORMS_SCHEMA),
    _json_channel(FOX_SCENE, FOXGLOVE_SCENE_UPDATE_SCHEMA),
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
