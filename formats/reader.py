"""read_match: opens a match file, whole or damaged, up to its last complete simulated second.

Records are read in file order with mcap's StreamReader; each chunk is checked (declared sizes against
the file size, zstd frame size, CRC) before it is decoded, and all chunks together may not expand to
more than _MAX_RATIO times the file. Reading stops at the first damaged record (a record of a type
that has no place there counts as damaged, so a chunk is never silently skipped); in a file that ends
early, or whose state hashes skip a second, everything after the last hash before the break is
dropped, so what is returned always ends on a whole second. Each record returned has its documented
shape (types included); one that does not is skipped and counted in the notes.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zstandard
from mcap.records import Attachment, Channel, Chunk, DataEnd, Header, Message, MessageIndex, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from . import schema as S
from .errors import RoboconError
from .records import (DataFile, Event, LogLine, Result, Scene, ScoreChange, ScoreSample, SeeRecord, StateHash,
                      Status, is_int, is_num)
from .units import NS

_MAGIC = b"\x89MCAP0\r\n"
# A zstd chunk this much larger than its compressed size is taken as a damaged size field; all
# chunks together may not expand to more than this ratio of the whole file (plus _SLACK).
_MAX_RATIO = 4096
_SLACK = 1 << 20
# The dense pose array (steps x bodies) is capped: a 3600 s match of 26 bodies needs 6M.
MAX_POSES = 1 << 23
# The records that may stand in the data section of a chunked file before DataEnd; anything else
# there (or a Schema, Channel or Message outside a chunk once chunks have begun) is damage, such as
# a flipped record type, not something to skip over.
_DATA_RECORDS = (Header, Chunk, MessageIndex, Attachment, Metadata, DataEnd)
_LOOSE_RECORDS = (Schema, Channel, Message)


class _StrictReader(StreamReader):
    """A StreamReader that reports a record of unknown type instead of skipping it: no robocon file
    has one, so in the data section it means damage (a skipped chunk would leave a silent gap)."""

    def _read_record(self, opcode: int, length: int):
        record = super()._read_record(opcode, length)
        if record is None:
            raise ValueError(f"a record of unknown type 0x{opcode:02x}")
        return record


class MatchFileError(RoboconError):
    """The file is not a readable match file; str() is one line naming the file and the problem."""

    def __init__(self, path: str, problem: str):
        self.path = path
        self.problem = " ".join(str(problem).split())
        super().__init__(f"{path}: {self.problem}")


@dataclass
class MatchLog:
    """Everything in a match file, decoded; poses dense per physics step."""

    path: str
    inputs: dict
    sources: dict[str, str]
    scene: Scene
    pose_times: np.ndarray  # int64 (n_steps,) ns
    poses: np.ndarray  # float32 (n_steps, n_bodies, 3), dense
    logs: list[LogLine]
    events: list[Event]
    scores: list[ScoreSample]
    hashes: list[StateHash]
    result: Result | None
    complete: bool
    truncated: bool
    recorded_until: float
    notes: list[str]
    pose_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # int64 step numbers
    sees: list[SeeRecord] = field(default_factory=list)  # by time of capture
    other: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)  # JSON channels of no record type
    # Data files the programs read from their folders: path -> bytes, or a folder's names.
    files: dict[str, bytes | list[str]] = field(default_factory=dict)
    # Why the score changed, at the score samples where it did (older files have none).
    score_changes: list[ScoreChange] = field(default_factory=list)
    python2: set[str] = field(default_factory=set)   # sources that were read as Python 2


def _check_chunk(chunk: Chunk, file_size: int) -> None:
    """Raise ValueError if a chunk's declared sizes or compression cannot be right."""
    if chunk.compression == "zstd":
        size = zstandard.frame_content_size(chunk.data)
        if size != chunk.uncompressed_size:
            raise ValueError(f"chunk declares {chunk.uncompressed_size} bytes, its zstd frame {size}")
        if size > _MAX_RATIO * max(len(chunk.data), 1) + file_size:
            raise ValueError(f"chunk declares an implausible size of {size} bytes")
    elif chunk.compression == "":
        if len(chunk.data) != chunk.uncompressed_size:
            raise ValueError("uncompressed chunk has the wrong length")
    else:
        raise ValueError(f"unsupported chunk compression {chunk.compression!r}")


