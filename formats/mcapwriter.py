"""McapWriter: the MCAP file that mcap.writer.Writer writes, byte for byte, for less work a message.

A match has some 16k messages; mcap's Writer spends several microseconds of Python on each (a
dataclass, a BytesIO record builder, two seeks), which is most of what the recording process does
(robocon.recorder). This writer gives the same bytes for the same calls with the settings of
formats.partial.mcap_writer (chunked, zstd, every index, statistics, summary offsets and CRC, no
data-section CRC), but encodes a message record with one struct.pack, and it also takes a run of
message records already encoded (add_message_records), as the simulation streams them
(formats.stream), checking each. It encodes the frequent records itself (messages, chunks,
message indexes); the rare ones (header, schemas, channels, attachments, metadata and the
summary) are encoded by mcap.records. tests/test_mcapwriter.py checks the bytes against mcap's
Writer's for any sequence of calls.
"""

from __future__ import annotations

import struct
import zlib
from typing import BinaryIO

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, ChunkIndex, DataEnd, Footer, Header, Metadata,
                          MetadataIndex, Schema, Statistics, SummaryOffset)

MAGIC = b"\x89MCAP0\r\n"                # the first and last bytes of an MCAP file
# A message record: opcode, length, then channel, sequence, log time, publish time and the data
# (the length counts MESSAGE_FIELDS bytes of fields, then the data).
MESSAGE = int(Opcode.MESSAGE)
MESSAGE_HEAD = struct.Struct("<BQHIQQ")
MESSAGE_FIELDS = MESSAGE_HEAD.size - 9
_PEEK = struct.Struct("<BQHIQ")                # a record's head up to its log time
_INDEX_HEAD = struct.Struct("<BQHI")           # a message index: opcode, length, channel, entry bytes
# A zstd chunk up to its data: opcode, length, start and end time, uncompressed size and CRC,
# the compression's name (length-prefixed) and the data's length.
_CHUNK_HEAD = struct.Struct("<BQQQQII4sQ")
_CHUNK_FIELDS = _CHUNK_HEAD.size - 9


def message_head(channel_id: int, log_time: int, size: int, publish_time: int, sequence: int) -> bytes:
    """The head of the MCAP message record of `size` bytes of data: the writer's (add_message)
    and the stream's (formats.stream), which sends them ready to be added."""
    return MESSAGE_HEAD.pack(MESSAGE, MESSAGE_FIELDS + size, channel_id, sequence, log_time, publish_time)


def _record(record) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


