"""The run summary, computed from the bag (not from the run's memory)."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hyst_recorder.bag.completeness import Completeness, bag_completeness
from hyst_recorder.bag.reader import final_statuses, read_channel_vectors, status_history
from hyst_common import topics


@dataclass(frozen=True)
class RunSummary:
    """What a finished run did, read back from its bag.

    Attributes
    ----------
    bag : str
        Bag folder.
    state : str
        The run state: the plant's final state, or ``incomplete`` when the
        bag lacks messages (:func:`hyst_recorder.bag.completeness.bag_completeness`).
    fault : str
        Why the run ended early, empty when it finished.
    steps : int
        Sensor samples recorded.
    commands : int
        Commands recorded.
    sim_time_s : float
        Simulated (lockstep) or elapsed (wall-clock) time of the run [s].
    loop_wall_s : float
        Wall time of the loop, first sample to end [s].
    real_time_factor : float
        ``sim_time_s / loop_wall_s``.
    max_abs_error, final_abs_error, rms_error : float
        Tracking error ``reference - output`` in ``unit``.
    unit : str
        Unit of the tracked quantity.
    counters : dict
        The plant's counters (missed, stale, future and bad commands,
        overruns), the controller's (``controller_*``: bad and stale
        samples, commands dropped by fault injection, sensor timeouts), and
        the samples and commands of another channel layout, left out of the
        figures (``stray_samples``, ``stray_commands``).
    round_trip_s : dict
        Round-trip latency, publishing a sample to receiving its command:
        ``mean``, ``p99``, ``max`` [s] (empty when the bag has none).
    plant_state : str
        The plant's final run state (``state`` unless the bag is incomplete).
    missing : dict
        Messages the bag lacks per topic (empty when complete or not known).
    incomplete_reason : str
        Why the bag is incomplete, empty when it is complete.
    """

    bag: str
    state: str
    fault: str
    steps: int
    commands: int
    sim_time_s: float
    loop_wall_s: float
    real_time_factor: float
    max_abs_error: float
    final_abs_error: float
    rms_error: float
    unit: str
    counters: dict
    round_trip_s: dict
    plant_state: str = ""
    missing: dict = field(default_factory=dict)
    incomplete_reason: str = ""

    def as_dict(self) -> dict:
        """Plain dict for ``--json``."""
        return asdict(self)

    def table(self) -> str:
        """Human-readable lines."""
        scale, shown = {"m": (1e6, "um"), "N": (1.0, "N"), "rad": (1.0, "rad")}[self.unit]
        lines = [
            f"bag               {self.bag}",
            f"state             {self.state}{' (' + self.fault + ')' if self.fault else ''}"
            + (f" (plant: {self.plant_state}; {self.incomplete_reason}"
               + "".join(f", {t} {n}" for t, n in self.missing.items()) + ")"
               if self.incomplete_reason else ""),
            f"steps             {self.steps} samples, {self.commands} commands",
            f"simulated time    {self.sim_time_s:.4f} s",
            f"loop wall time    {self.loop_wall_s:.3f} s "
            f"(real-time factor {self.real_time_factor:.2f})",
            f"max |error|       {self.max_abs_error * scale:.4f} {shown}",
            f"final |error|     {self.final_abs_error * scale:.4f} {shown}",
            f"rms error         {self.rms_error * scale:.4f} {shown}",
            "counters          " + ", ".join(f"{k} {v}" for k, v in self.counters.items()),
        ]
        if self.round_trip_s:
            lines.append("round trip        " + ", ".join(
                f"{k} {v * 1e3:.3f} ms" for k, v in self.round_trip_s.items()))
        return "\n".join(lines)



def _channel(bag: Path, spec: str) -> tuple[np.ndarray, np.ndarray]:
    topic, name = spec.rsplit(":", 1)
    vec = read_channel_vectors(bag, topic)
    return vec.t_ns, vec.column(name)


def tracking_error(bag: Path, reference: str, output: str) -> tuple[np.ndarray, np.ndarray]:
    """Sample times [ns] and ``reference - output`` at the samples both have.

    Parameters
    ----------
    bag : Path
        Bag folder.
    reference, output : str
        ``topic:channel`` of each signal, e.g. ``/bench/truth:position``.
    """
    t_r, r = _channel(bag, reference)
    t_y, y = _channel(bag, output)
    common, i_r, i_y = np.intersect1d(t_r, t_y, assume_unique=False, return_indices=True)
    return common, r[i_r] - y[i_y]


def summarize(bag: Path, reference: str, output: str, unit: str,
              history: list[tuple[str, dict[str, str]]] | None = None) -> RunSummary:
    """Summary of the run recorded in ``bag`` (its ``/diagnostics`` decoded once).

    ``history``: the bag's :func:`~hyst_recorder.bag.reader.status_history`,
    when the caller has read it (``/diagnostics`` is then not read again).
    """
    history = status_history(bag) if history is None else history
    statuses = final_statuses(bag, history)
    status = statuses.get("hyst_plant", {})
    controller = statuses.get("hyst_controller", {})
    t, e = tracking_error(bag, reference, output)
    sensors = read_channel_vectors(bag, topics.SENSORS)
    commands = read_channel_vectors(bag, topics.COMMAND)
    n_sensors, n_commands = len(sensors), len(commands)
    sim_time = float(status.get("sim_time_s", "nan"))
    wall = float(status.get("loop_wall_s", "nan"))
    counters = {k: int(status[k]) for k in ("missed_commands", "stale_commands",
                                            "future_commands", "bad_commands", "overruns")
                if k in status}
    counters.update({f"controller_{k}": int(controller[k]) for k in (
        "bad_samples", "stale_samples", "dropped_commands", "sensor_timeouts") if k in controller})
    # messages of another channel layout (another publisher's), left out of the figures
    counters.update(stray_samples=sensors.stray, stray_commands=commands.stray)
    round_trip = {k: float(status[f"rtt_{k}_s"]) for k in ("mean", "p99", "max")
                  if f"rtt_{k}_s" in status}
    ae = np.abs(e)
    plant_state = status.get("state", "unknown")
    if os.path.lexists(Path(bag) / "metadata.yaml"):
        completeness = bag_completeness(bag, history)
    else:  # read from its MCAP file alone: its recorder did not finish
        completeness = Completeness(False, reason="no metadata.yaml (the recorder did not "
                                                  "finish the bag)")
    return RunSummary(
        bag=str(bag), state=plant_state if completeness.complete else topics.STATE_INCOMPLETE,
        plant_state=plant_state, missing=dict(completeness.missing),
        incomplete_reason=completeness.reason, fault=status.get("fault", ""),
        steps=n_sensors, commands=n_commands, sim_time_s=sim_time, loop_wall_s=wall,
        real_time_factor=sim_time / wall if wall > 0 else float("nan"),
        max_abs_error=float(ae.max()) if ae.size else float("nan"),
        final_abs_error=float(ae[-1]) if ae.size else float("nan"),
        rms_error=float(np.sqrt(np.mean(e * e))) if ae.size else float("nan"),
        unit=unit, counters=counters, round_trip_s=round_trip)