def _scan(data: bytes, path: str) -> tuple[list, bool, bool, list[str]]:
    """Messages (topic, encoding, log_time, payload) in file order from whole chunks, whether the data
    section ended properly, whether the footer and closing magic were read, and notes."""
    notes: list[str] = []
    if len(data) < len(_MAGIC) or data[: len(_MAGIC)] != _MAGIC:
        raise MatchFileError(path, "not an MCAP file (no MCAP magic at the start)")
    stream = io.BytesIO(data)
    reader = _StrictReader(stream, emit_chunks=True, record_size_limit=len(data))
    channels: dict[int, Channel] = {}
    messages: list = []
    data_end = whole = chunked = False
    budget = _MAX_RATIO * len(data) + _SLACK  # bytes all chunks may expand to

    def take(record) -> None:
        if isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise ValueError(f"message on unknown channel {record.channel_id}")
            messages.append((channel.topic, channel.message_encoding, record.log_time, record.data))

    records = reader.records
    while True:
        try:
            record = next(records)
        except StopIteration:
            whole = True
            break
        except Exception as exc:  # any damage: EOF, bad length, bad magic, bad UTF-8...
            notes.append(f"file damaged or cut off after byte {stream.tell()}: "
                         f"{type(exc).__name__}: {exc}"[:300])
            break
        chunked = chunked or isinstance(record, Chunk)
        if not data_end and not (isinstance(record, _DATA_RECORDS)
                                 or (isinstance(record, _LOOSE_RECORDS) and not chunked)):
            notes.append(f"unexpected {type(record).__name__} record in the data section before byte "
                         f"{stream.tell()}: the file is damaged there")
            break
        if isinstance(record, Chunk):
            if data_end:  # no chunk follows the end of the data section: that "end" was damage
                notes.append(f"a chunk after the end of the data section, before byte {stream.tell()}: "
                             "the file is damaged there")
                break
            try:
                _check_chunk(record, len(data))
                budget -= record.uncompressed_size
                if budget < 0:
                    raise ValueError("the chunks expand to more data than a file of this size can hold")
                inner = breakup_chunk(record, validate_crc=True)
                before = len(messages)
                try:
                    for r in inner:
                        take(r)
                except Exception:
                    del messages[before:]
                    raise
            except Exception as exc:
                notes.append(f"damaged chunk ending at byte {stream.tell()}: "
                             f"{type(exc).__name__}: {exc}"[:300])
                break
        elif isinstance(record, DataEnd):
            data_end = True
        elif isinstance(record, (Channel, Message)) and not data_end:
            try:
                take(record)
            except Exception as exc:
                notes.append(f"bad record: {exc}")
                break
    return messages, data_end, whole, notes


def _json(payload: bytes) -> Any:
    try:
        return json.loads(payload.decode("utf-8"))
    except RecursionError:  # nested deeper than the interpreter's stack
        raise ValueError("JSON nested too deeply") from None


def _check_inputs(obj: Any) -> None:
    """The inputs' documented shape (they stay a dict: the engine's resolved config)."""
    if not isinstance(obj, dict):
        raise ValueError("inputs are not an object")
    config = obj.get("config", {})
    if not isinstance(config, dict):
        raise ValueError("inputs.config is not an object")
    if not (obj.get("version") is None or isinstance(obj["version"], str)):
        raise ValueError("inputs.version is not text")
    for where in (obj, config):
        if "seed" in where and not is_int(where["seed"]):
            raise ValueError("seed is not an integer")
    if "duration" in config and not (is_num(config["duration"]) and config["duration"] > 0):
        raise ValueError("config.duration is not a positive number")


