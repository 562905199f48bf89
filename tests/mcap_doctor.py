"""An MCAP conformance check in Python, after `mcap doctor --strict-message-order`.

The official `mcap` command line is a Rust program that is not cheap to build here, so the tests
check its rules themselves, on the records as they lie in the file (parsed by the `mcap` package,
framed and cross-checked here):

- the header names the library; every schema has a non-zero id and an encoding; channels
  name known schemas, messages known channels;
- messages are in log-time order in the file (strict: a message earlier than any before it is an
  error), and each chunk's message start/end times are those of the messages it holds;
- every chunk is followed by its message indexes: one per channel it holds, listing exactly that
  channel's messages (log time and offset into the decompressed chunk), and none for channels it
  does not hold; chunk CRCs are right;
- a complete file ends with DataEnd, a summary and a Footer: the summary repeats every schema
  and channel the chunks use, its chunk indexes agree with the chunks (offset, length, times,
  compression, sizes, message-index offsets), and its statistics count what the file holds.

`diagnose(data)` returns the errors found (an empty list for a conforming file).
"""

from __future__ import annotations

import io
import zlib
from collections import Counter, defaultdict

import zstandard
from mcap.records import (Attachment, Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message,
                          MessageIndex, Schema, Statistics)
from mcap.stream_reader import StreamReader

MAGIC = b"\x89MCAP0\r\n"
CHUNK, MESSAGE_INDEX = 0x06, 0x07


def frames(data: bytes, start: int, end: int):
    """(offset, opcode, record bytes) of each record framed in data[start:end]."""
    offset = start
    while offset + 9 <= end:
        opcode, length = data[offset], int.from_bytes(data[offset + 1: offset + 9], "little")
        if offset + 9 + length > end:
            raise ValueError(f"record at {offset} runs past the end ({length} bytes)")
        yield offset, opcode, data[offset: offset + 9 + length]
        offset += 9 + length
    if offset != end:
        raise ValueError(f"{end - offset} stray bytes at {offset}")


def whole_records(data: bytes):
    """(offset, opcode, record bytes) of each whole record of a file that may be cut anywhere."""
    offset = len(MAGIC)
    while offset + 9 <= len(data):
        length = int.from_bytes(data[offset + 1: offset + 9], "little")
        if offset + 9 + length > len(data):
            return
        yield offset, data[offset], data[offset: offset + 9 + length]
        offset += 9 + length


def parse(raw: bytes):
    """The mcap record of one framed record."""
    return next(StreamReader(io.BytesIO(raw), skip_magic=True, emit_chunks=True).records)


