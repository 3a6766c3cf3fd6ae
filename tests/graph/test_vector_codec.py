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


def test_decode_picks_channels_into_one_new_array():
    codec = VectorCodec(("a", "b", "c"))
    data = codec.encode(9, [1.5, -2.0, 3.25])
    stamp, picked = codec.decode(data, (2, 0))
    assert stamp == 9 and picked.dtype == np.float64 and picked.tolist() == [3.25, 1.5]
    _, again = codec.decode(data, (2, 0))
    assert again is not picked  # a new array per message: a core may keep it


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


@pytest.mark.parametrize("names", NAMES[1:])
def test_the_bag_readers_decoding_is_the_nodes_codec(names):
    """One codec: found from a recorded message, it reads every row as decode() reads each;
    garbage in the padding (Fast CDR leaves it undefined) changes nothing, a changed name
    makes the whole block decline."""
    from hyst_common.joint_state_cdr import decode_uniform_joint_states

    codec = VectorCodec(names, "frame")
    rng = np.random.default_rng(7)
    values = rng.normal(size=(5, len(names)))
    msgs = [bytearray(codec.encode(1000 * k, v)) for k, v in enumerate(values)]
    found = VectorCodec.of_message(bytes(msgs[0]))
    assert found is not None and found.names == tuple(names) and found.frame_id == "frame"
    layout = np.zeros(codec.size, dtype=bool)
    layout[found._layout_columns] = True
    padding = [i for i in range(12, codec.size) if not layout[i]
               and not codec._at <= i < codec._end]
    for m in msgs:
        for i in padding:
            m[i] = 0xA5
    t_ns, got_names, got = decode_uniform_joint_states(bytearray(b"".join(msgs)),
                                                       [len(m) for m in msgs])
    assert got_names == tuple(names) and t_ns.tolist() == [0, 1000, 2000, 3000, 4000]
    assert got.tobytes() == values.tobytes()
    for k, m in enumerate(msgs):
        stamp, one = codec.decode(bytes(m))
        assert stamp == 1000 * k and one.tobytes() == values[k].tobytes()
    other = VectorCodec(("z" * len(names[0]),) + tuple(names[1:]), "frame")
    if other.size == codec.size and other.names != codec.names:
        msgs[3] = bytearray(other.encode(3000, values[3]))
        assert decode_uniform_joint_states(bytearray(b"".join(msgs)),
                                           [len(m) for m in msgs]) is None
        assert codec.decode(bytes(msgs[3])) is None
