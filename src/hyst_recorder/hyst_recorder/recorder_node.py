"""The bench recorder: every bench topic into one rosbag2 MCAP bag per run.

The node subscribes to each topic of :data:`hyst_common.topics.BENCH_TOPICS`
with ``raw=True`` and the bench QoS (the plant publishes ``/clock`` and
``/diagnostics`` with that QoS too, and the end-of-run check below needs
every ``/clock`` message, so they are subscribed reliable like the rest; a
best-effort ``/clock`` source such as ``ros2 bag play --clock`` is then not
recorded unless ``qos_reliable`` is false). Each message goes into the bag
unchanged with

* ``log_time`` = the node clock when the message is taken (wall time), or,
  under ``use_sim_time``, the newest ``/clock`` time the recorder has taken
  (the simulated time at which the message arrived), as ``ros2 bag record``
  stamps it;
* ``publish_time`` = the publisher's DDS source timestamp (wall time), which
  Jazzy's rclpy hands to a two-argument subscription callback in its
  ``MessageInfo``; the log time when that is missing.

End of run: the plant publishes a ``/diagnostics`` status named
``hyst_plant`` whose ``state`` is ``finished``, ``safe_stop`` or
``command_timeout`` when the run ends, with the counts it published
(``samples``; ``clock_messages``, which is 0 in wallclock mode) and received
(``commands``). The recorder then waits, up to ``end_timeout_s`` of wall
time, until it holds at least that many messages on each topic
(``/bench/sensors``, ``/bench/truth``: samples; ``/clock``: clock_messages,
or samples when absent; ``/bench/command``, ``/controller/internals``:
commands) and, when it has recorded a controller status, the controller's
last one (state ``plant_ended``, at most :data:`FINAL_STATUS_GRACE_S` more),
finishes the bag, logs what it got against what was announced and sets
:attr:`RecorderNode.done`.

Flow control (lockstep): once every one of its readers has a matched
publisher, the recorder publishes its progress on
:data:`~hyst_common.topics.RECORDER_PROGRESS` (``diagnostic_msgs/KeyValue``:
its node name and the samples it holds on every per-sample topic,
:func:`~hyst_common.topics.recorded_samples`) every ``progress_every``
samples and every :data:`PROGRESS_PERIOD_S` while it changes (at least every
:data:`PROGRESS_KEEPALIVE_S`). The plant publishes sample *k* only when every
recorder it has matched holds sample *k* - ``bench.recorder_window``, so no
writer or reader history (keep-last ``qos_depth``) ever holds more than the
window of unrecorded messages: lossless whatever the load. The first progress
message is also the recorder's "ready": the plant starts no run before it.

A bag that lacks messages the plant announced says so in its metadata:
``hyst.complete: 'false'`` with the per-topic ``hyst.missing_counts`` (and
``hyst.expected_counts``); the node then exits with 5 (incomplete), as it
does when it finishes the bag before the plant's final state (the rest of
the run is not in it; stopped by a signal, it exits 128 + the signal).

Cost: the bench publishes five messages per sample, and rclpy's
``SingleThreadedExecutor`` rebuilds its wait set for every message it
delivers, which cost the recorder more than writing the bag. So each
callback, after writing its message, drains every subscription
(takes whatever messages are queued, in topic order) before it returns to
the executor: one wake-up per batch instead of one per message. Their log
time is the newest ``/clock`` taken before them. ``drain_queues: false``
turns this off. Under ``use_sim_time`` the recorder's own ``/clock``
messages set its node clock; rclpy's time source subscription to
``/clock`` (a second delivery and a deserialising callback per sample) is
removed.

Strangers: the recorder watches who publishes on every bench topic
(``publisher_check``, :class:`~hyst_common.ros_edge.PublisherWatch`).
It records every message (nothing is hidden) but acts on none of uncertain
origin: a plant final status taken while ``/diagnostics`` has a foreign
publisher, or more matched publishers than the plant and the controller, does
not end the bag (one whose state is ``foreign_publisher`` does), and such a
``/clock`` does not move the log time. Every foreign publisher seen is named
in the bag's ``hyst.foreign_publishers`` (a JSON list) and makes the exit code
7.

In a composed graph (:func:`hyst_experiments.runner.run_composed`) the
recorder is given the nodes' :class:`~hyst_common.ros_edge.LocalTap`:
it subscribes to nothing through DDS and receives every message the nodes
of its process publish as a function call, in publishing order, with the
wall-clock publish time and the publisher's sequence number (rclpy has no
intra-process transport; each DDS delivery and executor callback cost more
than the recorder's work on the message).
"""

