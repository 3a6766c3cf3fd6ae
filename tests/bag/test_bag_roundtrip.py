"""Bag writer and reader: round trips, rosbag2 compatibility, robustness."""

from __future__ import annotations

import io
import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.duration import Infinite
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hyst_recorder.bag import (BagWriter, TopicInfo, message_definition, qos_dict,
                              read_channel_vectors, read_messages, read_metadata, type_hash)
from hyst_recorder.bag.schemas import SEPARATOR, DefinitionNotFoundError
from hyst_common import topics
from hyst_common.ros_edge import make_vector, qos_profile
from hyst_common.topics import QosSpec

T0 = 1_700_000_000_000_000_000
CHANNELS = ("encoder_position", "coil1_current", "load_cell_force")
BENCH_QOS = qos_profile(QosSpec())
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
SRC = Path(__file__).resolve().parents[2] / "src"


def sensor_values(k: int) -> list[float]:
    return [1e-6 * k, 0.25 * k - 3.0, -k / 7.0]


def write_sensor_bag(bag: Path, n: int, chunk_size: int = 4096) -> BagWriter:
    w = BagWriter(bag, chunk_size=chunk_size, custom_data={"run": "unit"})
    w.open()
    w.add_topic(TopicInfo(topics.SENSORS, topics.JOINT_STATE, BENCH_QOS))
    for k in range(n):
        msg = make_vector(1000 * k, CHANNELS, sensor_values(k))
        w.write(topics.SENSORS, serialize_message(msg), T0 + 10 * k, T0 + 10 * k - 3)
    return w


def diagnostics(k: int) -> DiagnosticArray:
    st = DiagnosticStatus(level=DiagnosticStatus.WARN, name="hyst_plant", message=f"m{k}",
                          hardware_id="hw", values=[KeyValue(key="state", value="running"),
                                                    KeyValue(key="samples", value=str(k))])
    arr = DiagnosticArray(status=[st])
    arr.header.stamp.sec = k
    return arr


def full_joint_state(k: int) -> JointState:
    """A JointState with every array filled (serializes without trailing bytes)."""
    return JointState(name=["a", "b"], position=[k + 0.5, -k], velocity=[1.0, 2.0 * k],
                      effort=[-3.0, 4.0])


def test_joint_state_round_trip(tmp_path):
    w = write_sensor_bag(tmp_path / "run", 300)
    w.finish()
    msgs = list(read_messages(tmp_path / "run"))
    assert len(msgs) == 300
    for k, m in enumerate(msgs):
        assert (m.topic, m.type) == (topics.SENSORS, topics.JOINT_STATE)
        assert (m.log_time_ns, m.publish_time_ns) == (T0 + 10 * k, T0 + 10 * k - 3)
        assert list(m.message.name) == list(CHANNELS)
        assert list(m.message.position) == sensor_values(k)
        assert m.message.header.stamp.nanosec == 1000 * k

    cv = read_channel_vectors(tmp_path / "run", topics.SENSORS)
    assert cv.names == CHANNELS and len(cv) == 300
    assert cv.t_ns.dtype.name == "int64" and cv.t_ns[-1] == 299_000
    assert cv.values.shape == (300, 3)
    assert cv.column("coil1_current")[8] == sensor_values(8)[1]
    assert not cv.values.flags.writeable
    with pytest.raises(KeyError, match="encoder_position"):
        cv.column("nope")


def test_diagnostic_array_round_trip_and_topic_filter(tmp_path):
    with BagWriter(tmp_path / "diag") as w:
        w.add_topic(TopicInfo(topics.DIAGNOSTICS, topics.DIAGNOSTIC_ARRAY, BENCH_QOS))
        w.add_topic(TopicInfo(topics.CLOCK, topics.CLOCK_TYPE, BENCH_QOS))
        for k in range(5):
            w.write(topics.DIAGNOSTICS, serialize_message(diagnostics(k)), T0 + k, T0 + k)
            w.write(topics.CLOCK, serialize_message(Clock()), T0 + k, T0 + k)
    msgs = list(read_messages(tmp_path / "diag", topics=[topics.DIAGNOSTICS]))
    assert [m.message.header.stamp.sec for m in msgs] == list(range(5))
    st = msgs[3].message.status[0]
    assert (st.level, st.name, st.message, st.hardware_id) == (1, "hyst_plant", "m3", "hw")
    assert [(kv.key, kv.value) for kv in st.values] == [("state", "running"), ("samples", "3")]
    assert len(list(read_messages(tmp_path / "diag"))) == 10


