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
import os
import struct
import zlib
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, DataEnd, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from . import schema as S
from .errors import RoboconError
from .records import (DataFile, Event, LogLine, Result, Scene, ScoreChange, ScoreSample, SeeRecord, StateHash,
                      Status, is_int, is_num)
from .loglines import Chunks, LogLines, Words, index_chunk_lines
from .units import (EVENT_CAP, MATCH_SECONDS, MAX_MATCH_SECONDS, NS, PRINT_BYTE_CAP, PRINT_LINE_CAP,
                    PRINT_LINE_CHARS, STEPS_PER_SECOND, TEAMS)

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
_DATA_RECORDS = (Header, Chunk, Attachment, Metadata, DataEnd)
_LOOSE_RECORDS = (Schema, Channel, Message)
_MESSAGE_OPCODE, _CHANNEL_OPCODE = 0x05, 0x04
_MESSAGE_FIXED = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time
# A message record's opcode and length, then its channel id, (sequence,) log time.
_MESSAGE_HEAD = np.dtype({"names": ["opcode", "length", "channel", "log_time"], "formats": ["u1", "<u8", "<u2", "<u8"],
                          "offsets": [0, 1, 9, 15], "itemsize": 23})
_MAX_TIME = (1 << 63) - 1


class MatchFileError(RoboconError):
    """The file is not a readable match file; str() is one line naming the file and the problem."""

    def __init__(self, path: str, problem: str):
        self.path = path
        self.problem = " ".join(str(problem).split())
        super().__init__(f"{path}: {self.problem}")


class OverBudget(ValueError):
    """The file holds more than a match of its length and robots can (Budget)."""


class _Index:
    """A MessageIndex record read with numpy: channel id and (log time, offset) pairs."""

    def __init__(self, channel_id: int, entries: np.ndarray):
        self.channel_id, self.entries = channel_id, entries


