"""``hyst_results_reluctance``: rerun liu2014's two experiments and write docs/results/reluctance.md.

Every case runs through the node graph with ``hyst_experiment`` (lockstep,
composed, EventsExecutor: the same numbers as the process mode, bit for
bit, about four times faster) and writes a bag; the tables and figures are
then computed from those bags alone (:mod:`hyst_experiments.analysis.reluctance`).

Cases: example 1 (``reluctance_force_tracking``) and example 2
(``reluctance_stage_move``), each with ``--compensation none`` and ``mnn``,
over the noise seeds 0-4, both again on a second reference profile that
was not used while choosing the parameters (``*_profile2``), and both again
with the other core truths (``hysteresis.model: preisach`` and ``ja``, the
robustness cases of issue 17: the MNN is model-free); a table sets the
three cores side by side. ``--reuse``
keeps bags that exist already (only the document is rewritten). The runs
use the discovery range ``OFF`` (the composed nodes share one process), so
no other ROS run on the machine can cross-talk with them. A run that fails
leaves its stderr beside its bag (``<bags-dir>/<case>.stderr.log``, named in
the one-line error). Exit codes: 0 done, 1 a run failed, 2 a bag exists
already (without ``--reuse``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from hyst_experiments.analysis import reluctance as ana
from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.scenarios import bags_root, load_scenario
from hyst_experiments.study.cases import run_graph
from hyst_experiments.study.engine import add_scheduler_argument, run_tasks
from hyst_common.console import console_main
from hyst_recorder.bag.reader import bag_parameters

#: (key, scenario, title, plant overrides) of the experiments, in document order.
EXPERIMENTS = (
    ("force", "reluctance_force_tracking", "Example 1: force tracking on a fixed target", ()),
    ("stage", "reluctance_stage_move", "Example 2: one-axis stage, 350 um move", ()),
    ("force_profile2", "reluctance_force_tracking_profile2",
     "Example 1 on the second reference profile", ()),
    ("stage_profile2", "reluctance_stage_move_profile2", "Example 2 on the second move", ()),
    ("force_preisach", "reluctance_force_tracking",
     "Example 1 with a Preisach core (robustness case)", ("hysteresis.model=preisach",)),
    ("stage_preisach", "reluctance_stage_move",
     "Example 2 with a Preisach core (robustness case)", ("hysteresis.model=preisach",)),
    ("force_ja", "reluctance_force_tracking",
     "Example 1 with a Jiles-Atherton core (robustness case)", ("hysteresis.model=ja",)),
    ("stage_ja", "reluctance_stage_move",
     "Example 2 with a Jiles-Atherton core (robustness case)", ("hysteresis.model=ja",)),
)
#: The core truths of the cross-class table: (model, its experiments' key suffix, class).
CORES = (
    ("lambert_w", "", "the paper's own operator (the bench's default truth); the nonlinear "
                      "compensator assumes no hysteresis"),
    ("preisach", "_preisach", "Preisach (relay superposition): outside every compensator's "
                              "class"),
    ("ja", "_ja", "Jiles-Atherton (the LATM's JA inverse's class, not the MNN's)"),
)
COMPENSATIONS = ("none", "mnn")
#: The paper's figures (liu2014, section 4), for comparison in the tables.
PAPER = {"force_none_n": 2.0, "force_mnn_n": 0.1,
         "cv_none_s": 0.0198, "cv_mnn_s": 0.015, "stop_none_s": 0.05945, "stop_mnn_s": 0.0516}
#: The project's goals (issue 3).
GOAL_FORCE_N = 0.05


def run_name(key: str, comp: str, seed: int) -> str:
    """Bag folder name of one case."""
    return f"{key}_{comp}_seed{seed}"


def _run(scenario: str, comp: str, seed: int, bags_dir: Path, name: str,
         plant_overrides: tuple = ()) -> None:
    """One case through the node graph (:func:`hyst_experiments.study.cases.run_graph`)."""
    run_graph(scenario, [f"hyst_plant.seed={seed}", *[f"hyst_plant.{o}" for o in plant_overrides]],
              bags_dir, name, ["--compensation", comp])


def _run_task(item: tuple) -> float:
    """A task of :func:`run_all`: one case; its wall time, s."""
    t0 = time.monotonic()
    _run(*item)
    return time.monotonic() - t0


def run_all(bags_dir: Path, seeds: list[int], reuse: bool, *, scheduler: str | None = None,
            workers: int | None = None) -> None:
    """Make every bag (skipping existing ones with ``reuse``), a task each on the Dask engine.

    ``scheduler`` and ``workers`` choose the cluster
    (:func:`hyst_experiments.study.engine.dask_client`; its workers need
    ``bags_dir`` on shared storage).
    """
    todo = []
    for key, scenario, _, overrides in EXPERIMENTS:
        for comp in COMPENSATIONS:
            for seed in seeds:
                name = run_name(key, comp, seed)
                bag = bags_dir / name
                if reuse and (bag / "metadata.yaml").exists():
                    continue
                if bag.exists():
                    raise FileExistsError(f"{bag} exists; remove it or pass --reuse")
                todo.append((scenario, comp, seed, bags_dir, name, overrides))
    run_tasks(_run_task, todo, label="hyst_results_reluctance", unit="run",
              scheduler=scheduler, workers=workers,
              note=lambda j, wall: f"{todo[j][4]} {wall:.1f} s")


# ----------------------------------------------------------------------------- tables

def _f(v, scale=1.0, digits=4) -> str:
    return "not settled" if v is None else f"{v * scale:.{digits}f}"


def _stat(values: list, scale: float = 1.0, digits: int = 4) -> str:
    if any(v is None for v in values):
        n = sum(v is None for v in values)
        rest = [v for v in values if v is not None]
        return f"not settled in {n}/{len(values)}" + (
            f"; others {np.mean(rest) * scale:.{digits}f}" if rest else "")
    a = np.asarray(values, dtype=float) * scale
    return f"{a.mean():.{digits}f} ± {a.std():.{digits}f} ({a.min():.{digits}f}-{a.max():.{digits}f})"


def _ratio(a, b) -> float | None:
    return None if a is None or b is None or b == 0 else a / b


def force_tables(m: dict, key: str, seeds: list[int]) -> list[str]:
    """Markdown lines of one force-tracking experiment."""
    lines = []
    s0 = seeds[0]
    none, mnn = m[run_name(key, "none", s0)], m[run_name(key, "mnn", s0)]
    lines += [f"Seed {s0}. Force error `F_ref - F` with `F` the true actuator force; the "
              f"learning-transient window is the first {mnn['transient_s']:g} s (the nets "
              f"start from zero weights).", "",
              "| figure | without MNN | with MNN | paper without / with |",
              "| --- | --- | --- | --- |",
              f"| max \\|F_ref - F\\| over the run [N] | {none['max_abs_error_n']:.4f} | "
              f"{mnn['max_abs_error_n']:.4f} | about {PAPER['force_none_n']:g} / "
              f"{PAPER['force_mnn_n']:g} |",
              f"| max \\|F_ref - F\\| for t >= {mnn['transient_s']:g} s [N] | "
              f"{none['max_abs_error_after_transient_n']:.4f} | "
              f"{mnn['max_abs_error_after_transient_n']:.4f} | |",
              f"| where (t, F_ref) | {none['time_of_max_after_transient_s']:.3f} s, "
              f"{none['ref_at_max_after_transient_n']:.1f} N | "
              f"{mnn['time_of_max_after_transient_s']:.3f} s, "
              f"{mnn['ref_at_max_after_transient_n']:.1f} N | |",
              f"| rms error for t >= {mnn['transient_s']:g} s [N] | "
              f"{none['rms_error_after_transient_n']:.4f} | "
              f"{mnn['rms_error_after_transient_n']:.4f} | |",
              f"| F/F_ref for F_ref >= {ana.RATIO_MIN_FORCE_N:g} N (t >= "
              f"{mnn['transient_s']:g} s) | {none['ratio_min']:.4f}-{none['ratio_max']:.4f} | "
              f"{mnn['ratio_min']:.4f}-{mnn['ratio_max']:.4f} | close to 1 with |",
              f"| max \\|i_c\\| [A] | {none['max_abs_compensation_a']:.4f} | "
              f"{mnn['max_abs_compensation_a']:.4f} | |", ""]
    after = [m[run_name(key, "mnn", s)]["max_abs_error_after_transient_n"] for s in seeds]
    worst = max(after)
    lines += [f"Over the seeds {', '.join(map(str, seeds))}: mean ± standard deviation "
              "(min-max).", "",
              "| figure | without MNN | with MNN |", "| --- | --- | --- |"]
    for field, label in (("max_abs_error_n", "max \\|error\\| over the run [N]"),
                         ("max_abs_error_after_transient_n", "max \\|error\\| after the transient [N]"),
                         ("rms_error_after_transient_n", "rms error after the transient [N]")):
        lines.append(f"| {label} | "
                     + " | ".join(_stat([m[run_name(key, c, s)][field] for s in seeds])
                                  for c in COMPENSATIONS) + " |")
    verdict = "met" if worst <= GOAL_FORCE_N else "NOT met"
    lines += ["", f"Goal: at most {GOAL_FORCE_N:g} N after the transient with the MNN: "
              f"{verdict} (worst seed {worst:.4f} N).", ""]
    return lines


def stage_tables(m: dict, key: str, seeds: list[int]) -> list[str]:
    """Markdown lines of one stage-move experiment."""
    s0 = seeds[0]
    none, mnn = m[run_name(key, "none", s0)], m[run_name(key, "mnn", s0)]
    g = mnn["gains"]
    seg = mnn["segments"]
    lines = [f"Seed {s0}. Tracking error `r - x` with `x` the true position; settling band "
             f"{mnn['settle_tol_m'] * 1e6:g} um. Segments of the planned move (from the move "
             f"start at {mnn['move_start_s']:g} s): acceleration "
             f"{seg['acceleration'][0] - mnn['move_start_s']:.4f}-"
             f"{seg['acceleration'][1] - mnn['move_start_s']:.4f} s, constant velocity to "
             f"{seg['constant_velocity'][1] - mnn['move_start_s']:.4f} s, deceleration to "
             f"{seg['deceleration'][1] - mnn['move_start_s']:.4f} s, then stop. PID gains "
             f"(both runs): kp {g['kp']:g} N/m, ki {g['ki']:g} N/(m s), kd {g['kd']:g} N s/m, "
             f"derivative filter {g['derivative_filter_hz']:g} Hz.", "",
             "| figure | without MNN | with MNN | ratio | paper without / with (ratio) |",
             "| --- | --- | --- | --- | --- |"]
    for name, p_none, p_mnn in (("constant_velocity", "cv_none_s", "cv_mnn_s"),
                                ("stop", "stop_none_s", "stop_mnn_s")):
        a = none[f"{name}_settling_from_move_start_s"]
        b = mnn[f"{name}_settling_from_move_start_s"]
        r = _ratio(a, b)
        if a is None and b is not None:
            end = seg[name][1]
            rtext = (f"> {(end - mnn['move_start_s']) / b:.2f}" if end is not None else "n/a")
        else:
            rtext = _f(r, digits=2) if r is not None else "n/a"
        lines.append(
            f"| {name.replace('_', ' ')} settling time from the move start [s] | {_f(a)} | "
            f"{_f(b)} | {rtext} | {PAPER[p_none]:g} / {PAPER[p_mnn]:g} "
            f"({PAPER[p_none] / PAPER[p_mnn]:.2f}) |")
        lines.append(
            f"| {name.replace('_', ' ')} settling after the segment start [s] | "
            f"{_f(none[f'{name}_settling_after_segment_start_s'])} | "
            f"{_f(mnn[f'{name}_settling_after_segment_start_s'])} | | |")
    for name in ana.STAGE_SEGMENTS:
        lines.append(f"| max \\|error\\| {name.replace('_', ' ')} [um] | "
                     f"{_f(none[f'max_abs_error_{name}_m'], 1e6, 3)} | "
                     f"{_f(mnn[f'max_abs_error_{name}_m'], 1e6, 3)} | | |")
    lines += ["", f"Over the seeds {', '.join(map(str, seeds))}: mean ± standard deviation "
              "(min-max).", "", "| figure | without MNN | with MNN |", "| --- | --- | --- |"]
    for field, label, scale in (
            ("constant_velocity_settling_from_move_start_s", "constant-velocity settling [s]", 1),
            ("stop_settling_from_move_start_s", "stop settling [s]", 1),
            ("max_abs_error_constant_velocity_m", "max \\|error\\| constant velocity [um]", 1e6),
            ("max_abs_error_stop_m", "max \\|error\\| stop [um]", 1e6),
            ("max_abs_error_m", "max \\|error\\| over the run [um]", 1e6)):
        lines.append(f"| {label} | " + " | ".join(
            _stat([m[run_name(key, c, s)][field] for s in seeds], scale)
            for c in COMPENSATIONS) + " |")
    lines.append("")
    return lines


def cross_class_table(m: dict, seeds: list[int]) -> list[str]:
    """The MNN's verdicts on each core truth of :data:`CORES` (examples 1 and 2, worst seed)."""
    def worst(key: str, comp: str, field: str) -> float | None:
        values = [m[run_name(key, comp, s)][field] for s in seeds]
        return None if any(v is None for v in values) else max(values)

    lines = ["## The verdicts on every core truth", "",
             "Worst seed of " + ", ".join(map(str, seeds)) + "; example 1 on profile 1, "
             "example 2 on the first move. The compensators are the nonlinear current "
             "compensator (`i_d = sqrt(F_d xg^2 / k_hat)`, no hysteresis model) alone and with "
             "the MNN (model-free); the model class of each truth is marked.", "",
             "| core truth | its class | ex. 1 max \\|F_ref - F\\| after the transient, "
             "without / with MNN [N] | goal <= 0.05 N | ex. 2 stop settling without / with "
             "MNN [s] | ex. 2 max \\|error\\| without / with MNN [um] |",
             "| --- | --- | --- | --- | --- | --- |"]
    for model, suffix, cls in CORES:
        f, st = f"force{suffix}", f"stage{suffix}"
        e_none = worst(f, "none", "max_abs_error_after_transient_n")
        e_mnn = worst(f, "mnn", "max_abs_error_after_transient_n")
        s_none = worst(st, "none", "stop_settling_from_move_start_s")
        s_mnn = worst(st, "mnn", "stop_settling_from_move_start_s")
        x_none = worst(st, "none", "max_abs_error_m")
        x_mnn = worst(st, "mnn", "max_abs_error_m")
        lines.append(f"| `{model}` | {cls} | {_f(e_none)} / {_f(e_mnn)} | "
                     f"{'met' if e_mnn is not None and e_mnn <= GOAL_FORCE_N else 'NOT met'} | "
                     f"{_f(s_none)} / {_f(s_mnn)} | {_f(x_none, 1e6, 3)} / "
                     f"{_f(x_mnn, 1e6, 3)} |")
    return lines + [""]


