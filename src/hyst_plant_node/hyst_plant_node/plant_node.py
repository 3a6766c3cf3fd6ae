"""The plant emulator node: the physical bench behind a ROS interface.

The node declares the plant's parameter set, builds a
:mod:`plant model <hyst_plant_node.core.registry>` simulator once and converts
messages at the edge. Two clocks:

``lockstep``
    Simulated time. The node publishes ``/clock`` and the sample, waits for
    the command stamped with that sample's time, applies it and publishes the
    next sample, so a run is deterministic and as fast as the graph allows.
    A command that does not come within ``bench.command_timeout_s`` (wall
    time) ends the run with state ``command_timeout``. With
    ``bench.lockstep_thread`` (the runner sets it for process launches) a
    thread of the node's own takes the commands from a subscription that no
    executor serves (:class:`~hyst_common.ros_edge.RealtimeInput`,
    reliable) and answers each with the next sample; the executor serves the
    timers and the status.
``wallclock``
    Real time. A loop thread ticks at the sample rate from the monotonic
    clock; at each tick it applies the answer to the previous sample, or, when
    it has not come, counts a miss and applies 0 V
    (``bench.missed_command_policy: safe``, so a controller that dies leaves
    the amplifiers at 0 V from the first sample it fails to answer) or the
    last command (``hold``); then it publishes the sample and counts overruns.
    ``bench.max_missed_commands`` consecutive misses end the run with state
    ``command_timeout``. The loop thread takes the commands itself, as they
    come, from a subscription that no executor serves
    (:class:`~hyst_common.ros_edge.RealtimeInput`), and runs under
    ``SCHED_FIFO`` where permitted
    (:class:`~hyst_common.realtime.RealtimeSession`, ``bench.realtime.*``);
    the running status is published by the executor, off the loop. The tick
    schedule, its statistics and the missed-command policy are ROS-free
    cores (:mod:`hyst_plant_node.wallclock`).

Flow control (lockstep, ``bench.recorder_window`` W > 0): every recorder
publishes how many samples it holds on every per-sample topic
(:data:`~hyst_common.topics.RECORDER_PROGRESS`). The plant starts only
when every recorder it has matched has said so (its readers are matched) and
its own writers are matched, and it publishes sample *k* only once every one
of them holds sample *k - W*; otherwise it holds the sample until the progress
comes. No history (keep-last ``qos_depth`` > W, at the writers and at the
readers) then holds more than W unrecorded messages, so the recorder loses
none, however late it is scheduled; the plant's memory stays that of its
histories. A recorder that stays W behind for ``bench.recorder_timeout_s``
ends the run (state ``recorder_timeout``). Wall clock cannot wait: a run that
missed more than ``bench.max_missed_fraction`` of its commands ends with state
``missed_commands`` (exit code 6).

A command stamped before the newest sample is counted as stale, one stamped
after it as a future command; both are ignored. The round-trip latency
(monotonic wall time from publishing a sample to receiving its answer) is
published with the counters as ``rtt_mean_s``, ``rtt_p99_s`` and
``rtt_max_s``.

In wall-clock mode the ``/diagnostics`` status also carries the loop's
timing (:class:`TickTimes`): achieved period (``period_mean_s``, ``_min_s``,
``_max_s``), jitter, the tick's start minus its scheduled time
(``jitter_mean_s``, ``jitter_max_s``, and in the final status
``jitter_p50_s``, ``jitter_p99_s``), and the tick's execution time
(``exec_min_s``, ``exec_mean_s``, ``exec_max_s``, final: ``exec_p99_s``).

The sensor, truth and clock messages are serialised, and the commands
parsed, by the codecs of :mod:`hyst_common.ros_edge` (fixed layout, no
per-message rclpy conversion); a command of another layout is deserialised.

A command with a NaN, an infinity, a wrong channel list or a value beyond
the amplifier's input range latches the plant's safe state (0 V on every
amplifier) and ends the run with state ``safe_stop``. A publisher the run did
not start on any bench topic (``bench.publisher_check``, a graph poll of
:class:`~hyst_common.ros_edge.PublisherWatch`), or a command taken while
the command subscription is matched with more than one publisher (not
applied), latches the safe state too and ends the run with state
``foreign_publisher`` (exit code 7). Every end publishes a
final ``/diagnostics`` status that the recorder uses to finish the bag, and
waits (at most ``bench.final_ack_timeout_s``) until every reliable
subscriber has acknowledged it and the last samples, so a process that exits
right after the run loses nothing in flight.
"""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from hyst_common import topics
from hyst_common.console import console_main, node_description
from hyst_common.realtime import RealtimeSession, spin_until
from hyst_common.ros_edge import (ClockCodec, LocalTap, PublisherWatch, RealtimeInput,
                                      VectorCodec, declare_parameter_set, qos_profile, run_node,
                                      tapped, vector_stamp_ns)