def test_rosbags_reads_the_bag_with_equal_values(tmp_path):
    bag = tmp_path / "rb"
    with BagWriter(bag) as w:
        w.add_topic(TopicInfo(topics.SENSORS, topics.JOINT_STATE, BENCH_QOS))
        w.add_topic(TopicInfo(topics.DIAGNOSTICS, topics.DIAGNOSTIC_ARRAY, BENCH_QOS))
        w.add_topic(TopicInfo(topics.TRUTH, topics.JOINT_STATE, BENCH_QOS))
        for k in range(20):
            w.write(topics.SENSORS, serialize_message(full_joint_state(k)), T0 + k, T0 + k)
            w.write(topics.TRUTH, serialize_message(make_vector(k, CHANNELS, sensor_values(k))),
                    T0 + k, T0 + k)
        w.write(topics.DIAGNOSTICS, serialize_message(diagnostics(7)), T0 + 50, T0 + 49)

    with Reader(bag) as r:
        assert r.message_count == 41
        conns = {c.topic: c for c in r.connections}
        assert conns[topics.SENSORS].msgtype == topics.JOINT_STATE
        assert conns[topics.SENSORS].digest == type_hash(topics.JOINT_STATE)
        qos = conns[topics.SENSORS].ext.offered_qos_profiles[0]
        assert qos.depth == 1000 and qos.reliability.name == "RELIABLE"
        seen = {topics.SENSORS: 0, topics.TRUTH: 0, topics.DIAGNOSTICS: 0}
        for conn, t, raw in r.messages():
            if conn.topic == topics.SENSORS:
                k = t - T0
                msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
                ref = full_joint_state(k)
                assert list(msg.name) == ref.name
                for f in ("position", "velocity", "effort"):
                    assert list(getattr(msg, f)) == list(getattr(ref, f))
            elif conn.topic == topics.TRUTH:
                # Fast-CDR pads empty float64 sequences past the message end;
                # rosbags' deserialize_cdr rejects > 3 trailing bytes, so decode
                # with its message-level deserializer (which ignores them)
                msgdef = TYPESTORE.get_msgdef(conn.msgtype)
                msg, _ = msgdef.deserialize_cdr_le(raw[4:], 0, msgdef.cls, TYPESTORE)
                assert list(msg.position) == sensor_values(t - T0)
                assert msg.header.stamp.nanosec == t - T0
            else:
                msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
                st = msg.status[0]
                assert (st.name, st.message, st.values[1].value) == ("hyst_plant", "m7", "7")
            seen[conn.topic] += 1
        assert seen == {topics.SENSORS: 20, topics.TRUTH: 20, topics.DIAGNOSTICS: 1}


class _Unseekable(io.RawIOBase):
    def __init__(self, path: Path) -> None:
        self._f = open(path, "rb")

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False

    def readinto(self, b) -> int:
        return self._f.readinto(b)

    def close(self) -> None:
        self._f.close()
        super().close()


def test_mcap_streaming_reader_on_unseekable_stream(tmp_path):
    w = write_sensor_bag(tmp_path / "s", 50)
    w.finish()
    with _Unseekable(w.mcap_path) as raw:
        reader = make_reader(io.BufferedReader(raw), decoder_factories=[DecoderFactory()])
        assert isinstance(reader, NonSeekingReader)
        got = [(s, c, m, d) for s, c, m, d in reader.iter_decoded_messages(log_time_order=False)]
    assert len(got) == 50
    schema, channel, message, decoded = got[10]
    assert (schema.encoding, schema.name) == ("ros2msg", topics.JOINT_STATE)
    assert channel.message_encoding == "cdr"
    assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
    assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
    assert yaml.safe_load(channel.metadata["offered_qos_profiles"])[0]["depth"] == 1000
    assert message.log_time == T0 + 100 and list(decoded.position) == sensor_values(10)
    with _Unseekable(w.mcap_path) as raw:
        header = NonSeekingReader(io.BufferedReader(raw)).get_header()
    assert header.profile == "ros2" and header.library.startswith("hyst_recorder")


