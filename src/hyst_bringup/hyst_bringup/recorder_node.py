"""The bench recorder: every bench topic into one rosbag2 MCAP bag per run.

The node subscribes to each topic of :data:`hyst_interfaces.topics.BENCH_TOPICS`
with ``raw=True`` and the bench QoS (the plant publishes ``/clock`` and
``/diagnostics`` with that QoS too, and the end-of-run check below needs
every ``/clock`` message, so they are subscribed reliable like the rest; a
best-effort ``/clock`` source such as ``ros2 bag play --clock`` is then not
recorded unless ``qos_reliable`` is false). Each message goes into the bag
unchanged with

* ``log_time`` = the node clock when the callback runs (simulated time under
  ``use_sim_time``, else wall time), as ``ros2 bag record`` stamps it;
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
commands), finishes the bag, logs what it got against what was announced and
sets :attr:`RecorderNode.done`.
"""

from __future__ import annotations

import importlib
import json
import sys
import threading
import time
from datetime import datetime
from functools import partial
from pathlib import Path
from typing import Any

import rclpy
import rclpy.logging
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from hyst_bringup.bag.writer import BagWriter, TopicInfo
from hyst_interfaces import topics
from hyst_interfaces.params import ParameterError, flatten, param, parameter_set
from hyst_interfaces.ros_edge import declare_parameter_set, qos_profile, run_node
from hyst_interfaces.topics import QosSpec

#: Name of the plant's status in ``/diagnostics``.
PLANT_STATUS = "hyst_plant"
#: Plant states that end a run.
FINAL_STATES = frozenset({topics.STATE_FINISHED, topics.STATE_SAFE_STOP, topics.STATE_TIMEOUT})
_CHECK_PERIOD_S = 0.01


@parameter_set
class RecorderParams:
    """Parameters of the recorder node.

    Attributes are documented by their :func:`param` descriptions.
    """

    output_dir: str = param("bags", "directory that receives the run's bag directory")
    run_name: str = param("", "bag directory name; empty: hyst_<yyyy_mm_dd-hh_mm_ss> (local time)")
    qos_reliable: bool = param(True, "reliable (true) or best-effort subscriptions, as the plant's")
    qos_depth: int = param(1000, "history depth of the subscriptions", "", 1, 100000)
    end_timeout_s: float = param(5.0, "wall time to wait for the announced message counts "
                                 "after the plant's final state", "s", 0.0, 600.0)
    source_timestamps: bool = param(True, "record each message's DDS source timestamp as its "
                                    "publish time (needs MessageInfo callbacks, which this "
                                    "rclpy's EventsExecutor cannot deliver; false: publish "
                                    "time = log time)")

    def validate(self) -> None:
        """Cross-parameter rules (after every range check)."""
        if not self.output_dir:
            raise ParameterError("parameter 'output_dir' must not be empty")
        if "/" in self.run_name or self.run_name in (".", ".."):
            raise ParameterError(
                f"parameter 'run_name' = {self.run_name!r} must be a plain directory name")


def default_run_name(now: datetime | None = None) -> str:
    """Timestamped run name, ``hyst_YYYY_MM_DD-HH_MM_SS`` (as rosbag2 names its bags)."""
    return (now or datetime.now()).strftime("hyst_%Y_%m_%d-%H_%M_%S")


def _message_class(type_name: str) -> type:
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _int_value(values: dict[str, str], key: str) -> int | None:
    try:
        return int(values[key])
    except (KeyError, ValueError):
        return None


