"""Parameters of the plant node that are not physics (no rclpy)."""

from __future__ import annotations

from hyst_common.params import ParameterError, group, param, parameter_set
from hyst_common.realtime import RealtimeParams
from hyst_plant_node.core.registry import PLANT_MODELS


@parameter_set
class PlantSelection:
    """Which plant model the node emulates (top-level parameter ``plant``)."""

    plant: str = param("reluctance", "plant model", choices=tuple(PLANT_MODELS))


@parameter_set(prefix="bench")
class BenchParams:
    """How the plant node runs (the ``bench.*`` parameters)."""

    clock_mode: str = param("lockstep", "simulated lockstep time or wall-clock real time",
                            choices=("lockstep", "wallclock"))
    command_timeout_s: float = param(5.0, "lockstep: wall time to wait for a command", "s",
                                     1e-3, 3600.0)
    max_missed_commands: int = param(200, "wallclock: consecutive missed commands (after the "
                                     "first answer) that end "
                                     "the run", "", 1, 10**9)
    missed_command_policy: str = param(
        "safe", "wallclock: what drives the amplifiers over a sample whose command has not "
        "come at the next tick: 0 V (safe) or the last command (hold)",
        choices=("safe", "hold"))
    wait_for_subscribers: int = param(2, "sensor subscribers (controller, recorder) to wait "
                                      "for before the first sample", "", 0, 64)
    start_timeout_s: float = param(30.0, "wall time to wait for the subscribers", "s",
                                   0.1, 3600.0)
    diagnostics_period_s: float = param(0.1, "period of the running /diagnostics status, "
                                        "in the run's own time", "s", 1e-3, 3600.0)
    final_ack_timeout_s: float = param(2.0, "at the end of a run: wall time to wait until "
                                       "every reliable subscriber has acknowledged the last "
                                       "messages (so a recorder gets the whole run)", "s",
                                       0.0, 60.0)
    max_missed_fraction: float = param(0.1, "wallclock: a run that missed more than this "
                                       "fraction of its commands ends with state "
                                       "missed_commands (exit code 6)", "", 0.0, 1.0)
    recorder_window: int = param(200, "lockstep flow control: the plant publishes sample k "
                                 "only when every recorder has recorded sample k - window "
                                 "(/bench/recorder_progress), and starts only when every "
                                 "recorder is ready; 0: no flow control (a recorder in the "
                                 "same process, or none); below qos_depth", "samples",
                                 0, 100000)
    recorder_timeout_s: float = param(30.0, "lockstep: wall time to wait for a recorder that "
                                      "lags by the whole window before ending the run "
                                      "(state recorder_timeout)", "s", 0.01, 3600.0)
    qos_reliable: bool = param(True, "reliable (true) or best-effort bench topics")
    qos_depth: int = param(1000, "history depth of the bench topics", "", 1, 100000)
    lockstep_thread: bool = param(False, "lockstep: take the commands in a thread of the "
                                  "node's own (a wait set of that one subscription) instead "
                                  "of the executor; the runner sets it for process launches")
    spin_s: float = param(5e-5, "wallclock: the loop waits for commands until this long "
                          "before each tick, then busy-waits to it (a timer wake-up comes "
                          "tens of microseconds late)", "s", 0.0, 0.01)
    publisher_check: bool = param(True, "treat a publisher the run did not start on a bench "
                                  "topic as a fault: safe state, state foreign_publisher "
                                  "(hyst_common.publishers)")
    realtime: RealtimeParams = group(RealtimeParams)

    def validate(self) -> None:
        """The flow-control window must fit in the topics' history."""
        if self.recorder_window >= self.qos_depth:
            raise ParameterError(
                f"parameter 'bench.recorder_window' = {self.recorder_window} must be below "
                f"'bench.qos_depth' = {self.qos_depth} (the unrecorded messages of the window "
                "stay in the history)")
