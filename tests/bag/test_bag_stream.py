"""The fast bag path: streaming scan, vectorised channel vectors, bag info, repair."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from hyst_recorder.bag import BagWriter, TopicInfo, iter_raw_messages, read_channel_vectors
from hyst_recorder.bag.info import metadata_problems, scan_bag
from hyst_common.joint_state_cdr import joint_state_layout
from hyst_recorder.bag.reader import _decode_each, read_metadata
from hyst_recorder.bag.repair import needs_repair, repair_bag
from hyst_recorder.tools import bag_info
from hyst_common import topics
from hyst_common.ros_edge import make_vector

from test_bag_roundtrip import BENCH_QOS, KILLED_WRITER, SRC, T0, write_sensor_bag

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def test_vectorised_read_equals_message_by_message_decoding(tmp_path):
    bag = tmp_path / "fast"
    rng = np.random.default_rng(1)
    values = rng.standard_normal((500, 4))
    values[7, 2] = np.nan
    values[8, 0] = -0.0
    names = ("encoder_position", "accelerometer", "coil1_current", "coil2_current")
    with BagWriter(bag, chunk_size=2048) as w:
        w.add_topic(TopicInfo(topics.SENSORS, topics.JOINT_STATE, BENCH_QOS))
        for k in range(500):
            msg = make_vector(3 * 10**9 + 500_000 * k, names, values[k])
            w.write(topics.SENSORS, serialize_message(msg), T0 + k, T0 + k)
    fast = read_channel_vectors(bag, topics.SENSORS)
    slow = _decode_each(bag, topics.SENSORS)
    assert fast.names == slow.names == names
    np.testing.assert_array_equal(fast.t_ns, slow.t_ns)
    assert fast.t_ns[1] == 3 * 10**9 + 500_000
    # bit for bit, NaN and -0.0 included
    np.testing.assert_array_equal(fast.values.view(np.int64), slow.values.view(np.int64))
    np.testing.assert_array_equal(fast.values.view(np.int64), values.view(np.int64))


def test_layout_parser_and_fallbacks(tmp_path):
    data = bytes(serialize_message(make_vector(5, ("a", "bcd"), [1.0, 2.0], frame_id="xy")))
    names, offset, n, fixed = joint_state_layout(data)
    assert (names, n) == (("a", "bcd"), 2)
    assert np.frombuffer(data, "<f8", 2, offset).tolist() == [1.0, 2.0]
    full = bytes(serialize_message(JointState(name=["a"], position=[1.0], velocity=[2.0])))
    assert joint_state_layout(full) is None
    # frame ids of other lengths, then velocity filled: decoded message by message
    bag = tmp_path / "mixed"
    with BagWriter(bag) as w:
        w.add_topic(TopicInfo(topics.TRUTH, topics.JOINT_STATE, BENCH_QOS))
        for k in range(30):
            msg = make_vector(k, ("a", "b"), [k, -k], frame_id="f" * (k % 3))
            if k == 20:
                msg.velocity = [1.0, 2.0]
            w.write(topics.TRUTH, serialize_message(msg), T0 + k, T0 + k)
    cv = read_channel_vectors(bag, topics.TRUTH)
    assert cv.column("b").tolist() == [-k for k in range(30)]
    with BagWriter(tmp_path / "renamed") as w:
        w.add_topic(TopicInfo(topics.TRUTH, topics.JOINT_STATE, BENCH_QOS))
        for k, names in enumerate((("a", "b"), ("a", "b"), ("a", "c"))):
            w.write(topics.TRUTH, serialize_message(make_vector(k, names, [1.0, 2.0])), k, k)
    # a message of other channels (another publisher's) is left out and counted, not fatal
    with pytest.warns(RuntimeWarning, match="1 message"):
        renamed = read_channel_vectors(tmp_path / "renamed", topics.TRUTH)
    assert (renamed.names, len(renamed), renamed.stray) == (("a", "b"), 2, 1)
    assert renamed.t_ns.tolist() == [0, 1]


def test_raw_messages_are_the_written_bytes(tmp_path):
    written = []
    with BagWriter(tmp_path / "raw", chunk_size=1024) as w:
        w.add_topic(TopicInfo(topics.SENSORS, topics.JOINT_STATE, BENCH_QOS))
        for k in range(120):
            written.append(bytes(serialize_message(make_vector(k, ("a",), [k / 3]))))
            w.write(topics.SENSORS, written[-1], T0 + 10 * k, T0 + 10 * k - 3, sequence=k)
    raw = list(iter_raw_messages(tmp_path / "raw"))
    assert [m.data for m in raw] == written
    assert (raw[5].log_time_ns, raw[5].publish_time_ns, raw[5].sequence, raw[5].topic) == \
        (T0 + 50, T0 + 47, 5, topics.SENSORS)
    assert list(iter_raw_messages(tmp_path / "raw", ["/other"])) == []


def test_metadata_follows_the_jazzy_format(tmp_path):
    w = write_sensor_bag(tmp_path / "meta", 10)
    w.finish()
    info = read_metadata(tmp_path / "meta")
    assert metadata_problems(info) == []
    broken = json.loads(json.dumps(info))
    broken["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"][0][
        "reliability"] = 1  # the version-8 integer form
    del broken["ros_distro"]
    broken["message_count"] = 11
    problems = metadata_problems(broken)
    assert any("reliability" in p for p in problems)
    assert any("ros_distro" in p for p in problems)
    assert any("sum of the topics" in p for p in problems)


def _killed_bag(tmp_path, n=3000):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(SRC / "hyst_recorder"), str(SRC / "hyst_common")]))
    proc = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(tmp_path / "k"), str(n)],
                          env=env, capture_output=True, timeout=30)
    assert proc.returncode == -9, proc.stderr.decode()
    return tmp_path / "k"


def test_bag_info_and_repair_of_a_killed_writer(tmp_path, capsys):
    bag = _killed_bag(tmp_path)
    with pytest.warns(RuntimeWarning, match="ends early"):
        readable = [m.data for m in iter_raw_messages(bag)]
    assert 2000 < len(readable) < 3000
    stats = scan_bag(bag)
    assert not stats.complete and stats.message_count == len(readable)
    assert needs_repair(bag)
    with pytest.raises(Exception):  # a seeking reader refuses the cut file
        with Reader(bag):
            pass
    assert bag_info.main([str(bag)]) == 1
    assert "cut short" in capsys.readouterr().out

    assert bag_info.main([str(bag), "--repair", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["complete"] and out["problems"] == [] and out["message_count"] == len(readable)
    assert (bag / "k_0.mcap.orig").is_file() and not needs_repair(bag)
    info = read_metadata(bag)
    assert info["message_count"] == len(readable) and metadata_problems(info) == []
    assert info["custom_data"]["hyst.repaired_from"] == "k_0.mcap.orig"
    with Reader(bag) as r:  # the independent reader takes the repaired bag, same messages
        assert r.message_count == len(readable)
        got = [raw for _, _, raw in r.messages()]
        (conn,) = r.connections
        assert conn.msgtype == topics.CLOCK_TYPE
        secs = [TYPESTORE.deserialize_cdr(raw, conn.msgtype).clock.sec for raw in got]
    assert got == readable and secs == list(range(len(readable)))
    assert repair_bag(bag).repaired is False  # complete now: nothing to do
    with pytest.raises(FileExistsError, match="earlier repair"):
        repair_bag(bag, force=True)


@pytest.mark.parametrize("cut", ["after_chunk", "inside_message_index"])
def test_repair_of_a_file_cut_between_a_chunk_and_its_indexes(tmp_path, cut):
    """The ``mcap`` writer writes a chunk, then its message indexes: a writer killed
    between the two leaves a complete chunk without (or with part of) its indexes."""
    from mcap.reader import make_reader

    w = write_sensor_bag(tmp_path / "c", 400, chunk_size=4096)
    w.finish()
    with open(w.mcap_path, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    second = chunks[1]
    chunk_end = second.chunk_start_offset + second.chunk_length
    end = chunk_end if cut == "after_chunk" else chunk_end + second.message_index_length // 2
    data = w.mcap_path.read_bytes()[:end]
    w.mcap_path.write_bytes(data)
    w.metadata_path.unlink()
    with pytest.warns(RuntimeWarning, match="ends early"):
        kept = [m.data for m in iter_raw_messages(tmp_path / "c")]
    assert needs_repair(tmp_path / "c") and kept
    report = repair_bag(tmp_path / "c")
    assert report.repaired and report.messages == len(kept)
    assert report.dropped_bytes == end - chunk_end
    with Reader(tmp_path / "c") as r:  # the independent reader takes the repaired bag
        assert [raw for _, _, raw in r.messages()] == kept


def test_bag_info_table_of_a_complete_bag(tmp_path, capsys):
    w = write_sensor_bag(tmp_path / "ok", 50)
    w.finish()
    assert bag_info.main([str(tmp_path / "ok")]) == 0
    text = capsys.readouterr().out
    assert "Messages:          50" in text and "rosbag2 v9 ok" in text
    assert "Topic: /bench/sensors | Type: sensor_msgs/msg/JointState | Count: 50" in text
    assert "reliable, volatile, keep_last 1000" in text
    assert bag_info.main([str(tmp_path / "nope")]) == 2
    meta = yaml.safe_load((tmp_path / "ok" / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"]["message_count"] = 49
    (tmp_path / "ok" / "metadata.yaml").write_text(yaml.safe_dump(meta))
    assert bag_info.main([str(tmp_path / "ok")]) == 1
    assert "metadata.yaml counts 49 messages, the MCAP file holds 50" in capsys.readouterr().out


def test_completeness_of_a_repaired_bag_from_statuses_decoded_once(tmp_path, monkeypatch):
    """A repaired bench bag's counts come from the plant's final status; a caller that
    has the bag's statuses (the run summary) passes them and nothing is decoded again."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from hyst_recorder.bag import completeness, reader
    from hyst_recorder.bag.completeness import bag_completeness

    w = write_sensor_bag(tmp_path / "r", 40)
    w.add_topic(TopicInfo(topics.DIAGNOSTICS, topics.BENCH_TOPICS[topics.DIAGNOSTICS], BENCH_QOS))
    final = DiagnosticStatus(name=topics.PLANT_STATUS, values=[
        KeyValue(key="state", value="finished"), KeyValue(key="samples", value="50"),
        KeyValue(key="commands", value="50")])
    w.write(topics.DIAGNOSTICS, serialize_message(DiagnosticArray(status=[final])), T0, T0)
    w.set_custom_data("hyst.repaired_from", "r_0.mcap.orig")
    w.finish()
    history = reader.status_history(tmp_path / "r")
    assert history == [(topics.PLANT_STATUS, {"state": "finished", "samples": "50",
                                              "commands": "50"})]
    decoded = []
    monkeypatch.setattr(completeness, "status_history",
                        lambda bag: decoded.append(bag) or history)
    given = bag_completeness(tmp_path / "r", history)
    assert not decoded
    assert not given.complete and not given.by_recorder
    assert given.missing[topics.SENSORS] == 10 and given.expected[topics.SENSORS] == 50
    assert bag_completeness(tmp_path / "r") == given and len(decoded) == 1


def test_one_rule_of_complete_for_a_finished_bag():
    """``hyst.complete`` (the recorder) and bag_completeness (the tools) are one rule."""
    from hyst_recorder.bag.completeness import finished_completeness

    expected = {topics.SENSORS: 5}
    assert finished_completeness(topics.STATE_FINISHED, {topics.SENSORS: 0}, expected).complete
    assert finished_completeness(topics.STATE_FOREIGN, {}, expected).complete
    for end_state in (None, "interrupted", topics.STATE_RECORDER_TIMEOUT):
        c = finished_completeness(end_state, {}, expected)
        assert not c.complete and c.reason and c.by_recorder
    c = finished_completeness(topics.STATE_FINISHED, {topics.SENSORS: 2, topics.TRUTH: 0},
                              expected)
    assert not c.complete and c.missing == {topics.SENSORS: 2} and "lacks 2" in c.reason