class RecorderNode(Node):
    """Records the bench topics into ``<output_dir>/<run_name>/``.

    Parameters
    ----------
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

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("hyst_recorder", **kwargs)
        self.params: RecorderParams = declare_parameter_set(self, RecorderParams)
        self.run_name = self.params.run_name or default_run_name()
        self.bag_dir = Path(self.params.output_dir) / self.run_name
        custom = {"hyst.run_name": self.run_name}
        custom.update({f"hyst.recorder.{k}": str(v) for k, v in flatten(self.params).items()})
        self._writer = BagWriter(self.bag_dir, custom_data=custom)
        self._writer.open()
        try:
            self._clock = self.get_clock()
            self._steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._lock = threading.Lock()
            self._done = False
            self._end_state: str | None = None
            self._expected: dict[str, int] = {}
            self._missing: dict[str, int] = {}
            self._deadline = 0.0
            self._end_timer = None
            qos = qos_profile(QosSpec(self.params.qos_reliable, self.params.qos_depth))
            self._subs = []
            for topic, type_name in topics.BENCH_TOPICS.items():
                self._writer.add_topic(TopicInfo(topic, type_name, qos))
                callback = (partial(self._on_message, topic) if self.params.source_timestamps
                            else partial(self._on_message_no_info, topic))
                self._subs.append(self.create_subscription(
                    _message_class(type_name), topic, callback, qos, raw=True))
            self.get_logger().info(f"recording {len(self._subs)} topics into {self.bag_dir}")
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

    # -- recording -----------------------------------------------------------
    def _on_message_no_info(self, topic: str, data: bytes) -> None:
        self._on_message(topic, data, {})

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        log_ns = self._clock.now().nanoseconds
        with self._lock:
            if self._done:
                return
            self._writer.write(topic, data, log_ns, info.get("source_timestamp") or log_ns,
                               info.get("publication_sequence_number") or 0)
        if topic == topics.DIAGNOSTICS and self._end_state is None:
            self._on_diagnostics(data)

    def _on_diagnostics(self, data: bytes) -> None:
        arr = deserialize_message(data, DiagnosticArray)
        for status in arr.status:
            if status.name != PLANT_STATUS:
                continue
            values = {kv.key: kv.value for kv in status.values}
            state = values.get("state")
            if state in FINAL_STATES:
                self._start_end(state, values)
                return

    def _start_end(self, state: str, values: dict[str, str]) -> None:
        samples = _int_value(values, "samples")
        clock = _int_value(values, "clock_messages")
        commands = _int_value(values, "commands")
        if samples is None or commands is None:
            self.get_logger().warning(
                f"final plant status '{state}' lacks integer 'samples'/'commands' "
                f"({values}); finishing without waiting for counts")
        expected: dict[str, int] = {}
        if samples is not None:
            expected[topics.SENSORS] = samples
            expected[topics.TRUTH] = samples
            expected[topics.CLOCK] = samples if clock is None else clock
        if commands is not None:
            expected[topics.COMMAND] = commands
            expected[topics.INTERNALS] = commands
        self._end_state = state
        self._expected = expected
        self._deadline = time.monotonic() + self.params.end_timeout_s
        self.get_logger().info(f"plant ended the run ({state}); waiting up to "
                               f"{self.params.end_timeout_s:g} s for {expected}")
        if not self._check_end():
            self._end_timer = self.create_timer(_CHECK_PERIOD_S, self._check_end,
                                                clock=self._steady)

    def _short(self) -> dict[str, int]:
        counts = self._writer.counts
        return {t: n - counts[t] for t, n in self._expected.items() if counts[t] < n}

    def _check_end(self) -> bool:
        if self._done:
            return True
        if self._short() and time.monotonic() < self._deadline:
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
            w = self._writer
            w.set_custom_data("hyst.end_state", self._end_state or "interrupted")
            w.set_custom_data("hyst.expected_counts", json.dumps(self._expected, sort_keys=True))
            w.set_custom_data("hyst.missing_counts", json.dumps(self._missing, sort_keys=True))
            w.finish()
        got = ", ".join(f"{t} {counts[t]}" + (f"/{self._expected[t]}" if t in self._expected
                                              else "") for t in counts)
        # after a SIGINT the context is shut down and /rosout is gone
        log = (self.get_logger() if self.context.ok()
               else rclpy.logging.get_logger(self.get_name()))
        if self._end_state is None:
            log.warning(f"bag {self.bag_dir} finished before the plant's final state: {got}")
        elif self._missing:
            lost = ", ".join(f"{t} {n}" for t, n in self._missing.items())
            log.warning(f"bag {self.bag_dir} finished after {self.params.end_timeout_s:g} s "
                        f"with messages missing ({lost}): {got}")
        else:
            log.info(f"bag {self.bag_dir} complete ({self._end_state}): {got}")

    @property
    def exit_code(self) -> int:
        """0 when the bag holds every announced message, 1 when some are missing."""
        return 1 if self._missing else 0

    def destroy_node(self) -> None:
        """Finish the bag, then destroy the node."""
        self.finish()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Record until the run ends, SIGINT or SIGTERM; the bag is finished in every case.

    Returns
    -------
    int
        0 when the bag holds every announced message, 1 when messages are
        missing, 2 for an invalid parameter or an existing bag directory,
        128 + the signal when stopped by SIGINT (130) or SIGTERM (143); the
        bag is finished then too.
    """
    return run_node(RecorderNode, args)


if __name__ == "__main__":
    sys.exit(main())