def _mnn_text(m: dict, seeds: list[int]) -> str:
    p = m[run_name("force", "mnn", seeds[0])]["mnn"]
    return ", ".join(f"`mnn.{k}` = {v:g}" for k, v in p.items())


def write_document(bags_dir: Path, out: Path, seeds: list[int]) -> Path:
    """Compute every table and figure from the bags and write the markdown."""
    m = {}
    for key, _, _, _ in EXPERIMENTS:
        for comp in COMPENSATIONS:
            for seed in seeds:
                name = run_name(key, comp, seed)
                m[name] = ana.metrics(bags_dir / name)
    fig_dir = out.parent
    stem = out.stem
    lines = [
        "# liu2014 reproduced: the adaptive MNN hysteresis current compensator",
        "",
        "Generated by `hyst_results_reluctance` from the bags in "
        f"`{os.path.relpath(bags_dir)}` (one per case, recorded through the node graph in lockstep); "
        "do not edit by hand. Every number below is computed from those bags by "
        "`hyst_experiments.analysis.reluctance`.",
        "",
        f"MNN parameters of every `mnn` run (read from the bags): {_mnn_text(m, seeds)}; "
        "plus the force controller's `reference.lead_s` = "
        f"{_lead(bags_dir / run_name('force', 'mnn', seeds[0])):g} s. The choices are "
        "explained at the end.",
        "",
    ]
    for key, scenario, title, overrides in EXPERIMENTS:
        sets = "".join(f" with `{o}`" for o in overrides)
        lines += [f"## {title}", "", f"Scenario `{scenario}`{sets}.", ""]
        bags = {"without MNN": bags_dir / run_name(key, "none", seeds[0]),
                "with MNN": bags_dir / run_name(key, "mnn", seeds[0])}
        if key.startswith("force"):
            lines += force_tables(m, key, seeds)
            figs = ana.plot_force_tracking(bags, fig_dir, f"{stem}_{key}")
        else:
            lines += stage_tables(m, key, seeds)
            figs = ana.plot_stage_move(bags, fig_dir, f"{stem}_{key}")
        lines += [f"![{p.stem}]({p.name})" for p in figs] + [""]
    lines += cross_class_table(m, seeds)
    lines += choices_section(learning_rate_sweep(seeds[0]), _sensitivities(bags_dir, seeds),
                             seeds[0])
    out.write_text("\n".join(lines) + "\n")
    return out


