"""Analysis of the LATM closed-loop tests (experiment types ``latm_sine`` and ``latm_steps``).

Both use the controller's ``ref_angle`` (``/controller/internals``) and the
encoder reading (``/bench/sensors:encoder_angle``) at the same sample, as
the paper's bench measured them.

``latm_sine`` (ja_nn eq. 5)
    ``tracking_error_rad``: mean ``|theta_r - theta|`` over the run;
    ``max_error_rad``; ``saturated_fraction``: share of samples whose
    command hit the amplifier range; ``chatter_fraction``: share of samples
    whose command moved by more than :data:`CHATTER_STEP_V` from the sample
    before; ``unstable``: ``saturated_fraction >``
    :data:`UNSTABLE_SATURATION` or ``chatter_fraction >``
    :data:`UNSTABLE_CHATTER` (a stable loop never needs the full range at
    these amplitudes and moves its command by at most about 0.05 V per
    sample on a 10 Hz sine; a diverging loop sits on the range, a limit
    cycle near the sampling rate moves the command by volts every sample).
``latm_steps``
    Each change of the reference from ``a`` to ``b`` is a step, analysed up
    to the next change: ``rise_time_s``, the time from the step to the first
    sample with ``(theta - a) / (b - a) >= 0.63``; ``overshoot_pct``,
    ``100 max((theta - b) / (b - a), 0)``. Their means over the steps (a
    step that never reaches 63 % gets the window length as its rise time and
    is counted in ``steps_not_risen``), plus ``saturated_fraction``,
    ``chatter_fraction`` and ``unstable`` as above (the steps themselves
    move the command 20 times: far below the threshold).

The same functions serve the sweep (arrays from the batch path) and bags.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hyst_recorder.bag.reader import read_channel_vectors
from hyst_common import topics
from hyst_common.topics import ENCODER_ANGLE
from hyst_experiments.analysis.registry import experiment_type

#: Share of saturated samples above which a run counts as unstable.
UNSTABLE_SATURATION = 0.05
#: A command change per sample larger than this is a chatter sample, V.
CHATTER_STEP_V = 0.25
#: Share of chatter samples above which a run counts as unstable.
UNSTABLE_CHATTER = 0.01


def stability(saturated: np.ndarray, voltage: np.ndarray) -> dict:
    """``saturated_fraction``, ``chatter_fraction`` and ``unstable`` of a run."""
    sat = float(np.mean(saturated)) if len(saturated) else 0.0
    chatter = float(np.mean(np.abs(np.diff(voltage)) > CHATTER_STEP_V)) if len(voltage) > 1 \
        else 0.0
    return {"saturated_fraction": sat, "chatter_fraction": chatter,
            "unstable": sat > UNSTABLE_SATURATION or chatter > UNSTABLE_CHATTER}
#: The rise-time threshold (the paper's 63 %).
RISE_FRACTION = 0.63


def sine_metrics(ref: np.ndarray, angle: np.ndarray, saturated: np.ndarray,
                 voltage: np.ndarray) -> dict:
    """Tracking figures of a sine run (see the module docstring)."""
    e = np.abs(np.asarray(ref) - np.asarray(angle))
    return {"tracking_error_rad": float(np.mean(e)), "max_error_rad": float(np.max(e)),
            **stability(saturated, voltage)}


def step_metrics(t: np.ndarray, ref: np.ndarray, angle: np.ndarray,
                 saturated: np.ndarray, voltage: np.ndarray) -> dict:
    """Rise time and overshoot averaged over the steps of a run (see the module docstring)."""
    t, ref, angle = np.asarray(t, float), np.asarray(ref, float), np.asarray(angle, float)
    changes = np.flatnonzero(np.diff(ref) != 0.0) + 1
    bounds = list(changes) + [len(ref)]
    rises, overshoots, not_risen = [], [], 0
    for k0, k1 in zip(bounds[:-1], bounds[1:]):
        a, b = ref[k0 - 1], ref[k0]
        progress = (angle[k0:k1] - a) / (b - a)
        risen = np.flatnonzero(progress >= RISE_FRACTION)
        if risen.size:
            rises.append(t[k0 + risen[0]] - t[k0])
        else:
            not_risen += 1
            rises.append(t[k1 - 1] - t[k0])
        overshoots.append(100.0 * max(float(np.max(progress)) - 1.0, 0.0))
    return {"steps": len(rises), "rise_time_s": float(np.mean(rises)) if rises else None,
            "overshoot_pct": float(np.mean(overshoots)) if overshoots else None,
            "steps_not_risen": not_risen, **stability(saturated, voltage)}


def step_itae(t: np.ndarray, ref: np.ndarray, angle: np.ndarray) -> float:
    """ITAE of a step run: sum over the steps of ``int (t - t_step) |e| dt``, rad s^2.

    Each step's integral runs from its start to the next change of the
    reference, with the time measured from the step (the tuning criterion
    of the paper's section 3.1).
    """
    t, ref, angle = np.asarray(t, float), np.asarray(ref, float), np.asarray(angle, float)
    dt = float(t[1] - t[0])
    starts = np.concatenate(([0], np.flatnonzero(np.diff(ref) != 0.0) + 1))
    since = t - t[starts[np.searchsorted(starts, np.arange(t.size), side="right") - 1]]
    return float(np.sum(since * np.abs(ref - angle)) * dt)


def bag_signals(bag: Path) -> dict[str, np.ndarray]:
    """``t`` (s), ``ref``, ``angle`` (rad), ``saturated``, ``voltage`` (V) of a LATM bag."""
    internals = read_channel_vectors(bag, topics.INTERNALS)
    sensors = read_channel_vectors(bag, topics.SENSORS)
    if not np.array_equal(internals.t_ns, sensors.t_ns):
        raise ValueError(f"{bag}: /bench/sensors and /controller/internals stamps differ")
    return {"t": sensors.t_s, "ref": internals.column("ref_angle"),
            "angle": sensors.column(ENCODER_ANGLE), "saturated": internals.column("saturated"),
            "voltage": internals.column("voltage")}


def metrics(bag: Path) -> dict:
    """The figures of a ``latm_sine`` or ``latm_steps`` bag."""
    s = bag_signals(Path(bag))
    if experiment_type(Path(bag)) == "latm_steps":
        return step_metrics(s["t"], s["ref"], s["angle"], s["saturated"], s["voltage"])
    return sine_metrics(s["ref"], s["angle"], s["saturated"], s["voltage"])


def plots(bag: Path, out_dir: Path) -> list[Path]:
    """Reference and encoder angle, and the error, against time (``<bag>_tracking.png``)."""
    # heavy import: matplotlib, only to draw
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bag = Path(bag)
    s = bag_signals(bag)
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    axes[0].plot(s["t"], np.degrees(s["ref"]), lw=0.8, label="reference")
    axes[0].plot(s["t"], np.degrees(s["angle"]), lw=0.8, label="encoder")
    axes[0].set_ylabel("angle [deg]")
    axes[0].legend()
    axes[1].plot(s["t"], np.degrees(s["ref"] - s["angle"]), lw=0.6)
    axes[1].set_ylabel("error [deg]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, lw=0.3)
    fig.tight_layout()
    out = Path(out_dir) / f"{bag.name}_tracking.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return [out]


__all__ = ["UNSTABLE_SATURATION", "CHATTER_STEP_V", "UNSTABLE_CHATTER", "stability",
           "RISE_FRACTION", "sine_metrics", "step_metrics", "step_itae",
           "bag_signals", "metrics", "plots"]
