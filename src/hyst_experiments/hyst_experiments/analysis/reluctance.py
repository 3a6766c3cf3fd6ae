"""Analysis of the reluctance-actuator experiments of liu2014 from their bags.

Two experiment types (``hyst_experiment.analysis``):

``force_tracking`` (example 1, fixed target)
    The force error is ``e = F_ref(t_k) - F(t_k)`` with ``F_ref`` the
    controller's ``ref_force`` (``/controller/internals``) and ``F`` the true
    actuator force (``/bench/truth:actuator1_force``) at the same sample.
    Figures: max ``|e|`` over the run and after the learning transient (the
    window starts at :data:`FORCE_TRANSIENT_S`: the nets start from zero
    weights), the rms after it, and the ratio ``F/F_ref`` where ``F_ref >=``
    :data:`RATIO_MIN_FORCE_N` (the ratio is meaningless near 0 N).
``stage_move`` (example 2, one-axis stage)
    The tracking error is ``e = r(t_k) - x(t_k)`` (``ref_position`` against
    ``/bench/truth:true_position``). The segments come from the move planned
    from the run's own setpoint parameters (``params.yaml`` in the bag):
    acceleration, constant velocity, deceleration, stop (from the end of the
    move to the end of the run). A settling time is the first sample of a
    segment after which ``|e| <`` :data:`SETTLE_TOL_M` to the segment's end,
    given as the paper does, from the start of the move (so a segment that
    never leaves the band settles at its own start: 0.015 s for the
    constant-velocity segment of the default move), and as the time after the
    segment starts. ``None`` when the error is still outside the band at the
    segment's last sample.

Everything is read from the bag folder: the recorded channels and the run's
parameters.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hyst_experiments.analysis.figures import fix_ticks, save_png
from hyst_experiments.analysis.registry import experiment_type
from hyst_recorder.bag.reader import bag_parameters
from hyst_recorder.bag.reader import read_channel_vectors
from hyst_controller_node.core.setpoint import SetpointParams, plan_setpoint
from hyst_common import topics
from hyst_common.params import build, describe

#: Start of the window after the MNN's learning transient (example 1) [s].
FORCE_TRANSIENT_S = 1.0
#: Smallest reference force of the ``F/F_ref`` ratio [N].
RATIO_MIN_FORCE_N = 10.0
#: Settling band of the stage tracking error [m] (the paper's 1 um).
SETTLE_TOL_M = 1e-6

STAGE_SEGMENTS = ("acceleration", "constant_velocity", "deceleration", "stop")


def _aligned(bag: Path, topic_a: str, name_a: str, topic_b: str, name_b: str
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample times [s] and the two channels at the samples both topics have."""
    a = read_channel_vectors(bag, topic_a)
    b = read_channel_vectors(bag, topic_b)
    _, ia, ib = np.intersect1d(a.t_ns, b.t_ns, return_indices=True)
    return a.t_s[ia], a.column(name_a)[ia], b.column(name_b)[ib]


def force_tracking_signals(bag: Path) -> dict[str, np.ndarray]:
    """``t`` [s], ``ref`` [N], ``force`` (true) [N], ``error`` [N] and the compensation current [A]."""
    t, ref, force = _aligned(bag, topics.INTERNALS, "ref_force", topics.TRUTH,
                             "actuator1_force")
    internals = read_channel_vectors(bag, topics.INTERNALS)
    _, idx, _ = np.intersect1d(internals.t_s, t, return_indices=True)
    return {"t": t, "ref": ref, "force": force, "error": ref - force,
            "i_c": internals.column("current_compensation")[idx],
            "w_norm": internals.column("mnn_w_norm")[idx]}


def _run_info(bag: Path) -> dict:
    params = bag_parameters(bag)
    ctl = params.get("hyst_controller", {})
    plant = params.get("hyst_plant", {})
    return {"compensation": ctl.get("compensation", ""), "seed": plant.get("seed"),
            "mnn": ctl.get("mnn", {})}


def force_error_figures(t: np.ndarray, ref: np.ndarray, force: np.ndarray) -> dict:
    """Error figures of a force-tracking run from its arrays (times [s], forces [N])."""
    e = ref - force
    after = t >= FORCE_TRANSIENT_S
    big = after & (ref >= RATIO_MIN_FORCE_N)
    ratio = force[big] / ref[big]
    k = int(np.argmax(np.abs(e) * after))
    return {
        "max_abs_error_n": float(np.max(np.abs(e))),
        "transient_s": FORCE_TRANSIENT_S,
        "max_abs_error_after_transient_n": float(np.max(np.abs(e[after]))),
        "time_of_max_after_transient_s": float(t[k]),
        "ref_at_max_after_transient_n": float(ref[k]),
        "rms_error_after_transient_n": float(np.sqrt(np.mean(e[after] ** 2))),
        "ratio_min": float(ratio.min()), "ratio_max": float(ratio.max()),
    }