def _lead(bag: Path) -> float:
    return bag_parameters(bag)["hyst_controller"]["reference"]["lead_s"]


#: Learning-rate sweep on example 1 (profile 1, seed 0): (label, overrides).
SWEEP = (("paper's update (unnormalised), gamma_w 0.0006",
          ("mnn.sensitivity_floor_n_a=0.0", "mnn.gamma_w=0.0006")),) + tuple(
    (f"normalised, gamma_w {g:g}", (f"mnn.gamma_w={g!r}",))
    for g in (0.0003, 0.0006, 0.001, 0.0015, 0.002, 0.003))


def learning_rate_sweep(seed: int) -> list[tuple[str, dict]]:
    """Example 1 with the MNN for each :data:`SWEEP` entry, on the batch path.

    The batch loop gives the graph's numbers bit for bit (tested in
    ``tests/graph``), so the sweep does not need bags.
    """
    out = []
    for label, over in SWEEP:
        sc = load_scenario("reluctance_force_tracking",
                           ["hyst_controller.compensation=mnn", f"hyst_plant.seed={seed}"]
                           + [f"hyst_controller.{o}" for o in over])
        rec = run_batch(*scenario_cores(sc))
        ref = rec.internals[:, rec.internal_channels.index("ref_force")]
        force = rec.truth[:, rec.truth_channels.index("actuator1_force")]
        figs = ana.force_error_figures(rec.t_ns * 1e-9, ref, force)
        out.append((label, figs))
    return out


