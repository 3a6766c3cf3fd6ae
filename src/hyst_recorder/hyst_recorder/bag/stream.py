"""A fast, streaming walk over the data section of one MCAP file (no seeking).

:class:`McapScan` reads the file front to back, one record at a time, and
yields the raw (still serialized) messages with their channel; it needs
neither the summary section nor the indexes, so it reads a file whose writer
was killed up to its last complete record (:attr:`McapScan.complete` tells).
It is the fast path under :func:`~hyst_recorder.bag.reader.read_channel_vectors`,
:func:`~hyst_recorder.bag.reader.iter_raw_messages`, the bag tools and the
repair: per message it does one ``struct.unpack_from`` and one slice, no
record objects, no CDR decoding. Record layouts are those of the MCAP
specification (https://mcap.dev/spec); schema and channel records, which are
few, are parsed with ``mcap``'s own record classes.

A file that is not what it claims raises :class:`BagError` naming the file,
the offset and what is wrong: not a regular file (a FIFO would block the
reader), no magic, a first record that is no header, a record that overruns
its chunk, a chunk whose CRC, compression or sizes do not hold, or that
claims more than :data:`MAX_CHUNK_BYTES` uncompressed. What is read is
bounded by the file: a record longer than the rest of the file is a file cut
short (:attr:`McapScan.complete` stays False), never a read of that length.
"""

from __future__ import annotations

import io
import os
import stat
import struct
import zlib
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
#: Largest uncompressed chunk read [bytes]; the bench writes 1 MiB chunks.
MAX_CHUNK_BYTES = 256 * 1024 * 1024
#: What the ``mcap`` record classes raise on bytes that are not their record.
_RECORD_ERRORS = (McapError, struct.error, UnicodeDecodeError)


class BagError(Exception):
    """A bag, or a file of it, cannot be read as one; the message says which and why.

    The one error type of the bag library for bad input (files, metadata,
    records); the bag tools turn it into one line on stderr and exit code 2.
    """


def regular_file(path: Path | str) -> os.stat_result:
    """``stat`` of ``path``, which must be a regular file (not a FIFO, device or folder).

    Raises
    ------
    BagError
        When ``path`` is missing or not a regular file.
    """
    try:
        st = os.stat(path)
    except OSError as e:
        raise BagError(f"{path}: {e.strerror or e}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = ("a folder" if stat.S_ISDIR(st.st_mode) else
                "a FIFO" if stat.S_ISFIFO(st.st_mode) else "not a regular file")
        raise BagError(f"{path} is {kind}, not a regular file")
    return st


