"""Fuzzing the match-file reader with hostile input (property-based, hypothesis).

The contract (SPEC 7-8, issue 5): `read_match` and `summarize` either refuse a file with one
MatchFileError line naming it, or return what is intact, well-formed; never another exception,
never memory out of proportion to the file. `robocon info` on the same bytes exits 0 or 2.
tests/test_formats.py covers truncation of a synthetic file at every offset, random single bit
flips and non-MCAP input; here the base is a real recording (programs, prints, a crash, see()),
and the damage is chosen by hypothesis: cuts with garbage after them, flips inside chunks, valid
MCAP files whose records have the wrong shape, wrong pose payloads and huge declared sizes.
"""

from __future__ import annotations

import json
import math
import struct
import tempfile
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import zstandard
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from hostile import messages
from robocon.cli import cli
from robocon.engine.config import load_match
from robocon.engine.match import run_match
from robocon.formats import schema as S
from robocon.formats.reader import LogLine, MatchFileError, read_match_bytes
from robocon.formats.summary import summarize
from robocon.formats.writer import MatchWriter

NAME = "fuzz.mcap"
PEAK = 8_000_000  # bytes; reading the intact 3 s recording (about 27 kB) peaks near 0.5 MB
FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])

PROGRAMS = {
    "looker.py": """\
import time
import robot
R = robot.Robot()
R.motors[1] = R.motors[2] = 40
for i in range(4):
    print("sees", len(R.see()), "at", i)
    R.servos[1] = 10 * i
    R.gpio[1].mode = robot.OUTPUT
    R.gpio[1].digital = bool(i % 2)
""",
    "crasher.py": "import time, robot\nR = robot.Robot()\ntime.sleep(1.2)\nprint('bye')\n{}['x']\n",
}


class Real:
    """A real 3 s recording (made once): its bytes, its log, its messages in file order and its
    chunks' byte ranges. Not a fixture, so that hypothesis does not print it with every example."""

    _cache = None

    def __init__(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="robocon-fuzz-")
        folder = Path(self.tmp.name)
        for name, text in PROGRAMS.items():
            (folder / name).write_text(text)
        (folder / "match.toml").write_text('duration = 3\n[[robots]]\nprogram = "looker.py"\n'
                                           '[[robots]]\nprogram = "crasher.py"\n')
        path = run_match(load_match(folder / "match.toml"), folder / "real.mcap").path
        self.data = path.read_bytes()
        self.log = read_match_bytes(self.data, NAME)
        assert self.log.complete and self.log.sees and any(e.kind == "crashed" for e in self.log.events)
        self.msgs = messages(self.data)
        with open(path, "rb") as f:
            self.chunks = [(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length)
                           for c in make_reader(f).get_summary().chunk_indexes]

    @classmethod
    def get(cls) -> "Real":
        if cls._cache is None:
            cls._cache = cls()
        return cls._cache



def write(path: Path, msgs) -> bytes:
    """A match file holding exactly `msgs` (topic, t, payload), a chunk per second as recorded."""
    w = MatchWriter(path)
    for topic, t, payload in msgs:
        w.raw(topic, t, payload)
        if topic == S.HASH:
            w.flush()
    return w.finish().read_bytes()


# -- the contract ------------------------------------------------------------------------------------


def _is_int(x):
    return isinstance(x, int) and not isinstance(x, bool)


def check_summary(s: dict) -> None:
    """The JSON summary of SPEC 8, with the types its readers rely on."""
    assert _is_int(s["seed"]) and isinstance(s["duration"], float) and math.isfinite(s["duration"])
    assert set(s["scores"]) == {"0", "1", "2", "3"} and all(_is_int(v) for v in s["scores"].values())
    for item in s["breakdown"]:
        assert item["code"] is None or _is_int(item["code"])
        assert item["team"] is None or _is_int(item["team"])
        assert _is_int(item["points"]) and isinstance(item["for"], str)
    for robot in s["robots"]:
        assert _is_int(robot["zone"]) and robot["status"] in ("running", "finished", "crashed")
        assert robot["program"] is None or isinstance(robot["program"], str)
        err = robot["error"]
        if err is not None:
            assert isinstance(err["type"], str) and isinstance(err["message"], str)
            assert isinstance(err["traceback"], str)
            assert err["file"] is None or isinstance(err["file"], str)
            assert err["line"] is None or _is_int(err["line"])
    if "recorded_until" in s:
        assert isinstance(s["recorded_until"], float) and math.isfinite(s["recorded_until"])
        assert s["recorded_until"] >= 0 and s["complete"] is False
    json.dumps(s, allow_nan=False)