def force_tracking_metrics(bag: Path) -> dict:
    """Figures of a force-tracking bag (see the module docstring); forces in N."""
    s = force_tracking_signals(bag)
    return {
        **_run_info(bag), "type": "force_tracking", "samples": int(s["t"].size),
        **force_error_figures(s["t"], s["ref"], s["force"]),
        "max_abs_compensation_a": float(np.max(np.abs(s["i_c"]))),
        "final_w_norm_a": float(s["w_norm"][-1]),
    }


def stage_plan(bag: Path):
    """The move planned from the bag's own setpoint parameters."""
    ctl = bag_parameters(bag).get("hyst_controller", {})
    sp = ctl.get("setpoint", {})
    names = {i.name for i in describe(SetpointParams)}
    return plan_setpoint(build(SetpointParams, {k: v for k, v in sp.items() if k in names}))


def settling_time(t: np.ndarray, e: np.ndarray, t0: float, t1: float,
                  tol: float = SETTLE_TOL_M) -> float | None:
    """First sample time in ``[t0, t1)`` after which ``|e| < tol`` up to ``t1``.

    Returns ``None`` when the last sample of the window is outside the band
    (or the window holds no sample).
    """
    m = (t >= t0) & (t < t1)
    tt, ae = t[m], np.abs(e[m])
    if tt.size == 0 or ae[-1] >= tol:
        return None
    bad = np.nonzero(ae >= tol)[0]
    return float(tt[0] if bad.size == 0 else tt[bad[-1] + 1])


def stage_segments(bag: Path) -> dict[str, tuple[float, float]]:
    """``segment -> (start, end)`` [s] of the planned move; the stop ends after the run."""
    plan = stage_plan(bag)
    return {"acceleration": (plan.t_accel_start_s, plan.t_accel_end_s),
            "constant_velocity": (plan.t_accel_end_s, plan.t_decel_start_s),
            "deceleration": (plan.t_decel_start_s, plan.t_decel_end_s),
            "stop": (plan.t_decel_end_s, np.inf)}


def stage_signals(bag: Path) -> dict[str, np.ndarray]:
    """``t`` [s], ``ref`` and ``x`` (true position) [m], ``error`` [m]."""
    t, ref, x = _aligned(bag, topics.INTERNALS, "ref_position", topics.TRUTH, "true_position")
    return {"t": t, "ref": ref, "x": x, "error": ref - x}


def stage_move_metrics(bag: Path) -> dict:
    """Figures of a stage-move bag (see the module docstring); times in s, errors in m."""
    s = stage_signals(bag)
    t, e = s["t"], s["error"]
    segs = stage_segments(bag)
    t_move = segs["acceleration"][0]
    out = {**_run_info(bag), "type": "stage_move", "samples": int(t.size),
           "move_start_s": t_move, "settle_tol_m": SETTLE_TOL_M,
           "segments": {k: [v[0], None if np.isinf(v[1]) else v[1]] for k, v in segs.items()},
           "gains": bag_parameters(bag).get("hyst_controller", {}).get("pid", {})}
    for name in ("constant_velocity", "stop"):
        t0, t1 = segs[name]
        ts = settling_time(t, e, t0, t1)
        out[f"{name}_settling_from_move_start_s"] = None if ts is None else ts - t_move
        out[f"{name}_settling_after_segment_start_s"] = None if ts is None else ts - t0
    for name, (t0, t1) in segs.items():
        m = (t >= t0) & (t < t1)
        out[f"max_abs_error_{name}_m"] = float(np.max(np.abs(e[m]))) if m.any() else None
    out["max_abs_error_m"] = float(np.max(np.abs(e)))
    return out


def metrics(bag: Path) -> dict:
    """The figures of a ``force_tracking`` or ``stage_move`` bag."""
    kind = experiment_type(bag)
    if kind == "force_tracking":
        return force_tracking_metrics(Path(bag))
    if kind == "stage_move":
        return stage_move_metrics(Path(bag))
    raise ValueError(f"bag {bag} is of type {kind!r}, not force_tracking or stage_move")


# ----------------------------------------------------------------------------- plots

