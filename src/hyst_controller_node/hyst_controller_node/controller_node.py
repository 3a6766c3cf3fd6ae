"""The controller node: the bench's real-time machine behind a ROS interface.

It sees only what a real controller sees: the sensor vector on
``/bench/sensors``, its own parameters and its model files. For every sensor
sample it runs one step of the selected controller core and publishes the
amplifier command on ``/bench/command``, stamped with the time of the sample
it answers, and its internals on ``/controller/internals``. The control law
itself lives in :mod:`hyst_controller_node.core`; this module only declares
parameters and converts messages.

Guards at the edge:

* a sensor sample that lacks a channel or holds a NaN or an infinity is
  counted (``bad_samples``) and answered with 0 V on every amplifier (the
  core does not see it); a sample stamped at or before the previous one is
  counted (``stale_samples``) and ignored;
* a steady-clock watchdog: no sensor sample for ``sensor_timeout_s`` after the
  first one stops the output (state ``sensor_timeout``) until samples come
  again; once the plant has announced the end of the run on ``/diagnostics``
  (state ``plant_ended``) the silence that follows is expected and not an error,
  and the node ends (:attr:`ControllerNode.done`; its process exits with 0) once
  its last status is acknowledged by every reader (at most
  :data:`FINAL_ACK_TIMEOUT_S`); the state machine is the ROS-free
  :class:`~hyst_controller_node.watchdog.SensorWatchdog`;
* a publisher the run did not start on ``/bench/sensors`` or ``/diagnostics``
  (``publisher_check``: a graph poll, and per sample the matched publisher
  count) latches state ``foreign_publisher``: every later sample is answered
  with 0 V, and a plant status of uncertain origin is not acted on;
* ``fault_injection.drop_probability`` drops computed commands on purpose
  (seeded), to test the plant's handling of lost messages.

The node's state and counters go to ``/diagnostics`` (status
``hyst_controller``) every ``diagnostics_period_s`` of steady time and at
every change of state, with the execution time of a sample (control step and
publishing: ``exec_min_s``, ``exec_mean_s``, ``exec_max_s``) and the longest
wall time between two samples (``sample_interval_max_s``).

With ``realtime_thread`` (the runner sets it for wall-clock runs and for
process launches) the sensor samples are taken and answered by a thread of
the node's own, the moment they come, from a subscription that no executor
serves (:class:`~hyst_common.ros_edge.RealtimeInput`; best effort unless
``realtime_best_effort`` is false, as the runner sets it for lockstep runs,
where a lost sample would stall the loop), under ``SCHED_FIFO`` where
permitted (:class:`~hyst_common.realtime.RealtimeSession`,
``realtime.*``); a runtime parameter change waits for the step in progress.

Messages of the fixed channel layout are parsed and serialised by
:class:`~hyst_common.ros_edge.VectorCodec` (no per-message rclpy
conversion); a sensor message of another layout is deserialised and looked
up by channel name.
"""

from __future__ import annotations

import math
import random
import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from hyst_controller_node.core.registry import CONTROLLERS
from hyst_controller_node.node_params import ControllerNodeParams
from hyst_controller_node.watchdog import (FAULT_STATES, STATE_WAITING, SensorWatchdog,
                                            Transition)
from hyst_common import topics
from hyst_common.exec_times import ExecTimes
from hyst_common.console import console_main, node_description
from hyst_common.realtime import RealtimeSession
from hyst_common.ros_edge import (LocalTap, PublisherWatch, RealtimeInput, VectorCodec,
                                      declare_parameter_set, qos_profile, run_node, tapped,
                                      vector_stamp_ns, watch_parameter_set)
from hyst_common.stamps import ns_to_s, split_ns
from hyst_common.topics import QosSpec

#: Longest wait for the readers to acknowledge the last status before the node ends [s].
FINAL_ACK_TIMEOUT_S = 2.0


