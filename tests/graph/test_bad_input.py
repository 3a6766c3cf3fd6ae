"""Bad input through the node graph: bad commands, silent controllers, bad parameters."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from hyst_recorder.bag import read_channel_vectors, read_messages, read_metadata
from hyst_recorder.recorder_node import RecorderNode
from hyst_controller_node.controller_node import ControllerNode
from hyst_controller_node.core.registry import CONTROLLERS
from hyst_common import topics
from hyst_common.params import ParameterError
from hyst_common.ros_edge import make_vector, qos_profile, vector_stamp_ns
from hyst_common.topics import QosSpec
from hyst_plant_node.plant_node import PlantNode

pytestmark = pytest.mark.ros


class ScriptedController(Node):
    """Answers each sensor sample with ``answer(k)`` volts; None means stay silent."""

    def __init__(self, context, answer):
        super().__init__("hyst_controller", context=context)  # the role it plays
        qos = qos_profile(QosSpec())
        self._pub = self.create_publisher(JointState, topics.COMMAND, qos)
        self._pub_int = self.create_publisher(JointState, topics.INTERNALS, qos)
        self.create_subscription(JointState, topics.SENSORS, self._on_sensors, qos)
        self._answer = answer
        self.k = 0

    def _on_sensors(self, msg):
        u = self._answer(self.k)
        self.k += 1
        if u is None:
            return
        t_ns = vector_stamp_ns(msg)
        self._pub.publish(make_vector(t_ns, (topics.AMP1_VOLTAGE, topics.AMP2_VOLTAGE), u))
        self._pub_int.publish(make_vector(t_ns, ("k",), [float(self.k)]))


def _bench(graph, tmp_path, answer, plant_overrides=()):
    recorder = graph.add(RecorderNode(context=graph.context, parameter_overrides=[
        Parameter("output_dir", value=str(tmp_path)), Parameter("run_name", value="run"),
        Parameter("end_timeout_s", value=2.0)]))
    graph.add(ScriptedController(graph.context, answer))
    plant = graph.add(PlantNode(context=graph.context, parameter_overrides=[
        Parameter("duration_s", value=0.05), *plant_overrides]))
    assert graph.spin_until(lambda: recorder.done, 20.0), "run did not end"
    return plant, recorder, tmp_path / "run"


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 10.5])
def test_bad_command_latches_safe_state_and_leaves_a_readable_bag(graph, tmp_path, bad):
    bad_at = 5
    plant, recorder, bag = _bench(
        graph, tmp_path, lambda k: [bad, 1.0] if k == bad_at else [1.0, 1.0])
    assert plant.state == topics.STATE_SAFE_STOP and plant.exit_code == 3
    assert plant.sim.bad_commands == 1
    assert "amp1_voltage" in plant.fault
    assert not recorder.missing
    assert read_metadata(bag)["message_count"] > 0
    final = [m for m in read_messages(bag, [topics.DIAGNOSTICS])][-1].message.status[0]
    values = {kv.key: kv.value for kv in final.values}
    assert values["state"] == topics.STATE_SAFE_STOP and values["bad_commands"] == "1"
    truth = read_channel_vectors(bag, topics.TRUTH)
    assert len(truth) == bad_at + 1  # samples 0..5 published, the run ended at the bad one


def test_wrong_channel_list_is_a_bad_command(graph, tmp_path):
    class OneChannel(ScriptedController):
        def _on_sensors(self, msg):
            self._pub.publish(make_vector(vector_stamp_ns(msg), (topics.AMP1_VOLTAGE,), [1.0]))

    recorder = graph.add(RecorderNode(context=graph.context, parameter_overrides=[
        Parameter("output_dir", value=str(tmp_path)), Parameter("run_name", value="run"),
        Parameter("end_timeout_s", value=0.5)]))
    graph.add(OneChannel(graph.context, lambda k: None))
    plant = graph.add(PlantNode(context=graph.context,
                                parameter_overrides=[Parameter("duration_s", value=0.05)]))
    assert graph.spin_until(lambda: recorder.done, 20.0)
    assert plant.state == topics.STATE_SAFE_STOP


def test_silent_controller_ends_a_lockstep_run_with_a_timeout(graph, tmp_path):
    plant, recorder, bag = _bench(
        graph, tmp_path, lambda k: [0.5, 0.5] if k < 3 else None,
        [Parameter("bench.command_timeout_s", value=0.3)])
    assert plant.state == topics.STATE_TIMEOUT and plant.exit_code == 4
    assert "bench.command_timeout_s" in plant.fault
    assert plant.commands.received == 3
    assert len(read_channel_vectors(bag, topics.SENSORS)) == 4


def test_stale_command_is_counted_and_ignored(graph, tmp_path):
    class Stale(ScriptedController):
        def _on_sensors(self, msg):
            t_ns = vector_stamp_ns(msg)
            if self.k == 2:  # a command for a sample that does not exist, then the right one
                self._pub.publish(make_vector(t_ns - 1, (topics.AMP1_VOLTAGE,
                                                         topics.AMP2_VOLTAGE), [9.0, 9.0]))
            self.k += 1
            self._pub.publish(make_vector(t_ns, (topics.AMP1_VOLTAGE, topics.AMP2_VOLTAGE),
                                          [0.0, 0.0]))
            self._pub_int.publish(make_vector(t_ns, ("k",), [float(self.k)]))

    recorder = graph.add(RecorderNode(context=graph.context, parameter_overrides=[
        Parameter("output_dir", value=str(tmp_path)), Parameter("run_name", value="run")]))
    graph.add(Stale(graph.context, lambda k: None))
    plant = graph.add(PlantNode(context=graph.context,
                                parameter_overrides=[Parameter("duration_s", value=0.01)]))
    assert graph.spin_until(lambda: recorder.done, 20.0)
    assert plant.state == topics.STATE_FINISHED
    assert plant.stale_commands == 1
    applied = read_channel_vectors(tmp_path / "run", topics.TRUTH).column("amp1_applied_voltage")
    assert np.all(applied == 0.0)


@pytest.mark.parametrize("node_cls, name, value, text", [
    (PlantNode, "amplifier.bandwidth_hz", -5.0, "[1, 1e+06] Hz"),
    (PlantNode, "configuration", "rotary", "one of {stage, fixed_target}"),
    (PlantNode, "sample_time_s", 3.333333333e-4, "whole number"),
    (ControllerNode, "pid.kp", -1.0, "[0, 1e+08] N/m"),
    (ControllerNode, "controller", "magic", "one of {" + ", ".join(CONTROLLERS) + "}"),
])
def test_invalid_parameter_at_start_names_it_and_its_range(graph, node_cls, name, value, text):
    with pytest.raises(ParameterError) as info:
        node_cls(context=graph.context, parameter_overrides=[Parameter(name, value=value)])
    assert name in str(info.value) and text in str(info.value)


def test_runtime_change_out_of_range_is_rejected_with_the_reason(graph):
    node = graph.add(ControllerNode(context=graph.context))
    (bad,) = node.set_parameters([Parameter("pid.kp", value=-1.0)])
    assert not bad.successful and ("pid.kp" in bad.reason or "range" in bad.reason)
    (choice,) = node.set_parameters([Parameter("compensation", value="magic")])
    assert not choice.successful and "compensation" in choice.reason
    (good,) = node.set_parameters([Parameter("pid.kp", value=4.0e5)])
    assert good.successful and node.core.params.pid.kp == 4.0e5


@pytest.mark.parametrize("node_cls, name, value", [
    (ControllerNode, "sample_time_s", 1e-3),   # the controller's laws were discretised with it
    (PlantNode, "sample_time_s", 1e-3),        # the simulator's step was made with it
    (RecorderNode, "output_dir", "/tmp/elsewhere"),  # the bag is open already
    (RecorderNode, "run_name", "other"),
])
def test_parameters_read_at_start_reject_runtime_changes(graph, tmp_path, node_cls, name,
                                                         value):
    overrides = ([Parameter("output_dir", value=str(tmp_path))] if node_cls is RecorderNode
                 else [])
    node = graph.add(node_cls(context=graph.context, parameter_overrides=overrides))
    before = node.get_parameter(name).value
    (result,) = node.set_parameters([Parameter(name, value=value)])
    assert not result.successful and "read-only" in result.reason
    assert node.get_parameter(name).value == before
    assert node.describe_parameter(name).read_only


def test_a_stray_command_of_other_channels_is_counted_not_fatal(graph, tmp_path, capsys):
    """A command of other channel names after the sample's answer: the plant ignores it
    (stale); the summary and hyst_analyze read the bag and count the stray command."""
    from hyst_experiments.summary import summarize
    from hyst_experiments.tools import analyze

    class WithStranger(ScriptedController):
        def _on_sensors(self, msg):
            super()._on_sensors(msg)
            if self.k == 4:  # another publisher's layout on the command topic
                self._pub.publish(make_vector(vector_stamp_ns(msg), ("valve",), [1.0]))

    recorder = graph.add(RecorderNode(context=graph.context, parameter_overrides=[
        Parameter("output_dir", value=str(tmp_path)), Parameter("run_name", value="run"),
        Parameter("end_timeout_s", value=2.0)]))
    graph.add(WithStranger(graph.context, lambda k: [1.0, 1.0]))
    plant = graph.add(PlantNode(context=graph.context,
                                parameter_overrides=[Parameter("duration_s", value=0.05)]))
    assert graph.spin_until(lambda: recorder.done, 20.0)
    bag = tmp_path / "run"
    with pytest.warns(RuntimeWarning, match="1 message"):
        commands = read_channel_vectors(bag, topics.COMMAND)
    assert commands.stray == 1 and commands.names == (topics.AMP1_VOLTAGE, topics.AMP2_VOLTAGE)
    assert plant.state == topics.STATE_FINISHED and plant.stale_commands == 1
    summary = summarize(bag, "/bench/truth:true_position", "/bench/truth:true_position", "m")
    assert summary.counters["stray_commands"] == 1 and summary.commands == len(commands)
    assert summary.counters["stray_samples"] == 0
    assert analyze.main([str(bag), "--json"]) == 0, capsys.readouterr().err
