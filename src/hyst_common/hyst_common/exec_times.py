"""Execution times of a loop's steps (no rclpy): the plant's ticks and the controller's samples.

:class:`ExecTimes` keeps running minima, maxima and sums, so a periodic
status costs nothing in the loop, and the first ``capacity`` times for the
99th percentile of a final status. The plant's wall-clock loop times its
ticks with it (:class:`hyst_plant_node.wallclock.TickTimes`), the controller
the samples it answers (``hyst_controller_node.controller_node``).
"""

from __future__ import annotations

import math

import numpy as np


class ExecTimes:
    """Execution times [s]: minimum, mean, maximum, and the 99th percentile of those kept.

    Parameters
    ----------
    capacity : int, optional
        Most times kept for the percentile (0: none, no ``exec_p99_s``).
    """

    def __init__(self, capacity: int = 0) -> None:
        self._kept_times = np.empty(max(0, capacity))
        self.n = 0
        self._kept = 0
        self._min = math.inf
        self._max = 0.0
        self._sum = 0.0

    def add(self, exec_s: float) -> None:
        """One step that took ``exec_s`` [s]."""
        self.n += 1
        self._sum += exec_s
        if exec_s < self._min:
            self._min = exec_s
        if exec_s > self._max:
            self._max = exec_s
        if self._kept < len(self._kept_times):
            self._kept_times[self._kept] = exec_s
            self._kept += 1

    def stats(self, percentile: bool = False) -> dict[str, str]:
        """``exec_min_s``, ``exec_mean_s``, ``exec_max_s`` as text (empty before a step).

        ``percentile`` adds ``exec_p99_s`` over the times kept (sorts them:
        for a final status) when any are kept.
        """
        if not self.n:
            return {}
        out = {"exec_min_s": f"{self._min:.9f}", "exec_mean_s": f"{self._sum / self.n:.9f}",
               "exec_max_s": f"{self._max:.9f}"}
        if percentile and self._kept:
            out["exec_p99_s"] = f"{float(np.percentile(self._kept_times[:self._kept], 99)):.9f}"
        return out


__all__ = ["ExecTimes"]