def check_log(log) -> None:
    """Every record the reader returns has its documented shape."""
    n_bodies = len(log.scene.bodies)
    assert log.poses.shape == (len(log.pose_times), n_bodies, 3) and log.poses.dtype == np.float32
    assert len(log.pose_steps) == len(log.pose_times)
    assert isinstance(log.inputs, dict)
    for line in log.logs:
        assert isinstance(line, LogLine) and _is_int(line.zone) and isinstance(line.text, str)
        assert line.stream in ("stdout", "stderr", "traceback")
        assert line.file is None or isinstance(line.file, str)
        assert line.line is None or _is_int(line.line)
    for e in log.events:
        assert (e.zone is None or _is_int(e.zone)) and isinstance(e.kind, str) and isinstance(e.data, dict)
    for t, scores in log.scores:
        assert all(_is_int(k) and _is_int(v) for k, v in scores.items())
    for t, second, digest in log.hashes:
        assert _is_int(second) and isinstance(digest, str)
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in log.sources.items())
    assert isinstance(log.recorded_until, float) and math.isfinite(log.recorded_until)
    assert all(isinstance(n, str) and "\n" not in n for n in log.notes)


def open_or_refuse(data: bytes, memory: int | None = None):
    """The reader's contract on `data`: a one-line refusal (None) or a well-formed log; with
    `memory`, reading and summarising may allocate at most that many bytes at their peak."""
    if memory is not None:
        tracemalloc.start()
    try:
        log = read_match_bytes(data, NAME)
        summary = summarize(log)
    except MatchFileError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(NAME + ": ")
        return None
    finally:
        if memory is not None:
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            assert peak < memory, peak
    check_log(log)
    check_summary(summary)
    return log


def check_info(tmp_path: Path, data: bytes) -> None:
    """`robocon info` (plain and --json) on `data`: exit 0 or a one-line error with exit 2."""
    path = tmp_path / NAME
    path.write_bytes(data)
    for args in (["info", str(path)], ["info", "--json", str(path)]):
        result = CliRunner().invoke(cli, args)
        assert result.exit_code in (0, 2), result.output
        assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
        if result.exit_code == 0 and "--json" in args:
            check_summary(json.loads(result.output))


def is_prefix(log, full) -> None:
    """What an intact-prefix reading returns is exactly the start of the whole file's records."""
    n = len(log.pose_times)
    assert np.array_equal(log.pose_times, full.pose_times[:n])
    assert np.array_equal(log.poses, full.poses[:n], equal_nan=True)
    for part in ("logs", "events", "scores", "hashes"):
        got, want = getattr(log, part), getattr(full, part)
        assert got == want[: len(got)], part
    assert all(full.sources.get(k) == v for k, v in log.sources.items())
    assert log.inputs == full.inputs and log.scene == full.scene
    if log.result is not None:
        assert log.result == full.result


# -- damaged real files ---------------------------------------------------------------------------


@FUZZ
@given(data=st.data())
def test_cut_with_garbage_after(data):
    real = Real.get()
    raw, full = real.data, real.log
    size = data.draw(st.integers(0, len(raw)), label="cut at")
    tail = data.draw(st.binary(max_size=64), label="garbage after the cut")
    log = open_or_refuse(raw[:size] + tail, memory=PEAK)
    if log is not None:
        is_prefix(log, full)
        if log.truncated and log.result is None:
            assert log.recorded_until == len(log.hashes) and log.notes[0].startswith("truncated after")