def test_schema_text_holds_the_dependencies():
    text = message_definition(topics.JOINT_STATE)
    assert text.startswith("# This is a message that holds data")
    blocks = text.split(f"\n{SEPARATOR}\n")
    assert [b.splitlines()[0] for b in blocks[1:]] == ["MSG: std_msgs/Header",
                                                       "MSG: builtin_interfaces/Time"]
    assert "float64[] position" in blocks[0] and "uint32 nanosec" in blocks[2]
    diag = message_definition(topics.DIAGNOSTIC_ARRAY)
    heads = [line for line in diag.splitlines() if line.startswith("MSG: ")]
    assert heads == ["MSG: diagnostic_msgs/DiagnosticStatus", "MSG: diagnostic_msgs/KeyValue",
                     "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert message_definition("sensor_msgs/JointState") == text
    assert type_hash(topics.JOINT_STATE) == \
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
    with pytest.raises(DefinitionNotFoundError, match="NoSuchType"):
        message_definition("sensor_msgs/msg/NoSuchType")
    with pytest.raises(ValueError, match="not a message type"):
        message_definition("JointState")
    assert type_hash("sensor_msgs/msg/NoSuchType") == ""


def test_metadata_yaml_has_counts_times_and_topics(tmp_path):
    w = write_sensor_bag(tmp_path / "meta", 40)
    w.add_topic(TopicInfo(topics.COMMAND, topics.JOINT_STATE, BENCH_QOS))
    w.write(topics.COMMAND, serialize_message(JointState()), T0 + 1000, T0 + 999)
    w.set_custom_data("hyst.answer", 42)
    w.finish()
    with open(tmp_path / "meta" / "metadata.yaml") as f:
        info = yaml.safe_load(f)["rosbag2_bagfile_information"]
    assert info == read_metadata(tmp_path / "meta")
    assert (info["version"], info["storage_identifier"], info["ros_distro"]) == (9, "mcap", "jazzy")
    assert info["message_count"] == 41
    assert info["starting_time"] == {"nanoseconds_since_epoch": T0}
    assert info["duration"] == {"nanoseconds": 1000}
    assert info["relative_file_paths"] == ["meta_0.mcap"]
    assert info["files"] == [{"path": "meta_0.mcap",
                              "starting_time": {"nanoseconds_since_epoch": T0},
                              "duration": {"nanoseconds": 1000}, "message_count": 41}]
    assert (info["compression_format"], info["compression_mode"]) == ("", "")
    assert info["custom_data"] == {"run": "unit", "hyst.answer": "42"}
    by_name = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert by_name[topics.SENSORS]["message_count"] == 40
    assert by_name[topics.COMMAND]["message_count"] == 1
    meta = by_name[topics.SENSORS]["topic_metadata"]
    assert (meta["type"], meta["serialization_format"]) == (topics.JOINT_STATE, "cdr")
    assert meta["type_description_hash"] == type_hash(topics.JOINT_STATE)
    assert meta["offered_qos_profiles"][0]["history"] == "keep_last"
    # the same metadata inside the MCAP file, as rosbag2 stores it
    with open(w.mcap_path, "rb") as f:
        records = list(make_reader(f).iter_metadata())
    assert [r.name for r in records] == ["rosbag2"]
    assert yaml.safe_load(records[0].metadata["serialized_metadata"]) == info


def test_finish_is_idempotent_and_closes_the_bag(tmp_path):
    w = write_sensor_bag(tmp_path / "idem", 10)
    w.finish()
    size, meta = w.mcap_path.stat().st_size, w.metadata_path.read_text()
    w.finish()
    assert w.finished and not w.is_open
    assert (w.mcap_path.stat().st_size, w.metadata_path.read_text()) == (size, meta)
    with pytest.raises(RuntimeError, match="finished"):
        w.write(topics.SENSORS, b"\x00\x01\x00\x00", T0, T0)
    unopened = BagWriter(tmp_path / "never")
    unopened.finish()
    assert not (tmp_path / "never").exists()


def test_refuses_an_existing_non_empty_directory(tmp_path):
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "old.txt").write_text("x")
    with pytest.raises(FileExistsError, match="not empty"):
        BagWriter(tmp_path / "busy").open()
    assert sorted(os.listdir(tmp_path / "busy")) == ["old.txt"]
    (tmp_path / "empty").mkdir()
    BagWriter(tmp_path / "empty").open().finish()
    assert (tmp_path / "empty" / "empty_0.mcap").is_file()