def _sensitivities(bags_dir: Path, seeds: list[int]) -> dict[str, tuple[float, float]]:
    """Range of the model's dF/di = 2 sqrt(k F)/gap [N/A] in both experiments."""
    force = bag_parameters(bags_dir / run_name("force", "mnn", seeds[0]))["hyst_controller"]
    k, gap = force["model"]["force_constant"], force["model"]["gap_m"]
    stage = bag_parameters(bags_dir / run_name("stage", "mnn", seeds[0]))["hyst_controller"]
    ks, f0 = stage["model"]["force_constant"], stage["allocation"]["bias_force_n"]
    plan = ana.stage_plan(bags_dir / run_name("stage", "mnn", seeds[0]))
    xs = (plan.x_start_m, plan.x_end_m)
    gaps = [stage["model"]["gap1_0_m"] - x for x in xs] + \
        [stage["model"]["gap2_0_m"] + x for x in xs]
    sens = lambda kk, f, g: 2.0 * np.sqrt(kk * f) / g  # noqa: E731
    return {"force": (sens(k, ana.RATIO_MIN_FORCE_N, gap), sens(k, 200.0, gap)),
            "force_range_n": (ana.RATIO_MIN_FORCE_N, 200.0),
            "stage": (sens(ks, f0, max(gaps)), sens(ks, f0, min(gaps))),
            "stage_gaps_m": (min(gaps), max(gaps)), "stage_f0_n": (f0, f0)}


