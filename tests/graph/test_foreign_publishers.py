"""Strangers on a run's domain: a forged status, clock or command ends nothing and moves nothing.

The run's nodes share the test's context (one participant); the stranger
publishes from a second context (a participant of its own), as another
process on the domain would, under the plant's node name or its own.
"""

from __future__ import annotations

import json
import os

import pytest
import rclpy
import rclpy.duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hyst_recorder.bag import read_metadata
from hyst_recorder.bag.reader import iter_raw_messages
from hyst_recorder.recorder_node import RecorderNode
from hyst_recorder.tools import bag_info
from hyst_controller_node.controller_node import ControllerNode
from hyst_common import topics
from hyst_common.ros_edge import make_vector, qos_profile, vector_stamp_ns
from hyst_common.topics import QosSpec
from hyst_plant_node.plant_node import PlantNode

pytestmark = pytest.mark.ros

DURATION = [Parameter("duration_s", value=2.0)]  # 4000 samples: the stranger comes long before


@pytest.fixture
def stranger_context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _run_graph(graph, tmp_path, plant_check: bool = True):
    recorder = graph.add(RecorderNode(context=graph.context, parameter_overrides=[
        Parameter("output_dir", value=str(tmp_path)), Parameter("run_name", value="run"),
        Parameter("end_timeout_s", value=2.0), Parameter("use_sim_time", value=True)]))
    graph.add(ControllerNode(context=graph.context, parameter_overrides=[
        Parameter("wait_for_recorder", value=True)]))
    plant = graph.add(PlantNode(context=graph.context, parameter_overrides=[
        *DURATION, Parameter("bench.publisher_check", value=plant_check)]))
    assert graph.spin_until(lambda: plant.samples_published >= 50, 20.0), "the run did not start"
    return recorder, plant


def _matched(graph, pub, n: int = 1) -> None:
    assert graph.spin_until(lambda: pub.get_subscription_count() >= n, 10.0), "no discovery"


def test_a_forged_final_status_and_clock_end_nothing_and_the_bag_names_the_forger(
        graph, tmp_path, stranger_context, capsys):
    recorder, plant = _run_graph(graph, tmp_path)
    forger = Node("hyst_plant", context=stranger_context)  # the plant's name, not its process
    try:
        qos = qos_profile(QosSpec())
        diag = forger.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos)
        clock = forger.create_publisher(Clock, topics.CLOCK, qos)
        _matched(graph, diag, 2)  # the recorder and the controller
        _matched(graph, clock)
        forged = Clock()
        forged.clock.sec = 1_000_000
        clock.publish(forged)
        done = DiagnosticStatus(name=topics.PLANT_STATUS, values=[
            KeyValue(key="state", value=topics.STATE_FINISHED),
            KeyValue(key="samples", value=str(plant.samples_published)),
            KeyValue(key="commands", value=str(plant.samples_published))])
        diag.publish(DiagnosticArray(status=[done]))
        assert graph.spin_until(lambda: recorder.done, 30.0), "the bag was not finished"
    finally:
        forger.destroy_node()
    # the plant saw the stranger and ended the run in its safe state
    assert plant.state == topics.STATE_FOREIGN and plant.exit_code == 7
    assert plant.sim.safe_state and "foreign publisher" in plant.fault
    # the recorder ended on the plant's own final status, not on the forged 'finished'
    assert recorder.end_state == topics.STATE_FOREIGN and recorder.exit_code == 7
    bag = tmp_path / "run"
    custom = read_metadata(bag)["custom_data"]
    named = json.loads(custom["hyst.foreign_publishers"])
    assert any("/diagnostics from /hyst_plant" in line for line in named), named
    assert any("/clock from /hyst_plant" in line for line in named), named
    # the forged clock (recorded when it came before the end) set no log time
    assert max(m.log_time_ns for m in iter_raw_messages(bag)) < 10**12
    # and hyst_bag_info does not call the bag ok
    assert bag_info.main([str(bag)]) == 1
    assert "foreign publishers on the run's topics: /" in capsys.readouterr().out


def test_a_foreign_nan_command_is_not_applied(graph, tmp_path, stranger_context):
    recorder, plant = _run_graph(graph, tmp_path)
    intruder = Node("intruder", context=stranger_context)
    try:
        qos = qos_profile(QosSpec())
        pub = intruder.create_publisher(JointState, topics.COMMAND, qos)
        names = (topics.AMP1_VOLTAGE, topics.AMP2_VOLTAGE)
        intruder.create_subscription(JointState, topics.SENSORS, lambda m: pub.publish(
            make_vector(vector_stamp_ns(m), names, [float("nan"), 0.0])), qos)
        executor = rclpy.executors.SingleThreadedExecutor(context=stranger_context)
        executor.add_node(intruder)
        while not recorder.done:
            graph.executor.spin_once(timeout_sec=0.005)
            executor.spin_once(timeout_sec=0.001)
        executor.shutdown()
    finally:
        intruder.destroy_node()
    assert plant.state == topics.STATE_FOREIGN and plant.exit_code == 7
    assert plant.sim.bad_commands == 0  # the NaN never reached the simulator
    assert "foreign publisher" in plant.fault


def test_the_recorder_ignores_a_forged_status_and_clock_and_ends_on_the_plants_own(
        graph, tmp_path, stranger_context):
    # the plant does not check here: the run goes on, only the recorder judges
    recorder, plant = _run_graph(graph, tmp_path, plant_check=False)
    forger = Node("hyst_plant", context=stranger_context)
    qos = qos_profile(QosSpec())
    diag = forger.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos)
    clock = forger.create_publisher(Clock, topics.CLOCK, qos)
    _matched(graph, diag, 2)
    _matched(graph, clock)
    forged = Clock()
    forged.clock.sec = 1_000_000
    clock.publish(forged)
    cut = plant.samples_published
    diag.publish(DiagnosticArray(status=[DiagnosticStatus(name=topics.PLANT_STATUS, values=[
        KeyValue(key="state", value=topics.STATE_FINISHED),
        KeyValue(key="samples", value=str(cut)), KeyValue(key="commands", value=str(cut))])]))
    assert diag.wait_for_all_acked(rclpy.duration.Duration(seconds=5))
    assert clock.wait_for_all_acked(rclpy.duration.Duration(seconds=5))
    graph.spin_until(lambda: recorder.done, 0.5)
    forger.destroy_node()  # gone: the plant's own final status is certain again
    assert graph.spin_until(lambda: recorder.done, 60.0), "the bag was not finished"
    n = plant.samples_published
    assert plant.state == topics.STATE_FINISHED and n > cut
    assert recorder.ignored_statuses == 1
    assert recorder.end_state == topics.STATE_FINISHED and recorder.missing == {}
    assert recorder.counts[topics.SENSORS] == n  # not cut at the forged count
    assert recorder.counts[topics.CLOCK] == n + 1  # recorded, not hidden
    assert recorder.exit_code == 7
    bag = tmp_path / "run"
    assert max(m.log_time_ns for m in iter_raw_messages(bag)) <= 2_000_000_000
    named = json.loads(read_metadata(bag)["custom_data"]["hyst.foreign_publishers"])
    assert any("/clock from /hyst_plant" in line for line in named), named