from __future__ import annotations

import importlib
import json
import struct
import sys
import threading
import time
from datetime import datetime
from functools import partial
from pathlib import Path
from typing import Any

import rclpy
import rclpy.logging
from diagnostic_msgs.msg import DiagnosticArray, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.time import Time

from hyst_recorder.bag.completeness import finished_completeness
from hyst_recorder.bag.writer import BagWriter, TopicInfo, bag_name_problem
from hyst_common import topics
from hyst_common.console import console_main, node_description
from hyst_common.params import ParameterError, flatten, param, parameter_set, shown
from hyst_common.ros_edge import (LocalTap, PublisherWatch, declare_parameter_set,
                                      qos_profile, run_node)
from hyst_common.topics import QosSpec

#: Name of the plant's status in ``/diagnostics``.
PLANT_STATUS = topics.PLANT_STATUS
#: Plant states that end a run.
FINAL_STATES = topics.FINAL_STATES
_CHECK_PERIOD_S = 0.01
#: ``builtin_interfaces/Time`` of a serialised ``rosgraph_msgs/Clock`` (after the CDR header).
_STAMP = struct.Struct("<iI")
#: Longest wait, once the announced counts are in, for the controller's last status
#: (``plant_ended``, its answer to the plant's final one) when a controller was heard [s].
FINAL_STATUS_GRACE_S = 0.5
#: Longest wait for the controller's writers before subscribing to the samples [s]
#: (see :meth:`RecorderNode._subscribe_sensors`).
SENSORS_GATE_TIMEOUT_S = 10.0
#: Period of the progress timer: a changed progress is published at least this often [s].
PROGRESS_PERIOD_S = 0.01
#: An unchanged progress is published again after this long [s] (a plant that matched
#: the progress topic late still gets the recorder's "ready").
PROGRESS_KEEPALIVE_S = 0.2


@parameter_set
class RecorderParams:
    """Parameters of the recorder node.

    Attributes are documented by their :func:`param` descriptions.
    """

    output_dir: str = param("bags", "directory that receives the run's bag directory",
                            read_only=True)
    run_name: str = param("", "bag directory name; empty: hyst_<yyyy_mm_dd-hh_mm_ss> (local "
                          "time)", read_only=True)
    qos_reliable: bool = param(True, "reliable (true) or best-effort subscriptions, as the plant's")
    qos_depth: int = param(1000, "history depth of the subscriptions", "", 1, 100000)
    end_timeout_s: float = param(5.0, "wall time to wait for the announced message counts "
                                 "after the plant's final state, counted from the last "
                                 "message received (a recorder still draining a backlog "
                                 "keeps waiting)", "s", 0.0, 600.0)
    source_timestamps: bool = param(True, "record each message's DDS source timestamp as its "
                                    "publish time (needs MessageInfo callbacks, which this "
                                    "rclpy's EventsExecutor cannot deliver; false: publish "
                                    "time = log time)")
    progress_every: int = param(50, "publish the recording progress (lockstep flow control, "
                                "/bench/recorder_progress) each time it grows by this many "
                                "samples (and every 10 ms while it changes)", "", 1, 100000)
    publisher_check: bool = param(True, "watch who publishes on the bench topics: name "
                                  "foreign publishers in the bag (hyst.foreign_publishers) "
                                  "and act on no status or clock of uncertain origin")
    drain_queues: bool = param(True, "after each message, take every message already queued "
                               "on the subscriptions (one executor wake-up per burst; for the "
                               "SingleThreadedExecutor, false under the EventsExecutor)")

    def validate(self) -> None:
        """Cross-parameter rules (after every range check)."""
        if not self.output_dir:
            raise ParameterError("parameter 'output_dir' must not be empty")
        problem = bag_name_problem(self.run_name) if self.run_name else None
        if problem:
            raise ParameterError(f"parameter 'run_name' = {shown(self.run_name)} {problem}")


def default_run_name(now: datetime | None = None) -> str:
    """Timestamped run name, ``hyst_YYYY_MM_DD-HH_MM_SS`` (as rosbag2 names its bags)."""
    return (now or datetime.now()).strftime("hyst_%Y_%m_%d-%H_%M_%S")


