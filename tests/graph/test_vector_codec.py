"""The fixed-layout message codec: the same messages as rclpy's, parsed back exactly."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hyst_common.ros_edge import ClockCodec, VectorCodec, make_vector, vector_stamp_ns

NAMES = [(), ("a",), ("ab", "abc"), ("encoder_position", "accelerometer", "coil1_current",
                                      "coil2_current"), tuple(f"ch{i}" * (i % 4 + 1)
                                                             for i in range(23))]


@pytest.mark.parametrize("names", NAMES)
def test_encoded_message_deserialises_to_the_vector(names):
    codec = VectorCodec(names)
    rng = np.random.default_rng(len(names))
    for t_ns in (0, 500_000, 123_456_789_012):
        values = rng.normal(size=len(names)) * 1e3
        data = codec.encode(t_ns, values)
        assert len(data) == codec.size
        msg = deserialize_message(data, JointState)
        assert list(msg.name) == list(names) and vector_stamp_ns(msg) == t_ns
        assert np.array_equal(np.asarray(msg.position), values)
        assert len(msg.velocity) == 0 and len(msg.effort) == 0 and msg.header.frame_id == ""
        stamp, decoded = codec.decode(data)
        assert stamp == t_ns and decoded.tobytes() == values.tobytes()  # bit for bit


def test_decode_rejects_another_layout_and_reads_rclpy_bytes_or_declines():
    codec = VectorCodec(("amp1_voltage", "amp2_voltage"))
    assert codec.decode(VectorCodec(("amp2_voltage", "amp1_voltage")).encode(5, [1.0, 2.0])) \
        is None
    assert codec.decode(VectorCodec(("amp1_voltage",)).encode(5, [1.0])) is None
    assert codec.decode(b"") is None
    # rclpy's own serialisation of the same vector: either parsed exactly or left to the
    # caller's full deserialisation (rclpy leaves padding bytes undefined)
    got = codec.decode(bytes(serialize_message(make_vector(7, codec.names, [3.0, -4.0]))))
    assert got is None or (got[0] == 7 and got[1].tolist() == [3.0, -4.0])


def test_non_finite_values_travel_unchanged():
    codec = VectorCodec(("x", "y"))
    _, v = codec.decode(codec.encode(1, [np.nan, np.inf]))
    assert np.isnan(v[0]) and v[1] == np.inf


def test_clock_codec():
    m = deserialize_message(ClockCodec().encode(5_000_000_007), Clock)
    assert (m.clock.sec, m.clock.nanosec) == (5, 7)
