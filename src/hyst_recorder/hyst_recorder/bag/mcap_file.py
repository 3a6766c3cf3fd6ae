"""A chunked MCAP writer whose message path costs one ``struct.pack``.

The ``mcap`` package's :class:`mcap.writer.Writer` builds a ``Message``
record object per message and writes its six fields one call at a time;
the recorder writes five messages per bench step, so in a composed graph
that cost a large share of the loop (``make bench`` measures the recorder's
rate: docs/PERFORMANCE.md). :class:`McapFileWriter` writes the same file (the records, chunk
layout, indexes, summary and CRCs of ``mcap.writer.Writer`` with its
defaults: schemas and channels in the chunk that is open when they are
registered, every index type, statistics and summary offsets, chunk CRCs
and no data-section CRC), with the ``mcap`` package's record classes for
every record except messages, which it packs into the open chunk directly.

Lifecycle: ``McapFileWriter(stream, ...)`` -> :meth:`start` ->
:meth:`register_schema` / :meth:`register_channel` / :meth:`add_message`
/ :meth:`add_metadata` ... -> :meth:`finish`, the method names of
``mcap.writer.Writer``. The stream needs ``write`` and ``tell``; each chunk
reaches it, with its message indexes, in one ``write``.
"""

from __future__ import annotations

import struct
import zlib
from typing import Any

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, MessageIndex,
                          Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)
from mcap.writer import MCAP0_MAGIC

#: Message record header: opcode, record length, channel id, sequence, log time, publish time.
_MESSAGE = struct.Struct("<BQHIQQ")
#: Bytes of a message record's fields after its length field, data excluded.
_MESSAGE_FIELDS = 2 + 4 + 8 + 8
#: The footer's opcode, length and two offsets, covered by the summary CRC.
_FOOTER_HEAD = struct.Struct("<BQQQ")


def _compressor(compression: str):
    if compression == "zstd":
        # optional codec: imported only for a chunk compressed with it
        import zstandard
        return zstandard.compress
    if compression == "lz4":
        # optional codec: imported only for a chunk compressed with it
        import lz4.frame
        return lz4.frame.compress
    if compression == "":
        return None
    raise ValueError(f"compression '{compression}' is not one of 'zstd', 'lz4', ''")


class McapFileWriter:
    """Writes one chunked MCAP file.

    Parameters
    ----------
    stream : file-like
        Binary output with ``write`` and ``tell``; not closed by :meth:`finish`.
    chunk_size : int
        A chunk is closed once its uncompressed records exceed this many bytes.
    compression : {"zstd", "lz4", ""}
        Chunk compression.
    """

    def __init__(self, stream: Any, chunk_size: int, compression: str) -> None:
        self._stream = stream
        self._chunk_size = int(chunk_size)
        self._compression = compression
        self._compress = _compressor(compression)
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._channel_counts: dict[int, int] = {}
        self._chunk = bytearray()
        self._index: dict[int, list[tuple[int, int]]] = {}   # channel -> (log time, offset)
        self._chunk_messages = 0
        self._chunk_t0 = self._chunk_t1 = 0

    # -- records ---------------------------------------------------------------
    def start(self, profile: str = "", library: str = "") -> None:
        """Write the magic and the header record."""
        out = RecordBuilder()
        Header(profile, library).write(out)
        self._stream.write(MCAP0_MAGIC + out.end())

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a schema (into the open chunk); returns its id, from 1."""
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas.append(schema)
        self._add_to_chunk(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        """Add a channel (into the open chunk); returns its id, from 1."""
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=message_encoding, schema_id=schema_id,
                          metadata=dict(metadata or {}))
        self._channels.append(channel)
        self._channel_counts[channel.id] = 0
        self._add_to_chunk(channel)
        return channel.id

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        """Append one message to the open chunk (times in ns)."""
        chunk = self._chunk
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index.append((log_time, len(chunk)))
        chunk += _MESSAGE.pack(Opcode.MESSAGE, _MESSAGE_FIELDS + len(data), channel_id,
                               sequence, log_time, publish_time)
        chunk += data
        self._channel_counts[channel_id] += 1
        if self._chunk_messages:
            if log_time < self._chunk_t0:
                self._chunk_t0 = log_time
            elif log_time > self._chunk_t1:
                self._chunk_t1 = log_time
        else:
            self._chunk_t0 = self._chunk_t1 = log_time
        self._chunk_messages += 1
        if len(chunk) > self._chunk_size:
            self._finish_chunk()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a metadata record (outside any chunk) and index it."""
        out = RecordBuilder()
        Metadata(name=name, metadata=data).write(out)
        record = out.end()
        self._metadata_indexes.append(MetadataIndex(offset=self._stream.tell(),
                                                    length=len(record), name=name))
        self._stream.write(record)

    def finish(self) -> None:
        """Close the open chunk; write the data end, summary, summary offsets and footer."""
        self._finish_chunk()
        out = RecordBuilder()
        DataEnd(0).write(out)
        self._stream.write(out.end())
        summary_start = self._stream.tell()
        summary = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: Opcode, records: list) -> None:
            start = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                         group_length=summary.count - start))

        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        chunks = self._chunk_indexes
        group(Opcode.STATISTICS, [Statistics(
            attachment_count=0, channel_count=len(self._channels),
            channel_message_counts={c: n for c, n in self._channel_counts.items() if n},
            chunk_count=len(chunks), message_count=sum(self._channel_counts.values()),
            message_end_time=max((c.message_end_time for c in chunks), default=0),
            message_start_time=min((c.message_start_time for c in chunks), default=0),
            metadata_count=len(self._metadata_indexes), schema_count=len(self._schemas))])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        crc = zlib.crc32(_FOOTER_HEAD.pack(Opcode.FOOTER, 8 + 8 + 4, summary_start, offset_start),
                         zlib.crc32(data))
        out = RecordBuilder()
        Footer(summary_start=summary_start, summary_offset_start=offset_start,
               summary_crc=crc).write(out)
        self._stream.write(data + out.end() + MCAP0_MAGIC)

    # -- chunks ----------------------------------------------------------------
    def _add_to_chunk(self, record: Schema | Channel) -> None:
        out = RecordBuilder()
        record.write(out)
        self._chunk += out.end()
        if len(self._chunk) > self._chunk_size:
            self._finish_chunk()

    def _finish_chunk(self) -> None:
        """Write the open chunk and its message indexes (nothing without a message)."""
        if not self._chunk_messages:
            return
        raw = bytes(self._chunk)
        packed = self._compress(raw) if self._compress else raw
        chunk = Chunk(compression=self._compression, data=packed,
                      message_start_time=self._chunk_t0, message_end_time=self._chunk_t1,
                      uncompressed_crc=zlib.crc32(raw), uncompressed_size=len(raw))
        out = RecordBuilder()
        chunk.write(out)
        chunk_length = out.count
        start = self._stream.tell()
        index_offsets = {}
        for channel_id, entries in self._index.items():
            index_offsets[channel_id] = start + out.count
            MessageIndex(channel_id=channel_id, records=entries).write(out)
        records = out.end()
        self._stream.write(records)   # the chunk and its indexes in one write
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_t0, message_end_time=self._chunk_t1,
            chunk_start_offset=start, chunk_length=chunk_length,
            message_index_offsets=index_offsets,
            message_index_length=len(records) - chunk_length,
            compression=self._compression, compressed_size=len(packed),
            uncompressed_size=len(raw)))
        self._chunk = bytearray()
        self._index = {}
        self._chunk_messages = 0