def ends_with_magic(path: Path | str) -> bool:
    """True when the file ends with the closing magic (its writer finished it)."""
    path = Path(path)
    size = regular_file(path).st_size
    if size < 2 * len(MAGIC):
        return False
    with open(path, "rb") as f:
        f.seek(size - len(MAGIC))
        return f.read() == MAGIC


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    """The records of a chunk; raises BagError for data that does not decompress."""
    if compression == "":
        return data
    if compression == "zstd":
        # optional codec: imported only for a chunk compressed with it
        import zstandard
        try:
            out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        except zstandard.ZstdError as e:
            raise BagError(f"zstd: {e}") from None
    elif compression == "lz4":
        # optional codec: imported only for a chunk compressed with it
        import lz4.frame
        try:
            out = lz4.frame.decompress(data)
        except RuntimeError as e:
            raise BagError(f"lz4: {e}") from None
    else:
        raise BagError(f"unsupported chunk compression {compression!r}")
    if len(out) != size:
        raise BagError(f"the chunk decompresses to {len(out)} bytes, not the {size} it states")
    return out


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

    def _known(self, channel_id: int) -> None:
        """Raise BagError for a message on a channel no channel record defined."""
        if channel_id not in self.channels:
            raise BagError(f"a message on channel {channel_id}, which no channel record "
                           "before it defines")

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
        BagError
            When the path is not a regular file, the file does not start
            with the MCAP magic and a header record, or a record does not
            hold (see the module docstring); the message names the offset.
        """
        size = regular_file(self.path).st_size
        with open(self.path, "rb") as f:
            if f.read(len(MAGIC)) != MAGIC:
                raise BagError(f"{self.path} is not an MCAP file (no magic)")
            self.bytes_read = len(MAGIC)
            self._topics = topics
            self._wanted = self.channel_ids(topics)
            while True:
                offset = self.bytes_read
                head = f.read(9)
                if len(head) < 9:
                    return
                op, length = _OPCODE_LENGTH.unpack(head)
                if offset == len(MAGIC) and op != OP_HEADER:
                    raise BagError(f"{self.path} is not an MCAP file (its first record, "
                                   f"opcode {op:#04x}, is not a header)")
                if length > size - offset - 9:
                    return  # longer than the rest of the file: cut short
                body = f.read(length)
                if len(body) < length:
                    return
                self.bytes_read += 9 + length
                try:
                    if op == OP_CHUNK:
                        yield from self._chunk(body)
                    elif op == OP_MESSAGE:
                        ch, seq, log, pub = _MESSAGE_HEAD.unpack_from(body, 0)
                        if self._wanted is None:
                            self._known(ch)
                        if self._wanted is None or ch in self._wanted:
                            yield ch, seq, log, pub, memoryview(body)[_MESSAGE_HEAD_SIZE:]
                    elif op in (OP_SCHEMA, OP_CHANNEL):
                        self._definition(op, body)
                    elif op == OP_HEADER:
                        self.header = Header.read(ReadDataStream(io.BytesIO(body)))
                    elif op in (OP_DATA_END, OP_FOOTER):
                        self.complete = True
                        return
                except BagError as e:
                    raise BagError(f"{self.path}: record at byte {offset}: {e}") from None
                except _RECORD_ERRORS as e:
                    raise BagError(f"{self.path}: record at byte {offset} (opcode {op:#04x}) "
                                   f"does not hold: {e or type(e).__name__}") from None

    def _chunk(self, body: bytes) -> Iterator[tuple[int, int, int, int, memoryview]]:
        """The messages of one chunk record (its sizes, compression and CRC checked)."""
        start, end, size, crc, clen = _CHUNK_HEAD.unpack_from(body, 0)
        p = _CHUNK_HEAD.size
        compression = body[p:p + clen].decode()
        p += clen
        (dlen,) = struct.unpack_from("<Q", body, p)
        if p + 8 + dlen > len(body):
            raise BagError(f"chunk data of {dlen} bytes overruns its record")
        if size > MAX_CHUNK_BYTES:
            raise BagError(f"chunk claims {size} bytes uncompressed, more than the "
                           f"{MAX_CHUNK_BYTES} this reader takes")
        records = _decompress(compression, body[p + 8:p + 8 + dlen], size)
        if crc and zlib.crc32(records) != crc:
            raise BagError("chunk CRC mismatch (the chunk's bytes were changed)")
        self.chunks += 1
        self.compressions.add(compression)
        yield from self._walk(records)

    def _walk(self, records: bytes) -> Iterator[tuple[int, int, int, int, memoryview]]:
        view = memoryview(records)
        unpack_head = _OPCODE_LENGTH.unpack_from
        unpack_msg = _MESSAGE_HEAD.unpack_from
        pos, end = 0, len(records)
        while pos + 9 <= end:
            op, length = unpack_head(records, pos)
            body = pos + 9
            pos = body + length
            if pos > end:
                raise BagError(f"a record of {length} bytes at byte {body - 9} of the chunk "
                               "overruns it")
            if op == OP_MESSAGE:
                ch, seq, log, pub = unpack_msg(records, body)
                wanted = self._wanted
                if wanted is None and ch not in self.channels:
                    self._known(ch)
                if wanted is None or ch in wanted:
                    yield ch, seq, log, pub, view[body + _MESSAGE_HEAD_SIZE:pos]
            elif op in (OP_SCHEMA, OP_CHANNEL):
                self._definition(op, view[body:pos])