def _message_class(type_name: str) -> type:
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class RecorderNode(Node):
    """Records the bench topics into ``<output_dir>/<run_name>/``.

    Parameters
    ----------
    tap : LocalTap, optional
        Take the bench topics from this tap (the nodes of this process)
        instead of subscribing to them.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``,
        ``parameter_overrides``, ...).

    Raises
    ------
    ParameterError
        For an invalid parameter.
    FileExistsError
        When the bag directory exists and is not empty.
    """

    def __init__(self, tap: LocalTap | None = None, **kwargs: Any) -> None:
        super().__init__("hyst_recorder", **kwargs)
        self.params: RecorderParams = declare_parameter_set(self, RecorderParams)
        self.run_name = self.params.run_name or default_run_name()
        self._write_error = ""  # why the bag could not be written, once it could not
        self.bag_dir = Path(self.params.output_dir) / self.run_name
        custom = {"hyst.run_name": self.run_name}
        custom.update({f"hyst.recorder.{k}": str(v) for k, v in flatten(self.params).items()})
        self._writer = BagWriter(self.bag_dir, custom_data=custom)
        self._writer.open()
        try:
            self._clock = self.get_clock()
            # under use_sim_time the log time is the newest /clock this recorder took (its
            # own /clock subscription, so a drained burst is stamped as it arrived)
            self._sim_time = bool(self.get_parameter("use_sim_time").value)
            self._sim_ns = self._clock.now().nanoseconds if self._sim_time else 0
            if self._sim_time:
                # rclpy's time source takes /clock through a subscription of its own
                # (a second delivery and a deserialising callback per sample); the
                # recorder's /clock messages set the node clock instead (_record)
                self._time_source.detach_node()
            self._steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._lock = threading.Lock()
            self._done = False
            self._complete = False  # what finish() writes as hyst.complete
            self._end_state: str | None = None
            self._expected: dict[str, int] = {}
            self._missing: dict[str, int] = {}
            self._deadline = 0.0
            self._received_at_deadline = 0
            self._controller_seen = False     # a hyst_controller status was recorded
            self._controller_final = False    # ... and its plant_ended one
            self._end_started = 0.0
            self._end_timer = None
            qos = qos_profile(QosSpec(self.params.qos_reliable, self.params.qos_depth))
            self._qos = qos
            # flow control: the progress the plant waits for (published once every reader
            # has a matched publisher: that first message is the recorder's "ready")
            self._progress_name = self.get_fully_qualified_name()
            self._pub_progress = self.create_publisher(
                KeyValue, topics.RECORDER_PROGRESS,
                qos_profile(QosSpec(True, topics.RECORDER_PROGRESS_DEPTH)))
            self._ready = tap is not None
            self._progress_sent = -1
            self._progress_sent_at = 0.0
            self._progress_timer = self.create_timer(PROGRESS_PERIOD_S, self._progress_tick,
                                                     clock=self._steady)
            self._topic_subs = []
            self._local = tap is not None   # messages of this process only: no stranger's
            self.ignored_statuses = 0       # final statuses of uncertain origin
            self._watch = (PublisherWatch(self, topics.BENCH_TOPICS, self._on_foreign)
                           if self.params.publisher_check else None)
            for topic, type_name in topics.BENCH_TOPICS.items():
                self._writer.add_topic(TopicInfo(topic, type_name, qos))
                if tap is not None:
                    tap.subscribe(topic, partial(self._on_local_message, topic))
                elif topic != topics.SENSORS:
                    self._subscribe(topic)
            if tap is None:
                # reliability fix (H3): see _subscribe_sensors
                self._sensors_deadline = time.monotonic() + SENSORS_GATE_TIMEOUT_S
                self._sensors_timer = self.create_timer(
                    _CHECK_PERIOD_S, self._subscribe_sensors, clock=self._steady)
            self.get_logger().info(f"recording {len(topics.BENCH_TOPICS)} topics into "
                                   f"{self.bag_dir}")
        except BaseException:
            # interrupted (SIGINT) or failed half-way: still leave a readable bag
            self._writer.set_custom_data("hyst.end_state", "interrupted")
            self._writer.finish()
            raise

    # -- state ---------------------------------------------------------------
    @property
    def done(self) -> bool:
        """True once the bag is finished."""
        return self._done

    @property
    def counts(self) -> dict[str, int]:
        """Messages recorded per topic so far."""
        return dict(self._writer.counts)

    @property
    def expected(self) -> dict[str, int]:
        """Per-topic counts announced by the plant's final status (empty before it)."""
        return dict(self._expected)

    @property
    def missing(self) -> dict[str, int]:
        """Per-topic messages short of the announced counts when the bag was finished."""
        return dict(self._missing)

    @property
    def end_state(self) -> str | None:
        """The plant's final state, None before it was seen."""
        return self._end_state

    @property
    def foreign(self) -> list[str]:
        """The foreign publishers seen on the bench topics (one line each)."""
        return [f.text() for f in self._watch.foreign] if self._watch is not None else []

    def _on_foreign(self, foreign) -> None:
        self.get_logger().error(f"foreign publisher: {foreign.text()}; the bag names it")

    def _uncertain(self, topic: str) -> bool:
        """True when a message just taken on ``topic`` may be a stranger's."""
        if self._watch is None or self._local:
            return False
        sub = next((sub for t, sub in self._topic_subs if t == topic), None)
        return self._watch.uncertain(topic, sub.get_publisher_count() if sub else 0)

    # -- subscribing ---------------------------------------------------------
    def _subscribe(self, topic: str) -> None:
        """Subscribe to ``topic`` (raw); the drain visits the topics in their bag order."""
        callback = (partial(self._on_message, topic) if self.params.source_timestamps
                    else partial(self._on_message_no_info, topic))
        sub = self.create_subscription(_message_class(topics.BENCH_TOPICS[topic]), topic,
                                       callback, self._qos, raw=True)
        order = list(topics.BENCH_TOPICS)
        self._topic_subs = sorted([*self._topic_subs, (topic, sub)],
                                  key=lambda ts: order.index(ts[0]))

    def _subscribe_sensors(self) -> None:
        """Subscribe to the sensor samples once the controller's writers are matched.

        The plant starts its run when its sensor subscribers (controller and
        recorder) are there; it cannot see whether the recorder has matched the
        controller's writers, which DDS discovers pair by pair. On a loaded
        machine the recorder then missed every ``/bench/command`` and
        ``/controller/internals`` message of some runs. So the recorder's
        sensor subscription, which the plant waits for, comes only once its
        command and internals readers each have a matched publisher (or after
        :data:`SENSORS_GATE_TIMEOUT_S`, with a warning, for a bench without a
        controller).
        """
        gated = [sub for topic, sub in self._topic_subs
                 if topic in (topics.COMMAND, topics.INTERNALS)]
        matched = all(sub.get_publisher_count() >= 1 for sub in gated)
        if not matched and time.monotonic() < self._sensors_deadline:
            return
        self._sensors_timer.cancel()
        if not matched:
            self.get_logger().warning(
                f"no publisher of {topics.COMMAND} and {topics.INTERNALS} matched after "
                f"{SENSORS_GATE_TIMEOUT_S:g} s; subscribing to {topics.SENSORS} anyway")
        self._subscribe(topics.SENSORS)

    # -- recording -----------------------------------------------------------
    def _on_message_no_info(self, topic: str, data: bytes) -> None:
        self._on_message(topic, data, {})

    def _on_local_message(self, topic: str, data: bytes, publish_ns: int, sequence: int) -> None:
        """A message handed over by the :class:`LocalTap` of a composed graph."""
        self._record(topic, data, {"source_timestamp": publish_ns,
                                   "publication_sequence_number": sequence}
                     if self.params.source_timestamps else {})

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        self._record(topic, data, info)
        if self.params.drain_queues:
            self._drain()
        if self._ready and self._progress() - self._progress_sent >= self.params.progress_every:
            self._publish_progress()

    # -- flow control --------------------------------------------------------
    def _progress(self) -> int:
        """Samples held on every per-sample topic (``/clock`` too under simulated time)."""
        return topics.recorded_samples(self._writer.counts, self._sim_time)

    def _publish_progress(self) -> None:
        progress = self._progress()
        self._progress_sent = progress
        self._progress_sent_at = time.monotonic()
        self._pub_progress.publish(KeyValue(key=self._progress_name, value=str(progress)))

    def _progress_tick(self) -> None:
        """Publish a changed progress (and, now and then, an unchanged one); become ready."""
        if self._done:
            self._progress_timer.cancel()
            return
        if not self._ready:
            subs = [sub for _, sub in self._topic_subs]
            self._ready = len(subs) == len(topics.BENCH_TOPICS) and all(
                sub.get_publisher_count() >= 1 for sub in subs)
            if not self._ready:
                return
            self.get_logger().info("every reader matched: publishing the recording progress")
        if (self._progress() != self._progress_sent
                or time.monotonic() - self._progress_sent_at >= PROGRESS_KEEPALIVE_S):
            self._publish_progress()

    def _record(self, topic: str, data: bytes, info: dict) -> None:
        if self._sim_time:
            if topic == topics.CLOCK and len(data) >= 12 and not self._uncertain(topic):
                sec, nanosec = _STAMP.unpack_from(data, 4)
                t_ns = sec * 1_000_000_000 + nanosec
                if t_ns > self._sim_ns:
                    self._sim_ns = t_ns
                    self._clock.set_ros_time_override(Time(nanoseconds=t_ns,
                                                           clock_type=ClockType.ROS_TIME))
            log_ns = self._sim_ns
        else:
            log_ns = self._clock.now().nanoseconds
        with self._lock:
            if self._done:
                return
            try:
                self._writer.write(topic, data, log_ns, info.get("source_timestamp") or log_ns,
                                   info.get("publication_sequence_number") or 0)
            except OSError as e:  # a full disk, a folder gone read-only: stop recording
                self._write_error = f"{e.strerror or e}"
        if self._write_error:
            self.get_logger().error(f"cannot write the bag {self.bag_dir}: {self._write_error}; "
                                    "recording stopped (hyst_bag_info --repair recovers the "
                                    "chunks written)")
            self.finish()
            return
        if topic == topics.DIAGNOSTICS and not (self._end_state and self._controller_final):
            self._on_diagnostics(data)

    def _drain(self, limit: int = 10000) -> None:
        """Take and record the messages already queued on every subscription."""
        taken = 1
        while taken and limit > 0 and not self._done:
            taken = 0
            for topic, sub in self._topic_subs:
                try:
                    with sub.handle:
                        got = sub.handle.take_message(sub.msg_type, sub.raw)
                except Exception:  # destroyed under us (shutdown): stop draining
                    return
                if got is not None:
                    taken += 1
                    self._record(topic, got[0], got[1] if self.params.source_timestamps else {})
            limit -= taken

    def _on_diagnostics(self, data: bytes) -> None:
        arr = deserialize_message(data, DiagnosticArray)
        for status in arr.status:
            if status.name == topics.CONTROLLER_STATUS:
                self._controller_seen = True
                if any(kv.key == "state" and kv.value == topics.STATE_PLANT_ENDED
                       for kv in status.values):
                    self._controller_final = True
                continue
            if status.name != PLANT_STATUS or self._end_state is not None:
                continue
            values = {kv.key: kv.value for kv in status.values}
            state = values.get("state")
            if state in FINAL_STATES:
                if state != topics.STATE_FOREIGN and self._uncertain(topics.DIAGNOSTICS):
                    self.ignored_statuses += 1
                    self.get_logger().error(
                        f"ignored a final plant status '{state}' of uncertain origin (a "
                        f"foreign publisher on {topics.DIAGNOSTICS})")
                    continue
                self._start_end(state, values)

    def _start_end(self, state: str, values: dict[str, str]) -> None:
        expected = topics.expected_counts(values)
        if topics.SENSORS not in expected or topics.COMMAND not in expected:
            self.get_logger().warning(
                f"final plant status '{state}' lacks integer 'samples'/'commands' "
                f"({values}); finishing without waiting for counts")
        self._end_state = state
        self._expected = expected
        self._end_started = time.monotonic()
        self._deadline = self._end_started + self.params.end_timeout_s
        self._received_at_deadline = self._received()
        self.get_logger().info(f"plant ended the run ({state}); waiting up to "
                               f"{self.params.end_timeout_s:g} s for {expected}")
        if not self._check_end():
            self._end_timer = self.create_timer(_CHECK_PERIOD_S, self._check_end,
                                                clock=self._steady)

    def _short(self) -> dict[str, int]:
        counts = self._writer.counts
        return {t: n - counts[t] for t, n in self._expected.items() if counts[t] < n}

    def _received(self) -> int:
        """Messages recorded so far on the topics whose counts the plant announced."""
        counts = self._writer.counts
        return sum(counts[t] for t in self._expected)

    def _check_end(self) -> bool:
        if self._done:
            return True
        now = time.monotonic()
        if not self._short():
            if (self._controller_seen and not self._controller_final
                    and now < self._end_started + FINAL_STATUS_GRACE_S):
                return False  # the controller's last status is on its way
            self.finish()
            return True
        received = self._received()
        if received > self._received_at_deadline:   # still draining: wait on
            self._received_at_deadline = received
            self._deadline = now + self.params.end_timeout_s
        if now < self._deadline:
            return False
        self.finish()
        return True

    # -- end -----------------------------------------------------------------
    def finish(self) -> None:
        """Finish the bag (idempotent): log the counts, write its metadata, set :attr:`done`."""
        with self._lock:
            if self._done:
                return
            self._done = True
            if self._end_timer is not None:
                self._end_timer.cancel()
            self._missing = self._short()
            counts = dict(self._writer.counts)
            # the rule every tool reads the bag with (bag_completeness)
            self._complete = finished_completeness(self._end_state, self._missing,
                                                   self._expected).complete
            w = self._writer
            w.set_custom_data("hyst.end_state", self._end_state or "interrupted")
            w.set_custom_data("hyst.expected_counts", json.dumps(self._expected, sort_keys=True))
            w.set_custom_data("hyst.missing_counts", json.dumps(self._missing, sort_keys=True))
            w.set_custom_data("hyst.complete", "true" if self._complete else "false")
            if self._watch is not None:
                self._watch.cancel()
                w.set_custom_data("hyst.foreign_publishers", json.dumps(self.foreign))
                w.set_custom_data("hyst.ignored_statuses", str(self.ignored_statuses))
            try:
                w.finish()
            except OSError as e:
                self._write_error = self._write_error or f"{e.strerror or e}"
        if self._write_error:
            (self.get_logger() if self.context.ok() else rclpy.logging.get_logger(
                self.get_name())).error(f"bag {self.bag_dir} is cut short: "
                                        f"{self._write_error}")
            return
        got = ", ".join(f"{t} {counts[t]}" + (f"/{self._expected[t]}" if t in self._expected
                                              else "") for t in counts)
        # after a SIGINT the context is shut down and /rosout is gone
        log = (self.get_logger() if self.context.ok()
               else rclpy.logging.get_logger(self.get_name()))
        if self._end_state is None:
            log.warning(f"bag {self.bag_dir} finished before the plant's final state: {got}")
        elif self._missing:
            lost = ", ".join(f"{t} {n}" for t, n in self._missing.items())
            log.warning(f"bag {self.bag_dir} finished {self.params.end_timeout_s:g} s after its last message "
                        f"with messages missing ({lost}): {got}")
        else:
            log.info(f"bag {self.bag_dir} complete ({self._end_state}): {got}")

    @property
    def exit_code(self) -> int:
        """The recorder's exit code once the bag is finished (:attr:`done`).

        0 when the bag holds every announced message, 7 when a foreign
        publisher was seen, 5 (incomplete) when ``hyst.complete`` is false
        (messages missing, the bag finished before the plant's final state,
        or the run ended as ``recorder_timeout``), 1 when the bag could not
        be written.
        """
        code = (topics.EXIT_FAILURE if self._write_error
                else topics.EXIT_FOREIGN if self.foreign else topics.EXIT_FINISHED)
        return topics.run_exit_code(code, incomplete=not self._complete)

    def destroy_node(self) -> None:
        """Finish the bag, then destroy the node."""
        self.finish()
        super().destroy_node()


@console_main
def main(args: list[str] | None = None) -> int:
    """Record until the run ends, SIGINT or SIGTERM; the bag is finished in every case.

    Returns
    -------
    int
        0 when the bag holds every announced message, 5 (incomplete) when
        messages are missing or the bag was finished before the plant's final
        state, 7 when a foreign publisher was seen (named in the
        bag), 1 when the bag could not be written, 2 for an invalid parameter or
        an existing bag directory, 128 + the signal when stopped by SIGHUP (129),
        SIGINT (130) or SIGTERM (143); the bag is finished then too.
    """
    return run_node(RecorderNode, args, prog="recorder", description=node_description(
        "The bench recorder (node hyst_recorder): every bench topic into one rosbag2 MCAP "
        "bag per run, <output_dir>/<run_name>, finished when the plant's final status "
        "says the run ended, or on SIGINT / SIGTERM.",
        subscribes=list(topics.BENCH_TOPICS), publishes=[topics.RECORDER_PROGRESS]))


if __name__ == "__main__":
    sys.exit(main())
