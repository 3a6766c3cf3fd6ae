"""The plant's wall-clock loop without ROS: tick schedule, timing statistics, missed commands.

:mod:`hyst_plant_node.plant_node` runs these from its loop thread; each is
driven by plain monotonic times [s] and command vectors, so tests drive them
without ``rclpy.init`` (``tests/core/test_wallclock.py``).

* :class:`TickSchedule` says when each tick is due, times it
  (:class:`TickTimes`), counts the overruns and skips the ticks already past;
* :class:`RoundTripTimes` keeps the round-trip latency of every sample;
* :class:`MissedCommandPolicy` says what a tick applies when the answer to the
  previous sample has not come (``bench.missed_command_policy``) and when the
  misses end the run (``bench.max_missed_commands``,
  ``bench.start_timeout_s``, ``bench.max_missed_fraction``).
"""

from __future__ import annotations

import math

import numpy as np

from hyst_common import topics
from hyst_common.exec_times import ExecTimes


class RoundTripTimes:
    """Round-trip latencies of a run in a buffer allocated once.

    Parameters
    ----------
    capacity : int
        Most latencies kept (one per sample of the run).
    """

    def __init__(self, capacity: int) -> None:
        self._values = np.empty(max(1, capacity))
        self.n = 0

    def add(self, latency_s: float) -> None:
        """Record one round trip [s] (beyond the capacity it is dropped)."""
        if self.n < len(self._values):
            self._values[self.n] = latency_s
            self.n += 1

    def stats(self, percentile: bool = True) -> dict[str, str]:
        """``rtt_samples`` and the mean, maximum and 99th percentile [s] as text.

        ``percentile=False`` leaves out the percentile (it sorts the buffer).
        """
        if self.n == 0:
            return {"rtt_samples": "0"}
        v = self._values[:self.n]
        out = {"rtt_samples": str(self.n), "rtt_mean_s": f"{float(v.mean()):.9f}",
               "rtt_max_s": f"{float(v.max()):.9f}"}
        if percentile:
            out["rtt_p99_s"] = f"{float(np.percentile(v, 99)):.9f}"
        return out


class TickTimes:
    """Wall-clock loop timing of a run in buffers allocated once.

    Per tick: its start time, its lateness against the schedule (jitter) and
    its execution time (apply the command, integrate, publish;
    :class:`hyst_common.exec_times.ExecTimes`, as the controller times its
    samples). Running minima, maxima and sums are kept per tick, so a
    periodic status costs nothing in the loop; the percentiles (sorting the
    buffers) are computed for the final status only.

    Parameters
    ----------
    capacity : int
        Most ticks kept for the percentiles.
    """

    def __init__(self, capacity: int) -> None:
        self._late = np.empty(max(1, capacity))
        self.exec = ExecTimes(max(1, capacity))
        self.n = 0
        self._kept = 0
        self._first = self._last = 0.0
        self._p_min, self._p_max = math.inf, 0.0
        self._l_sum, self._l_max = 0.0, -math.inf

    def add(self, start_s: float, late_s: float, exec_s: float) -> None:
        """One tick: monotonic start [s], lateness [s], execution time [s]."""
        if self.n:
            period = start_s - self._last
            if period < self._p_min:
                self._p_min = period
            if period > self._p_max:
                self._p_max = period
        else:
            self._first = start_s
        self._last = start_s
        self.n += 1
        self._l_sum += late_s
        if late_s > self._l_max:
            self._l_max = late_s
        if self._kept < len(self._late):
            self._late[self._kept] = late_s
            self._kept += 1
        self.exec.add(exec_s)

    def stats(self, percentile: bool = True) -> dict[str, str]:
        """Achieved period, jitter and execution time [s] as text (empty before 2 ticks).

        Keys: ``ticks``, ``period_mean_s``, ``period_min_s``, ``period_max_s``,
        ``jitter_mean_s``, ``jitter_max_s``, ``exec_min_s``, ``exec_mean_s``,
        ``exec_max_s``, and with ``percentile`` (sorts the buffers, for the
        final status) ``jitter_p50_s``, ``jitter_p99_s``, ``exec_p99_s``.
        Jitter is the tick's start minus its scheduled time.
        """
        n = self.n
        if n < 2:
            return {}
        out = {"period_mean_s": (self._last - self._first) / (n - 1),
               "period_min_s": self._p_min, "period_max_s": self._p_max,
               "jitter_mean_s": self._l_sum / n, "jitter_max_s": self._l_max}
        if percentile:
            p50, p99 = np.percentile(self._late[:self._kept], [50, 99])
            out.update(jitter_p50_s=p50, jitter_p99_s=p99)
        return {"ticks": str(n), **{k: f"{float(v):.9f}" for k, v in out.items()},
                **self.exec.stats(percentile)}