@FUZZ
@given(data=st.data())
def test_flips_inside_chunks(data):
    real = Real.get()
    raw, full, chunks = real.data, real.log, real.chunks
    start, end = data.draw(st.sampled_from(chunks), label="chunk")
    flipped = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 4), label="flips")):
        pos = data.draw(st.integers(start, end - 1), label="byte")
        flipped[pos] ^= 1 << data.draw(st.integers(0, 7), label="bit")
    log = open_or_refuse(bytes(flipped), memory=PEAK)
    if log is not None:
        is_prefix(log, full)


@FUZZ
@given(data=st.data())
def test_overwritten_bytes(data):
    real = Real.get()
    raw, full = real.data, real.log
    pos = data.draw(st.integers(0, len(raw) - 1), label="at")
    junk = data.draw(st.binary(min_size=1, max_size=32), label="junk")
    log = open_or_refuse(raw[:pos] + junk + raw[pos + len(junk):], memory=PEAK)
    if log is not None:
        is_prefix(log, full)


def test_damaged_record_type_of_a_chunk():
    # a chunk's opcode damaged into any other record type (known ones parse as something else,
    # unknown ones are skipped by MCAP readers): the file reads up to the second before, no gap
    real = Real.get()
    start, _ = real.chunks[3]  # seconds 2-3 (chunk 0 holds what is written before the match starts)
    assert real.data[start] == 0x06
    for opcode in range(256):
        if opcode == 0x06:
            continue
        data = bytearray(real.data)
        data[start] = opcode
        log = open_or_refuse(bytes(data))
        assert log is not None and log.truncated and log.recorded_until == 2.0, hex(opcode)
        is_prefix(log, real.log)
        assert [h[1] for h in log.hashes] == [1, 2]


KNOWN_BAD = {
    # each of these once made summarize or `robocon info` raise
    "config not an object": (S.INPUTS, lambda o: o.update(config=True)),
    "seed not an integer": (S.INPUTS, lambda o: o.update(seed=None)),
    "duration null": (S.INPUTS, lambda o: o["config"].update(duration=None)),
    "duration NaN": (S.INPUTS, lambda o: o["config"].update(duration=float("nan"))),
    "scene robot not an object": (S.SCENE, lambda o: o.update(robots=[1])),
    "scene robot zone text": (S.SCENE, lambda o: o["robots"][0].update(zone="x")),
    "scene bodies not objects": (S.SCENE, lambda o: o.update(bodies=[None])),
    "event zone a list": (S.EVENTS, lambda o: o.update(zone=[])),
    "crash error not an object": (S.EVENTS, lambda o: o.update(error=7) if o["kind"] == "crashed" else None),
    "crash error without type": (S.EVENTS, lambda o: o["error"].pop("type") if o["kind"] == "crashed" else None),
    "result scores a list": (S.RESULT, lambda o: o.update(scores=[1])),
    "result score key text": (S.RESULT, lambda o: o["scores"].update(x=1)),
    "result robot not an object": (S.RESULT, lambda o: o.update(robots=["x"])),
    "result robot error text": (S.RESULT, lambda o: o["robots"][0].update(error="x")),
    "result breakdown points text": (S.RESULT, lambda o: o.update(breakdown=[{"code": 1, "team": 0,
                                                                             "points": "x", "for": "zone"}])),
    "result recorded_until true": (S.RESULT, lambda o: o.update(recorded_until=True)),
    "result recorded_until infinite": (S.RESULT, lambda o: o.update(recorded_until=float("inf"))),
    "log name a number": (S.FOX_LOG, lambda o: o.update(name=5)),
    "log message an object": (S.FOX_LOG, lambda o: o.update(message={})),
    "hash second text": (S.HASH, lambda o: o.update(second="2")),
}


@pytest.mark.parametrize("case", sorted(KNOWN_BAD))
def test_known_wrong_shapes(case, tmp_path):
    topic, change = KNOWN_BAD[case]
    msgs = Real.get().msgs

    def edit(t, p):
        if t != topic:
            return p
        obj = json.loads(p)
        change(obj)
        return S.dumps(obj)

    raw = write(tmp_path / "bad.mcap", [(t, time, edit(t, p)) for t, time, p in msgs])
    open_or_refuse(raw)
    check_info(tmp_path, raw)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=2048), st.booleans())