class McapWriter:
    """mcap.writer.Writer(stream, chunk_size, CompressionType.ZSTD, IndexType.ALL), the same bytes.

    Schemas and channels are written into the chunk being built, as mcap's Writer does; a chunk
    ends after the call that takes it past `chunk_size` bytes, at flush() and at finish(), and
    only if it holds a message; attachments and metadata go to the file at once."""

    def __init__(self, stream: BinaryIO, chunk_size: int = 1024 * 1024):
        self._stream = stream
        self._chunk_size = chunk_size
        self._schemas: list[Schema] = []
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}       # messages per channel, in the order of their first
        self._messages = 0
        self._start_time = self._end_time = 0
        self._chunks = 0
        self._compress = zstandard.ZstdCompressor(level=3).compress   # what zstandard.compress() does
        self._reset_chunk()

    def _reset_chunk(self) -> None:
        self._parts: list = []                  # the chunk's records, in order
        self._size = 0                          # their bytes
        self._index: dict[int, list[int]] = {}  # channel -> [log time, offset in the chunk, ...]
        self._in_chunk = 0                      # messages in the chunk

    # -- the Writer interface ---------------------------------------------------------------------

    def start(self, profile: str = "", library: str = "") -> None:
        """The magic and the header (mcap's Writer names itself as the library by default; the
        match file names robocon: formats.schema.LIBRARY)."""
        self._stream.write(MAGIC)
        self._stream.write(_record(Header(profile, library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        record = _record(schema)
        self._schemas.append(schema)
        self._add_to_chunk(record)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata=None) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata={} if metadata is None else metadata)
        record = _record(channel)
        self._channels[channel.id] = channel
        self._add_to_chunk(record)
        return channel.id

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0) -> None:
        head = message_head(channel_id, log_time, len(data), publish_time, sequence)
        entries = self._index.get(channel_id)
        if entries is None:
            entries = self._index[channel_id] = []
        entries += (log_time, self._size)
        self._parts += (head, data)
        self._size += len(head) + len(data)
        self._in_chunk += 1
        if self._size > self._chunk_size:
            self._finish_chunk()

    def add_message_records(self, records) -> None:
        """Add MCAP message records, back to back, as the add_message calls that encode them
        would. ValueError at the first that is cut short, is not a message record or is on a
        channel never registered (the ones before it are added)."""
        view = memoryview(records).cast("B")
        at, end = 0, len(view)
        while at < end:
            at = self._add_records(view, at, end)
            if self._size > self._chunk_size:
                self._finish_chunk()

    def _add_records(self, view: memoryview, at: int, end: int) -> int:
        """Add the records from `at` to the chunk, up to `end` or the first that takes the chunk
        past its size; where they end."""
        start, base, index, channels = at, self._size - at, self._index, self._channels
        room, added, peek = self._chunk_size - base, 0, _PEEK.unpack_from
        try:
            while at < end:
                if end - at < MESSAGE_HEAD.size:
                    raise ValueError("a message record is cut short")
                opcode, length, channel, _, log_time = peek(view, at)
                following = at + 9 + length
                if opcode != MESSAGE or length < MESSAGE_FIELDS:
                    raise ValueError("not a message record")
                if following > end:
                    raise ValueError("a message record is cut short")
                entries = index.get(channel)
                if entries is None:
                    if channel not in channels:
                        raise ValueError(f"a message on channel {channel}, which was never registered")
                    entries = index[channel] = []
                entries += (log_time, base + at)
                added += 1
                at = following
                if at > room:
                    break
        finally:
            if at > start:
                self._parts.append(bytes(view[start:at]))
                self._size = base + at
                self._in_chunk += added
        return at

    def add_attachment(self, create_time: int, log_time: int, name: str, media_type: str, data: bytes) -> None:
        attachment = Attachment(create_time=create_time, log_time=log_time, name=name, media_type=media_type,
                                data=data)
        record = _record(attachment)
        offset = self._stream.tell()
        self._stream.write(record)
        self._attachment_indexes.append(AttachmentIndex(
            offset=offset, length=len(record), create_time=create_time, log_time=log_time, data_size=len(data),
            name=name, media_type=media_type))

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        record = _record(Metadata(name=name, metadata=data))
        offset = self._stream.tell()
        self._stream.write(record)
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=len(record), name=name))

    def flush(self) -> None:
        """End the chunk being built (if it holds a message) and flush the stream."""
        self._finish_chunk()
        self._stream.flush()

    def finish(self) -> None:
        """Write the last chunk, the data end, the summary and the footer (the stream stays open)."""
        self._finish_chunk()
        stream = self._stream
        stream.write(_record(DataEnd(0)))
        summary_start = stream.tell()
        statistics = Statistics(
            attachment_count=len(self._attachment_indexes), channel_count=len(self._channels),
            channel_message_counts=self._counts, chunk_count=self._chunks, message_count=self._messages,
            message_end_time=self._end_time, message_start_time=self._start_time,
            metadata_count=len(self._metadata_indexes), schema_count=len(self._schemas))
        groups = [(Opcode.SCHEMA, self._schemas), (Opcode.CHANNEL, self._channels.values()),
                  (Opcode.STATISTICS, [statistics]), (Opcode.CHUNK_INDEX, self._chunk_indexes),
                  (Opcode.ATTACHMENT_INDEX, self._attachment_indexes),
                  (Opcode.METADATA_INDEX, self._metadata_indexes)]
        summary = RecordBuilder()
        offsets = []
        for opcode, records in groups:
            group_start = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + group_start,
                                         group_length=summary.count - group_start))
        offsets_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, offsets_start),
                         zlib.crc32(data))
        stream.write(data)
        stream.write(_record(Footer(summary_start=summary_start, summary_offset_start=offsets_start,
                                    summary_crc=crc)))
        stream.write(MAGIC)

    # -- chunks -----------------------------------------------------------------------------------

    def _add_to_chunk(self, record: bytes) -> None:
        self._parts.append(record)
        self._size += len(record)
        if self._size > self._chunk_size:
            self._finish_chunk()

    def _finish_chunk(self) -> None:
        """Write the chunk being built and its message indexes, if it holds a message."""
        if not self._in_chunk:
            return
        data = b"".join(self._parts)
        index = self._index
        start = min(min(entries[::2]) for entries in index.values())
        end = max(0, *(max(entries[::2]) for entries in index.values()))
        compressed = self._compress(data)
        records = [_CHUNK_HEAD.pack(Opcode.CHUNK, _CHUNK_FIELDS + len(compressed), start, end, len(data),
                                    zlib.crc32(data), 4, b"zstd", len(compressed)), compressed]
        stream = self._stream
        chunk_start = stream.tell()
        indexes_start = chunk_start + _CHUNK_HEAD.size + len(compressed)
        offsets, at = {}, indexes_start
        for channel, entries in index.items():       # the chunk's message indexes follow it
            offsets[channel] = at
            records.append(_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + 8 * len(entries), channel, 8 * len(entries)))
            records.append(struct.pack(f"<{len(entries)}Q", *entries))
            at += 15 + 8 * len(entries)
        stream.write(b"".join(records))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_start,
            chunk_length=indexes_start - chunk_start, message_index_offsets=offsets,
            message_index_length=at - indexes_start, compression="zstd", compressed_size=len(compressed),
            uncompressed_size=len(data)))
        counts = self._counts
        for channel, entries in index.items():
            counts[channel] = counts.get(channel, 0) + len(entries) // 2
        self._start_time = start if not self._messages else min(start, self._start_time)
        self._end_time = max(end, self._end_time)
        self._messages += self._in_chunk
        self._chunks += 1
        self._reset_chunk()