def diagnose(data: bytes, *, strict_message_order: bool = True, complete: bool = True) -> list[str]:
    """Errors in an MCAP file's bytes. complete=False: a file cut off on purpose (a .partial):
    no DataEnd, summary or footer expected."""
    errors: list[str] = []
    if not data.startswith(MAGIC):
        return ["no MCAP magic at the start"]
    end = len(data) - len(MAGIC) if complete else len(data)
    if complete and not data.endswith(MAGIC):
        errors.append("no MCAP magic at the end")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    summary_schemas, summary_channels = set(), set()
    chunks: dict[int, tuple[int, Chunk, dict[int, list]]] = {}  # offset -> (length, chunk, per-channel)
    chunk_indexes: list[ChunkIndex] = []
    message_index_at: dict[int, int] = {}    # offset of a MessageIndex record -> its channel
    counts: Counter = Counter()
    statistics = footer = None
    latest, attachments = None, 0
    in_summary = saw_data_end = False
    pending: tuple[int, dict[int, list]] | None = None  # the chunk whose message indexes may follow
    seen_indexes: dict[int, MessageIndex] = {}

    def close_chunk():
        nonlocal pending
        if pending is None:
            return
        offset, held = pending
        for channel_id, entries in held.items():
            index = seen_indexes.get(channel_id)
            if index is None:
                errors.append(f"chunk at {offset}: no message index for channel {channel_id}")
            elif sorted(index.records) != sorted(entries) or list(index.records) != sorted(index.records):
                errors.append(f"chunk at {offset}: the message index of channel {channel_id} does not list "
                              "its messages in log-time order")
        for channel_id in set(seen_indexes) - set(held):
            errors.append(f"chunk at {offset}: a message index for channel {channel_id}, which it does not hold")
        pending = None
        seen_indexes.clear()

    def define(record, known: dict, in_summary_ids: set, what: str):
        """A schema or channel record: the first definition counts; the summary's must repeat one."""
        if in_summary:
            in_summary_ids.add(record.id)
            if record.id not in known:
                errors.append(f"{what} {record.id} in the summary is not in the data section")
        known.setdefault(record.id, record)

    def check_schema(record: Schema):
        if record.id == 0:
            errors.append("Schema.ID 0 is reserved")
        if not record.encoding:
            errors.append(f"schema {record.id} has no encoding")
        define(record, schemas, summary_schemas, "schema")

    def check_channel(record: Channel):
        if record.schema_id and record.schema_id not in schemas:
            errors.append(f"channel {record.id} names unknown schema {record.schema_id}")
        define(record, channels, summary_channels, "channel")

    def check_message(record: Message, where: str):
        nonlocal latest
        if record.channel_id not in channels:
            errors.append(f"{where}: a message on unknown channel {record.channel_id}")
        if latest is not None and record.log_time < latest:
            topic = channels[record.channel_id].topic if record.channel_id in channels else "?"
            message = (f"{where}: Message.log_time {record.log_time} on {topic!r} is less than the latest "
                       f"log time {latest}")
            if strict_message_order:
                errors.append(message)
        latest = record.log_time if latest is None else max(latest, record.log_time)
        counts[record.channel_id] += 1

    try:
        for offset, opcode, raw in frames(data, len(MAGIC), end):
            record = parse(raw)
            if not isinstance(record, MessageIndex):
                close_chunk()
            if isinstance(record, Header):
                if not record.library:
                    errors.append("Header.library is empty")
                if record.profile not in ("", "ros1", "ros2"):
                    errors.append(f"Header.profile {record.profile!r} is not a well-known profile")
            elif isinstance(record, Schema):
                check_schema(record)
            elif isinstance(record, Channel):
                check_channel(record)
            elif isinstance(record, Message):
                errors.append(f"a message outside any chunk at {offset}")
                check_message(record, f"byte {offset}")
            elif isinstance(record, Chunk):
                if saw_data_end:
                    errors.append(f"a chunk at {offset}, after DataEnd")
                inner = zstandard.ZstdDecompressor().decompress(
                    record.data, max_output_size=record.uncompressed_size) if record.compression == "zstd" \
                    else record.data
                if record.compression not in ("", "zstd"):
                    errors.append(f"chunk at {offset}: compression {record.compression!r}")
                if len(inner) != record.uncompressed_size:
                    errors.append(f"chunk at {offset}: uncompressed size {len(inner)} != {record.uncompressed_size}")
                if record.uncompressed_crc and zlib.crc32(inner) != record.uncompressed_crc:
                    errors.append(f"chunk at {offset}: CRC mismatch")
                held: dict[int, list] = defaultdict(list)
                times = []
                for inner_offset, _, inner_raw in frames(inner, 0, len(inner)):
                    item = parse(inner_raw)
                    if isinstance(item, Schema):
                        check_schema(item)
                    elif isinstance(item, Channel):
                        check_channel(item)
                    elif isinstance(item, Message):
                        check_message(item, f"chunk at {offset}")
                        held[item.channel_id].append((item.log_time, inner_offset))
                        times.append(item.log_time)
                    else:
                        errors.append(f"chunk at {offset}: illegal {type(item).__name__} record inside")
                if times and (min(times), max(times)) != (record.message_start_time, record.message_end_time):
                    errors.append(f"chunk at {offset}: message start/end times {record.message_start_time}/"
                                  f"{record.message_end_time}, its messages span {min(times)}/{max(times)}")
                chunks[offset] = (len(raw), record, held)
                pending = (offset, held)
            elif isinstance(record, MessageIndex):
                if pending is None:
                    errors.append(f"a message index at {offset} that follows no chunk")
                else:
                    seen_indexes[record.channel_id] = record
                message_index_at[offset] = record.channel_id
            elif isinstance(record, Attachment):
                attachments += 1
            elif isinstance(record, DataEnd):
                saw_data_end = in_summary = True
            elif isinstance(record, ChunkIndex):
                chunk_indexes.append(record)
            elif isinstance(record, Statistics):
                statistics = record
            elif isinstance(record, Footer):
                footer = record
        close_chunk()
    except Exception as exc:  # a record that does not parse: report it like the doctor does
        errors.append(f"failed to read the file: {type(exc).__name__}: {exc}")
        return errors

    used_channels = {c for _, _, held in chunks.values() for c in held}
    if not chunks:
        errors.append("no chunks")
    if not complete:
        return errors
    if not saw_data_end:
        errors.append("no DataEnd record")
    if footer is None:
        errors.append("no Footer record")
    for channel_id in sorted(used_channels - summary_channels):
        errors.append(f"channel {channel_id} is not repeated in the summary")
    for schema_id in sorted({channels[c].schema_id for c in used_channels if c in channels} - summary_schemas - {0}):
        errors.append(f"schema {schema_id} is not repeated in the summary")
    indexed = {index.chunk_start_offset: index for index in chunk_indexes}
    if set(indexed) != set(chunks):
        errors.append(f"chunk indexes name offsets {sorted(set(indexed) ^ set(chunks))} that hold no chunk, "
                      "or chunks have no index")
    for offset, index in indexed.items():
        if offset not in chunks:
            continue
        length, chunk, held = chunks[offset]
        if (index.chunk_length, index.message_start_time, index.message_end_time, index.compression,
                index.compressed_size, index.uncompressed_size) != (
                length, chunk.message_start_time, chunk.message_end_time, chunk.compression,
                len(chunk.data), chunk.uncompressed_size):
            errors.append(f"the chunk index of the chunk at {offset} does not match the chunk")
        if not index.message_index_offsets and held:
            errors.append(f"the chunk index of the chunk at {offset} has no message index offsets")
        for channel_id, at in index.message_index_offsets.items():
            if message_index_at.get(at) != channel_id:
                errors.append(f"the chunk index of the chunk at {offset} points at no message index of "
                              f"channel {channel_id} ({at})")
        if set(index.message_index_offsets) != set(held):
            errors.append(f"the chunk index of the chunk at {offset} lists other channels than it holds")
    if statistics is None:
        errors.append("no Statistics record")
    else:
        if statistics.message_count != sum(counts.values()):
            errors.append(f"statistics count {statistics.message_count} messages, the file holds {sum(counts.values())}")
        if {k: v for k, v in statistics.channel_message_counts.items() if v} != dict(counts):
            errors.append("statistics' per-channel message counts do not match the file")
        if statistics.chunk_count != len(chunks) or statistics.attachment_count != attachments:
            errors.append("statistics' chunk or attachment count does not match the file")
    return errors