def _hash_cut(messages: list) -> int | None:
    """Where the run of state hashes 1, 2, 3, ... first breaks (a whole second's chunk went
    missing, e.g. its record type was damaged into one that is skipped): the index just after the
    last hash before the gap, or None if they run on without a gap."""
    expected, last = 1, -1
    for k, (topic, encoding, _, payload) in enumerate(messages):
        if topic != S.HASH:
            continue
        try:
            second = _json(payload)["second"]
        except (ValueError, KeyError, TypeError, UnicodeDecodeError):
            second = expected  # an unreadable hash record is skipped later; it is no gap
        if is_int(second) and second != expected:
            return last + 1
        expected, last = expected + 1, k
    return None


def _decode_poses(pose_msgs: list[tuple[int, bytes]], n_bodies: int, notes: list[str]):
    """Dense (n_steps, n_bodies, 3) float32 poses from keyframe + change messages."""
    times, steps, counts, bodies = [], [], [], []
    for t_ns, payload in pose_msgs:
        try:
            step, _, count = S.decode_pose_header(payload)
        except ValueError as exc:
            notes.append(str(exc))
            continue
        times.append(t_ns)
        steps.append(step)
        counts.append(count)
        bodies.append(payload[S.POSE_HEADER.size:])
    n_steps = len(times)
    recs = np.frombuffer(b"".join(bodies), S.POSE_RECORD)
    which = np.repeat(np.arange(n_steps), counts)
    ok = recs["i"] < n_bodies
    if not ok.all():
        notes.append(f"{int((~ok).sum())} pose records name a body index beyond the {n_bodies} bodies")
        recs, which = recs[ok], which[ok]
    raw = np.full((n_steps, n_bodies, 3), np.nan, np.float32)
    raw[which, recs["i"]] = recs["p"]
    # Forward-fill each body from the last step that carried it.
    have = np.full((n_steps, n_bodies), -1, np.int32)
    have[which, recs["i"]] = which
    np.maximum.accumulate(have, axis=0, out=have)
    dense = raw[np.maximum(have, 0), np.arange(n_bodies)[None, :]]
    dense[have < 0] = np.nan
    return np.asarray(times, np.int64), np.asarray(steps, np.int64), dense