def _pyplot():
    # heavy import: matplotlib, only to draw
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_force_tracking(bags: dict[str, Path], out_dir: Path, stem: str) -> list[Path]:
    """Figures 7 and 8 of the paper for labelled bags: error and output against the reference."""
    plt = _pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    sig = {label: force_tracking_signals(Path(b)) for label, b in bags.items()}
    paths = []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for i, (label, s) in enumerate(sig.items()):
        axes[0].plot(s["ref"], s["error"], lw=0.6, label=label, color=f"C{i}")
    last = list(sig)[-1]
    s = sig[last]
    after = s["t"] >= FORCE_TRANSIENT_S
    axes[1].plot(s["ref"][after], s["error"][after], lw=0.5, label=last, color=f"C{len(sig) - 1}")
    axes[0].set(xlabel="reference force F_ref [N]", ylabel="force error F_ref - F [N]",
                title="force error against reference (fig. 7)")
    axes[1].set(xlabel="reference force F_ref [N]", ylabel="force error [N]",
                title=f"{last}, after the transient (t >= {FORCE_TRANSIENT_S:g} s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.tight_layout()
    paths.append(out_dir / f"{stem}_error.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for label, s in sig.items():
        axes[0].plot(s["ref"], s["force"], lw=0.6, label=label)
        axes[1].plot(s["ref"], s["force"], lw=0.8, label=label)
    axes[0].plot([0, 200], [0, 200], "k:", lw=0.6)
    axes[0].set(xlabel="reference force [N]", ylabel="output force F [N]",
                title="output force against reference (fig. 8)")
    axes[1].set(xlim=(80, 90), ylim=(78, 92), xlabel="reference force [N]",
                ylabel="output force [N]", title="zoom 80-90 N")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.tight_layout()
    paths.append(out_dir / f"{stem}_output.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def plot_stage_move(bags: dict[str, Path], out_dir: Path, stem: str, title: str = ""
                    ) -> list[Path]:
    """Figures 10-13 of the paper: reference, tracking error, zooms on two segments.

    Parameters
    ----------
    bags : dict
        Legend label -> stage-move bag; the segments come from the first.
    out_dir : Path
        Folder of the PNG, ``<stem>.png``.
    stem : str
        File name without ``.png``.
    title : str, optional
        Title over the four panels.
    """
    # heavy import: matplotlib, only to draw
    from matplotlib.figure import Figure

    out_dir.mkdir(parents=True, exist_ok=True)
    sig = {label: stage_signals(Path(b)) for label, b in bags.items()}
    first = next(iter(bags.values()))
    segs = stage_segments(Path(first))
    t_move = segs["acceleration"][0]
    t_end = segs["deceleration"][1]
    s0 = next(iter(sig.values()))
    # not pyplot's figure: nothing to close, no figure manager; savefig renders with Agg
    fig = Figure(figsize=(11, 7))
    axes = fig.subplots(2, 2)
    ax = axes[0, 0]
    rel = s0["t"] - t_move
    ax.plot(rel, s0["ref"] * 1e6, "k", lw=0.8)
    v = np.gradient(s0["ref"], s0["t"]) * 1e3
    ax2 = ax.twinx()
    ax2.plot(rel, v, "C2", lw=0.8)
    ax.set(xlim=(-0.005, t_end - t_move + 0.03), xlabel="t - t_move [s]",
           ylabel="reference position [um]")
    ax.set_title("reference (fig. 10)", y=1.0)  # a fixed place: no search around the ticks
    ax.grid(True, alpha=0.3)
    ax2.set_ylabel("reference velocity [mm/s]", color="C2")
    ax2.tick_params(axis="y", colors="C2")
    fix_ticks(ax, x=5, y=5)
    fix_ticks(ax2, y=5)
    views = [(axes[0, 1], (-0.005, 0.35), "tracking error (fig. 11)"),
             (axes[1, 0], (segs["constant_velocity"][0] - t_move,
                           segs["constant_velocity"][1] - t_move),
              "constant-velocity segment (fig. 12)"),
             (axes[1, 1], (segs["stop"][0] - t_move, segs["stop"][0] - t_move + 0.03),
              "stop segment, after the move (fig. 13)")]
    for ax, xlim, panel in views:
        shown = []
        for label, s in sig.items():
            t_rel, e_um = s["t"] - t_move, s["error"] * 1e6
            ax.plot(t_rel, e_um, lw=0.8, label=label)
            shown.append(e_um[(t_rel >= xlim[0]) & (t_rel <= xlim[1])])
        if ax is not axes[0, 1]:  # the zooms: the settling band
            ax.axhspan(-SETTLE_TOL_M * 1e6, SETTLE_TOL_M * 1e6, color="0.85", zorder=0,
                       label=f"±{SETTLE_TOL_M * 1e6:g} um band")
        ax.set(xlim=xlim, xlabel="t - t_move [s]", ylabel="tracking error r - x [um]")
        ax.set_title(panel, y=1.0)
        inside = np.concatenate(shown)
        if inside.size:  # the y range of what the zoom shows, not of the whole run
            lo, hi = min(inside.min(), -SETTLE_TOL_M * 1e6), max(inside.max(), SETTLE_TOL_M * 1e6)
            pad = 0.08 * (hi - lo)
            ax.set_ylim(lo - pad, hi + pad)
        fix_ticks(ax, x=5, y=5)
        ax.grid(True, alpha=0.3)
        ax.legend()
    if title:
        fig.suptitle(title)
    # fixed margins (the twin axis's label between the columns): no layout pass
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.08, top=0.9 if title else 0.95,
                        wspace=0.32, hspace=0.36)
    return [save_png(fig, out_dir / f"{stem}.png", 110)]


def plots(bag: Path, out_dir: Path) -> list[Path]:
    """The figures of one bag (error and output plots, or the stage views)."""
    bag = Path(bag)
    kind = experiment_type(bag)
    if kind == "force_tracking":
        return plot_force_tracking({bag.name: bag}, Path(out_dir), bag.name)
    if kind == "stage_move":
        return plot_stage_move({bag.name: bag}, Path(out_dir), bag.name)
    raise ValueError(f"bag {bag} is of type {kind!r}, not force_tracking or stage_move")
