"""LogLines: a match's printed lines, indexed by numpy arrays and decoded only when asked for.

Four robots that print as fast as they can fill a match file with four million lines (the print
cap); as Python objects they would take gigabytes and tens of seconds to make. The reader keeps
instead, per line, its time, robot and stream in arrays (what the viewer's indexes need) and where
its record lies in the file's compressed chunks; `lines[i]` decodes that one record (a few
chunks stay decompressed). A record that turns out malformed when decoded is shown as DAMAGED,
with the time, robot and stream the index gave it.

`index_chunk_lines` finds the robot and stream of every line of one decompressed chunk with
numpy, on the canonical JSON the writer writes (sorted keys, no spaces); a line written any other
way is decoded with json to learn them (slower, same result).
"""

from __future__ import annotations

import json
from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import zstandard

from .records import LOG_LEVELS, LogLine, Stream
from .units import NS, TEAMS

STREAMS = (Stream.STDOUT, Stream.STDERR, Stream.TRACEBACK)   # stream codes in LogLines.stream
DAMAGED = "[robocon: this line is damaged in the match file]"
_STREAM_CODE = {LOG_LEVELS[s]: k for k, s in enumerate(STREAMS)}
_CACHED_CHUNKS = 2
_MESSAGE_FIXED = 2 + 4 + 8 + 8  # a message record's channel id, sequence, log time, publish time


class Chunks:
    """The compressed chunks that hold log lines, decompressed on demand (the last few kept)."""

    def __init__(self):
        self._chunks: list[tuple[bytes, str, int]] = []   # (data, compression, uncompressed size)
        self._cache: OrderedDict[int, bytes] = OrderedDict()

    def add(self, data: bytes, compression: str, size: int, decompressed=None) -> int:
        """Keep a chunk; its number. `decompressed` (if at hand) starts the cache."""
        self._chunks.append((data, compression, size))
        k = len(self._chunks) - 1
        if decompressed is not None:
            self._remember(k, decompressed)
        return k

    def __len__(self) -> int:
        return len(self._chunks)

    def _remember(self, k: int, data: bytes) -> None:
        self._cache[k] = data
        self._cache.move_to_end(k)
        while len(self._cache) > _CACHED_CHUNKS:
            self._cache.popitem(last=False)

    def get(self, k: int) -> bytes:
        data = self._cache.get(k)
        if data is None:
            raw, compression, size = self._chunks[k]
            data = zstandard.decompress(raw, max_output_size=size) if compression == "zstd" else raw
            self._remember(k, data)
        else:
            self._cache.move_to_end(k)
        return data


class LogLines(Sequence):
    """The printed lines of a match in time order: arrays t_ns (int64), zone (int8) and stream
    (int8, an index into STREAMS), and each line decoded on demand as a LogLine."""

    def __init__(self, t_ns: np.ndarray, zone: np.ndarray, stream: np.ndarray, fetch: Callable[[int], LogLine]):
        self.t_ns, self.zone, self.stream = t_ns, zone, stream
        self._fetch = fetch

    @classmethod
    def of(cls, lines) -> LogLines:
        """LogLines of LogLine objects at hand (a list, or LogLines already)."""
        if isinstance(lines, LogLines):
            return lines
        lines = list(lines)
        codes = {s: k for k, s in enumerate(STREAMS)}
        return cls(np.asarray([l.t_ns for l in lines], np.int64), np.asarray([l.zone for l in lines], np.int8),
                   np.asarray([codes.get(l.stream, 0) for l in lines], np.int8), lines.__getitem__)

    @classmethod
    def in_chunks(cls, chunks: Chunks, t_ns, zone, stream, chunk, start) -> LogLines:
        """LogLines whose records lie in `chunks`: line i is the payload of the message record
        whose payload starts at byte start[i] of chunk chunk[i] (its length is the record's)."""

        def fetch(i: int) -> LogLine:
            data = chunks.get(int(chunk[i]))
            a = int(start[i])
            t, z, s = int(t_ns[i]), int(zone[i]), STREAMS[int(stream[i])]
            try:
                # The record's length stands 8 + 24 bytes before its payload (a message's fixed fields).
                length = int.from_bytes(data[a - _MESSAGE_FIXED - 8:a - _MESSAGE_FIXED], "little") - _MESSAGE_FIXED
                line = LogLine.from_json(t, json.loads(bytes(data[a:a + length]).decode("utf-8")))
            except (ValueError, KeyError, TypeError, UnicodeDecodeError, RecursionError):
                return LogLine(t, z, s, DAMAGED, None, None)
            return LogLine(t, z, s, line.text, line.file, line.line)

        return cls(t_ns, zone, stream, fetch)

    def __len__(self) -> int:
        return len(self.t_ns)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self._fetch(k) for k in range(*i.indices(len(self)))]
        n = len(self)
        k = int(i) + n if int(i) < 0 else int(i)
        if not 0 <= k < n:
            raise IndexError("log line index out of range")
        return self._fetch(k)

    def __iter__(self):
        return (self._fetch(k) for k in range(len(self)))

    def select(self, which: np.ndarray) -> LogLines:
        """The lines at the (ascending) indices `which`, as LogLines."""
        which = np.asarray(which, np.int64)
        return LogLines(self.t_ns[which], self.zone[which], self.stream[which], lambda k: self._fetch(int(which[k])))

    def __eq__(self, other: Any) -> bool:
        if not isinstance(other, Sequence) or len(other) != len(self):
            return False
        return all(a == b for a, b in zip(self, other))

    __hash__ = None

    def __repr__(self) -> str:
        return f"LogLines({len(self)} lines)"


