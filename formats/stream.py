"""An MCAP writer's calls as a byte stream: how a match file is written by a process that is not
the one simulating it (SPEC 7; issue 16: the file out of the robots' reach).

The simulation process hands `MatchWriter` a `StreamWriter` in place of the MCAP writer: it has
the same methods, but each call is encoded into bytes and handed to `send` in frames (at each
flush(), at finish(), and whenever a frame grows past `frame_bytes`). The process that owns the
file feeds those frames to a `StreamReplay`, which replays the calls on a real writer
(formats.mcapwriter). The calls are the same, in the same order, so the file is byte for byte
what an in-process MatchWriter writes.

The encoding is plain struct and JSON, never pickle: the receiving side must not run anything the
sending side (which runs robot programs) could have crafted. `StreamReplay` checks every call and
raises StreamError for anything malformed. Consecutive add_message calls travel as one run of
MCAP message records, which the writer adds to its chunk in one step (checking each record).

    R  length u32, MCAP message records                            add_message, ...
    S C H A T  length u32, JSON object, length u32, bytes        start, register_schema (data),
                                                                   register_channel, add_attachment
                                                                   (data), add_metadata
    F  flush        Z  finish

Schema and channel ids are the writer's own (1, 2, ... in the order registered): a call that
names another is refused.
"""

from __future__ import annotations

import json
import struct
from typing import Any, Callable

from .mcapwriter import message_head

_LENGTH = struct.Struct("<I")
FRAME_BYTES = 1 << 20          # a frame is sent once it holds this much, even between flushes
MAX_FIELD = 1 << 28            # no single schema or attachment is larger


class StreamError(ValueError):
    """A frame that is not a well-formed sequence of writer calls."""


class StreamWriter:
    """The part of the MCAP writer that MatchWriter uses, encoding its calls into frames."""

    def __init__(self, send: Callable[[bytes], None], frame_bytes: int = FRAME_BYTES):
        self._send = send
        self._frame_bytes = frame_bytes
        self._parts: list[bytes] = []
        self._size = 0
        self._run: list[bytes] = []             # message records since the last other call
        self._run_size = 0
        self._schemas = 0
        self._channels = 0

    # -- the Writer interface ---------------------------------------------------------------------

    def start(self, profile: str = "", library: str = "") -> None:
        self._op(b"S", {"profile": profile, "library": library})

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        self._schemas += 1
        self._op(b"C", {"id": self._schemas, "name": name, "encoding": encoding}, data)
        return self._schemas

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata=None) -> int:
        self._channels += 1
        self._op(b"H", {"id": self._channels, "topic": topic, "message_encoding": message_encoding,
                        "schema_id": schema_id, "metadata": dict(metadata or {})})
        return self._channels

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0) -> None:
        head = message_head(channel_id, log_time, len(data), publish_time, sequence)
        self._run += (head, data)
        self._run_size += len(head) + len(data)
        if self._size + self._run_size >= self._frame_bytes:
            self._send_frame()

    def add_attachment(self, create_time: int, log_time: int, name: str, media_type: str, data: bytes) -> None:
        self._op(b"A", {"create_time": create_time, "log_time": log_time, "name": name,
                        "media_type": media_type}, data)

    def add_metadata(self, name: str, data: dict) -> None:
        self._op(b"T", {"name": name, "data": dict(data)})

    def flush(self) -> None:
        self._end_run()
        self._parts.append(b"F")
        self._send_frame()

    def finish(self) -> None:
        self._end_run()
        self._parts.append(b"Z")
        self._send_frame()

    # -- framing ----------------------------------------------------------------------------------

    def _end_run(self) -> None:
        if self._run:
            self._parts += [b"R", _LENGTH.pack(self._run_size), *self._run]
            self._size += 5 + self._run_size
            self._run, self._run_size = [], 0

    def _op(self, code: bytes, fields: dict, blob: bytes = b"") -> None:
        self._end_run()
        head = json.dumps(fields).encode()
        self._parts += [code, _LENGTH.pack(len(head)), head, _LENGTH.pack(len(blob)), bytes(blob)]
        self._size += 9 + len(head) + len(blob)

    def _send_frame(self) -> None:
        self._end_run()
        frame = b"".join(self._parts)
        self._parts, self._size = [], 0
        self._send(frame)


