"""A fast, streaming walk over the data section of one MCAP file (no seeking).

:class:`McapScan` reads the file front to back, one record at a time, and
yields the raw (still serialized) messages with their channel; it needs
neither the summary section nor the indexes, so it reads a file whose writer
was killed up to its last complete record (:attr:`McapScan.complete` tells).
It is the fast path under :func:`~hyst_bringup.bag.reader.read_channel_vectors`,
:func:`~hyst_bringup.bag.reader.iter_raw_messages`, the bag tools and the
repair: per message it does one ``struct.unpack_from`` and one slice, no
record objects, no CDR decoding. Record layouts are those of the MCAP
specification (https://mcap.dev/spec); schema and channel records, which are
few, are parsed with ``mcap``'s own record classes.
"""

from __future__ import annotations

import io
import struct
from pathlib import Path
from typing import Iterator

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.records import Channel, Header, Schema

#: The 8 magic bytes that open and close an MCAP file.
MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_DATA_END = 0x0F
_OPCODE_LENGTH = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_MESSAGE_HEAD_SIZE = _MESSAGE_HEAD.size
_CHUNK_HEAD = struct.Struct("<QQQII")   # start, end, uncompressed size, crc, compression len


def ends_with_magic(path: Path | str) -> bool:
    """True when the file ends with the closing magic (its writer finished it)."""
    path = Path(path)
    size = path.stat().st_size
    if size < 2 * len(MAGIC):
        return False
    with open(path, "rb") as f:
        f.seek(size - len(MAGIC))
        return f.read() == MAGIC


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame
        return lz4.frame.decompress(data)
    raise McapError(f"unsupported chunk compression {compression!r}")


class McapScan:
    """One streaming pass over an MCAP file.

    Parameters
    ----------
    path : pathlib.Path or str
        The ``.mcap`` file.

    Attributes
    ----------
    header : mcap.records.Header or None
        The file's header record (profile, library), once read.
    schemas : dict of int to mcap.records.Schema
        Schemas seen so far, by id.
    channels : dict of int to mcap.records.Channel
        Channels seen so far, by id.
    complete : bool
        True once the walk reached the data-end record; False while walking
        and when the file ends inside a record (a writer that was killed).
    bytes_read : int
        Offset just past the last complete record read.
    chunks : int
        Chunk records read.
    compressions : set of str
        Chunk compressions seen ("" for uncompressed chunks).
    """

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.header: Header | None = None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.complete = False
        self.bytes_read = 0
        self.chunks = 0
        self.compressions: set[str] = set()
        self._topics: set[str] | None = None
        self._wanted: set[int] | None = None

    def topic_type(self, channel_id: int) -> tuple[str, str]:
        """Topic and message type (schema name) of a channel."""
        ch = self.channels[channel_id]
        schema = self.schemas.get(ch.schema_id)
        return ch.topic, schema.name if schema is not None else ""

    def channel_ids(self, topics: set[str] | None) -> set[int] | None:
        """Ids of the channels seen so far whose topic is in ``topics`` (None: all)."""
        if topics is None:
            return None
        return {i for i, c in self.channels.items() if c.topic in topics}

    def _definition(self, op: int, body: bytes | memoryview) -> None:
        """Keep a schema or channel record (and update the wanted channels)."""
        stream = ReadDataStream(io.BytesIO(bytes(body)))
        if op == OP_SCHEMA:
            s = Schema.read(stream)
            self.schemas[s.id] = s
        else:
            c = Channel.read(stream)
            self.channels[c.id] = c
            self._wanted = self.channel_ids(self._topics)

    def messages(self, topics: set[str] | None = None
                 ) -> Iterator[tuple[int, int, int, int, memoryview]]:
        """Yield ``(channel_id, sequence, log_time_ns, publish_time_ns, data)`` in file order.

        ``data`` is a view into the decompressed chunk (copy it to keep it).
        Only messages of ``topics`` when given. The walk stops quietly at a
        record cut short; check :attr:`complete` afterwards.

        Raises
        ------
        McapError
            When the file does not start with the MCAP magic, or a chunk
            uses an unknown compression.
        """
        with open(self.path, "rb") as f:
            if f.read(len(MAGIC)) != MAGIC:
                raise McapError(f"{self.path} is not an MCAP file (no magic)")
            self.bytes_read = len(MAGIC)
            self._topics = topics
            self._wanted = self.channel_ids(topics)
            while True:
                head = f.read(9)
                if len(head) < 9:
                    return
                op, length = _OPCODE_LENGTH.unpack(head)
                body = f.read(length)
                if len(body) < length:
                    return
                self.bytes_read += 9 + length
                if op == OP_CHUNK:
                    start, end, size, crc, clen = _CHUNK_HEAD.unpack_from(body, 0)
                    p = _CHUNK_HEAD.size
                    compression = body[p:p + clen].decode()
                    p += clen
                    (dlen,) = struct.unpack_from("<Q", body, p)
                    records = _decompress(compression, body[p + 8:p + 8 + dlen], size)
                    self.chunks += 1
                    self.compressions.add(compression)
                    yield from self._walk(records)
                elif op == OP_MESSAGE:
                    ch, seq, log, pub = _MESSAGE_HEAD.unpack_from(body, 0)
                    if self._wanted is None or ch in self._wanted:
                        yield ch, seq, log, pub, memoryview(body)[_MESSAGE_HEAD_SIZE:]
                elif op in (OP_SCHEMA, OP_CHANNEL):
                    self._definition(op, body)
                elif op == OP_HEADER:
                    self.header = Header.read(ReadDataStream(io.BytesIO(body)))
                elif op in (OP_DATA_END, OP_FOOTER):
                    self.complete = True
                    return

    def _walk(self, records: bytes) -> Iterator[tuple[int, int, int, int, memoryview]]:
        view = memoryview(records)
        unpack_head = _OPCODE_LENGTH.unpack_from
        unpack_msg = _MESSAGE_HEAD.unpack_from
        pos, end = 0, len(records)
        while pos + 9 <= end:
            op, length = unpack_head(records, pos)
            body = pos + 9
            pos = body + length
            if op == OP_MESSAGE:
                ch, seq, log, pub = unpack_msg(records, body)
                wanted = self._wanted
                if wanted is None or ch in wanted:
                    yield ch, seq, log, pub, view[body + _MESSAGE_HEAD_SIZE:pos]
            elif op in (OP_SCHEMA, OP_CHANNEL):
                self._definition(op, view[body:pos])