def test_random_bytes(blob, with_magic):
    data = (b"\x89MCAP0\r\n" + blob) if with_magic else blob
    assert open_or_refuse(data) is None  # no inputs record can be in there


# -- valid MCAP, wrong records ---------------------------------------------------------------------

JSON_TOPICS = [S.INPUTS, S.SOURCE, S.SCENE, S.FOX_LOG, S.EVENTS, S.SCORE, S.HASH, S.RESULT, S.SEE]

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-2**70, 2**70) | st.floats(allow_nan=False) | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12)


# Values that break code expecting another type: wrong scalars, empty and one-item containers,
# numbers JSON can carry but arithmetic dislikes.
tricky = st.sampled_from([None, True, False, 0, -1, 2**70, 1.5, float("inf"), float("nan"), "", "x",
                          [], {}, [None], {"": None}, [[1]], {"zone": []}])


def mutate(draw, value, leaves=None, depth=3):
    """`value` with one place in it (usually deep) replaced by a value drawn from `leaves` (by
    default a tricky or any JSON value), or a key deleted; it goes one level deeper with odds
    depth : 1."""
    leaves = tricky | json_values if leaves is None else leaves
    if isinstance(value, (dict, list)) and value and draw(st.integers(0, depth)) > 0:
        if isinstance(value, dict):
            key = draw(st.sampled_from(sorted(value)))
            out = dict(value)
            if draw(st.integers(0, 5)) == 0:
                del out[key]
            else:
                out[key] = mutate(draw, value[key], leaves, depth)
            return out
        i = draw(st.integers(0, len(value) - 1))
        out = list(value)
        out[i] = mutate(draw, value[i], leaves, depth)
        return out
    return draw(leaves)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_wrong_record_shapes(data, tmp_path_factory):
    msgs = Real.get().msgs
    topic = data.draw(st.sampled_from(JSON_TOPICS), label="topic")
    indices = [i for i, m in enumerate(msgs) if m[0] == topic]
    i = data.draw(st.sampled_from(indices), label="message")
    how = data.draw(st.sampled_from(["mutate", "any json", "bytes"]), label="how")
    if how == "mutate":
        payload = S.dumps(mutate(data.draw, json.loads(msgs[i][2])))
    elif how == "any json":
        payload = S.dumps(data.draw(json_values))
    else:
        payload = data.draw(st.binary(max_size=64))
    changed = list(msgs)
    changed[i] = (topic, msgs[i][1], payload)
    tmp = tmp_path_factory.mktemp("shape")
    raw = write(tmp / "shape.mcap", changed)
    open_or_refuse(raw)
    check_info(tmp, raw)


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_wrong_record_shapes_everywhere(data, tmp_path_factory):
    # every record of one topic replaced at once (e.g. every event with a non-object)
    msgs = Real.get().msgs
    topic = data.draw(st.sampled_from(JSON_TOPICS), label="topic")
    value = data.draw(tricky | json_values, label="value")
    changed = [(t, time, S.dumps(value) if t == topic else p) for t, time, p in msgs]
    tmp = tmp_path_factory.mktemp("shapes")
    raw = write(tmp / "shapes.mcap", changed)
    open_or_refuse(raw)
    check_info(tmp, raw)


pose_payloads = st.one_of(
    st.binary(max_size=64),  # any bytes
    st.builds(lambda step, flags, count, body: struct.pack("<IBH", step, flags, count) + body,
              st.integers(0, 2**32 - 1), st.integers(0, 255), st.integers(0, 2**16 - 1),
              st.binary(max_size=14 * 8)),  # a header whose count may not match
    st.builds(lambda step, recs: S.encode_poses(step, False, np.array(recs, S.POSE_RECORD)),
              st.integers(0, 2**32 - 1),
              st.lists(st.tuples(st.integers(0, 2**16 - 1),
                                 st.tuples(*[st.floats(width=32)] * 3)), max_size=6)),  # any index, NaN, inf
)


