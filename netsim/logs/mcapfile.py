"""A fast MCAP writer for the logger's one shape of file: chunked, zstd,
every index, the summary with repeated schemas and channels, statistics and
summary offsets, summary CRC on, data-section CRC off.

It writes the same bytes as the ``mcap`` package's
``Writer(compression=CompressionType.ZSTD)`` given the same calls (tested in
``tests/test_mcap_log.py``), but a message costs one ``struct.pack`` and two
appends instead of a ``Message`` dataclass and six ``BytesIO`` writes, and a
chunk's message index is packed with one ``struct.pack`` per channel. The rare
records (header, schema, channel, metadata, attachment, chunk, the summary)
are written by the ``mcap`` package's own record classes.

Layout (MCAP spec, https://mcap.dev/spec): a message record is opcode 0x05,
u64 length, u16 channel id, u32 sequence, u64 log time, u64 publish time, the
data; a chunk's records are its uncompressed data, and each channel's message
index (opcode 0x07: u16 channel id, u32 byte length of the u64 (log time,
offset) pairs, the pairs) follows the chunk, offsets counted from the start
of the chunk's uncompressed data.
"""
from __future__ import annotations

import struct
import zlib
from typing import IO, Any

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd,
                          Footer, Header, Metadata, MetadataIndex, Schema, Statistics,
                          SummaryOffset)

MAGIC = b"\x89MCAP0\r\n"
#: Opcode, record length, channel id, sequence, log time, publish time.
_MESSAGE = struct.Struct("<BQHIQQ")
_MESSAGE_INDEX = struct.Struct("<BQHI")


class ChunkWriter:
    """Write an MCAP file to ``stream``; chunks end only at :meth:`flush`
    and :meth:`finish`. The methods mirror ``mcap.writer.Writer``'s."""

    def __init__(self, stream: IO[bytes]) -> None:
        self._stream = stream
        self._chunk = bytearray()             # the uncompressed records of the chunk
        self._index: dict[int, list[int]] = {}   # channel -> [log time, offset, ...]
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}     # channel -> messages (in order of first message)
        self._messages = 0
        self._start_time = 0
        self._end_time = 0
        # one compressor for every chunk: zstandard.compress's bytes, without a
        # new context per chunk
        self._zstd = zstandard.ZstdCompressor()

    def _record(self, record: Any) -> bytes:
        builder = RecordBuilder()
        record.write(builder)
        return builder.end()

    def start(self, profile: str = "", library: str = "") -> None:
        self._stream.write(MAGIC)
        self._stream.write(self._record(Header(profile, library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas.append(schema)
        self._chunk += self._record(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=message_encoding, schema_id=schema_id,
                          metadata=metadata or {})
        self._channels.append(channel)
        self._chunk += self._record(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        offset = self._stream.tell()
        record = self._record(Metadata(name=name, metadata=data))
        self._stream.write(record)
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=len(record), name=name))

    def add_attachment(self, create_time: int, log_time: int, name: str, media_type: str,
                       data: bytes) -> None:
        offset = self._stream.tell()
        record = self._record(Attachment(create_time=create_time, log_time=log_time, name=name,
                                         media_type=media_type, data=data))
        self._stream.write(record)
        self._attachment_indexes.append(AttachmentIndex(
            offset=offset, length=len(record), create_time=create_time, log_time=log_time,
            data_size=len(data), name=name, media_type=media_type))

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        chunk = self._chunk
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index += (log_time, len(chunk))
        chunk += _MESSAGE.pack(Opcode.MESSAGE, 22 + len(data), channel_id, sequence,
                               log_time, publish_time)
        chunk += data

    def _finish_chunk(self) -> None:
        if not self._index:
            return   # (schemas and channels alone stay for the next chunk, as mcap's Writer does)
        data = bytes(self._chunk)
        start = min(min(ix[0::2]) for ix in self._index.values())
        end = max(max(ix[0::2]) for ix in self._index.values())
        n = 0
        for channel_id, ix in self._index.items():
            k = len(ix) // 2
            self._counts[channel_id] = self._counts.get(channel_id, 0) + k
            n += k
        self._start_time = start if self._messages == 0 else min(start, self._start_time)
        self._end_time = max(end, self._end_time)
        self._messages += n
        compressed = self._zstd.compress(data)
        chunk_offset = self._stream.tell()
        record = self._record(Chunk(compression="zstd", data=compressed,
                                    message_start_time=start, message_end_time=end,
                                    uncompressed_crc=zlib.crc32(data),
                                    uncompressed_size=len(data)))
        self._stream.write(record)
        index_start = chunk_offset + len(record)
        offsets: dict[int, int] = {}
        parts = []
        at = index_start
        for channel_id, ix in self._index.items():
            offsets[channel_id] = at
            body = 8 * len(ix)
            part = _MESSAGE_INDEX.pack(Opcode.MESSAGE_INDEX, 6 + body, channel_id, body) + \
                struct.pack(f"<{len(ix)}Q", *ix)
            parts.append(part)
            at += len(part)
        self._stream.write(b"".join(parts))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_offset,
            chunk_length=len(record), message_index_offsets=offsets,
            message_index_length=at - index_start, compression="zstd",
            compressed_size=len(compressed), uncompressed_size=len(data)))
        self._chunk = bytearray()
        self._index = {}

    def flush(self) -> None:
        """Finish the chunk in progress (if it has messages) and flush the stream."""
        self._finish_chunk()
        self._stream.flush()

    def finish(self) -> None:
        """The last chunk, the data end, the summary and the footer (the
        stream stays open)."""
        self._finish_chunk()
        self._stream.write(self._record(DataEnd(0)))
        summary_start = self._stream.tell()
        summary = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: int, records: list) -> None:
            begin = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                         group_length=summary.count - begin))

        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        group(Opcode.STATISTICS, [Statistics(
            attachment_count=len(self._attachment_indexes), channel_count=len(self._channels),
            channel_message_counts=self._counts, chunk_count=len(self._chunk_indexes),
            message_count=self._messages, message_end_time=self._end_time,
            message_start_time=self._start_time, metadata_count=len(self._metadata_indexes),
            schema_count=len(self._schemas))])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, self._attachment_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start),
                         zlib.crc32(data))
        self._stream.write(data)
        self._stream.write(self._record(Footer(summary_start=summary_start,
                                               summary_offset_start=offset_start,
                                               summary_crc=crc)))
        self._stream.write(MAGIC)
