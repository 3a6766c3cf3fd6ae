"""Bad messages at both ends of the loop: each is handled and counted.

The plant side (NaN, infinity, out-of-range value, wrong channel list, stale
stamp, silent controller) is in ``tests/graph/test_bad_input.py``; here:
future stamps at the plant, and at the controller non-finite or incomplete
sensor samples, stale sensor stamps, the sensor watchdog and the seeded drop
injection.
"""

from __future__ import annotations

import math
import os
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from hyst_controller_node.controller_node import ControllerNode
from hyst_common import topics
from hyst_common.params import ParameterError
from hyst_common.ros_edge import make_vector, qos_profile, vector_stamp_ns
from hyst_common.topics import QosSpec
from hyst_plant_node.plant_node import PlantNode

pytestmark = pytest.mark.ros

#: A controller without a recorder in the graph: its first answer waits for none.
FORCE = [Parameter("controller", value="force"), Parameter("wait_for_recorder", value=False)]
SENSORS = (topics.LOAD_CELL_FORCE, topics.COIL1_CURRENT)


@pytest.fixture
def ctx():
    """An isolated rclpy context and executor."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    executor = SingleThreadedExecutor(context=context)
    nodes = []

    def add(node):
        nodes.append(node)
        executor.add_node(node)
        return node

    def spin_until(predicate, timeout_s):
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return False
            executor.spin_once(timeout_sec=0.01)
        return True

    yield context, add, spin_until
    for node in reversed(nodes):
        node.destroy_node()
    executor.shutdown()
    rclpy.try_shutdown(context=context)


class FakePlant(Node):
    """Publishes sensor vectors on demand; records commands and controller statuses."""

    def __init__(self, context):
        super().__init__("hyst_plant", context=context)  # the role it plays
        qos = qos_profile(QosSpec())
        self.pub = self.create_publisher(JointState, topics.SENSORS, qos)
        self.commands: list[tuple[int, list[float]]] = []
        self.statuses: list[dict[str, str]] = []
        self.create_subscription(JointState, topics.COMMAND, lambda m: self.commands.append(
            (vector_stamp_ns(m), list(m.position))), qos)
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, qos)

    def _on_diag(self, msg):
        for st in msg.status:
            if st.name == "hyst_controller":
                self.statuses.append({kv.key: kv.value for kv in st.values})

    def send(self, t_ns, values, names=SENSORS):
        self.pub.publish(make_vector(t_ns, names, values))


def _controller_bench(ctx, overrides=()):
    context, add, spin_until = ctx
    plant = add(FakePlant(context))
    ctl = add(ControllerNode(context=context, parameter_overrides=[*FORCE, *overrides]))
    assert spin_until(lambda: plant.pub.get_subscription_count() >= 1
                      and ctl._pub_command.get_subscription_count() >= 1, 10.0)
    return plant, ctl, spin_until


def test_controller_answers_a_non_finite_or_incomplete_sample_with_zero_volts(ctx):
    plant, ctl, spin_until = _controller_bench(ctx)
    dt = 500_000
    plant.send(0, [1.0, 0.1])
    plant.send(dt, [math.nan, 0.1])
    plant.send(2 * dt, [math.inf, 0.1])
    plant.send(3 * dt, [0.1], names=(topics.COIL1_CURRENT,))   # the load cell missing
    plant.send(4 * dt, [1.0, 0.1])
    assert spin_until(lambda: len(plant.commands) == 5, 10.0), plant.commands
    assert [u for _, u in plant.commands[1:4]] == [[0.0], [0.0], [0.0]]
    assert all(math.isfinite(v) for _, u in plant.commands for v in u)
    assert ctl.bad_samples == 3 and ctl.steps == 2


def test_controller_ignores_and_counts_stale_sensor_stamps(ctx):
    plant, ctl, spin_until = _controller_bench(ctx)
    for t_ns in (0, 500_000, 500_000, 250_000, 1_000_000):
        plant.send(t_ns, [1.0, 0.1])
    assert spin_until(lambda: ctl.stale_samples + ctl.steps == 5 and len(plant.commands) == 3,
                      10.0)
    assert ctl.stale_samples == 2 and [t for t, _ in plant.commands] == [0, 500_000, 1_000_000]


def test_sensor_watchdog_stops_the_output_and_reports_it(ctx):
    timeout = 0.1
    plant, ctl, spin_until = _controller_bench(
        ctx, [Parameter("sensor_timeout_s", value=timeout)])
    for k in range(3):
        plant.send(k * 500_000, [1.0, 0.1])
    assert spin_until(lambda: len(plant.commands) == 3, 10.0)
    t_last = time.monotonic()
    assert spin_until(lambda: ctl.state == "sensor_timeout", 5.0)
    waited = time.monotonic() - t_last
    assert timeout <= waited <= timeout + 0.2
    assert spin_until(lambda: any(s["state"] == "sensor_timeout" for s in plant.statuses), 5.0)
    assert ctl.sensor_timeouts == 1 and len(plant.commands) == 3  # no output while silent
    plant.send(3 * 500_000, [1.0, 0.1])  # the stream comes back: so does the output
    assert spin_until(lambda: len(plant.commands) == 4 and ctl.state == "running", 5.0)


def test_drop_injection_is_seeded_and_counted(ctx):
    plant, ctl, spin_until = _controller_bench(ctx, [
        Parameter("fault_injection.drop_probability", value=0.5),
        Parameter("fault_injection.seed", value=7)])
    n = 40
    for k in range(n):
        plant.send(k * 500_000, [1.0, 0.1])
    assert spin_until(lambda: ctl.steps == n, 10.0)
    spin_until(lambda: len(plant.commands) == n - ctl.dropped_commands, 2.0)
    assert 0 < ctl.dropped_commands < n
    assert len(plant.commands) == n - ctl.dropped_commands
    import random
    rng = random.Random(7)  # the same draws: the same samples dropped
    kept = [k * 500_000 for k in range(n) if not rng.random() < 0.5]
    assert [t for t, _ in plant.commands] == kept


class FutureStamps(Node):
    """A controller that first answers with a future stamp, then correctly."""

    def __init__(self, context):
        super().__init__("hyst_controller", context=context)  # the role it plays
        qos = qos_profile(QosSpec())
        self._pub = self.create_publisher(JointState, topics.COMMAND, qos)
        self._int = self.create_publisher(JointState, topics.INTERNALS, qos)
        self.create_subscription(JointState, topics.SENSORS, self._on_sensors, qos)

    def _on_sensors(self, msg):
        t_ns = vector_stamp_ns(msg)
        names = (topics.AMP1_VOLTAGE, topics.AMP2_VOLTAGE)
        self._pub.publish(make_vector(t_ns + 500_000, names, [9.0, 9.0]))
        self._pub.publish(make_vector(t_ns, names, [0.0, 0.0]))
        self._int.publish(make_vector(t_ns, ("k",), [0.0]))


def test_plant_counts_and_ignores_future_stamps(ctx):
    context, add, spin_until = ctx
    add(FutureStamps(context))
    plant = add(PlantNode(context=context, parameter_overrides=[
        Parameter("duration_s", value=0.005), Parameter("bench.wait_for_subscribers", value=1),
        Parameter("bench.recorder_window", value=0)]))  # no recorder: no flow control
    assert spin_until(lambda: plant.done, 20.0)
    assert plant.state == topics.STATE_FINISHED
    assert plant.future_commands == plant.commands.received == 10
    assert plant.stale_commands == 0 and plant.rtt.n == 10


@pytest.mark.parametrize("name, value, text", [
    ("bench.missed_command_policy", "ignore", "one of {safe, hold}"),
    ("fault_injection.drop_probability", 1.5, "[0, 1]"),
    ("sensor_timeout_s", 0.0, "[0.001, 3600] s"),
])
def test_reliability_parameters_are_range_checked(ctx, name, value, text):
    context, _, _ = ctx
    cls = PlantNode if name.startswith("bench.") else ControllerNode
    with pytest.raises(ParameterError) as info:
        cls(context=context, parameter_overrides=[Parameter(name, value=value)])
    assert name in str(info.value) and text in str(info.value)
