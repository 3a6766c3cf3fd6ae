"""The metric sets of a study: figures of one case from its signals.

A metric set is a function ``(signals, scenario) -> dict`` of plain numbers
(and text or true/false). ``signals`` is a :class:`CaseSignals`: the
channel-vector topics of the case, the same on both paths (the batch
path's arrays, or the bag of a graph run), so one function serves both.
A study names a set of :data:`METRIC_SETS` or any ``module:function``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from hyst_common import topics
from hyst_common.params import ParameterError, shown
from hyst_experiments.analysis.latm_control import sine_metrics, step_metrics
from hyst_experiments.analysis.reluctance import force_error_figures
from hyst_experiments.batch import LoopRecord
from hyst_experiments.scenarios import Scenario
from hyst_recorder.bag.reader import ChannelVectors, read_channel_vectors


@dataclass(frozen=True)
class CaseSignals:
    """The recorded topics of one case.

    Attributes
    ----------
    topics : mapping of str to ChannelVectors, or None
        The batch path's arrays by topic (None: read from ``bag``).
    bag : Path or None
        The case's bag (graph runs).
    fault : str or None
        Why the plant entered its safe state, if it did.
    """

    topics: dict[str, ChannelVectors] | None = None
    bag: Path | None = None
    fault: str | None = None

    @classmethod
    def from_record(cls, rec: LoopRecord) -> "CaseSignals":
        """The arrays of a batch-path run, under the topics the graph records them on."""
        def vectors(topic: str, names: tuple[str, ...], values: np.ndarray) -> ChannelVectors:
            return ChannelVectors(topic, rec.t_ns, names, values)
        found = {topics.SENSORS: vectors(topics.SENSORS, rec.sensor_channels, rec.sensors),
                 topics.COMMAND: vectors(topics.COMMAND, rec.command_channels, rec.commands),
                 topics.INTERNALS: vectors(topics.INTERNALS, rec.internal_channels,
                                           rec.internals)}
        if len(rec.truth) == len(rec.t_ns):
            found[topics.TRUTH] = vectors(topics.TRUTH, rec.truth_channels, rec.truth)
        return cls(topics=found, fault=rec.fault)

    def vectors(self, topic: str) -> ChannelVectors:
        """One topic's channels."""
        if self.topics is not None:
            try:
                return self.topics[topic]
            except KeyError:
                raise KeyError(f"the batch path records no topic {topic}; it records "
                               f"{', '.join(self.topics)}") from None
        return read_channel_vectors(self.bag, topic)

    def aligned(self, *channels: str) -> tuple[np.ndarray, ...]:
        """Times [s] and the ``topic:channel`` signals at the samples all of them have."""
        pairs = [c.rsplit(":", 1) for c in channels]
        vs = [self.vectors(topic) for topic, _ in pairs]
        t_ns = vs[0].t_ns
        for v in vs[1:]:
            t_ns = np.intersect1d(t_ns, v.t_ns)
        cols = [v.column(name)[np.searchsorted(v.t_ns, t_ns)] for v, (_, name) in zip(vs, pairs)]
        return (t_ns * 1e-9, *cols)


def tracking(signals: CaseSignals, scenario: Scenario) -> dict:
    """Error of the scenario's tracked output against its reference.

    The channels are the scenario's ``hyst_experiment.tracking_reference``
    and ``tracking_output``; figures in their unit.
    """
    exp = scenario.experiment
    t, ref, out = signals.aligned(exp.tracking_reference, exp.tracking_output)
    e = ref - out
    return {"samples": int(t.size), "mean_abs_error": float(np.mean(np.abs(e))),
            "rms_error": float(np.sqrt(np.mean(e ** 2))),
            "max_abs_error": float(np.max(np.abs(e))), "fault": signals.fault or ""}


def force_tracking(signals: CaseSignals, scenario: Scenario) -> dict:
    """The force-tracking figures of liu2014's example 1 (forces in N).

    :func:`hyst_experiments.analysis.reluctance.force_error_figures` of the
    controller's reference and the true actuator force: among them
    ``max_abs_error_after_transient_n``, the project's 0.05 N goal.
    """
    t, ref, force = signals.aligned(f"{topics.INTERNALS}:ref_force",
                                    f"{topics.TRUTH}:actuator1_force")
    return {"samples": int(t.size), **force_error_figures(t, ref, force),
            "fault": signals.fault or ""}


def latm_tracking(signals: CaseSignals, scenario: Scenario) -> dict:
    """The LATM figures (:mod:`hyst_experiments.analysis.latm_control`) of a sine or step run.

    Sine runs (``latm_sine``): the mean absolute error and the stability
    figures; step runs (``latm_steps``): rise time and overshoot too. The
    columns the other test has are NaN, so both fill one table.
    """
    t, ref, angle, sat, volts = signals.aligned(
        f"{topics.INTERNALS}:ref_angle", f"{topics.SENSORS}:{topics.ENCODER_ANGLE}",
        f"{topics.INTERNALS}:saturated", f"{topics.INTERNALS}:voltage")
    blank = {"tracking_error_rad": np.nan, "max_error_rad": np.nan, "steps": 0,
             "rise_time_s": np.nan, "overshoot_pct": np.nan, "steps_not_risen": 0}
    if scenario.experiment.analysis == "latm_steps":
        m = step_metrics(t, ref, angle, sat, volts)
        m = {k: (np.nan if v is None else v) for k, v in m.items()}
    else:
        m = sine_metrics(ref, angle, sat, volts)
    return {**blank, **m, "dispersion_ma": round(
        scenario.resolved["hyst_plant"]["backlash.width_a"] * 1e3, 9),
        "samples": int(t.size), "fault": signals.fault or ""}


#: The batch path may skip the plant's truth for these sets (they read none of it).
latm_tracking.uses_truth = False  # type: ignore[attr-defined]

#: Metric sets by name.
METRIC_SETS: dict[str, Callable[[CaseSignals, Scenario], dict]] = {
    "tracking": tracking, "force_tracking": force_tracking, "latm_tracking": latm_tracking}


def resolve_metrics(name: Any) -> Callable[[CaseSignals, Scenario], dict]:
    """The function of a metric set's name, or of ``module:function``."""
    if not isinstance(name, str):
        raise ParameterError(f"expected a metric set name, got {shown(name)}")
    if name in METRIC_SETS:
        return METRIC_SETS[name]
    if ":" not in name:
        raise ParameterError(f"no metric set {name!r}; known: {', '.join(METRIC_SETS)} "
                             "(or module:function)")
    module, _, function = name.partition(":")
    fn = getattr(importlib.import_module(module), function)
    if not callable(fn):
        raise ParameterError(f"{name} is not a function")
    return fn


__all__ = ["CaseSignals", "METRIC_SETS", "resolve_metrics", "tracking", "force_tracking",
           "latm_tracking"]
