"""formats.stream: a match file written through frames of writer calls is byte for byte the file
written in process, and frames that do not decode are refused with StreamError, never more."""

import io
import json

from hypothesis import given, settings, strategies as st

from robocon.engine.config import load_match
from robocon.engine.match import run_match
from robocon.formats.stream import StreamError, StreamReplay, StreamWriter
from robocon.formats import schema as S
from robocon.formats.mcapwriter import MESSAGE_HEAD
from robocon.formats.partial import mcap_writer

from conftest import write_match

PROGRAM = """
import time
import robot
R = robot.Robot()
R.motors[1] = 30
for i in range(3):
    print("line", i, "x" * 300)
    R.see()
    time.sleep(0.4)
"""


def _frames(tmp_path, frame_bytes):
    match = load_match(write_match(tmp_path, {"bot.py": PROGRAM}, duration=2))
    frames = []
    run_match(match, "streamed.mcap", mcap=StreamWriter(frames.append, frame_bytes=frame_bytes))
    run_match(match, tmp_path / "direct.mcap")
    return frames, (tmp_path / "direct.mcap").read_bytes()


def _replay(frames):
    out = io.BytesIO()
    replay = StreamReplay(mcap_writer(out))
    calls = [call for frame in frames for call in replay.feed(frame)]
    return out.getvalue(), calls


def test_streamed_writer_calls_give_the_same_bytes(tmp_path):
    for frame_bytes in (1 << 20, 512):     # one frame a second, or many small ones
        frames, direct = _frames(tmp_path / str(frame_bytes), frame_bytes)
        data, calls = _replay(frames)
        assert data == direct
        # A flush after the inputs, one every simulated second, then finish.
        assert calls == ["flush", "flush", "flush", "finish"]
        assert (len(frames) > 20) == (frame_bytes == 512)


def test_nothing_is_written_without_the_stream_saying_so(tmp_path):
    # The simulation side holds no file: the match file exists only where frames are replayed.
    frames, _ = _frames(tmp_path, 1 << 20)
    assert not (tmp_path / "streamed.mcap").exists() and not (tmp_path / "streamed.mcap.partial").exists()


def _refused_or_fine(frames):
    out = io.BytesIO()
    replay = StreamReplay(mcap_writer(out))
    try:
        for frame in frames:
            replay.feed(frame)
    except StreamError:
        pass


@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_mutated_frames_are_refused_cleanly(tmp_path_factory, data):
    frames = _cached_frames(tmp_path_factory)
    i = data.draw(st.integers(0, len(frames) - 1))
    frame = bytearray(frames[i])
    how = data.draw(st.sampled_from(["flip", "cut", "insert"]))
    at = data.draw(st.integers(0, len(frame) - 1))
    if how == "flip":
        frame[at] ^= data.draw(st.integers(1, 255))
    elif how == "cut":
        del frame[at:]
    else:
        frame[at:at] = data.draw(st.binary(min_size=1, max_size=16))
    _refused_or_fine(frames[:i] + [bytes(frame)] + frames[i + 1:])


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_are_refused_cleanly(junk):
    _refused_or_fine([junk])
    _refused_or_fine([b"S" + (2).to_bytes(4, "little") + b"{}" + bytes(4), junk])


def test_what_is_refused(tmp_path_factory):
    frames = _cached_frames(tmp_path_factory)
    start = frames[0]

    def refused(*frames):
        try:
            _replay(list(frames))
        except StreamError as exc:
            return str(exc)
        return None

    assert refused(b"R" + bytes(4)) == "a writer call before start"
    assert refused(b"F") == "a writer call before start"
    message = MESSAGE_HEAD.pack(5, 22, 99, 0, 0, 0)
    assert refused(start, b"R" + len(message).to_bytes(4, "little") + message) == (
        "a message on channel 99, which was never registered")
    assert refused(start, b"R" + (len(message) + 1).to_bytes(4, "little") + message) == (
        "a run of messages is cut short")
    assert refused(start, b"R" + (len(message) - 1).to_bytes(4, "little") + message) == (
        "a message record is cut short")
    assert refused(start, b"Z", b"F") == "a writer call after finish"
    # Ids are the writer's own, in the order registered.
    channels = schemas = len(S.CHANNELS)       # MatchWriter registers a schema for each channel
    assert refused(start, _op(b"C", {"id": 1, "name": "x", "encoding": "y"})) == (
        f"schema 1 registered out of order (the next is {schemas + 1})")
    channel = {"topic": "/x", "message_encoding": "json", "schema_id": 0}
    assert refused(start, _op(b"H", {"id": channels + 2, **channel})) == (
        f"channel {channels + 2} registered out of order (the next is {channels + 1})")
    assert refused(start, _op(b"H", {"id": channels + 1, **channel, "schema_id": schemas + 1})) == (
        f"channel {channels + 1} names schema {schemas + 1}, which was never registered")
    assert refused(start, _op(b"H", {"id": channels + 1, **channel})) is None
    assert refused(start, b"Q") is not None


def _op(code, fields, blob=b""):
    head = json.dumps(fields).encode()
    return code + len(head).to_bytes(4, "little") + head + len(blob).to_bytes(4, "little") + blob


_CACHE = {}


def _cached_frames(factory):
    if "frames" not in _CACHE:
        _CACHE["frames"] = _frames(factory.mktemp("stream"), 4096)[0]
    return _CACHE["frames"]
