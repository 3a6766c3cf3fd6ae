"""McapFileWriter writes the file the ``mcap`` package's writer writes, byte for byte."""

from __future__ import annotations

import io

import pytest
from mcap.writer import CompressionType, Writer

from hyst_recorder.bag.mcap_file import McapFileWriter

_MCAP_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                     "": CompressionType.NONE}


def _write(writer, n_messages: int) -> None:
    """The same content through either writer: two schemas, three channels, messages."""
    writer.start(profile="ros2", library="test")
    s1 = writer.register_schema(name="a/msg/A", encoding="ros2msg", data=b"float64 x")
    s2 = writer.register_schema(name="b/msg/B", encoding="ros2msg", data=b"int32 y")
    channels = [writer.register_channel(topic=f"/t{k}", message_encoding="cdr",
                                        schema_id=(s1, s2, s1)[k], metadata={"k": str(k)})
                for k in range(3)]
    for i in range(n_messages):
        # out-of-order log times and messages of varying size on varying channels
        t = 1_000_000 + 1000 * i + (500 if i % 7 == 3 else 0)
        writer.add_message(channel_id=channels[i % 3 if i % 11 else 0], log_time=t,
                           data=bytes([i % 251]) * (8 + i % 40), publish_time=t - 5,
                           sequence=i)
    writer.add_metadata("rosbag2", {"serialized_metadata": "x: 1\n"})
    writer.finish()


@pytest.mark.parametrize("compression", ["", "zstd", "lz4"])
@pytest.mark.parametrize("n_messages", [0, 1, 3000])
def test_same_bytes_as_the_mcap_package_writer(compression, n_messages):
    ours, theirs = io.BytesIO(), io.BytesIO()
    _write(McapFileWriter(ours, chunk_size=4096, compression=compression), n_messages)
    _write(Writer(theirs, chunk_size=4096, compression=_MCAP_COMPRESSION[compression]),
           n_messages)
    assert ours.getvalue() == theirs.getvalue()


def test_an_unknown_compression_is_refused():
    with pytest.raises(ValueError, match="compression 'gzip'"):
        McapFileWriter(io.BytesIO(), chunk_size=4096, compression="gzip")
