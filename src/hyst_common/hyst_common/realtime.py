"""Real-time scheduling and pacing of the wall-clock threads (no rclpy).

A wall-clock run is only as steady as the threads that close the loop get
the CPU when they need it. Under Linux's normal scheduler (``SCHED_OTHER``) a
thread woken by its timer waits behind every other runnable thread of the
machine (the recorder, a build, other runs): on two loaded cores that is
milliseconds. Four things decide the loop's timing, and this module handles
each:

* **Policy.** :class:`RealtimeSession` puts the calling thread (the plant's
  loop, the controller's sample thread) under ``SCHED_FIFO`` at
  :attr:`RealtimeParams.priority`, and the process's other threads (the
  middleware's receive and event threads, the executor) one priority below,
  so a message on its way to the loop is not queued behind the machine's
  load either. ``SCHED_RESET_ON_FORK`` keeps child processes out of it. When
  the policy is not permitted (not root, no ``CAP_SYS_NICE``, ``ulimit -r``
  below the priority), the threads keep the normal scheduler and
  :attr:`Scheduling.text` says so and why; the run goes on.
* **Affinity.** :attr:`RealtimeParams.cpu` pins the thread to one CPU (off
  by default: on two cores the scheduler places the plant and the controller
  better than a fixed split).
* **The GIL.** A thread that wakes needs the interpreter lock; CPython lets
  the thread holding it run on for the switch interval (5 ms by default)
  before it must hand it over. The session sets
  :attr:`RealtimeParams.switch_interval_s` while it lasts.
* **Wake-up latency.** A timer wake-up comes tens of microseconds late;
  :func:`spin_until` busy-waits the last ``spin_s`` before a deadline, after
  the thread has slept (or waited for messages) until just before it.

Everything is undone when the session ends (the policy of each thread it
changed, the affinity, the switch interval), so a process that runs a
wall-clock loop in a thread (a composed run, a test) is left as it was.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from dataclasses import dataclass

from hyst_common.params import param, parameter_set

#: Thread ids of the running sessions' threads in this process (never demoted
#: by another session of the same process, e.g. plant and controller composed).
_SESSION_TIDS: set[int] = set()
_LOCK = threading.Lock()


@parameter_set
class RealtimeParams:
    """Scheduling of a node's real-time thread in wall-clock mode."""

    priority: int = param(80, "SCHED_FIFO priority of the real-time thread; the process's "
                          "other threads (middleware, executor) run one below it; 0: the "
                          "normal scheduler. Falls back to the normal scheduler, with a "
                          "warning, where the policy is not permitted", "", 0, 99)
    cpu: int = param(-1, "CPU the real-time thread is pinned to (-1: any)", "", -1, 1023)
    switch_interval_s: float = param(5e-5, "CPython's GIL switch interval while the "
                                     "real-time thread runs (the default 5 ms lets another "
                                     "thread of the process keep the interpreter that long)",
                                     "s", 1e-6, 0.1)


@dataclass(frozen=True)
class Scheduling:
    """What a :class:`RealtimeSession` obtained.

    Attributes
    ----------
    policy : str
        ``SCHED_FIFO`` or ``SCHED_OTHER``.
    priority : int
        Priority of the real-time thread (0 under ``SCHED_OTHER``).
    cpus : tuple of int
        CPUs the thread may run on.
    note : str
        Why the requested policy or pinning was not obtained (empty when it was).
    """

    policy: str
    priority: int
    cpus: tuple[int, ...]
    note: str = ""

    @property
    def text(self) -> str:
        """One line for logs and ``/diagnostics``, e.g. ``SCHED_FIFO 80, cpus 0-1``."""
        cpus = (f"{self.cpus[0]}-{self.cpus[-1]}" if len(self.cpus) > 1
                and list(self.cpus) == list(range(self.cpus[0], self.cpus[-1] + 1))
                else ",".join(map(str, self.cpus)))
        head = f"{self.policy} {self.priority}" if self.policy == "SCHED_FIFO" else self.policy
        return f"{head}, cpus {cpus}" + (f" ({self.note})" if self.note else "")


def _process_tids() -> list[int]:
    """Thread ids of this process (Linux ``/proc/self/task``)."""
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return []


class RealtimeSession:
    """Real-time scheduling of the calling thread while a ``with`` block runs.

    Enter it in the thread that must keep time; see the module docstring
    for what it changes and undoes.

    Parameters
    ----------
    params : RealtimeParams
        Priority, CPU and GIL switch interval.

    Attributes
    ----------
    scheduling : Scheduling
        What was obtained (set on entry).
    """

    def __init__(self, params: RealtimeParams) -> None:
        self.params = params
        self.scheduling = Scheduling("SCHED_OTHER", 0, ())
        self._tid = 0
        self._saved: dict[int, tuple[int, int]] = {}
        self._affinity: set[int] | None = None
        self._switch = sys.getswitchinterval()

    def __enter__(self) -> "RealtimeSession":
        p = self.params
        self._tid = threading.get_native_id()
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(p.switch_interval_s)
        notes = []
        policy, priority = "SCHED_OTHER", 0
        if p.priority > 0:
            try:
                self._raise(self._tid, p.priority)
                policy, priority = "SCHED_FIFO", p.priority
            except (PermissionError, OSError) as e:
                notes.append(f"SCHED_FIFO {p.priority} not permitted ({e.strerror or e}): "
                             "run as root, with CAP_SYS_NICE or an rtprio limit "
                             f">= {p.priority}; normal scheduler")
            if policy == "SCHED_FIFO":
                with _LOCK:
                    _SESSION_TIDS.add(self._tid)
                    others = [t for t in _process_tids() if t not in _SESSION_TIDS]
                for tid in others:
                    try:
                        self._raise(tid, max(1, p.priority - 1))
                    except (PermissionError, OSError):
                        pass  # a thread that ended meanwhile
        if p.cpu >= 0:
            allowed = os.sched_getaffinity(0)
            if p.cpu in allowed:
                self._affinity = allowed
                os.sched_setaffinity(0, {p.cpu})
            else:
                notes.append(f"cpu {p.cpu} not available (allowed {sorted(allowed)})")
        self.scheduling = Scheduling(policy, priority, tuple(sorted(os.sched_getaffinity(0))),
                                     "; ".join(notes))
        return self

    def _raise(self, tid: int, priority: int) -> None:
        before = (os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
        os.sched_setscheduler(tid, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK,
                              os.sched_param(priority))
        self._saved.setdefault(tid, before)

    def __exit__(self, *exc) -> None:
        for tid, (policy, priority) in self._saved.items():
            try:
                os.sched_setscheduler(tid, policy, os.sched_param(priority))
            except (PermissionError, OSError):
                pass  # the thread has ended
        self._saved.clear()
        with _LOCK:
            _SESSION_TIDS.discard(self._tid)
        if self._affinity is not None:
            os.sched_setaffinity(0, self._affinity)
            self._affinity = None
        sys.setswitchinterval(self._switch)


def spin_until(deadline_s: float) -> float:
    """Busy-wait until the monotonic clock reaches ``deadline_s`` [s]; returns the time [s].

    For the last few tens of microseconds before a tick, after sleeping until
    ``deadline_s - spin_s``: a timer wake-up alone comes that much late.
    """
    now = time.monotonic()
    while now < deadline_s:
        now = time.monotonic()
    return now
