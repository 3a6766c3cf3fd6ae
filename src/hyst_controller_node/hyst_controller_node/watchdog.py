"""The controller node's sensor watchdog without ROS.

:class:`SensorWatchdog` is the state machine of
:mod:`hyst_controller_node.controller_node` (the ``state`` on
``/diagnostics``; the node times the samples it answers with
:class:`hyst_common.exec_times.ExecTimes`). It is driven by plain
monotonic times [s], so tests drive it without ``rclpy.init``
(``tests/core/test_controller_watchdog.py``).

States::

    waiting --first sample--> running --silent sensor_timeout_s--> sensor_timeout
                                 ^                                      |
                                 +-------------- a sample --------------+
    any state but foreign_publisher --the plant's final state--> plant_ended
    any state --the first foreign publisher--> foreign_publisher (latched)
"""

from __future__ import annotations

from dataclasses import dataclass

from hyst_common import topics

#: Controller states on /diagnostics (key ``state``).
STATE_WAITING, STATE_RUNNING, STATE_SENSOR_TIMEOUT = "waiting", "running", "sensor_timeout"
STATE_PLANT_ENDED = topics.STATE_PLANT_ENDED
STATE_FOREIGN = topics.STATE_FOREIGN
#: States whose status is an error (no output, or output 0 V).
FAULT_STATES = (STATE_SENSOR_TIMEOUT, STATE_FOREIGN)


@dataclass(frozen=True)
class Transition:
    """A change of state: the new state and the message to log and publish."""

    state: str
    message: str

    @property
    def error(self) -> bool:
        """The new state is a fault (logged as an error, status level ERROR)."""
        return self.state in FAULT_STATES


class SensorWatchdog:
    """The controller's state: is the sensor stream running, and may it be answered.

    Parameters
    ----------
    sensor_timeout_s : float
        Silence after a sample [s] that stops the output (``sensor_timeout``).

    Attributes
    ----------
    state : str
        ``waiting``, ``running``, ``sensor_timeout``, ``plant_ended`` or
        ``foreign_publisher``.
    sensor_timeouts : int
        Times the stream stopped for ``sensor_timeout_s``.
    foreign : str or None
        The first foreign publisher seen (latched).
    last_sample_s : float
        Monotonic time of the newest sample [s].
    interval_max_s : float
        Longest time between two samples [s].
    """

    def __init__(self, sensor_timeout_s: float) -> None:
        self.sensor_timeout_s = sensor_timeout_s
        self.state = STATE_WAITING
        self.sensor_timeouts = 0
        self.foreign: str | None = None
        self.last_sample_s = 0.0
        self.interval_max_s = 0.0
        self._samples = 0

    def sample(self, now_s: float) -> bool:
        """A sample came at ``now_s`` [s]; True when it (re)starts the stream.

        Then the caller makes ready (the first one: waits for the command
        subscribers), calls :meth:`resume`, and applies its transition.
        """
        if self._samples:
            self.interval_max_s = max(self.interval_max_s, now_s - self.last_sample_s)
        self._samples += 1
        self.last_sample_s = now_s
        return self.state not in (STATE_RUNNING, STATE_PLANT_ENDED, STATE_FOREIGN)

    def resume(self, now_s: float) -> Transition:
        """The stream runs (again) from ``now_s`` [s]: the silence counts from then."""
        self.last_sample_s = now_s
        self.state = STATE_RUNNING
        return Transition(STATE_RUNNING, "sensor stream running")

    def check(self, now_s: float) -> Transition | None:
        """The periodic check at ``now_s`` [s]: ``sensor_timeout`` after a silence, or None."""
        silent = now_s - self.last_sample_s
        if self.state == STATE_RUNNING and silent > self.sensor_timeout_s:
            self.sensor_timeouts += 1
            self.state = STATE_SENSOR_TIMEOUT
            return Transition(STATE_SENSOR_TIMEOUT,
                              f"no sensor sample for {silent:.3f} s (sensor_timeout_s="
                              f"{self.sensor_timeout_s:g} s); output stopped")
        return None

    @property
    def listens_to_plant(self) -> bool:
        """The plant's status may still end the run (not ended, no foreign publisher)."""
        return self.state not in (STATE_PLANT_ENDED, STATE_FOREIGN)

    def plant_state(self, plant_state: str | None, steps: int) -> Transition | None:
        """The plant reported ``plant_state``: ``plant_ended`` when it is final, else None."""
        if not self.listens_to_plant or plant_state not in topics.FINAL_STATES:
            return None
        self.state = STATE_PLANT_ENDED
        return Transition(STATE_PLANT_ENDED, f"the plant ended the run ({plant_state}) after "
                          f"{steps} steps; output stopped")

    def latch_foreign(self, reason: str) -> Transition | None:
        """A publisher the run did not start: ``foreign_publisher`` the first time, else None."""
        if self.foreign is not None:
            return None
        self.foreign = reason
        self.state = STATE_FOREIGN
        return Transition(STATE_FOREIGN, f"foreign publisher: {reason}; output 0 V")
