"""The controller node: the bench's real-time machine behind a ROS interface.

It sees only what a real controller sees: the sensor vector on
``/bench/sensors``, its own parameters and its model files. For every sensor
sample it runs one step of the selected controller core and publishes the
amplifier command on ``/bench/command``, stamped with the time of the sample
it answers, and its internals on ``/controller/internals``. The control law
itself lives in :mod:`hyst_controller_node.core`; this module only declares
parameters and converts messages.
"""

from __future__ import annotations

import sys

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from hyst_controller_node.core.registry import CONTROLLERS
from hyst_controller_node.node_params import ControllerNodeParams
from hyst_interfaces import topics
from hyst_interfaces.ros_edge import (declare_parameter_set, make_vector,
                                      qos_profile, run_node, vector_stamp_ns,
                                      watch_parameter_set)
from hyst_interfaces.stamps import ns_to_s
from hyst_interfaces.topics import QosSpec

class ControllerNode(Node):
    """ROS face of a controller core.

    Attributes
    ----------
    steps : int
        Control steps computed.
    bad_samples : int
        Sensor messages that lacked a channel the controller needs.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__("hyst_controller", **kwargs)
        self.node_params: ControllerNodeParams = declare_parameter_set(self, ControllerNodeParams)
        model = CONTROLLERS[self.node_params.controller]
        self.params = declare_parameter_set(self, model.params)
        self.core = model.driver(self.params)
        watch_parameter_set(self, model.params, self._apply_params)
        qos = qos_profile(QosSpec(self.node_params.qos_reliable, self.node_params.qos_depth))
        self._pub_command = self.create_publisher(JointState, topics.COMMAND, qos)
        self._pub_internals = self.create_publisher(JointState, topics.INTERNALS, qos)
        self._sub = self.create_subscription(JointState, topics.SENSORS, self._on_sensors, qos)
        self._sensor_index: np.ndarray | None = None
        self._sensor_names: list[str] | None = None
        self.steps = 0
        self.bad_samples = 0
        self.get_logger().info(
            f"controller '{self.node_params.controller}' ready, reads "
            f"{', '.join(self.core.sensor_channels)}")

    def _apply_params(self, new) -> None:
        """Swap in a validated parameter set changed at runtime (state kept)."""
        self.params = new
        self.core.set_params(new)

    def _sensor_vector(self, msg: JointState) -> np.ndarray | None:
        names = msg.name
        if self._sensor_names != names:
            try:
                self._sensor_index = np.array([list(names).index(c)
                                               for c in self.core.sensor_channels])
                self._sensor_names = list(names)
            except ValueError:
                missing = sorted(set(self.core.sensor_channels) - set(names))
                self.get_logger().error(f"sensor sample lacks channel(s) {missing}",
                                        throttle_duration_sec=1.0)
                return None
        if len(msg.position) != len(names):
            return None
        return np.asarray(msg.position, dtype=float)[self._sensor_index]

    def _on_sensors(self, msg: JointState) -> None:
        y = self._sensor_vector(msg)
        if y is None:
            self.bad_samples += 1
            return
        t_ns = vector_stamp_ns(msg)
        u, internals = self.core.step(ns_to_s(t_ns), y)
        self._pub_command.publish(make_vector(t_ns, self.core.command_channels, u))
        self._pub_internals.publish(make_vector(t_ns, self.core.internal_channels, internals))
        self.steps += 1


def main(args: list[str] | None = None) -> int:
    """Run the controller node until it is stopped."""
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