from hyst_common.stamps import split_ns
from hyst_common.topics import QosSpec
from hyst_plant_node.core.registry import PLANT_MODELS
from hyst_plant_node.node_params import BenchParams, PlantSelection
from hyst_plant_node.wallclock import MissedCommandPolicy, RoundTripTimes, TickSchedule

#: Exit codes of a run, shared by the nodes and the experiment runner.
EXIT_CODES = topics.STATE_EXIT_CODES


class PlantNode(Node):
    """ROS face of the plant emulator.

    Attributes
    ----------
    done : bool
        True once the run has ended (any state).
    state : str
        Run state: ``running``, ``finished``, ``safe_stop``,
        ``command_timeout`` or ``foreign_publisher``.
    commands : hyst_plant_node.wallclock.MissedCommandPolicy
        Commands applied and missed, and the policy over a miss.
    schedule : hyst_plant_node.wallclock.TickSchedule
        Wall clock: the ticks, their timing and overruns.
    """

    def __init__(self, tap: LocalTap | None = None, **kwargs) -> None:
        """``tap``: also hand every published message to a recorder in this process
        (:class:`~hyst_common.ros_edge.LocalTap`, composed graphs); ``kwargs`` go to
        :class:`rclpy.node.Node`."""
        super().__init__("hyst_plant", **kwargs)
        self.bench: BenchParams = declare_parameter_set(self, BenchParams, "bench")
        self.model_name = declare_parameter_set(self, PlantSelection).plant
        model = PLANT_MODELS[self.model_name]
        self.params = declare_parameter_set(self, model.params)
        self.sim = model.simulator(self.params)
        self._dt_ns = self.sim.dt_ns
        self._n_samples = self.sim.n_samples
        self._diag_every = max(1, int(round(self.bench.diagnostics_period_s
                                            / (self.sim.dt_ns * 1e-9))))
        qos = qos_profile(QosSpec(self.bench.qos_reliable, self.bench.qos_depth))
        self._pub_clock = tapped(tap, self.create_publisher(ClockMsg, topics.CLOCK, qos))
        # wall clock: the loop thread takes the commands itself, on a node of its own that
        # also publishes the samples (the controller matches the two by node), best effort:
        # a lost command is one miss, where a reliable reader would hold every later one
        # until the repair (the recorder's reader of the same topic stays reliable)
        # lockstep with bench.lockstep_thread: the same input, reliable (every answer is
        # waited for), served by a thread of its own (_lockstep_input_loop)
        threaded = self.bench.clock_mode == "lockstep" and self.bench.lockstep_thread
        self._lockstep_lock = threading.Lock()  # the input thread against the executor's
        # (wall clock: only the newest command is kept, depth 1)
        self._io = (RealtimeInput(self, JointState, topics.COMMAND,
                                  qos_profile(QosSpec(threaded and self.bench.qos_reliable,
                                                      self.bench.qos_depth if threaded else 1)),
                                  self._on_command_locked if threaded else self._on_command_data)
                    if self.bench.clock_mode == "wallclock" or threaded else None)
        self._pub_sensors = tapped(tap, (self._io.node if self._io else self).create_publisher(
            JointState, topics.SENSORS, qos))
        self._pub_truth = tapped(tap, self.create_publisher(JointState, topics.TRUTH, qos))
        self._pub_diag = tapped(tap, self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                                           qos))
        # the hot path: messages of fixed layout serialised and parsed by codecs
        # (no per-message rclpy conversion); any other layout is deserialised
        self._sub_command = self._io or self.create_subscription(
            JointState, topics.COMMAND, self._on_command_data, qos, raw=True)
        self._clock_codec = ClockCodec()
        self._sensor_codec = VectorCodec(self.sim.sensor_channels)
        self._truth_codec = VectorCodec(self.sim.truth_channels)
        self._command_codec = VectorCodec(self.sim.command_channels)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._lockstep = self.bench.clock_mode == "lockstep"
        # flow control: the progress of every recorder (by node name), served by the
        # executor; the recorders heard before the start are the ones waited for
        self._window = self.bench.recorder_window
        self._progress: dict[str, int] = {}
        self._recorders: frozenset[str] | None = None  # fixed at the start
        self._held_since = 0.0  # monotonic time a sample was first held for the window
        self.held_samples = 0   # samples held back for a recorder
        self._sub_progress = (self.create_subscription(
            KeyValue, topics.RECORDER_PROGRESS, self._on_progress,
            qos_profile(QosSpec(True, topics.RECORDER_PROGRESS_DEPTH)))
            if self._window else None)

        # counters
        self.samples_published = 0
        self.stale_commands = 0
        self.future_commands = 0
        period_s = self._dt_ns * 1e-9
        self.commands = MissedCommandPolicy(
            len(self.sim.command_channels), self.bench.missed_command_policy == "hold",
            self.bench.max_missed_commands, self.bench.start_timeout_s,
            self.bench.max_missed_fraction, period_s)
        self.rtt = RoundTripTimes(self._n_samples + 1)
        self.schedule = TickSchedule(period_s, self.bench.spin_s,
                                     1 if self._lockstep else self._n_samples + 1)
        self._published_t_ns = -1       # stamp of the newest published sample
        self._published_wall = 0.0      # monotonic time it was published (RTT, timeout)
        self.state = topics.STATE_RUNNING
        self.fault: str | None = None
        self.done = False
        self._command_index: np.ndarray | None = None
        self._latest: tuple[int, np.ndarray] | None = None  # wallclock: (stamp, u)
        self._next_ignored_warning = 0.0  # monotonic time the next warning may be logged
        self._loop_start_wall = 0.0
        self._loop_wall_s = 0.0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._status_lock = threading.Lock()  # wall clock: the final status is the last one
        self.scheduling = ""  # wall clock: the loop thread's scheduling (RealtimeSession)

        self.foreign_commands = 0       # commands of uncertain origin, not applied
        self._foreign_fault: str | None = None  # wall clock: the loop thread ends the run
        self._watch = (PublisherWatch(self, topics.BENCH_TOPICS, self._on_foreign)
                       if self.bench.publisher_check else None)
        self._start_timer = self.create_timer(0.01, self._try_start, clock=self._steady)
        self._start_deadline = time.monotonic() + self.bench.start_timeout_s
        self._watchdog = None
        self.get_logger().info(
            f"plant '{self.model_name}' ready: dt={self.sim.dt_ns * 1e-9:g} s, "
            f"{self._n_samples} samples, {self.bench.clock_mode}; waiting for "
            f"{self.bench.wait_for_subscribers} sensor subscriber(s)")

    # -- start ---------------------------------------------------------------
    def _peers_ready(self) -> bool:
        if not (self._pub_sensors.get_subscription_count() >= self.bench.wait_for_subscribers
                and (self.bench.wait_for_subscribers == 0
                     or self._sub_command.get_publisher_count() >= 1)):
            return False
        if not self._window:
            return True
        # every matched recorder is ready (its readers are matched), and the writers that
        # only a recorder reads have matched it (discovery is pair by pair)
        recorders = self._sub_progress.get_publisher_count()
        only_recorded = [self._pub_truth] + ([self._pub_clock] if self._lockstep else [])
        return (recorders >= 1 and len(self._progress) >= recorders
                and all(p.get_subscription_count() >= 1 for p in only_recorded))

    def _on_progress(self, msg: KeyValue) -> None:
        """A recorder's progress: samples it holds on every per-sample topic."""
        try:
            recorded = int(msg.value)
        except ValueError:
            return
        with self._lockstep_lock:
            if self._recorders is not None and msg.key not in self._recorders:
                return  # a recorder that joined after the start is not waited for
            self._progress[msg.key] = max(recorded, self._progress.get(msg.key, 0))
            if self._held_since and not self.done and self._window_open():
                self._publish_sample()

    def _window_open(self) -> bool:
        """Every recorder holds sample ``k - window`` (``k``: the next sample to publish)."""
        return not self._progress or (min(self._progress.values())
                                      > self.samples_published - self._window)

    def _try_start(self) -> None:
        if not self._peers_ready():
            if time.monotonic() > self._start_deadline:
                self._start_timer.cancel()
                self._end(topics.STATE_TIMEOUT,
                          f"no controller/recorder after {self.bench.start_timeout_s:g} s")
            return
        self._start_timer.cancel()
        self._loop_start_wall = time.monotonic()
        with self._lockstep_lock:
            self._recorders = frozenset(self._progress)
        if self._lockstep:
            period = min(0.05, self.bench.command_timeout_s / 4)
            self._watchdog = self.create_timer(period, self._check_timeout, clock=self._steady)
            with self._lockstep_lock:  # its answer may come before this publish returns
                if self._io is not None:
                    self._thread = threading.Thread(target=self._lockstep_input_loop,
                                                    daemon=True, name="plant-commands")
                    self._thread.start()
                self._publish_sample()
        else:
            # the running status is published from this executor, off the loop thread
            self._watchdog = self.create_timer(self.bench.diagnostics_period_s,
                                               self._publish_running_status, clock=self._steady)
            self._thread = threading.Thread(target=self._wallclock_loop, daemon=True,
                                            name="plant-wallclock")
            self._thread.start()

    # -- publishing ----------------------------------------------------------
    def _publish_sample(self) -> None:
        if self._lockstep and self._window and not self._window_open():
            # flow control: held until every recorder has caught up (_on_progress)
            if not self._held_since:
                self._held_since = time.monotonic()
                self.held_samples += 1
            return
        self._held_since = 0.0
        t_ns = self.sim.t_ns
        if self._lockstep:
            self._pub_clock.publish(self._clock_codec.encode(t_ns))
        sensors = self._sensor_codec.encode(t_ns, self.sim.measure())
        # set before publishing: the answer may arrive before publish() returns
        self._published_t_ns = t_ns
        self._published_wall = time.monotonic()
        self._pub_sensors.publish(sensors)
        self._pub_truth.publish(self._truth_codec.encode(t_ns, self.sim.truth()))
        self.samples_published += 1
        if self._lockstep and self.sim.k % self._diag_every == 0:
            self._publish_status(DiagnosticStatus.OK, "running")

    def _publish_status(self, level: bytes, message: str) -> None:
        st = DiagnosticStatus(level=level, name="hyst_plant", message=message,
                              hardware_id=f"emulated {self.model_name} bench")
        counts = {
            "state": self.state, "samples": self.samples_published,
            "clock_messages": self.samples_published if self._lockstep else 0,
            "commands": self.commands.received, "stale_commands": self.stale_commands,
            "future_commands": self.future_commands,
            "missed_commands": self.commands.missed, "bad_commands": self.sim.bad_commands,
            "foreign_commands": self.foreign_commands,
            "overruns": self.schedule.overruns,
            "max_tick_s": f"{self.schedule.max_tick_s:.9f}",
            "loop_wall_s": f"{self._loop_wall_s:.6f}", "sim_time_s": f"{self.sim.t_ns * 1e-9:.9f}",
            "clock_mode": self.bench.clock_mode, "fault": self.fault or "",
            "held_samples": self.held_samples,
            **self.rtt.stats(percentile=self.done or self.state != topics.STATE_RUNNING),
        }
        if not self._lockstep:
            counts.update(self.schedule.times.stats(
                percentile=self.state != topics.STATE_RUNNING))
            counts["scheduling"] = self.scheduling
        st.values = [KeyValue(key=k, value=str(v)) for k, v in counts.items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp.sec, arr.header.stamp.nanosec = split_ns(self.sim.t_ns)
        self._pub_diag.publish(arr)

    # -- commands ------------------------------------------------------------
    def _command_vector(self, msg: JointState) -> np.ndarray | None:
        """Command values in the simulator's channel order, or None if malformed."""
        if self._command_index is None or len(msg.name) != len(self._command_index):
            try:
                self._command_index = np.array(
                    [list(msg.name).index(c) for c in self.sim.command_channels])
            except ValueError:
                self._command_index = None
                return None
        if len(msg.position) != len(msg.name):
            return None
        return np.asarray(msg.position, dtype=float)[self._command_index]

    # -- foreign publishers ----------------------------------------------------
    def _on_foreign(self, foreign) -> None:
        """The graph poll found a publisher the run did not start (executor thread)."""
        self.get_logger().error(f"foreign publisher: {foreign.text()}")
        with self._lockstep_lock:
            self._foreign(foreign.text())

    def _foreign(self, reason: str) -> None:
        """End the run in the safe state, ``foreign_publisher`` (the loop thread's, if any)."""
        if self.done:
            return
        if not self._lockstep and self._thread is not None and self._thread.is_alive():
            self._foreign_fault = self._foreign_fault or reason  # the loop ends at its tick
            return
        self._start_timer.cancel()
        self.sim.enter_safe_state(f"foreign publisher: {reason}")
        self._end(topics.STATE_FOREIGN, f"foreign publisher: {reason}")

    def _on_command_data(self, data: bytes) -> None:
        if self.done:
            return
        if self._watch is not None and self._watch.uncertain(
                topics.COMMAND, self._sub_command.get_publisher_count()):
            # a stranger's command may be this one: not applied
            self.foreign_commands += 1
            self._foreign(f"a command came while {self._sub_command.get_publisher_count()} "
                          f"publishers were matched on {topics.COMMAND}")
            return
        decoded = self._command_codec.decode(data)
        if decoded is not None:
            self._on_command_vector(*decoded)
            return
        self._on_command(deserialize_message(data, JointState))

    def _on_command(self, msg: JointState) -> None:
        """Handle a deserialised command message (the codec's fallback path)."""
        if self.done:
            return
        stamp = vector_stamp_ns(msg)
        self._on_command_vector(stamp, self._command_vector(msg)
                                if stamp == self._published_t_ns else None)

    def _on_command_vector(self, stamp: int, u: np.ndarray | None) -> None:
        """A command stamped ``stamp`` [ns]; ``u`` in channel order, None if malformed."""
        expected = self._published_t_ns
        if stamp != expected:
            if stamp > expected:
                self.future_commands += 1
            else:
                self.stale_commands += 1
            # throttled here: rclpy's own throttle inspects the caller's frame and
            # source file on every call (hundreds of us), before it filters
            now = time.monotonic()
            if now >= self._next_ignored_warning:
                self._next_ignored_warning = now + 1.0
                self.get_logger().warning(
                    f"ignored command stamped {stamp} ns while waiting for {expected} ns")
            return
        self.rtt.add(time.monotonic() - self._published_wall)
        if u is None:
            # wrong channel list: the simulator's own check latches the safe state
            u = np.full(len(self.sim.command_channels) + 1, np.nan)
        if not self._lockstep:
            self._latest = (stamp, u)
            return
        self.sim.advance(self.commands.command(u))
        if self.sim.safe_state:
            self._end(topics.STATE_SAFE_STOP, self.sim.fault)
        elif self.sim.k >= self._n_samples:
            self._end(topics.STATE_FINISHED, None)
        else:
            self._publish_sample()

    def _on_command_locked(self, data: bytes) -> None:
        with self._lockstep_lock:
            self._on_command_data(data)

    def _lockstep_input_loop(self) -> None:
        """Lockstep with ``bench.lockstep_thread``: answer each command as it comes."""
        self._io.serve(lambda: self._stop.is_set() or self.done)

    def _check_timeout(self) -> None:
        with self._lockstep_lock:
            if self.done:
                return
            if self._held_since:  # waiting for a recorder, not for a command
                waited = time.monotonic() - self._held_since
                if waited > self.bench.recorder_timeout_s:
                    lag = self.samples_published - min(self._progress.values())
                    self._end(topics.STATE_RECORDER_TIMEOUT,
                              f"a recorder stayed {lag} samples behind for {waited:.3f} s "
                              f"(bench.recorder_window={self._window}, "
                              f"bench.recorder_timeout_s={self.bench.recorder_timeout_s:g} s)")
                return
            waited = time.monotonic() - self._published_wall
            if waited > self.bench.command_timeout_s:
                self._end(topics.STATE_TIMEOUT,
                          f"no command for sample t={self.sim.t_ns * 1e-9:.6f} s within "
                          f"bench.command_timeout_s={self.bench.command_timeout_s:g} s")

    # -- wall-clock loop -----------------------------------------------------
    def _publish_running_status(self) -> None:
        """Wall clock: the periodic status, from the executor (the loop thread only ticks)."""
        with self._status_lock:
            if self.state == topics.STATE_RUNNING and not self._stop.is_set():
                self._publish_status(DiagnosticStatus.OK, "running")

    def _wallclock_loop(self) -> None:
        """The real-time loop: one tick per sample, paced by the monotonic clock.

        Between ticks the thread handles the commands as they come
        (:class:`~hyst_common.ros_edge.RealtimeInput`, no executor) until
        ``bench.spin_s`` before the next tick, then busy-waits to it. A tick
        applies the answer to the previous sample (or counts a miss), integrates,
        publishes the sample and is timed. The schedule, its statistics and the
        missed-command policy are the ROS-free cores of
        :mod:`hyst_plant_node.wallclock` (:attr:`schedule`, :attr:`commands`). The thread
        runs under :class:`~hyst_common.realtime.RealtimeSession`
        (``bench.realtime.*``); the periodic status is published by the executor.
        """
        io = self._io
        schedule = self.schedule
        with RealtimeSession(self.bench.realtime) as rt:
            self.scheduling = rt.scheduling.text
            (self.get_logger().warning if rt.scheduling.note else self.get_logger().info)(
                f"wall-clock loop at {1.0 / schedule.period_s:g} Hz: {self.scheduling}")
            schedule.start(time.monotonic())
            self._publish_sample()
            while not self._stop.is_set():
                io.wait_until(schedule.next())  # commands handled as they come
                schedule.begin(spin_until(schedule.due_s))
                io.wait(0.0)  # a command that came during the spin
                latest = self._latest
                answered = latest is not None and latest[0] == self.sim.t_ns
                command = self.commands.command(latest[1] if answered else None)
                if self._foreign_fault is not None:
                    self.sim.enter_safe_state(f"foreign publisher: {self._foreign_fault}")
                    self._end(topics.STATE_FOREIGN, f"foreign publisher: {self._foreign_fault}")
                    return
                self.sim.advance(command)
                if self.sim.safe_state:
                    self._end(topics.STATE_SAFE_STOP, self.sim.fault)
                    return
                timeout = self.commands.timeout()
                if timeout is not None:
                    self._end(topics.STATE_TIMEOUT, timeout)
                    return
                if self.sim.k >= self._n_samples:
                    self._end(*self.commands.end_state(self.sim.k))
                    return
                self._publish_sample()
                schedule.end(time.monotonic())

    # -- end -----------------------------------------------------------------
    def _end(self, state: str, fault: str | None) -> None:
        if self.done:
            return
        self.state = state
        self.fault = fault
        if self._loop_start_wall:
            self._loop_wall_s = time.monotonic() - self._loop_start_wall
        self._stop.set()
        if self._watchdog is not None:
            self._watchdog.cancel()
        if self._watch is not None:
            self._watch.cancel()
        level = DiagnosticStatus.OK if state == topics.STATE_FINISHED else DiagnosticStatus.ERROR
        with self._status_lock:  # after any running status the executor is publishing
            self._publish_status(level, fault or state)
        ack_start = time.monotonic()
        deadline = ack_start + self.bench.final_ack_timeout_s
        acked = True
        for pub in (self._pub_diag, self._pub_sensors, self._pub_truth, self._pub_clock):
            left = max(0.0, deadline - time.monotonic())
            acked &= pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        ack_s = time.monotonic() - ack_start
        log = self.get_logger().info if state == topics.STATE_FINISHED else self.get_logger().error
        log(f"run ended: {state}{': ' + fault if fault else ''} after {self.samples_published} "
            f"samples, {self.commands.received} commands, {self.commands.missed} missed, "
            f"{self.stale_commands} stale, {self.future_commands} future, "
            f"{self.schedule.overruns} overruns, {self.held_samples} held for a recorder; "
            + (f"every subscriber acknowledged in {ack_s:.3f} s" if acked else
               f"not every subscriber acknowledged after {ack_s:.3f} s"))
        self.done = True

    @property
    def exit_code(self) -> int:
        """Process exit code for the run's end state."""
        return EXIT_CODES.get(self.state, 1)

    def destroy_node(self) -> None:
        """Stop the input thread (wall-clock loop, lockstep input), destroy its node, then this."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=self.bench.final_ack_timeout_s + 1.0)
        if self._io is not None:
            self._io.destroy()
        super().destroy_node()


@console_main
def main(args: list[str] | None = None) -> int:
    """Run the plant node until its run ends; the exit code tells how it ended."""
    return run_node(PlantNode, args, prog="plant_node", description=node_description(
        "The bench's plant emulator (node hyst_plant): amplifiers, hysteretic actuators, "
        "mechanics and sensors; it answers each command with the next sensor sample "
        "(lockstep) or ticks at the sample rate (wallclock), and ends the run with exit "
        "code 0 finished, 3 safe stop, 4 command timeout, 2 invalid parameter.",
        subscribes=[topics.COMMAND],
        publishes=[f"{topics.CLOCK} (lockstep)", topics.SENSORS, topics.TRUTH,
                   topics.DIAGNOSTICS]))


if __name__ == "__main__":
    sys.exit(main())
