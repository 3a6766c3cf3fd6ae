"""Parameters of the controller node that are not control laws (no rclpy)."""

from __future__ import annotations

from hyst_controller_node.core.registry import CONTROLLERS
from hyst_common.params import group, param, parameter_set
from hyst_common.realtime import RealtimeParams


@parameter_set(prefix="fault_injection")
class FaultInjectionParams:
    """Faults the controller node injects on purpose, for reliability tests.

    Off by default; never set them on a real bench.
    """

    drop_probability: float = param(0.0, "fault injection: probability that a computed "
                                    "command is not published (seeded draws)", "", 0.0, 1.0)
    seed: int = param(0, "fault injection: seed of the drop draws", "", 0, 2**31 - 1)


@parameter_set
class ControllerNodeParams:
    """Which controller runs and how it talks (top-level parameters)."""

    controller: str = param("stage", "controller core", choices=tuple(CONTROLLERS))
    qos_reliable: bool = param(True, "reliable (true) or best-effort bench topics")
    qos_depth: int = param(1000, "history depth of the bench topics", "", 1, 100000)
    sensor_timeout_s: float = param(0.5, "steady (wall) time without a sensor sample after "
                                    "which the controller stops its output and reports "
                                    "sensor_timeout on /diagnostics", "s", 1e-3, 3600.0)
    wait_for_recorder: bool = param(True, "before the first answer, also wait (at most "
                                    "sensor_timeout_s) until a second /bench/command "
                                    "subscriber and a /controller/internals subscriber (the "
                                    "recorder) are matched, so the bag gets the first commands")
    diagnostics_period_s: float = param(0.1, "steady (wall) time between /diagnostics "
                                        "statuses", "s", 1e-3, 3600.0)
    fault_injection: FaultInjectionParams = group(FaultInjectionParams)
    realtime_thread: bool = param(False, "take the sensor samples in a thread of the node's "
                                  "own at real-time priority (realtime.*) instead of the "
                                  "executor; the runner sets it for wall-clock runs and "
                                  "process launches")
    realtime_best_effort: bool = param(True, "realtime_thread: take the samples best effort, "
                                       "newest only (a lost or overtaken sample is one "
                                       "unanswered sample, as a wall-clock run wants; "
                                       "false: with the bench QoS, as a lockstep run, which "
                                       "waits for every answer, needs)")
    publisher_check: bool = param(True, "treat a publisher the run did not start on "
                                  "/bench/sensors or /diagnostics as a fault: 0 V answers, "
                                  "state foreign_publisher (hyst_common.publishers)")
    realtime: RealtimeParams = group(RealtimeParams)