class ControllerNode(Node):
    """ROS face of a controller core.

    Attributes
    ----------
    steps : int
        Control steps computed.
    bad_samples : int
        Sensor messages that lacked a channel or held a non-finite value.
    stale_samples : int
        Sensor messages stamped at or before the previous one (ignored).
    dropped_commands : int
        Commands dropped by fault injection.
    watchdog : hyst_controller_node.watchdog.SensorWatchdog
        The node's state (``waiting``, ``running``, ``sensor_timeout``,
        ``plant_ended`` or ``foreign_publisher``), the sensor timeouts and the
        foreign publisher seen; :attr:`state`, :attr:`sensor_timeouts` and
        :attr:`foreign` read it.
    done : bool
        True once the plant has ended the run and the last status has left.
    """

    def __init__(self, tap: LocalTap | None = None, **kwargs) -> None:
        """``tap``: also hand every published message to a recorder in this process
        (:class:`~hyst_common.ros_edge.LocalTap`, composed graphs); ``kwargs`` go to
        :class:`rclpy.node.Node`."""
        super().__init__("hyst_controller", **kwargs)
        self.node_params: ControllerNodeParams = declare_parameter_set(self, ControllerNodeParams)
        model = CONTROLLERS[self.node_params.controller]
        self.params = declare_parameter_set(self, model.params)
        self.core = model.driver(self.params)
        # load the kernels of the first step now, not on the first sample (a wall-clock run
        # cannot wait for them): a single step at t=0 with zero inputs of a throwaway
        # driver, the core's state untouched
        model.driver(self.params).step(0.0, [0.0] * len(self.core.sensor_channels))
        self._core_step = self.core.step  # sequences of floats out (the codecs take any)
        watch_parameter_set(self, model.params, self._apply_params)
        qos = qos_profile(QosSpec(self.node_params.qos_reliable, self.node_params.qos_depth))
        self._pub_command = tapped(tap, self.create_publisher(JointState, topics.COMMAND, qos))
        self._pub_internals = tapped(tap, self.create_publisher(JointState, topics.INTERNALS,
                                                                qos))
        self._pub_diag = tapped(tap, self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                                           qos))
        # the hot path: fixed-layout messages serialised and parsed by codecs (no
        # per-message rclpy conversion); a sample of another layout is deserialised
        # (realtime_thread: taken by a real-time thread of this node's, not by the executor)
        self._step_lock = threading.Lock()  # a sample's step against a parameter change
        # wall clock, best effort: a lost sample is one unanswered sample, where a
        # reliable reader would hold every later one until the repair; and only the
        # newest sample is kept (depth 1): after a stall the thread answers the
        # current sample, not a backlog of samples whose time has passed
        best_effort = self.node_params.realtime_best_effort
        sample_qos = QosSpec(self.node_params.qos_reliable and not best_effort,
                             1 if best_effort else self.node_params.qos_depth)
        self._io = (RealtimeInput(self, JointState, topics.SENSORS, qos_profile(sample_qos),
                                  self._on_sensor_locked)
                    if self.node_params.realtime_thread else None)
        self._sub = self._io or self.create_subscription(
            JointState, topics.SENSORS, self._on_sensor_data, qos, raw=True)
        # the plant's status: its final state ends the run (the watchdog then stays quiet)
        self._sub_diag = self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS,
                                                  self._on_diagnostics, qos)
        # the layout of the incoming samples (the plant's channel list, which may hold
        # more channels than this controller reads), learnt from the first sample
        self._sensor_codec: VectorCodec | None = None
        self._sensor_pick: tuple[int, ...] | None = None
        self._command_codec = VectorCodec(self.core.command_channels)
        self._internals_codec = VectorCodec(self.core.internal_channels)
        self._sensor_index: np.ndarray | None = None
        self._sensor_names: list[str] | None = None
        self._zero = [0.0] * len(self.core.command_channels)
        self._nan_internals = [math.nan] * len(self.core.internal_channels)
        faults = self.node_params.fault_injection
        self._drop_p = faults.drop_probability
        self._drop_rng = random.Random(faults.seed)
        self.steps = 0
        self.bad_samples = 0
        self.stale_samples = 0
        self.dropped_commands = 0
        self.watchdog = SensorWatchdog(self.node_params.sensor_timeout_s)
        self.done = False
        self._last_stamp = -1
        self._last_status_wall = 0.0
        # execution time of a sample (control step and publishing), monotonic [s]
        self._step_times = ExecTimes()
        self.foreign_samples = 0  # samples of uncertain origin, answered with 0 V
        self._watch = (PublisherWatch(self, (topics.SENSORS, topics.DIAGNOSTICS),
                                      self._on_foreign)
                       if self.node_params.publisher_check else None)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        period = min(0.05, self.node_params.sensor_timeout_s / 4,
                     self.node_params.diagnostics_period_s)
        self._watchdog = self.create_timer(period, self._check_sensors, clock=steady)
        self.scheduling = ""  # realtime_thread: the sample thread's scheduling
        self._rt_stop = threading.Event()
        self._rt_thread: threading.Thread | None = None
        if self._io is not None:
            self._rt_thread = threading.Thread(target=self._sample_loop, daemon=True,
                                               name="controller-samples")
            self._rt_thread.start()
        self.get_logger().info(
            f"controller '{self.node_params.controller}' ready, reads "
            f"{', '.join(self.core.sensor_channels)}")

    # -- real-time sample thread (realtime_thread) ----------------------------
    def _sample_loop(self) -> None:
        """Take each sensor sample the moment it comes and answer it, at real-time priority."""
        with RealtimeSession(self.node_params.realtime) as rt:
            self.scheduling = rt.scheduling.text
            (self.get_logger().warning if rt.scheduling.note else self.get_logger().info)(
                f"sample thread: {self.scheduling}")
            self._io.serve(self._rt_stop.is_set)

    def _on_sensor_locked(self, data: bytes) -> None:
        with self._step_lock:
            self._on_sensor_data(data)

    def destroy_node(self) -> None:
        """Stop the sample thread and destroy its input node, then this node."""
        self._rt_stop.set()
        if self._rt_thread is not None and self._rt_thread is not threading.current_thread():
            self._rt_thread.join(timeout=1.0)
        if self._io is not None:
            self._io.destroy()
        super().destroy_node()

    def _apply_params(self, new) -> None:
        """Swap in a validated parameter set changed at runtime (state kept)."""
        with self._step_lock:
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
        y = np.asarray(msg.position, dtype=float)[self._sensor_index]
        if not all(math.isfinite(v) for v in y.tolist()):
            self.get_logger().error(f"sensor sample holds a non-finite value: {y.tolist()}",
                                    throttle_duration_sec=1.0)
            return None
        return y

    def _on_foreign(self, foreign) -> None:
        """A publisher the run did not start: latch ``foreign_publisher`` (0 V from now on)."""
        self.get_logger().error(f"foreign publisher: {foreign.text()}")
        self._latch_foreign(foreign.text())

    def _latch_foreign(self, reason: str) -> None:
        self._apply(self.watchdog.latch_foreign(reason))

    def _on_sensor_data(self, data: bytes) -> None:
        if self._watch is not None and self._watch.uncertain(
                topics.SENSORS, self._sub.get_publisher_count()):
            self.foreign_samples += 1
            self._latch_foreign(f"a sample came while {self._sub.get_publisher_count()} "
                                f"publishers were matched on {topics.SENSORS}")
        decoded = (self._sensor_codec.decode(data, self._sensor_pick)
                   if self._sensor_codec is not None else None)
        if decoded is None:
            msg = deserialize_message(data, JointState)
            self._learn_sensor_layout(msg)
            self._on_sensors(msg)
            return
        t_ns, y = decoded  # one new array: this controller's channels, in its order
        if not math.isfinite(float(y.sum())):  # NaN or infinity somewhere
            self.get_logger().error(f"sensor sample holds a non-finite value: {y.tolist()}",
                                    throttle_duration_sec=1.0)
            y = None
        self._on_sample(t_ns, y)

    def _learn_sensor_layout(self, msg: JointState) -> None:
        """Parse the next samples of this layout with a codec (when it has every channel)."""
        names = tuple(msg.name)
        if len(msg.position) != len(names) or msg.velocity or msg.effort \
                or not set(self.core.sensor_channels) <= set(names):
            return
        self._sensor_codec = VectorCodec(names, msg.header.frame_id)
        self._sensor_pick = tuple(names.index(c) for c in self.core.sensor_channels)

    def _on_sensors(self, msg: JointState) -> None:
        """Handle a deserialised sensor message (the codec's fallback path)."""
        t_ns = vector_stamp_ns(msg)
        self._on_sample(t_ns, self._sensor_vector(msg) if t_ns > self._last_stamp else None)

    def _on_sample(self, t_ns: int, y: np.ndarray | None) -> None:
        """A sensor sample stamped ``t_ns`` [ns]; ``y`` in channel order, None if malformed."""
        if t_ns <= self._last_stamp:
            self.stale_samples += 1
            return
        t0 = time.monotonic()
        self._last_stamp = t_ns
        if self.watchdog.sample(t0):
            if self.watchdog.state == STATE_WAITING:
                self._await_command_subscribers()
                # the wait may take up to sensor_timeout_s: the watchdog counts from now
                t0 = time.monotonic()
            self._apply(self.watchdog.resume(t0))
            t0 = time.monotonic()  # the step time leaves out the start-up wait and the status
        if y is None or self.foreign is not None:
            self.bad_samples += y is None
            u, internals = self._zero, self._nan_internals  # safe output, nothing computed
        else:
            u, internals = self._core_step(ns_to_s(t_ns), y)
            self.steps += 1
        if self._drop_p and self._drop_rng.random() < self._drop_p:
            self.dropped_commands += 1
        else:
            self._pub_command.publish(self._command_codec.encode(t_ns, u))
        self._pub_internals.publish(self._internals_codec.encode(t_ns, internals))
        self._step_times.add(time.monotonic() - t0)

    def _await_command_subscribers(self) -> None:
        """Before the first command: wait until every known command subscriber is matched.

        Discovery is not symmetric: the plant may see this node's command
        publisher, and send its first sample, before this publisher has
        matched the plant's subscription; a command published then is lost
        (volatile QoS) and a lockstep run stalls. So the first answer waits
        until the nodes that publish the sensor samples are known command
        subscribers and every known command subscriber is matched (with
        ``wait_for_recorder``, also the recorder's command and internals
        readers), at most ``sensor_timeout_s`` (DDS discovers in its own threads).
        """
        deadline = time.monotonic() + self.node_params.sensor_timeout_s
        while time.monotonic() < deadline:
            sources = {(i.node_namespace, i.node_name)
                       for i in self.get_publishers_info_by_topic(topics.SENSORS)}
            readers = self.get_subscriptions_info_by_topic(topics.COMMAND)
            names = {(i.node_namespace, i.node_name) for i in readers}
            # the nodes that send the samples are known as command subscribers, and every
            # known command subscriber is matched
            recorder_matched = not self.node_params.wait_for_recorder or (
                self._pub_command.get_subscription_count() >= 2
                and self._pub_internals.get_subscription_count() >= 1)
            if sources and sources <= names and recorder_matched and \
                    self._pub_command.get_subscription_count() >= len(readers):
                return
            time.sleep(0.001)
        self.get_logger().warning(
            f"first command sent before every subscriber of {topics.COMMAND} was matched "
            f"({self._pub_command.get_subscription_count()} of "
            f"{self.count_subscribers(topics.COMMAND)})")

    # -- watchdog and status -------------------------------------------------
    def _on_diagnostics(self, arr: DiagnosticArray) -> None:
        if not self.watchdog.listens_to_plant:
            return
        if self._watch is not None and self._watch.uncertain(
                topics.DIAGNOSTICS, self._sub_diag.get_publisher_count()):
            return  # maybe a stranger's status: the run's end is not taken from it
        for status in arr.status:
            if status.name != topics.PLANT_STATUS:
                continue
            state = next((kv.value for kv in status.values if kv.key == "state"), None)
            if self._apply(self.watchdog.plant_state(state, self.steps)):
                # the run is over: end once the last status (and commands) have left
                for pub in (self._pub_diag, self._pub_command, self._pub_internals):
                    pub.wait_for_all_acked(Duration(seconds=FINAL_ACK_TIMEOUT_S))
                self.done = True
                return

    def _check_sensors(self) -> None:
        now = time.monotonic()
        if self._apply(self.watchdog.check(now)):
            return
        if now - self._last_status_wall >= self.node_params.diagnostics_period_s:
            self._publish_status("")

    def _apply(self, change: Transition | None) -> bool:
        """Log and publish a change of the watchdog's state; False when there is none."""
        if change is None:
            return False
        if change.error:  # one severity per call site (rclpy's logger insists)
            self.get_logger().error(change.message)
        else:
            self.get_logger().info(change.message)
        self._publish_status(change.message)
        return True

    @property
    def state(self) -> str:
        """``waiting``, ``running``, ``sensor_timeout``, ``plant_ended`` or
        ``foreign_publisher`` (:attr:`watchdog`)."""
        return self.watchdog.state

    @property
    def sensor_timeouts(self) -> int:
        """Times the sensor stream stopped for ``sensor_timeout_s``."""
        return self.watchdog.sensor_timeouts

    @property
    def foreign(self) -> str | None:
        """The first foreign publisher seen, or None."""
        return self.watchdog.foreign

    def _publish_status(self, message: str) -> None:
        self._last_status_wall = time.monotonic()
        level = DiagnosticStatus.ERROR if self.state in FAULT_STATES else DiagnosticStatus.OK
        counts = {"state": self.state, "steps": self.steps, "bad_samples": self.bad_samples,
                  "stale_samples": self.stale_samples,
                  "dropped_commands": self.dropped_commands,
                  "sensor_timeouts": self.sensor_timeouts,
                  "foreign_samples": self.foreign_samples, "foreign": self.foreign or "",
                  "last_sample_stamp_ns": self._last_stamp}
        if self._step_times.n:
            counts.update(self._step_times.stats(),
                          sample_interval_max_s=f"{self.watchdog.interval_max_s:.9f}")
        if self.scheduling:
            counts["scheduling"] = self.scheduling
        st = DiagnosticStatus(level=level, name="hyst_controller", message=message or self.state,
                              hardware_id=f"controller {self.node_params.controller}")
        st.values = [KeyValue(key=k, value=str(v)) for k, v in counts.items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp.sec, arr.header.stamp.nanosec = split_ns(max(self._last_stamp, 0))
        self._pub_diag.publish(arr)


@console_main
def main(args: list[str] | None = None) -> int:
    """Run the controller node until it is stopped."""
    return run_node(ControllerNode, args, prog="controller_node", description=node_description(
        "The bench's real-time controller (node hyst_controller): one step of the selected "
        "control law per sensor sample, answered with the amplifier command stamped with "
        "the sample's time; runs until SIGINT or SIGTERM (exit code 130 or 143, 2 for an "
        "invalid parameter).",
        subscribes=[topics.SENSORS, topics.DIAGNOSTICS],
        publishes=[topics.COMMAND, topics.INTERNALS, topics.DIAGNOSTICS]))


if __name__ == "__main__":
    sys.exit(main())