# -- finding each line's robot and stream in a decompressed chunk ------------------------------------

_POW10 = 10 ** np.arange(1, 20, dtype=np.uint64)


def _digits(x: np.ndarray) -> np.ndarray:
    """How many decimal digits each (unsigned) number has."""
    return 1 + np.searchsorted(_POW10, x, side="right")


class Words:
    """Little-endian unsigned numbers read at any byte offsets of a buffer, many at once (one
    numpy gather for any n)."""

    def __init__(self, data: bytes | None = None, *, size: int = 0, words: np.ndarray | None = None):
        """Words of `data` (copied), or of `words`, a buffer of which the first `size` bytes count
        and that has at least 8 zero bytes beyond them (as `Words.buffer` makes)."""
        if words is None:
            size = len(data)
            words = self.buffer(size)
            words.view(np.uint8)[:size] = np.frombuffer(data, np.uint8)
        self.size, self.words = size, words
        self.bytes = words.view(np.uint8)
        self.data = memoryview(self.bytes)[:size]   # the buffer's bytes, for slicing
        self._views: dict[np.dtype, np.ndarray] = {}

    @staticmethod
    def buffer(size: int) -> np.ndarray:
        """A buffer for `size` bytes and the zeroed padding `at` reads past them."""
        words = np.empty((size + 15) // 8, np.uint64)
        words[size // 8:] = 0
        return words

    def at(self, dtype, offsets: np.ndarray) -> np.ndarray:
        """The numbers of `dtype` ("u1", "<u2", "<u4", "<u8", or a structured dtype of several) at
        `offsets` (within the buffer): one gather from a view of the buffer with a stride of one
        byte (numpy reads unaligned)."""
        offsets = np.asarray(offsets, np.int64)
        dtype = np.dtype(dtype)
        view = self._views.get(dtype)
        if view is None:
            view = np.ndarray((len(self.bytes) - dtype.itemsize + 1,), dtype, buffer=self.words, strides=(1,))
            self._views[dtype] = view
        return view[offsets]

    def match(self, offsets: np.ndarray, pattern: bytes) -> np.ndarray:
        """Whether `pattern` stands at each offset (False where it would not fit)."""
        offsets = np.asarray(offsets, np.int64)
        n = len(pattern)
        ok = (offsets >= 0) & (offsets + n <= self.size)
        if not ok.any():
            return ok
        sel = np.flatnonzero(ok)
        at = offsets[sel]
        good = np.ones(len(sel), bool)
        step = 8 if n >= 8 else 1
        dtype = "<u8" if step == 8 else "u1"
        starts = list(range(0, n - step + 1, step))
        if starts[-1] != n - step:
            starts.append(n - step)  # the last word overlaps the one before
        for k in starts:
            want = np.frombuffer(pattern[k:k + step], dtype)[0]
            good &= self.at(dtype, at + k) == want
        ok[sel] = good
        return ok


def _decode_shape(payload: bytes, t_ns: int) -> tuple[int, int] | None:
    """(zone, stream code) of one log record decoded with json; None if it is malformed."""
    try:
        line = LogLine.from_json(t_ns, json.loads(payload.decode("utf-8")))
    except (ValueError, KeyError, TypeError, UnicodeDecodeError, RecursionError):
        return None
    return line.zone, STREAMS.index(line.stream)


def _word(pattern: bytes) -> np.uint64:
    return np.frombuffer(pattern, "<u8")[0]


_ROBOT = _word(b':"robot\0')          # ..."name":"robotZ, Z masked out
_ROBOT_MASK = np.uint64((1 << 56) - 1)
_AFTER_ZONE = _word(b'","times')
_LEVEL = _word(b'level":\0')           # level":L, L masked out
_LINE = _word(b',"line":')
_TWO_WORDS = np.dtype([("first", "<u8"), ("second", "<u8")])   # 16 bytes read at once


def index_chunk_lines(data: bytes, start: np.ndarray, end: np.ndarray, t_ns: np.ndarray, words: Words | None = None,
                      max_tries: int = 32):
    """(zone int8, stream int8, ok bool) of the log records at data[start:end] (payloads, times
    t_ns): ok False for a record that is not a log line (malformed), to be skipped.

    The canonical record is {"file":F,"level":L,"line":N,"message":M,"name":"robotZ","timestamp":
    {"nsec":A,"sec":B}} with A, B the record's own time: Z is found from the end, L after the file
    name F, tried for the few lengths of F a chunk holds (each learned by decoding one record that
    matches none so far). Keys stand unquoted nowhere else (a quote inside a text is escaped), so
    finding them where they belong is enough; what matches nothing is decoded one by one."""
    n = len(start)
    zone = np.zeros(n, np.int8)
    stream = np.zeros(n, np.int8)
    ok = np.zeros(n, bool)
    if not n:
        return zone, stream, ok
    words = Words(data) if words is None else words
    start, end = start.astype(np.int64), end.astype(np.int64)
    t = t_ns.astype(np.uint64)
    tail = len(b'","timestamp":{"nsec":') + _digits(t % NS) + len(b',"sec":') + _digits(t // NS) + 2
    zpos = end - tail.astype(np.int64) - 1                         # the zone digit
    fast = (zpos - 7 >= start + 8) & (end - start >= 60)
    z = np.where(fast, zpos, start + 8)
    around = words.at(_TWO_WORDS, z - 7)                          # :"robotZ and ","times
    before = around["first"]
    fast &= ((before & _ROBOT_MASK) == _ROBOT) & (around["second"] == _AFTER_ZONE)
    digit = (before >> np.uint64(56)).astype(np.int64) - ord("0")
    fast &= (digit >= 0) & (digit < len(TEAMS))
    todo = fast.copy()                                             # zone known; stream still to find
    pending = [np.flatnonzero(~fast)]                              # decoded one by one
    tried: set[int] = set()
    while todo.any() and len(tried) < max_tries:
        i = int(np.flatnonzero(todo)[0])
        try:
            obj = json.loads(bytes(data[start[i]:end[i]]).decode("utf-8"))
            flen = len(json.dumps(obj["file"])) if isinstance(obj, dict) and isinstance(obj.get("file"), str) else None
        except (ValueError, UnicodeDecodeError, RecursionError):
            flen = None
        todo[i] = False
        if flen is None or flen in tried:
            pending.append(np.array([i]))
            continue
        tried.add(flen)
        todo[i] = True
        rows = np.flatnonzero(todo)
        lpos = start[rows] + 8 + flen                              # ,"level":L,"line":
        fits = lpos + 18 <= end[rows]
        lpos = np.where(fits, lpos, start[rows])
        pair = words.at(_TWO_WORDS, lpos + 2)                      # level":L then ,"line": (only keys)
        level_word = pair["first"]
        match = fits & ((level_word & _ROBOT_MASK) == _LEVEL) & (pair["second"] == _LINE)
        level = (level_word >> np.uint64(56)).astype(np.int64) - ord("0")
        codes = np.full(len(rows), -1, np.int64)
        for lv, code in _STREAM_CODE.items():
            codes[level == lv] = code
        match &= codes >= 0
        hit = rows[match]
        stream[hit] = codes[match]
        zone[hit] = digit[hit]
        ok[hit] = True
        todo[hit] = False
        if todo[i]:  # the record the length came from did not match it: not canonical
            todo[i] = False
            pending.append(np.array([i]))
    pending.append(np.flatnonzero(todo))
    for i in np.concatenate(pending).astype(np.int64).tolist():
        shape = _decode_shape(bytes(data[start[i]:end[i]]), int(t_ns[i]))
        if shape is not None and shape[0] in TEAMS:
            zone[i], stream[i], ok[i] = shape[0], shape[1], True
    return zone, stream, ok
