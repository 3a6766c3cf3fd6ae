"""The composed graph's in-process path: LocalTap, spin_some, the recorder's /clock handling."""

from __future__ import annotations

import json

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hyst_experiments import runner as experiment
from hyst_recorder.bag.reader import iter_raw_messages
from hyst_recorder.recorder_node import RecorderNode
from hyst_common import topics
from hyst_common.ros_edge import (ClockCodec, LocalTap, TappedPublisher, VectorCodec,
                                      make_executor, make_vector, qos_profile, spin_some,
                                      tapped)
from hyst_common.topics import QosSpec

pytestmark = pytest.mark.ros


def test_tapped_publisher_feeds_dds_and_the_local_sinks_in_order(graph):
    tap = LocalTap()
    got: list[tuple[bytes, int, int]] = []
    tap.subscribe(topics.SENSORS, lambda data, t_ns, seq: got.append((data, t_ns, seq)))
    node = graph.add(Node("tap_source", context=graph.context))
    sink_node = graph.add(Node("tap_dds_sink", context=graph.context))
    qos = qos_profile(QosSpec())
    pub = tapped(tap, node.create_publisher(JointState, topics.SENSORS, qos))
    assert isinstance(pub, TappedPublisher) and tapped(None, pub) is pub
    dds: list[bytes] = []
    sink_node.create_subscription(JointState, topics.SENSORS, dds.append, qos, raw=True)
    assert pub.get_subscription_count() >= 1          # the local sink counts as matched
    assert graph.spin_until(lambda: pub.get_subscription_count() == 2, 5.0)
    codec = VectorCodec(("a", "b"))
    sent = [codec.encode(k * 1000, [k, -k]) for k in range(5)]
    for data in sent:
        pub.publish(data)
    msg = make_vector(9000, ("a", "b"), [1.5, 2.5])
    pub.publish(msg)                                  # a message object is serialised once
    assert [g[0] for g in got] == sent + [serialize_message(msg)]
    assert [g[2] for g in got] == [1, 2, 3, 4, 5, 6]  # per-topic sequence, as DDS numbers it
    assert all(a[1] <= b[1] for a, b in zip(got, got[1:]))
    assert graph.spin_until(lambda: len(dds) == 6, 5.0)
    assert dds[:5] == sent                            # DDS subscribers get the same bytes
    assert pub.topic_name == topics.SENSORS           # the rest is the rclpy publisher's


@pytest.mark.parametrize("executor", ["single_threaded", "events"])
def test_spin_some_delivers_and_returns(graph, executor):
    ex = make_executor(executor, context=graph.context)
    node = Node("spin_some_node", context=graph.context)
    ex.add_node(node)
    qos = qos_profile(QosSpec())
    got: list[bytes] = []
    node.create_subscription(Clock, topics.CLOCK, got.append, qos, raw=True)
    pub = node.create_publisher(Clock, topics.CLOCK, qos)
    codec = ClockCodec()
    try:
        for _ in range(200):
            if pub.get_subscription_count():
                break
            spin_some(ex, 0.01)
        for k in range(20):
            pub.publish(codec.encode(k))
        for _ in range(200):
            if len(got) == 20:
                break
            spin_some(ex, 0.01)
        assert got == [codec.encode(k) for k in range(20)]
    finally:
        ex.shutdown()
        node.destroy_node()


def test_recorder_under_sim_time_takes_clock_once_and_sets_its_clock(graph, tmp_path):
    tap = LocalTap()
    recorder = graph.add(RecorderNode(tap=tap, context=graph.context, parameter_overrides=[
        Parameter("output_dir", value=str(tmp_path)), Parameter("run_name", value="run"),
        Parameter("use_sim_time", value=True)]))
    # through the tap: no DDS subscription at all (rclpy's time source's one removed too)
    assert recorder.get_subscriptions_info_by_topic(topics.CLOCK) == []
    assert not list(recorder.subscriptions)
    node = graph.add(Node("tap_clock_source", context=graph.context))
    pub = tapped(tap, node.create_publisher(Clock, topics.CLOCK, qos_profile(QosSpec())))
    pub.publish(ClockCodec().encode(1_234_567_891))
    assert recorder.get_clock().now().nanoseconds == 1_234_567_891
    assert recorder.counts[topics.CLOCK] == 1


def test_composed_run_records_through_the_tap_with_publish_times(tmp_path, capsys):
    args = ["latm_sine", "--launch", "composed", "--executor", "events", "--bags-dir",
            str(tmp_path), "--run-name", "run", "--json", "--set", "hyst_plant.duration_s=0.02"]
    assert experiment.main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["state"] == "finished" and summary["steps"] == 200
    msgs = list(iter_raw_messages(tmp_path / "run", [topics.CLOCK, topics.SENSORS,
                                                      topics.COMMAND]))
    by_topic = {t: [m for m in msgs if m.topic == t]
                for t in (topics.CLOCK, topics.SENSORS, topics.COMMAND)}
    assert all(len(v) == 200 for v in by_topic.values())
    for m in by_topic[topics.SENSORS]:
        # logged at the simulated time of its sample (the /clock handed over just before it)
        sec, nanosec = _stamp(m.data)
        assert m.log_time_ns == sec * 10**9 + nanosec
    # publish time: the wall clock when the node published it, not the (simulated) log time
    assert all(m.publish_time_ns > 10**18 for m in msgs)
    assert [m.sequence for m in by_topic[topics.COMMAND]] == list(range(1, 201))


def _stamp(data: bytes) -> tuple[int, int]:
    """``(sec, nanosec)`` of a serialised stamped message (right after the CDR header)."""
    import struct

    return struct.unpack_from("<iI", data, 4)