def choices_section(sweep: list[tuple[str, dict]], sens: dict, seed: int) -> list[str]:
    """The section that explains the compensator's set-up, with the sweep that backs it."""
    fr, st = sens["force"], sens["stage"]
    lines = [
        "## How the compensator was set up, and why",
        "",
        "- Update sign: `W <- W + gamma_w S eps`, `eps = F_d - F` (the paper prints a minus; "
        "the force grows with the current, so this sign reduces the error; "
        "`tests/core/test_controller_mnn.py` checks it).",
        "- Causal inputs: `x = [F_d(k), F_d(k-1), F(k), F(k-1)] / mnn.force_scale_n` with the "
        "newest measured forces, not the paper's `F(k+1)`.",
        "- Time alignment: the force measured at `t_k` answers the command of `t_(k-2)` (one "
        "sample of computation delay, one of hold), so the update pairs `eps(k) = F_d(k-2) - "
        "F(k)` with the activations of step `k-2` (`mnn.delay_samples`). The force "
        "controller's demand leads the reference by those two samples (`reference.lead_s`), "
        "so the aligned error is `F_ref(t_k) - F(t_k)`, the error the tables report, in both "
        "runs.",
        "- Normalised update (`mnn.sensitivity_floor_n_a`): the error is scaled by "
        "`floor / max(dF/di, floor)` with the model's `dF/di = 2 F_d / i_d`. The update closes "
        "a loop through the plant with the gain `gamma_w |S|^2 dF/di` per sample and two "
        f"samples of delay; `dF/di` spans {fr[0]:.0f}-{fr[1]:.0f} N/A over "
        f"{sens['force_range_n'][0]:g}-{sens['force_range_n'][1]:g} N on the fixed target and "
        f"{st[0]:.0f}-{st[1]:.0f} N/A at {sens['stage_f0_n'][0]:g} N over the stage's gaps "
        f"({sens['stage_gaps_m'][0] * 1e6:.0f}-{sens['stage_gaps_m'][1] * 1e6:.0f} um), so "
        "without the scaling a rate that is stable at the largest sensitivity is slow at the "
        "smallest.",
        f"- Learning rate `gamma_w`, chosen on example 1, profile 1, seed {seed} (this sweep, "
        "computed on the batch path, which equals the graph bit for bit); `gamma_v` stays at "
        "the paper's 0.01:",
        "",
        r"| update | max \|error\| over the run [N] | max \|error\| after the transient [N] |",
        "| --- | --- | --- |",
    ]
    lines += [f"| {label} | {f['max_abs_error_n']:.4f} | "
              f"{f['max_abs_error_after_transient_n']:.4f} |" for label, f in sweep]
    lines += [
        "",
        "- Symmetry: with the paper's `W(0) = V(0) = 0` all hidden units get identical updates "
        "and stay identical, and the V updates are tiny (the output weights are of the order "
        "of milliamperes), so the net acts as an adaptive bias current driven by the aligned "
        "force error: an integral force loop around the open-loop inverse. That is what "
        "removes the hysteresis here.",
        "- Limits: every weight is projected into its box (`mnn.w_bound_a`, `mnn.v_bound`), "
        "and `0 <= i_d + i_c <= g_hat u_max` (the amplifier command stays inside its range; a "
        "negative current would flip the sign of `dF/di`); a limited step does not learn from "
        "an error that pushes further into the limit.",
        "- Stage: one net per actuator; the accelerometer measures only the net force "
        "`m_hat a`, split like the demand, so both nets learn from the net force error.",
        "",
    ]
    return lines


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_results_reluctance",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--bags-dir", type=Path, help="bag folder (default: bags/results_reluctance)")
    p.add_argument("--out", type=Path, default=Path("docs/results/reluctance.md"),
                   help="markdown file to write; the PNGs go next to it")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4],
                   help="noise seeds (the first one is the main case)")
    add_scheduler_argument(p)  # the runs are tasks (each reserves a ROS domain of its own)
    p.add_argument("--reuse", action="store_true", help="keep bags that exist already")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_results_reluctance``."""
    args = build_parser().parse_args(argv)
    bags_dir = (args.bags_dir or bags_root() / "results_reluctance").resolve()
    bags_dir.mkdir(parents=True, exist_ok=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    try:
        run_all(bags_dir, args.seeds, args.reuse, scheduler=args.scheduler,
                workers=args.workers)
    except FileExistsError as e:
        print(f"hyst_results_reluctance: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        print(f"hyst_results_reluctance: {e}", file=sys.stderr)
        return 1
    print(f"runs done in {time.monotonic() - t0:.0f} s", file=sys.stderr)
    path = write_document(bags_dir, args.out, args.seeds)
    print(f"wrote {path} ({time.monotonic() - t0:.0f} s in all)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
