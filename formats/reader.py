"""read_match: opens a match file, whole or damaged, up to its last complete simulated second.

Records are read in file order with mcap's StreamReader; each chunk is checked (declared sizes against
the file size, zstd frame size, CRC) before it is decoded. Reading stops at the first damaged record;
in a file that ends early everything after the last /robocon/hash record is dropped, so what is
returned always ends on a whole second.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zstandard
from mcap.records import Channel, Chunk, DataEnd, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from . import schema as S

_MAGIC = b"\x89MCAP0\r\n"
# A zstd chunk this much larger than its compressed size is taken as a damaged size field.
_MAX_RATIO = 4096


class MatchFileError(Exception):
    """The file is not a readable match file; str() is one line naming the file and the problem."""

    def __init__(self, path: str, problem: str):
        self.path = path
        self.problem = " ".join(str(problem).split())
        super().__init__(f"{path}: {self.problem}")


@dataclass
class LogLine:
    t_ns: int
    zone: int
    stream: str  # "stdout", "stderr" or "traceback"
    text: str
    file: str | None
    line: int | None


@dataclass
class Event:
    t_ns: int
    zone: int | None
    kind: str
    data: dict


@dataclass
class MatchLog:
    """Everything in a match file, decoded; poses dense per physics step."""

    path: str
    inputs: dict
    sources: dict[str, str]
    scene: dict
    pose_times: np.ndarray  # int64 (n_steps,) ns
    poses: np.ndarray  # float32 (n_steps, n_bodies, 3), dense
    logs: list[LogLine]
    events: list[Event]
    scores: list[tuple[int, dict[int, int]]]
    hashes: list[tuple[int, int, str]]  # (t_ns, second, sha256)
    result: dict | None
    complete: bool
    truncated: bool
    recorded_until: float
    notes: list[str]
    pose_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # int64 step numbers
    other: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)  # further JSON channels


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
    reader = StreamReader(stream, emit_chunks=True, record_size_limit=len(data))
    channels: dict[int, Channel] = {}
    messages: list = []
    data_end = whole = False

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
        if isinstance(record, Chunk):
            if data_end:
                continue
            try:
                _check_chunk(record, len(data))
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
    return json.loads(payload.decode("utf-8"))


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
    have = np.zeros((n_steps, n_bodies), np.int64) - 1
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


def read_match_bytes(data: bytes, name: str = "<bytes>") -> MatchLog:
    """read_match for the bytes of a match file; name stands for the file in messages."""
    messages, data_end, whole, notes = _scan(bytes(data), name)
    truncated = not whole
    if truncated and not data_end:
        last_hash = max((k for k, m in enumerate(messages) if m[0] == S.HASH), default=None)
        if last_hash is None:
            # No second was completed: keep only what was known at the start.
            messages = [m for m in messages if m[2] <= 0]
        else:
            messages = messages[: last_hash + 1]

    inputs = scene = result = None
    sources: dict[str, str] = {}
    pose_msgs: list[tuple[int, bytes]] = []
    logs: list[LogLine] = []
    events: list[Event] = []
    scores: list[tuple[int, dict[int, int]]] = []
    hashes: list[tuple[int, int, str]] = []
    other: dict[str, list[tuple[int, Any]]] = {}
    bad = 0
    for topic, encoding, t_ns, payload in messages:
        if topic == S.POSES:
            pose_msgs.append((t_ns, payload))
            continue
        if topic in S.FOXGLOVE_ONLY or encoding != S.JSON_ENCODING:
            continue
        try:
            obj = _json(payload)
            if topic == S.FOX_LOG:
                zone = int(obj["name"][len("robot"):])
                logs.append(LogLine(t_ns, zone, S.LOG_STREAMS.get(obj["level"], "stdout"), obj["message"],
                                    obj["file"] or None, obj["line"] or None))
            elif topic == S.EVENTS:
                rest = {k: v for k, v in obj.items() if k not in ("zone", "kind")}
                events.append(Event(t_ns, obj["zone"], obj["kind"], rest))
            elif topic == S.SCORE:
                scores.append((t_ns, {int(k): int(v) for k, v in obj["scores"].items()}))
            elif topic == S.HASH:
                hashes.append((t_ns, int(obj["second"]), obj["sha256"]))
            elif topic == S.SOURCE:
                sources[obj["path"]] = obj["text"]
            elif topic == S.INPUTS:
                inputs = obj
            elif topic == S.SCENE:
                scene = obj
            elif topic == S.RESULT:
                result = obj
            else:
                other.setdefault(topic, []).append((t_ns, obj))
        except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError):
            bad += 1
    if bad:
        notes.append(f"{bad} messages could not be decoded and were skipped")
    if not isinstance(inputs, dict):
        raise MatchFileError(name, "no /robocon/inputs record (not a robocon match file, or cut off "
                                   "before its first second)")
    if not isinstance(scene, dict) or not isinstance(scene.get("bodies"), list):
        raise MatchFileError(name, "no /robocon/scene record with a body list")

    pose_times, pose_steps, poses = _decode_poses(pose_msgs, len(scene["bodies"]), notes)
    if isinstance(result, dict) and isinstance(result.get("recorded_until"), (int, float)):
        recorded_until = float(result["recorded_until"])
    elif hashes:
        recorded_until = hashes[-1][0] / 1e9
    elif not truncated and len(pose_times):
        recorded_until = float(pose_times[-1]) / 1e9
    else:
        recorded_until = 0.0
    if truncated:
        notes.insert(0, f"truncated after {recorded_until:g} s")
    if result is None:
        notes.append("no result record")
    complete = whole and isinstance(result, dict) and result.get("status") == "complete"
    return MatchLog(path=name, inputs=inputs, sources=sources, scene=scene, pose_times=pose_times,
                    poses=poses, logs=logs, events=events, scores=scores, hashes=hashes, result=result,
                    complete=complete, truncated=truncated, recorded_until=recorded_until, notes=notes,
                    pose_steps=pose_steps, other=other)