class TickSchedule:
    """When the ticks of a wall-clock loop are due, and how each one went.

    One tick per period on the monotonic clock: :meth:`next` moves to the
    next tick and says until when the loop may wait for input (``spin_s``
    before the tick; the rest is a busy-wait,
    :func:`hyst_common.realtime.spin_until`), :meth:`begin` and :meth:`end`
    time the tick. A tick overruns when it ends after the next tick's
    scheduled time; the ticks already past are then skipped.

    Parameters
    ----------
    period_s : float
        Tick period [s].
    spin_s : float
        Busy-wait before each tick [s] (at most the period).
    capacity : int
        Most ticks kept for the percentiles (:class:`TickTimes`).

    Attributes
    ----------
    due_s : float
        Scheduled monotonic time of the current tick [s].
    times : TickTimes
        The timing of every tick.
    overruns : int
        Ticks that ended after the next tick's scheduled time.
    max_tick_s : float
        Longest tick [s].
    """

    def __init__(self, period_s: float, spin_s: float, capacity: int) -> None:
        self.period_s = period_s
        self.spin_s = min(spin_s, period_s)
        self.times = TickTimes(capacity)
        self.due_s = 0.0
        self.overruns = 0
        self.max_tick_s = 0.0
        self._start_s = 0.0
        self._late_s = 0.0

    def start(self, now_s: float) -> None:
        """The loop starts at ``now_s`` [s]: the first tick is due one period later."""
        self.due_s = now_s

    def next(self) -> float:
        """Move to the next tick; returns the time [s] until which input may be waited for."""
        self.due_s += self.period_s
        return self.due_s - self.spin_s

    def begin(self, now_s: float) -> None:
        """The tick starts at ``now_s`` [s] (its lateness is ``now_s - due_s``)."""
        self._start_s = now_s
        self._late_s = now_s - self.due_s

    def end(self, now_s: float) -> None:
        """The tick ends at ``now_s`` [s]: record it, count an overrun and skip past ticks."""
        tick = now_s - self._start_s
        self.times.add(self._start_s, self._late_s, tick)
        if tick > self.max_tick_s:
            self.max_tick_s = tick
        if now_s > self.due_s + self.period_s:
            self.overruns += 1
            # resynchronise: skip the ticks that are already past
            self.due_s += self.period_s * int((now_s - self.due_s) // self.period_s)


class MissedCommandPolicy:
    """What drives the amplifiers at each tick, and when the misses end the run.

    A tick applies the answer to the previous sample when it has come;
    otherwise it counts a miss and applies 0 V (``hold=False``, the ``safe``
    policy) or the last command applied (``hold=True``).

    Parameters
    ----------
    n_commands : int
        Command channels (the length of the 0 V vector).
    hold : bool
        Hold the last command over a miss instead of 0 V.
    max_missed : int
        Consecutive misses, after the first answer, that end the run.
    start_timeout_s : float
        Before the first answer: how long [s] of misses end the run.
    max_missed_fraction : float
        A run that missed more than this fraction of its commands ends
        ``missed_commands``.
    period_s : float
        Tick period [s].

    Attributes
    ----------
    received : int
        Commands applied.
    missed : int
        Ticks whose command had not come.
    missed_in_row : int
        Consecutive misses up to the current tick.
    """

    def __init__(self, n_commands: int, hold: bool, max_missed: int, start_timeout_s: float,
                 max_missed_fraction: float, period_s: float) -> None:
        self.hold = hold
        self.max_missed = max_missed
        self.start_timeout_s = start_timeout_s
        self.max_missed_fraction = max_missed_fraction
        self.period_s = period_s
        self._zero = np.zeros(n_commands)
        self._applied = self._zero
        self.received = 0
        self.missed = 0
        self.missed_in_row = 0

    def command(self, u: np.ndarray | None) -> np.ndarray:
        """The command to apply: ``u`` (the answer came) or, for a miss (None), 0 V or the last."""
        if u is not None:
            self._applied = u
            self.received += 1
            self.missed_in_row = 0
        else:
            self.missed += 1
            self.missed_in_row += 1
            if not self.hold:
                self._applied = self._zero
        return self._applied

    def timeout(self) -> str | None:
        """Why the misses so far end the run (state ``command_timeout``), or None.

        A controller still starting up (matching, first sample) gets the
        start timeout; the miss limit is for one that stopped answering.
        """
        if self.received == 0:
            if self.missed_in_row * self.period_s >= self.start_timeout_s:
                return (f"no command since the start within "
                        f"bench.start_timeout_s={self.start_timeout_s:g} s")
        elif self.missed_in_row >= self.max_missed:
            return (f"{self.missed_in_row} consecutive missed commands "
                    f"(bench.max_missed_commands={self.max_missed})")
        return None

    def end_state(self, samples: int) -> tuple[str, str | None]:
        """State and fault of a run that ran all its ``samples``: finished, unless it
        missed more than ``max_missed_fraction`` of its commands."""
        fraction = self.missed / max(1, samples)
        if fraction > self.max_missed_fraction:
            return (topics.STATE_MISSED_COMMANDS,
                    f"missed {self.missed} of {samples} commands "
                    f"({fraction:.1%} > bench.max_missed_fraction="
                    f"{self.max_missed_fraction:g})")
        return topics.STATE_FINISHED, None