def test_metadata_written_when_the_block_raises(tmp_path):
    with pytest.raises(ZeroDivisionError):
        with BagWriter(tmp_path / "boom") as w:
            w.add_topic(TopicInfo(topics.CLOCK, topics.CLOCK_TYPE, BENCH_QOS))
            w.write(topics.CLOCK, serialize_message(Clock()), T0, T0)
            1 / 0
    assert read_metadata(tmp_path / "boom")["message_count"] == 1
    assert len(list(read_messages(tmp_path / "boom"))) == 1


def test_unfinished_writer_leaves_complete_chunks(tmp_path):
    n = 2000
    w = write_sensor_bag(tmp_path / "cut", n, chunk_size=8192)
    # no finish(): the file holds what a killed process leaves behind
    with pytest.warns(RuntimeWarning, match="ends early"):
        msgs = list(read_messages(tmp_path / "cut"))
    k = len(msgs)
    assert 0 < k < n
    per_chunk = 8192 // 100 + 1  # a sensor message serializes to > 100 bytes
    assert n - k <= per_chunk
    assert [m.log_time_ns for m in msgs] == [T0 + 10 * i for i in range(k)]
    assert not w.metadata_path.exists()
    w.finish()
    assert len(list(read_messages(tmp_path / "cut"))) == n


KILLED_WRITER = """
import os, signal, struct, sys
from pathlib import Path
from hyst_recorder.bag.writer import BagWriter, TopicInfo
w = BagWriter(Path(sys.argv[1]), chunk_size=4096)
w.open()
w.add_topic(TopicInfo("/clock", "rosgraph_msgs/msg/Clock", ()))
for k in range(int(sys.argv[2])):
    w.write("/clock", b"\\x00\\x01\\x00\\x00" + struct.pack("<iI", k, 7), k, k)
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_sigkilled_writer_leaves_readable_chunks(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(SRC / "hyst_recorder"), str(SRC / "hyst_common")]))
    proc = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(tmp_path / "k"), "3000"],
                          env=env, capture_output=True, timeout=30)
    assert proc.returncode == -9, proc.stderr.decode()
    with pytest.warns(RuntimeWarning, match="ends early"):
        secs = [m.message.clock.sec for m in read_messages(tmp_path / "k")]
    assert len(secs) > 2000 and secs == list(range(len(secs)))


def test_topic_info_qos_conversion():
    info = TopicInfo(topics.SENSORS, topics.JOINT_STATE,
                     QoSProfile(depth=7, reliability=ReliabilityPolicy.BEST_EFFORT,
                                deadline=Infinite))
    (q,) = yaml.safe_load(info.qos)
    assert (q["history"], q["depth"], q["reliability"]) == ("keep_last", 7, "best_effort")
    assert q["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert TopicInfo("/a", "std_msgs/msg/String", "- depth: 3").qos == "- depth: 3"
    assert yaml.safe_load(TopicInfo("/a", "std_msgs/msg/String").qos) == []
    assert qos_dict({"depth": 1}) == {"depth": 1}
    with pytest.raises(ValueError, match="absolute"):
        TopicInfo("bench/sensors", topics.JOINT_STATE)
    with pytest.raises(ValueError, match="pkg/msg/Type"):
        TopicInfo("/x", "JointState")


def test_topic_registration_rules(tmp_path):
    with BagWriter(tmp_path / "reg") as w:
        info = TopicInfo(topics.SENSORS, topics.JOINT_STATE, BENCH_QOS)
        w.add_topic(info)
        w.add_topic(TopicInfo(topics.SENSORS, topics.JOINT_STATE, BENCH_QOS))
        with pytest.raises(ValueError, match="already"):
            w.add_topic(TopicInfo(topics.SENSORS, topics.CLOCK_TYPE, BENCH_QOS))
        with pytest.raises(KeyError, match="not added"):
            w.write(topics.TRUTH, b"", T0, T0)
        with pytest.raises(RuntimeError, match="already open"):
            w.open()
    assert read_metadata(tmp_path / "reg")["topics_with_message_count"][0]["message_count"] == 0


def test_hand_built_clock_cdr_matches_rclpy():
    """The killed-writer script builds Clock CDR by hand; check that layout."""
    c = Clock()
    c.clock.sec, c.clock.nanosec = 5, 7
    assert b"\x00\x01\x00\x00" + struct.pack("<iI", 5, 7) == bytes(serialize_message(c))