@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_wrong_pose_payloads(data, tmp_path_factory):
    real = Real.get()
    full, msgs = real.log, real.msgs
    poses = [i for i, m in enumerate(msgs) if m[0] == S.POSES]
    changed = list(msgs)
    picked = data.draw(st.lists(st.sampled_from(poses), min_size=1, max_size=5, unique=True), label="steps")
    for i in picked:
        changed[i] = (S.POSES, msgs[i][1], data.draw(pose_payloads, label="payload"))
    tmp = tmp_path_factory.mktemp("poses")
    log = open_or_refuse(write(tmp / "poses.mcap", changed))
    assert log is not None and log.complete  # bad pose messages are skipped, the rest is read
    assert len(log.pose_times) <= len(full.pose_times)
    assert log.hashes == full.hashes and log.logs == full.logs and log.result == full.result


# -- huge declared sizes -----------------------------------------------------------------------------


def measured(fn):
    """fn()'s peak traced allocation in bytes (whatever it returns or raises)."""
    tracemalloc.start()
    try:
        fn()
    except MatchFileError:
        pass
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak


def chunk_record(data: bytes, uncompressed_size: int, compression: str = "zstd", crc: int = 0) -> bytes:
    """An MCAP Chunk record around `data`."""
    body = (struct.pack("<QQQI", 0, 0, uncompressed_size, crc) + struct.pack("<I", len(compression))
            + compression.encode() + struct.pack("<Q", len(data)) + data)
    return bytes([0x06]) + struct.pack("<Q", len(body)) + body


def header_record() -> bytes:
    body = struct.pack("<I", 0) + struct.pack("<I", 0)  # empty profile and library
    return bytes([0x01]) + struct.pack("<Q", len(body)) + body


def mcap_message(channel_id: int, t: int, payload: bytes) -> bytes:
    body = struct.pack("<HIQQ", channel_id, 0, t, t) + payload
    return bytes([0x05]) + struct.pack("<Q", len(body)) + body


def inner_records(real_msgs, upto: int) -> bytes:
    """Schema, channel and message records (uncompressed) for the first `upto` real messages."""
    out = b""
    for cid, spec in enumerate(S.CHANNELS, start=1):
        sbody = (struct.pack("<H", cid) + struct.pack("<I", len(spec.schema_name)) + spec.schema_name.encode()
                 + struct.pack("<I", len(spec.schema_encoding)) + spec.schema_encoding.encode()
                 + struct.pack("<I", len(spec.schema_data)) + spec.schema_data)
        out += bytes([0x03]) + struct.pack("<Q", len(sbody)) + sbody
        cbody = (struct.pack("<HH", cid, cid) + struct.pack("<I", len(spec.topic)) + spec.topic.encode()
                 + struct.pack("<I", len(spec.message_encoding)) + spec.message_encoding.encode()
                 + struct.pack("<I", 0))
        out += bytes([0x04]) + struct.pack("<Q", len(cbody)) + cbody
    ids = {spec.topic: cid for cid, spec in enumerate(S.CHANNELS, start=1)}
    for topic, t, payload in real_msgs[:upto]:
        out += mcap_message(ids[topic], t, payload)
    return out


MAGIC = b"\x89MCAP0\r\n"


def test_huge_declared_sizes():
    msgs = Real.get().msgs
    head = MAGIC + header_record()
    inner = inner_records(msgs, 40)
    good = zstandard.ZstdCompressor().compress(inner)
    bomb = zstandard.ZstdCompressor(level=19).compress(b"\0" * (256 << 20))  # 256 MB of zeros, a few KB
    cases = {
        # a chunk declaring an exabyte, around a small frame
        "declared": head + chunk_record(good, 2**60),
        # a zstd frame of 256 MB inside a file of a few KB
        "bomb": head + chunk_record(bomb, 256 << 20),
        # a frame that does not say its size
        "unsized": head + chunk_record(zstandard.ZstdCompressor(write_content_size=False).compress(inner),
                                       len(inner)),
        # an uncompressed chunk declaring more than it holds
        "uncompressed": head + chunk_record(inner, 2**40, compression=""),
        # a message record inside a chunk declaring 2**62 bytes
        "inner length": head + chunk_record(inner[:-40] + bytes([0x05]) + struct.pack("<Q", 2**62),
                                            len(inner) - 31, compression=""),
        # an unknown compression
        "lz5": head + chunk_record(inner, len(inner), compression="lz5"),
    }
    for name, data in cases.items():
        peak = measured(lambda: open_or_refuse(data))
        assert peak < 20_000_000, (name, peak)


