"""formats.mcapwriter: for any sequence of writer calls, McapWriter writes exactly the bytes of
mcap's own Writer with the match file's settings: chunk boundaries (a chunk ends after the call
that takes it past chunk_size, and only if it holds a message), schemas and channels inside
chunks, attachments and metadata between them, flushes and the summary. A run of message
records (add_message_records) gives what the add_message calls that encode them give, and a
malformed run is refused at its first bad record, with the records before it kept."""

import io

import pytest
from hypothesis import given, settings, strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from robocon.formats.mcapwriter import MESSAGE_HEAD, McapWriter


def _theirs(out, chunk_size):
    return Writer(out, chunk_size=chunk_size, compression=CompressionType.ZSTD, index_types=IndexType.ALL)


def _encoded(channel, log_time, data, publish_time, sequence=0):
    return MESSAGE_HEAD.pack(5, 22 + len(data), channel, sequence, log_time, publish_time) + data


_times = st.integers(0, 2**64 - 1)
_text = st.text(max_size=12)
_data = st.binary(max_size=120)
_message = st.tuples(st.integers(1, 4), _times, _data, _times, st.integers(0, 2**32 - 1))
_call = st.one_of(
    st.tuples(st.just("message"), _message),
    st.tuples(st.just("run"), st.lists(_message, min_size=1, max_size=12)),
    st.tuples(st.just("schema"), st.tuples(_text, _text, _data)),
    st.tuples(st.just("channel"), st.tuples(_text, _text, st.dictionaries(_text, _text, max_size=3))),
    st.tuples(st.just("attachment"), st.tuples(_times, _times, _text, _text, _data)),
    st.tuples(st.just("metadata"), st.tuples(_text, st.dictionaries(_text, _text, max_size=3))),
    st.tuples(st.just("flush"), st.just(())),
)


def _play(calls, chunk_size, ours: bool) -> bytes:
    """The file from `calls` (messages only on channels registered by then), by either writer;
    on mcap's Writer a run is its messages one by one."""
    out = io.BytesIO()
    writer = McapWriter(out, chunk_size=chunk_size) if ours else _theirs(out, chunk_size)
    writer.start(profile="p", library="l")
    schemas = writer.register_schema("s", "jsonschema", b"{}")
    channels = [writer.register_channel("/first", "json", schemas)]
    for kind, args in calls:
        if kind == "message":
            channel, *rest = args
            writer.add_message(channels[channel % len(channels)], *rest)
        elif kind == "run":
            run = [(channels[m[0] % len(channels)], *m[1:]) for m in args]
            if ours:
                writer.add_message_records(b"".join(_encoded(*m) for m in run))
            else:
                for m in run:
                    writer.add_message(*m)
        elif kind == "schema":
            schemas = writer.register_schema(*args)
        elif kind == "channel":
            topic, encoding, metadata = args
            channels.append(writer.register_channel(topic, encoding, schemas, metadata))
        elif kind == "attachment":
            writer.add_attachment(*args)
        elif kind == "metadata":
            writer.add_metadata(*args)
        else:
            writer.flush()
    writer.finish()
    return out.getvalue()


@settings(max_examples=300, deadline=None)
@given(calls=st.lists(_call, max_size=40), chunk_size=st.sampled_from([0, 1, 60, 200, 700, 1 << 20]))
def test_the_same_bytes_as_mcaps_writer(calls, chunk_size):
    ours = _play(calls, chunk_size, True)
    assert ours == _play(calls, chunk_size, False)
    assert sum(1 for _ in make_reader(io.BytesIO(ours)).iter_messages()) == sum(
        1 if kind == "message" else len(args) for kind, args in calls if kind in ("message", "run"))


def test_a_chunk_ends_after_the_message_that_takes_it_past_its_size():
    # 31 bytes a record with empty data: the schema (24 B) and channel (29 B) records open the
    # chunk, then messages; with chunk_size exactly at a message's end, that message stays and
    # the next one ends the chunk.
    one = [("message", (1, t, b"", t, 0)) for t in range(4)]
    run = [("run", [(1, t, b"", t, 0) for t in range(4)])]
    for size in range(40, 200):
        assert _play(one, size, True) == _play(one, size, False) == _play(run, size, False)
        assert _play(run, size, True) == _play(run, size, False)


def test_an_empty_file_and_schemas_only():
    assert _play([], 1 << 20, True) == _play([], 1 << 20, False)
    calls = [("schema", ("a", "b", b"x" * 100)), ("flush", ()), ("channel", ("/t", "json", {}))]
    assert _play(calls, 10, True) == _play(calls, 10, False)


def test_a_malformed_run_is_refused_at_its_first_bad_record():
    good = _encoded(1, 5, b"ok", 5)

    def refused(run):
        out = io.BytesIO()
        writer = McapWriter(out)
        writer.start()
        writer.register_channel("/t", "json", 0)
        with pytest.raises(ValueError) as caught:
            writer.add_message_records(run)
        writer.finish()
        kept = [m.data for _, _, m in make_reader(io.BytesIO(out.getvalue())).iter_messages()]
        return str(caught.value), kept

    assert refused(good + good[:-1]) == ("a message record is cut short", [b"ok"])
    assert refused(good + good[:20]) == ("a message record is cut short", [b"ok"])
    assert refused(good + b"\x06" + good[1:]) == ("not a message record", [b"ok"])
    short = MESSAGE_HEAD.pack(5, 21, 1, 0, 0, 0)
    assert refused(good + short + good) == ("not a message record", [b"ok"])
    assert refused(good + _encoded(2, 5, b"no", 5)) == (
        "a message on channel 2, which was never registered", [b"ok"])