class StreamReplay:
    """Replays frames from a StreamWriter on a formats.mcapwriter.McapWriter.

    feed(frame) returns the writer's flush/finish calls it made ("flush", "finish"), so that the
    owner of the file knows when the file on disk ends at a whole simulated second. A schema or
    channel id out of order, a message on an unknown channel, a call after finish, or bytes that
    do not decode raise StreamError.
    """

    def __init__(self, writer):
        self._writer = writer
        self._schemas = 0
        self._channels = 0
        self.started = False
        self.finished = False

    def feed(self, frame: bytes) -> list[str]:
        done: list[str] = []
        view = memoryview(frame)
        at, end = 0, len(frame)
        writer = self._writer
        while at < end:
            if self.finished:
                raise StreamError("a writer call after finish")
            code = frame[at]
            at += 1
            if code == 0x52:                            # R: add_message calls, the frequent ones
                self._require_started()
                if at + 4 > end:
                    raise StreamError("a run of messages is cut short")
                (size,) = _LENGTH.unpack_from(frame, at)
                at += 4
                if at + size > end:
                    raise StreamError("a run of messages is cut short")
                try:
                    writer.add_message_records(view[at:at + size])
                except ValueError as exc:
                    raise StreamError(str(exc)) from None
                at += size
                continue
            if code == 0x46:                            # F
                self._require_started()
                writer.flush()
                done.append("flush")
                continue
            if code == 0x5A:                            # Z
                self._require_started()
                writer.finish()
                self.finished = True
                done.append("finish")
                continue
            fields, blob, at = self._fields(frame, view, at, end)
            self._call(code, fields, blob)
        return done

    def _require_started(self) -> None:
        if not self.started:
            raise StreamError("a writer call before start")

    @staticmethod
    def _fields(frame: bytes, view, at: int, end: int) -> tuple[dict, bytes, int]:
        parts = []
        for _ in range(2):
            if at + 4 > end:
                raise StreamError("a writer call is cut short")
            (size,) = _LENGTH.unpack_from(frame, at)
            at += 4
            if size > MAX_FIELD or at + size > end:
                raise StreamError("a writer call is cut short")
            parts.append(bytes(view[at:at + size]))
            at += size
        try:
            fields = json.loads(parts[0])
        except ValueError:
            raise StreamError("a writer call's fields do not decode") from None
        if not isinstance(fields, dict):
            raise StreamError("a writer call's fields are not an object")
        return fields, parts[1], at

    def _call(self, code: int, f: dict, blob: bytes) -> None:
        w = self._writer
        try:
            if code == 0x53:                            # S
                if self.started:
                    raise StreamError("start called twice")
                w.start(profile=_str(f, "profile"), library=_str(f, "library"))
                self.started = True
                return
            self._require_started()
            if code == 0x43:                            # C
                sid = _int(f, "id")
                if sid != self._schemas + 1:
                    raise StreamError(f"schema {sid} registered out of order (the next is {self._schemas + 1})")
                w.register_schema(_str(f, "name"), _str(f, "encoding"), blob)
                self._schemas = sid
            elif code == 0x48:                          # H
                cid, schema = _int(f, "id"), _int(f, "schema_id")
                if cid != self._channels + 1:
                    raise StreamError(f"channel {cid} registered out of order (the next is {self._channels + 1})")
                if schema > self._schemas:
                    raise StreamError(f"channel {cid} names schema {schema}, which was never registered")
                metadata = f.get("metadata", {})
                if not (isinstance(metadata, dict) and all(isinstance(k, str) and isinstance(v, str)
                                                           for k, v in metadata.items())):
                    raise StreamError("channel metadata is not a map of strings")
                w.register_channel(_str(f, "topic"), _str(f, "message_encoding"), schema, metadata)
                self._channels = cid
            elif code == 0x41:                          # A
                w.add_attachment(_int(f, "create_time"), _int(f, "log_time"), _str(f, "name"),
                                 _str(f, "media_type"), blob)
            elif code == 0x54:                          # T
                data = f.get("data")
                if not (isinstance(data, dict) and all(isinstance(k, str) and isinstance(v, str)
                                                       for k, v in data.items())):
                    raise StreamError("metadata is not a map of strings")
                w.add_metadata(_str(f, "name"), data)
            else:
                raise StreamError(f"unknown writer call {code:#04x}")
        except (TypeError, KeyError, struct.error) as exc:
            raise StreamError(f"a malformed writer call: {exc}") from None


def _str(fields: dict, key: str) -> str:
    value = fields.get(key)
    if not isinstance(value, str):
        raise StreamError(f"{key} is not a string")
    return value


def _int(fields: dict, key: str) -> int:
    value: Any = fields.get(key)
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value < 2**64:
        raise StreamError(f"{key} is not an unsigned integer")
    return value