def test_chunk_whose_inner_data_is_damaged_keeps_what_came_before():
    real = Real.get()
    full, msgs = real.log, real.msgs
    upto = next(i for i, m in enumerate(msgs) if m[0] == S.HASH) + 1  # through the first second
    first = inner_records(msgs, upto)
    data = (MAGIC + header_record() + chunk_record(zstandard.ZstdCompressor().compress(first), len(first))
            + chunk_record(b"\x28\xb5\x2f\xfd" + b"\xff" * 50, 5000))
    log = open_or_refuse(data)
    assert log is not None and log.truncated and log.recorded_until == 1.0
    is_prefix(log, full)
    assert any("damaged chunk" in n for n in log.notes)


def test_many_chunks_each_within_its_own_limit(monkeypatch):
    # each chunk may expand to a ratio of its own size plus the file's size; a file of many such
    # chunks must still not make the reader hold more than that ratio of the whole file. The ratio
    # is lowered to 8 here so that the file stays small and the overrun shows at once.
    monkeypatch.setattr("robocon.formats.reader._MAX_RATIO", 8)
    topic, encoding = S.POSES.encode(), S.POSES_ENCODING.encode()
    channel = (struct.pack("<HH", 1, 0) + struct.pack("<I", len(topic)) + topic
               + struct.pack("<I", len(encoding)) + encoding + struct.pack("<I", 0))
    inner = bytes([0x04]) + struct.pack("<Q", len(channel)) + channel + mcap_message(1, 0, b"\0" * 30_000)
    frame = zstandard.ZstdCompressor(level=19).compress(inner)
    data = MAGIC + header_record() + b"".join(chunk_record(frame, len(inner)) for _ in range(400))
    assert 30_000 < len(data) < 60_000  # every chunk alone is within 8 x its size + the file size
    peak = measured(lambda: open_or_refuse(data))
    assert peak < 3_000_000, peak  # 400 chunks of 30 kB would be 12 MB


def test_deeply_nested_json(tmp_path):
    msgs = Real.get().msgs
    for topic in (S.INPUTS, S.EVENTS, S.RESULT, S.SEE):
        i = next(i for i, m in enumerate(msgs) if m[0] == topic)
        changed = list(msgs)
        changed[i] = (topic, msgs[i][1], b"[" * 100_000 + b"]" * 100_000)
        raw = write(tmp_path / "deep.mcap", changed)
        log = open_or_refuse(raw)
        assert (log is None) == (topic == S.INPUTS)
        if log is not None:
            assert any("could not be decoded" in n for n in log.notes)
        check_info(tmp_path, raw)


def test_too_many_bodies(tmp_path):
    # a scene of 60,000 bodies and 200 steps would need a dense pose array of 144 MB+; it is
    # refused (no match has more than a few dozen bodies), without building it
    msgs = Real.get().msgs
    scene = json.loads(next(p for t, _, p in msgs if t == S.SCENE))
    body = scene["bodies"][0]
    scene["bodies"] = [body] * 60_000
    changed = [(t, time, S.dumps(scene) if t == S.SCENE else p) for t, time, p in msgs]
    raw = write(tmp_path / "bodies.mcap", changed)
    assert len(raw) < 300_000
    peak = measured(lambda: open_or_refuse(raw))
    assert peak < 60_000_000, peak
    with pytest.raises(MatchFileError, match="bodies|/robocon/scene record of"):
        read_match_bytes(raw, NAME)