def read_match(path) -> MatchLog:
    """Read a match file; raises MatchFileError if it is not one (or holds no inputs)."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise MatchFileError(str(path), f"cannot read: {exc.strerror or exc}") from None
    return read_match_bytes(data, str(path))


_ESSENTIALS = frozenset({S.INPUTS, S.SOURCE, S.SCENE, S.HASH, S.RESULT, S.FILE})


def read_match_bytes(data: bytes, name: str = "<bytes>", *, essentials_only: bool = False) -> MatchLog:
    """read_match for the bytes of a match file; name stands for the file in messages.

    essentials_only: decode only the inputs, sources, scene, state hashes and result (what a
    re-simulation needs), leaving poses, logs, events, scores and other channels empty."""
    messages, data_end, whole, notes = _scan(bytes(data), name)
    truncated = not whole
    if truncated and not data_end:
        last_hash = max((k for k, m in enumerate(messages) if m[0] == S.HASH), default=None)
        if last_hash is None:
            # No second was completed: keep only what was known at the start.
            messages = [m for m in messages if m[2] <= 0]
        else:
            messages = messages[: last_hash + 1]

    cut = _hash_cut(messages)
    if cut is not None:
        gap = sum(1 for m in messages[:cut] if m[0] == S.HASH) + 1
        notes.append(f"the records of second {gap} are missing (damaged); read up to the second before")
        messages = messages[:cut]
        truncated = True

    inputs = scene = result = None
    malformed: list[str] = []
    sources: dict[str, str] = {}
    pose_msgs: list[tuple[int, bytes]] = []
    logs: list[LogLine] = []
    events: list[Event] = []
    scores: list[ScoreSample] = []
    hashes: list[StateHash] = []
    sees: list[SeeRecord] = []
    score_changes: list[ScoreChange] = []
    other: dict[str, list[tuple[int, Any]]] = {}
    files: dict[str, bytes | list[str]] = {}
    python2: set[str] = set()
    bad = 0
    for topic, encoding, t_ns, payload in messages:
        if essentials_only and topic not in _ESSENTIALS:
            continue
        if topic == S.POSES:
            pose_msgs.append((t_ns, payload))
            continue
        if topic in S.FOXGLOVE_ONLY or encoding != S.JSON_ENCODING:
            continue
        try:
            obj = _json(payload)
            if topic == S.FOX_LOG:
                logs.append(LogLine.from_json(t_ns, obj))
            elif topic == S.EVENTS:
                events.append(Event.from_json(t_ns, obj))
            elif topic == S.SCORE:
                scores.append(ScoreSample.from_json(t_ns, obj))
            elif topic == S.HASH:
                hashes.append(StateHash.from_json(t_ns, obj))
            elif topic == S.SCORE_CHANGE:
                score_changes.append(ScoreChange.from_json(t_ns, obj))
            elif topic == S.SEE:
                sees.append(SeeRecord.from_json(obj))
            elif topic == S.SOURCE:
                if not (isinstance(obj["path"], str) and isinstance(obj["text"], str)):
                    raise ValueError("malformed source")
                sources[obj["path"]] = obj["text"]
                if obj.get("python") == 2:
                    python2.add(obj["path"])
            elif topic == S.FILE:
                record = DataFile.from_json(obj)
                files[record.path] = record.value
            elif topic == S.INPUTS:
                try:
                    _check_inputs(obj)
                except ValueError as exc:
                    malformed.append(f"{S.INPUTS} ({exc})")
                    raise
                inputs = obj
            elif topic == S.SCENE:
                try:
                    scene = Scene.from_json(obj)
                except ValueError as exc:
                    malformed.append(f"{S.SCENE} ({exc})")
                    raise
            elif topic == S.RESULT:
                result = Result.from_json(obj)
            else:
                other.setdefault(topic, []).append((t_ns, obj))
        except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError):
            bad += 1
    if bad:
        notes.append(f"{bad} messages could not be decoded and were skipped")
    if not isinstance(inputs, dict):
        if malformed and malformed[0].startswith(S.INPUTS):
            raise MatchFileError(name, f"its {malformed[0]} record is malformed")
        raise MatchFileError(name, f"no {S.INPUTS} record (not a robocon match file, or cut off "
                                   "before its first second)")
    if scene is None:
        if any(m.startswith(S.SCENE) for m in malformed):
            raise MatchFileError(name, f"its {next(m for m in malformed if m.startswith(S.SCENE))} "
                                       "record is malformed")
        raise MatchFileError(name, f"no {S.SCENE} record with a body list")
    n_bodies = len(scene.bodies)
    if len(pose_msgs) * n_bodies > MAX_POSES:
        raise MatchFileError(name, f"{len(pose_msgs)} pose steps of {n_bodies} bodies: more than a "
                                   f"match file can hold ({MAX_POSES} poses)")

    pose_times, pose_steps, poses = _decode_poses(pose_msgs, n_bodies, notes)
    if result is not None:
        recorded_until = float(result.recorded_until)
    elif hashes:
        recorded_until = hashes[-1][0] / NS
    elif not truncated and len(pose_times):
        recorded_until = float(pose_times[-1]) / NS
    else:
        recorded_until = 0.0
    if truncated:
        notes.insert(0, f"truncated after {recorded_until:g} s")
    if result is None:
        notes.append("no result record")
    complete = whole and result is not None and result.status == Status.COMPLETE
    return MatchLog(path=name, inputs=inputs, sources=sources, scene=scene, pose_times=pose_times,
                    poses=poses, logs=logs, events=events, scores=scores, hashes=hashes, result=result,
                    complete=complete, truncated=truncated, recorded_until=recorded_until, notes=notes,
                    pose_steps=pose_steps, sees=sees, other=other, files=files, score_changes=score_changes,
                    python2=python2)