class _StrictReader(StreamReader):
    """A StreamReader that reports a record of unknown type instead of skipping it (no robocon file
    has one, so in the data section it means damage: a skipped chunk would leave a silent gap), and
    reads message indexes as numpy arrays (a flood of prints has millions of entries)."""

    def _read_record(self, opcode: int, length: int):
        if opcode == Opcode.MESSAGE_INDEX:
            raw = self._stream.read(length)
            if length < 6:
                raise ValueError("message index record too short")
            channel_id, size = struct.unpack_from("<HI", raw)
            if size % 16 or 6 + size > length:
                raise ValueError("message index record of a wrong length")
            return _Index(channel_id, np.frombuffer(raw, "<u8", size // 8, 6).reshape(-1, 2))
        record = super()._read_record(opcode, length)
        if record is None:
            raise ValueError(f"a record of unknown type 0x{opcode:02x}")
        return record


@dataclass(frozen=True)
class Budget:
    """What a match file may hold, from what a real match of its length and robots can (the
    engine's caps on printed lines and bytes and on events a second (and its one note a second
    of those dropped), one pose record per physics step, a few hundred other records per second),
    times a generous FACTOR; checked before anything is allocated."""

    FACTOR = 4
    bytes: int            # all chunks decompressed
    lines: int            # printed lines (/log)
    events: int           # /robocon/events
    sees: int             # /robocon/see
    poses: int            # /robocon/poses messages (physics steps)
    others: int           # every other message

    @classmethod
    def of(cls, duration: float, robots: int) -> Budget:
        d, r, f = max(float(duration), 1.0), max(int(robots), 1), cls.FACTOR
        steps = int(d * STEPS_PER_SECOND) + STEPS_PER_SECOND + 1
        lines = r * (PRINT_LINE_CAP + 10_000)                       # + crash tracebacks, notices
        printed = r * (PRINT_BYTE_CAP * 6 + lines // r * 200)       # JSON escapes a byte as up to 6
        return cls(bytes=f * (printed + int(d) * 512 * 1024 + (64 << 20)), lines=2 * lines,
                   events=f * r * (int(d) * EVENT_CAP + 10_000), sees=f * r * steps, poses=steps,
                   others=f * (int(d) * 200 + 11_000))

    @classmethod
    def largest(cls) -> Budget:
        """Before a file's inputs are read: the budget of the longest match of four robots."""
        return cls.of(MAX_MATCH_SECONDS, len(TEAMS))


# Largest record of each topic (bytes of its JSON): a printed line is at most PRINT_LINE_CHARS
# characters (each up to 12 bytes escaped) and names its file; a data file up to 16 MB (base64).
MAX_CHUNK = 64 << 20
_MAX_PAYLOAD = {S.FOX_LOG: (PRINT_LINE_CHARS + 100) * 12 + 64 * 1024, S.EVENTS: 256 * 1024,
                S.SCORE: 4096, S.HASH: 4096, S.SCORE_CHANGE: 64 * 1024, S.SEE: 1 << 20, S.FOX_TF: 1 << 20,
                S.FOX_SCENE: 1 << 20, S.SCENE: 1 << 20, S.RESULT: 4 << 20}
_MAX_PAYLOAD_OTHER = 32 << 20      # sources, data files, inputs
_GROUP = {S.FOX_LOG: "lines", S.EVENTS: "events", S.SEE: "sees", S.POSES: "poses"}


class _Counts:
    """Records and bytes read so far, against the budget (raises OverBudget)."""

    def __init__(self):
        self.budget = Budget.largest()
        self.bytes = 0
        self.n = dict.fromkeys(("lines", "events", "sees", "poses", "others"), 0)

    def add_bytes(self, size: int) -> None:
        self.bytes += size
        if size > MAX_CHUNK:
            raise OverBudget(f"a chunk of {size / 1e6:.0f} MB, more than a match file's chunk holds "
                             f"({MAX_CHUNK >> 20} MB)")
        if self.bytes > self.budget.bytes:
            raise OverBudget(f"its records expand to more than {self.budget.bytes / 1e9:.1f} GB, more than "
                             "a match of its length and robots can hold")

    def add(self, group: str, n: int) -> None:
        self.n[group] += n
        if self.n[group] > getattr(self.budget, group):
            what = {"lines": "printed lines", "events": "events", "sees": "see() records",
                    "poses": "pose steps", "others": "records"}[group]
            raise OverBudget(f"more than {getattr(self.budget, group):,} {what}, more than a match of its "
                             "length and robots can hold")


def _check_chunk(chunk: Chunk) -> None:
    """Raise ValueError if a chunk's declared sizes or compression cannot be right."""
    if chunk.compression == "zstd":
        try:
            size = zstandard.frame_content_size(chunk.data)
        except zstandard.ZstdError as exc:
            raise ValueError(f"chunk holds no zstd frame: {exc}") from None
        if size != chunk.uncompressed_size:
            raise ValueError(f"chunk declares {chunk.uncompressed_size} bytes, its zstd frame {size}")
    elif chunk.compression == "":
        if len(chunk.data) != chunk.uncompressed_size:
            raise ValueError("uncompressed chunk has the wrong length")
    else:
        raise ValueError(f"unsupported chunk compression {chunk.compression!r}")


def _check_ratio(chunk: Chunk, file_size: int) -> None:
    """Raise ValueError for a zstd chunk much larger than its compressed size: a damaged size."""
    if chunk.compression == "zstd" and chunk.uncompressed_size > _MAX_RATIO * max(len(chunk.data), 1) + file_size:
        raise ValueError(f"chunk declares an implausible size of {chunk.uncompressed_size} bytes")


def _decompress(chunk: Chunk) -> Words:
    """The chunk's records, CRC checked, decompressed straight into the buffer Words reads."""
    size = chunk.uncompressed_size
    buffer = Words.buffer(size)
    view = memoryview(buffer.view(np.uint8))[:size]
    if chunk.compression == "zstd":
        # One read of the whole frame: the default read size (128 KB) makes this three times slower.
        with zstandard.ZstdDecompressor().stream_reader(chunk.data, read_size=len(chunk.data) + 1) as stream:
            got = 0
            while got < size:
                n = stream.readinto(view[got:])
                if not n:
                    break
                got += n
            if got != size or stream.read(1):
                raise ValueError("chunk decompresses to the wrong size")
    else:
        view[:] = chunk.data
    if chunk.uncompressed_crc and zlib.crc32(view) != chunk.uncompressed_crc:
        raise ValueError("chunk CRC mismatch")
    return Words(size=size, words=buffer)


def _walk(data: bytes, channels: dict[int, Channel]) -> tuple[np.ndarray, ...]:
    """(offset, length, channel id, log time) of every message record of a decompressed chunk,
    in order, taking its Channel records into `channels`; ValueError where it is damaged."""
    pos, end = 0, len(data)
    offsets, lengths, chans, times = array("q"), array("q"), array("l"), array("Q")
    while pos < end:
        if pos + 9 > end:
            raise ValueError("chunk ends inside a record header")
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > end:
            raise ValueError("a record runs past the end of its chunk")
        if opcode == _MESSAGE_OPCODE:
            if length < _MESSAGE_FIXED:
                raise ValueError("message record too short")
            channel_id, _, log_time = struct.unpack_from("<HIQ", data, pos + 9)
            offsets.append(pos), lengths.append(length), chans.append(channel_id), times.append(log_time)
        elif opcode == _CHANNEL_OPCODE:
            channel = Channel.read(ReadDataStream(io.BytesIO(data[pos + 9:pos + 9 + length])))
            channels[channel.id] = channel
        pos += 9 + length
    return (np.asarray(offsets, np.int64), np.asarray(lengths, np.int64), np.asarray(chans, np.int64),
            np.asarray(times, np.uint64))


def _indexed(words: Words, indexes: list[_Index]) -> tuple[np.ndarray, ...] | None:
    """_walk's arrays for a chunk, its records found through the chunk's message indexes (each
    entry a message record, together tiling the whole chunk); None if they do not describe it
    exactly (then the chunk is walked)."""
    if not indexes:
        return None
    offs = np.concatenate([ix.entries[:, 1] for ix in indexes])
    if not len(offs) or offs.max() > words.size - 9 - _MESSAGE_FIXED:
        return None
    offs = offs.astype(np.int64)
    if len(indexes) > 1 or (offs[1:] < offs[:-1]).any():
        offs = np.sort(offs)
    # Each entry must be a message record and together they must tile the chunk; the channel and
    # time are the records' own (an index is outside the chunk's CRC).
    head = words.at(_MESSAGE_HEAD, offs)  # each record's opcode, length, channel and time in one gather
    lengths = head["length"].astype(np.int64)
    ok = (head["opcode"] == _MESSAGE_OPCODE) & (lengths >= _MESSAGE_FIXED)
    ends = offs + 9 + lengths
    if not ok.all() or offs[0] != 0 or ends[-1] != words.size or (offs[1:] != ends[:-1]).any():
        return None
    chans = head["channel"].astype(np.int64)
    stamps = np.ascontiguousarray(head["log_time"])
    return offs, lengths, chans, stamps


class _Scan:
    """The messages of a match file in file order, from whole chunks, within the budget.

    Printed lines (/log) are kept as arrays (lines) when `lazy`, with their chunks in `chunks`;
    every other message as (seq, topic, encoding, log time, payload) in `messages`. seq numbers
    every message in file order (lines included), so that a cut can be applied to both."""

    def __init__(self, data, path: str, *, lazy: bool = True, skip_lines: bool = False):
        self.path, self.lazy, self.skip_lines = path, lazy, skip_lines
        self.messages: list[tuple[int, str, str, int, bytes]] = []
        self.line_parts: list[tuple[np.ndarray, ...]] = []   # per chunk: (seq, t, start, zone, stream, chunk)
        self.chunks = Chunks()
        self.notes: list[str] = []
        self.counts = _Counts()
        self.channels: dict[int, Channel] = {}
        self.seq = 0
        self.bad_lines = 0
        self.data_end = self.whole = False
        self._narrowed = False
        self._run(data)

    # -- the records of the file ---------------------------------------------------------------

    def _run(self, data) -> None:
        """Read the records of `data`: the file's bytes, or the file itself (opened, binary)."""
        if isinstance(data, (bytes, bytearray, memoryview)):
            stream, size = io.BytesIO(data), len(data)
        else:
            stream, size = data, os.fstat(data.fileno()).st_size
        if stream.read(len(_MAGIC)) != _MAGIC:
            raise MatchFileError(self.path, "not an MCAP file (no MCAP magic at the start)")
        stream.seek(0)
        reader = _StrictReader(stream, emit_chunks=True, record_size_limit=size)
        chunked = False
        pending: tuple[Chunk, list[_Index], int] | None = None
        ratio_budget = _MAX_RATIO * size + _SLACK  # bytes all chunks may expand to
        records = reader.records
        while True:
            try:
                record = next(records)
            except StopIteration:
                self.whole = True
                record = None
            except OverBudget:
                raise
            except Exception as exc:  # any damage: EOF, bad length, bad magic, bad UTF-8...
                self.notes.append(f"file damaged or cut off after byte {stream.tell()}: "
                                  f"{type(exc).__name__}: {exc}"[:300])
                record = None
            if pending is not None and not isinstance(record, _Index):
                chunk, indexes, at = pending
                pending = None
                if not self._chunk(chunk, indexes, at):
                    break
            if record is None:
                break
            if isinstance(record, _Index):
                if pending is None and not chunked:
                    self.notes.append(f"a message index before any chunk, before byte {stream.tell()}: "
                                      "the file is damaged there")
                    break
                if pending is not None:
                    pending[1].append(record)
                continue
            chunked = chunked or isinstance(record, Chunk)
            if not self.data_end and not (isinstance(record, _DATA_RECORDS)
                                          or (isinstance(record, _LOOSE_RECORDS) and not chunked)):
                self.notes.append(f"unexpected {type(record).__name__} record in the data section before byte "
                                  f"{stream.tell()}: the file is damaged there")
                break
            if isinstance(record, Chunk):
                if self.data_end:  # no chunk follows the end of the data section: that "end" was damage
                    self.notes.append(f"a chunk after the end of the data section, before byte {stream.tell()}: "
                                      "the file is damaged there")
                    break
                try:
                    _check_chunk(record)
                except ValueError as exc:
                    self.notes.append(f"damaged chunk ending at byte {stream.tell()}: {exc}"[:300])
                    break
                self.counts.add_bytes(record.uncompressed_size)  # over budget: refused, before allocating
                try:
                    _check_ratio(record, size)
                    ratio_budget -= record.uncompressed_size
                    if ratio_budget < 0:
                        raise ValueError("the chunks expand to more data than a file of this size can hold")
                except ValueError as exc:
                    self.notes.append(f"damaged chunk ending at byte {stream.tell()}: {exc}"[:300])
                    break
                pending = (record, [], stream.tell())
            elif isinstance(record, DataEnd):
                self.data_end = True
            elif isinstance(record, Channel) and not self.data_end:
                self.channels[record.id] = record
            elif isinstance(record, Message) and not self.data_end:
                channel = self.channels.get(record.channel_id)
                if channel is None:
                    self.notes.append(f"bad record: message on unknown channel {record.channel_id}")
                    break
                self._take(channel.topic, channel.message_encoding, record.log_time, record.data)

    def _take(self, topic: str, encoding: str, log_time: int, payload: bytes) -> None:
        """One message outside the arrays (budgeted and size-checked like those in chunks)."""
        self.counts.add(_GROUP.get(topic, "others"), 1)
        self._check_sizes(topic, np.asarray([len(payload)]))
        self.messages.append((self.seq, topic, encoding, int(log_time), payload))
        self.seq += 1
        self._narrow(topic, payload)

    def _narrow(self, topic: str, payload: bytes) -> None:
        """Once the inputs are read, the budget is the one of the match they describe."""
        if topic == S.INPUTS and not self._narrowed:
            self._narrowed = True
            try:
                self.set_budget(_json(payload))
            except (ValueError, UnicodeDecodeError):
                pass

    def _check_sizes(self, topic: str, sizes: np.ndarray) -> None:
        limit = _MAX_PAYLOAD.get(topic, _MAX_PAYLOAD_OTHER)
        if len(sizes) and int(sizes.max()) > limit:
            raise OverBudget(f"a {topic} record of {int(sizes.max()):,} bytes, more than any match writes "
                             f"({limit:,})")

    def _chunk(self, chunk: Chunk, indexes: list[_Index], at: int) -> bool:
        """Take a chunk's messages; False (with a note) if it is damaged."""
        try:
            words = _decompress(chunk)
            data = words.data
            channels = dict(self.channels)
            found = _indexed(words, indexes)
            offs, lengths, chans, times = found if found is not None else _walk(data, channels)
            present, counts = np.unique(chans, return_counts=True)
            unknown = set(present.tolist()) - set(channels)
            if unknown:
                raise ValueError(f"message on unknown channel {min(unknown)}")
            if len(times) and int(times.max()) > _MAX_TIME:
                raise ValueError("a message's log time does not fit a 64-bit signed number")
        except (ValueError, struct.error, EOFError, zstandard.ZstdError, UnicodeDecodeError) as exc:
            self.notes.append(f"damaged chunk ending at byte {at}: {type(exc).__name__}: {exc}"[:300])
            return False
        self.channels = channels
        is_line = None
        groups = {}
        for cid, n in zip(present.tolist(), counts.tolist()):  # only the channels this chunk uses
            topic, encoding = channels[cid].topic, channels[cid].message_encoding
            mine = chans == cid if len(present) > 1 else np.ones(len(chans), bool)
            group = _GROUP.get(topic, "others")
            groups[group] = groups.get(group, 0) + n
            self._check_sizes(topic, lengths[mine] - _MESSAGE_FIXED)
            if self.lazy and topic == S.FOX_LOG and encoding == S.JSON_ENCODING:
                is_line = mine
        for group, n in groups.items():
            self.counts.add(group, n)
        seq0 = self.seq
        self.seq += len(chans)
        if is_line is not None and not self.skip_lines:
            starts = offs[is_line] + 9 + _MESSAGE_FIXED
            ends = offs[is_line] + 9 + lengths[is_line]
            t = times[is_line].astype(np.int64)
            zone, stream, ok = index_chunk_lines(data, starts, ends, t, words)
            self.bad_lines += int(np.count_nonzero(~ok))
            k = self.chunks.add(chunk.data, chunk.compression, chunk.uncompressed_size)
            seqs = seq0 + np.flatnonzero(is_line)
            self.line_parts.append((seqs[ok], t[ok], starts[ok].astype(np.uint32), zone[ok], stream[ok],
                                    np.full(1, k, np.int64)))
        rest = np.flatnonzero(~is_line) if is_line is not None else np.arange(len(chans))
        view = memoryview(data)
        for i, off, length, cid, t_ns in zip(rest.tolist(), offs[rest].tolist(), lengths[rest].tolist(),
                                             chans[rest].tolist(), times[rest].tolist()):
            channel = channels[cid]
            payload = bytes(view[off + 9 + _MESSAGE_FIXED:off + 9 + length])
            self.messages.append((seq0 + i, channel.topic, channel.message_encoding, t_ns, payload))
            if channel.topic == S.INPUTS:
                self._narrow(channel.topic, payload)
        return True

    def set_budget(self, inputs: Any) -> None:
        """Narrow the budget to the match the inputs describe (once they are read)."""
        config = inputs.get("config") if isinstance(inputs, dict) else None
        config = config if isinstance(config, dict) else {}
        duration = config.get("duration", MATCH_SECONDS)
        robots = config.get("robots")
        n = len(robots) if isinstance(robots, list) else len(TEAMS)
        if is_num(duration) and 0 < duration <= MAX_MATCH_SECONDS:
            self.counts.budget = Budget.of(duration, min(n, len(TEAMS)))

    def lines(self, keep) -> LogLines:
        """The printed lines whose seq `keep` accepts, in time order."""
        if not self.line_parts:
            return LogLines.of([])
        kept = []
        for seq, *columns in self.line_parts:
            mask = keep(seq, columns[0])
            kept.append(columns if mask.all() else [column[mask] for column in columns[:-1]] + columns[-1:])
        self.line_parts = []
        columns = [list(column) for column in zip(*kept)]
        del kept
        # Each line's chunk: its part's chunk number, repeated (not stored per line until now).
        counts = [len(t) for t in columns[0]]
        which = np.concatenate(columns.pop())
        parts = [np.repeat(which.astype(np.uint16 if len(self.chunks) <= 1 << 16 else np.int32), counts)]
        for c in range(len(columns)):  # column by column, freeing the pieces as they are joined
            parts.append(np.concatenate(columns[c]))
            columns[c] = None
        chunk, t = parts[0], parts[1]
        if len(t) > 1 and (t[1:] < t[:-1]).any():  # the file holds them in time order; a damaged one may not
            order = np.argsort(t, kind="stable")
            parts = [column[order] for column in parts]
        chunk, t, start, zone, stream = parts
        return LogLines.in_chunks(self.chunks, t, zone, stream, chunk, start)


def _scan(data: bytes, path: str) -> tuple[list, bool, bool, list[str]]:
    """Every message (topic, encoding, log_time, payload) in file order from whole chunks, whether
    the data section ended properly, whether the footer and closing magic were read, and notes."""
    scan = _Scan(bytes(data), path, lazy=False)
    return [m[1:] for m in scan.messages], scan.data_end, scan.whole, scan.notes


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
    if "duration" in config and not (is_num(config["duration"]) and 0 < config["duration"] <= MAX_MATCH_SECONDS):
        raise ValueError(f"config.duration is not a number of seconds in (0, {MAX_MATCH_SECONDS:g}]")


def _hash_cut(messages: list) -> int | None:
    """Where the run of state hashes 1, 2, 3, ... first breaks (a whole second's chunk went
    missing, e.g. its record type was damaged into one that is skipped): the index just after the
    last hash before the gap, or None if they run on without a gap."""
    expected, last = 1, -1
    for k, (_, topic, _, _, payload) in enumerate(messages):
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
    finite = np.isfinite(recs["p"]).all(axis=1) & (np.abs(recs["p"]) < 1e6).all(axis=1)
    if not finite.all():
        notes.append(f"{int((~finite).sum())} pose records hold a position or heading that is no finite "
                     "number in the arena")
        recs, which = recs[finite], which[finite]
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
    """Read a match file; raises MatchFileError if it is not one (or holds no inputs). The file is
    read record by record, never held whole."""
    try:
        with open(path, "rb") as f:
            return read_match_bytes(f, str(path))
    except OSError as exc:
        raise MatchFileError(str(path), f"cannot read: {exc.strerror or exc}") from None


_ESSENTIALS = frozenset({S.INPUTS, S.SOURCE, S.SCENE, S.HASH, S.RESULT, S.FILE})


def read_match_bytes(data, name: str = "<bytes>", *, essentials_only: bool = False) -> MatchLog:
    """read_match for the bytes of a match file (or the file, opened binary); name stands for the
    file in messages.

    essentials_only: decode only the inputs, sources, scene, state hashes and result (what a
    re-simulation needs), leaving poses, logs, events, scores and other channels empty."""
    try:
        scan = _Scan(data if hasattr(data, "fileno") else bytes(data), name, skip_lines=essentials_only)
    except OverBudget as exc:
        raise MatchFileError(name, f"over budget: {exc}") from None
    messages, notes = scan.messages, scan.notes
    truncated = not scan.whole
    keep = lambda seq, t: np.ones(len(seq), bool)  # noqa: E731  (which printed lines stay)
    if truncated and not scan.data_end:
        last_hash = max((k for k, m in enumerate(messages) if m[1] == S.HASH), default=None)
        if last_hash is None:
            # No second was completed: keep only what was known at the start.
            messages = [m for m in messages if m[3] <= 0]
            keep = lambda seq, t: t <= 0  # noqa: E731
        else:
            last = messages[last_hash][0]
            messages = messages[: last_hash + 1]
            keep = lambda seq, t: seq <= last  # noqa: E731

    cut = _hash_cut(messages)
    if cut is not None:
        gap = sum(1 for m in messages[:cut] if m[1] == S.HASH) + 1
        notes.append(f"the records of second {gap} are missing (damaged); read up to the second before")
        before, limit = keep, messages[cut - 1][0] if cut else -1
        keep = lambda seq, t: before(seq, t) & (seq <= limit)  # noqa: E731
        messages = messages[:cut]
        truncated = True
    logs = scan.lines(keep)

    inputs = scene = result = None
    malformed: list[str] = []
    sources: dict[str, str] = {}
    pose_msgs: list[tuple[int, bytes]] = []
    events: list[Event] = []
    scores: list[ScoreSample] = []
    hashes: list[StateHash] = []
    sees: list[SeeRecord] = []
    score_changes: list[ScoreChange] = []
    other: dict[str, list[tuple[int, Any]]] = {}
    files: dict[str, bytes | list[str]] = {}
    python2: set[str] = set()
    bad = scan.bad_lines
    text_lines: list[LogLine] = []  # /log records not in the arrays (a file read without them)
    for _, topic, encoding, t_ns, payload in messages:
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
                text_lines.append(LogLine.from_json(t_ns, obj))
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
    _check_robots(name, inputs, scene)
    n_bodies = len(scene.bodies)
    named = [rec for rec in sees if all(m.get("body") is None or 0 <= m["body"] < n_bodies
                                        for m in (*rec.seen, *rec.rejected))]
    if len(named) != len(sees):
        notes.append(f"{len(sees) - len(named)} see() records name a body the scene does not have; skipped")
        sees = named
    if text_lines:
        logs = LogLines.of(sorted([*logs, *text_lines], key=lambda l: l.t_ns))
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
    complete = scan.whole and result is not None and result.status == Status.COMPLETE
    return MatchLog(path=name, inputs=inputs, sources=sources, scene=scene, pose_times=pose_times,
                    poses=poses, logs=logs, events=events, scores=scores, hashes=hashes, result=result,
                    complete=complete, truncated=truncated, recorded_until=recorded_until, notes=notes,
                    pose_steps=pose_steps, sees=sees, other=other, files=files, score_changes=score_changes,
                    python2=python2)


def _check_robots(name: str, inputs: dict, scene: Scene) -> None:
    """Refuse a file that names more robots than the arena has zones (at most four), or robots
    outside its zones: no match has them, and every part of robocon sizes itself by them."""
    rows = inputs.get("config", {}).get("robots")
    if isinstance(rows, list) and len(rows) > len(TEAMS):
        raise MatchFileError(name, f"its inputs name {len(rows)} robots; an arena has {len(TEAMS)} zones")
    zones = [r.zone for r in scene.robots]
    if len(zones) > len(TEAMS) or len(set(zones)) != len(zones) or not set(zones) <= set(TEAMS):
        raise MatchFileError(name, f"its scene names robots in zones {sorted(zones)[:8]}; an arena has one "
                                   f"robot in each of zones {TEAMS[0]}-{TEAMS[-1]} at most")
    robot_bodies = [b for b in scene.bodies if b.kind == "robot"]
    if len(robot_bodies) > len(TEAMS) or not {b.ident for b in robot_bodies} <= set(TEAMS):
        raise MatchFileError(name, f"its scene has {len(robot_bodies)} robot bodies; an arena has at most "
                                   f"{len(TEAMS)}, one in each zone")
