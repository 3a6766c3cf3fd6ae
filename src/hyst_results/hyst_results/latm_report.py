"""docs/results/latm.md from the results of ``hyst_sweep`` (tables, figures 7-10 of ja_nn).

Every number comes from the sweep's ``results.json``, the model files
(their provenance arrays) and, when present, ``tune.json`` of
``hyst_tune_latm``; the paper's numbers (:data:`PAPER`) are quotations of
its section 4, shown beside ours. Relative improvement = ``(JA - NN) / JA``
in %, the paper's definition (positive: the NN controller is better).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import inspect

import numpy as np

from hyst_identification.identify import JA_FILE, NN_FILE, default_models_dir
from hyst_controller_node.core.ja_inverse import JA_MODEL_KEYS
from hyst_controller_node.core.pi_feedforward import LatmPiParams
from hyst_results.latm import (CROSS_FEEDFORWARDS, MODEL_CLASS, TRUTHS, Case, Timing,
                               run_case)
from hyst_identification.nn_train import train_nn_inverse

#: Names of the compensators and the truths in the cross-class table.
COMPENSATOR_NAMES = {"none": "PI alone", "ja": "PI + JA inverse", "nn": "PI + NN inverse"}
TRUTH_NAMES = {"preisach": "Preisach (default)", "ja": "Jiles-Atherton (control case)"}

#: Issue 17's goal: NN/JA sine error ratio averaged over the matrix at most this.
GOAL_RATIO = 0.85
#: The paper's figures (ja_nn section 4), quoted.
PAPER = {
    "sine_improvement_pct": {0.5: "26", 1.0: "31", 2.5: "10", 5.0: "5", 7.5: "8",
                             10.0: "JA unstable above 20 mA"},
    "sine_overall": "8-21 %",
    "rise_improvement_pct": {0.5: "about 13", 1.0: "about 0", 1.5: "about 13"},
    "overshoot_improvement_pct": {0.5: "5", 1.0: "about 0", 1.5: "16"},
}


def improvement(ja: float, nn: float) -> float:
    """``100 (ja - nn) / ja`` (nan when undefined)."""
    return 100.0 * (ja - nn) / ja if ja and math.isfinite(ja) and math.isfinite(nn) \
        else math.nan


def _index(cases: list[dict]) -> dict:
    out = {}
    for c in cases:
        key = (c["test"], c["feedforward"], c["dispersion_ma"], c["frequency_hz"],
               c["kp_factor"])
        out[key] = c
    return out


#: The model files each truth's compensators were identified on (in the models folder).
TRUTH_MODEL_FILES = {"preisach": (JA_FILE, NN_FILE),
                     "ja": ("latm_ja_inverse_ja_truth.npz", "latm_nn_inverse_ja_truth.npz")}


def _fit_errors(models: Path, truth: str) -> dict:
    """A truth's identification errors from its model files (nan where absent).

    Returns
    -------
    dict
        ``ja_loss_a`` (the JA inverse's PSO training loss, RMS current
        error, A), ``ja_fit_ma`` and ``ja_decimate`` (the run it was fitted
        on and the sample step), ``nn_test_a`` (the NN's RMS current error
        on its test split, A) and ``nn_runs`` (the characterisation runs it
        was trained and tested on).
    """
    def load(name: str) -> dict:
        path = models / name
        if not path.exists():
            return {}
        with np.load(path) as f:
            return {k: float(f[k]) for k in f.files
                    if f[k].ndim == 0 and f[k].dtype.kind in "fiub"}

    ja, nn = (load(name) for name in TRUTH_MODEL_FILES[truth])
    return {"ja_loss_a": ja.get("loss_rms_a", math.nan),
            "ja_fit_ma": 1e3 * ja.get("fit_dispersion_a", math.nan),
            "ja_decimate": ja.get("fit_decimate", math.nan),
            "nn_test_a": nn.get("test_rms_a", math.nan),
            "nn_runs": nn.get("runs", math.nan)}


def _error_cell(e: dict) -> str:
    """The identification errors of a truth, each measure named."""
    return (f"JA: PSO training loss {1e3 * e['ja_loss_a']:.2f} on the {e['ja_fit_ma']:g} mA run "
            f"(every {e['ja_decimate']:g}th sample) / NN: test-split error "
            f"{1e3 * e['nn_test_a']:.2f} over {e['nn_runs']:g} runs")


def cross_ratios(cases: list[dict]) -> dict[str, float]:
    """NN/JA sine error ratio of each truth, mean over its (dispersion, frequency) pairs.

    Matrix cases only (no held-out plant); a truth without both
    compensators' sines is left out.
    """
    errors: dict = {}
    for c in cases:
        if c["test"] == "sine" and not c["held_out"]:
            errors.setdefault((c.get("truth", TRUTHS[0]), c["feedforward"]), {})[
                (c["dispersion_ma"], c["frequency_hz"])] = c["tracking_error_rad"]
    out = {}
    for t in TRUTHS:
        ja, nn = errors.get((t, "ja"), {}), errors.get((t, "nn"), {})
        common = sorted(set(ja) & set(nn))
        if common:
            out[t] = float(np.mean([nn[k] / ja[k] for k in common]))
    return out


def mean_sine_errors(cases: list[dict]) -> dict[tuple[str, str], float]:
    """Mean sine tracking error (rad) of each (truth, compensator) over the matrix."""
    sines: dict = {}
    for c in cases:
        if c["test"] == "sine" and not c["held_out"]:
            sines.setdefault((c.get("truth", TRUTHS[0]), c["feedforward"]), []).append(
                c["tracking_error_rad"])
    return {k: float(np.mean(v)) for k, v in sines.items()}


def cross_class_table(cases: list[dict], models: Path | None = None) -> list[str]:
    """The cross-class table: every compensator on every LATM truth (sine cases).

    Each cell: the mean over the (dispersion, frequency) sine cases of the
    mean absolute tracking error, its ratio to the PI alone on that truth,
    and the unstable runs; ``(own class)`` marks a compensator built from
    the truth's model class. With ``models``, a row of each truth's
    identification errors (the JA inverse's PSO training loss on the run it was
    fitted on, the NN's test-split error) from its model files.
    """
    sines = {}
    for c in cases:
        if c["test"] == "sine" and not c["held_out"]:
            sines.setdefault((c.get("truth", TRUTHS[0]), c["feedforward"]), []).append(c)
    truths = [t for t in TRUTHS if any((t, ff) in sines for ff in CROSS_FEEDFORWARDS)]
    if not truths:
        return []
    lines = ["## Cross-class table: every compensator on every LATM truth", "",
             "Sines at every (dispersion, frequency) of the matrix; each truth with the "
             "compensators identified on it (the JA truth's are the model files identified "
             "on it before issue 17, `latm_*_inverse_ja_truth.npz`; the PI gains are the "
             "same). Cell: mean over the cases of the mean absolute error [mdeg], its ratio "
             "to the PI alone on that truth, unstable runs. *(own class)*: the compensator "
             "is built from the truth's model class, the case where a bench judges a model "
             "on itself.", "",
             "| compensator | " + " | ".join(TRUTH_NAMES.get(t, t) for t in truths) + " |",
             "| --- |" + " --- |" * len(truths)]
    mean = mean_sine_errors(cases)
    for ff in CROSS_FEEDFORWARDS:
        cells = []
        for t in truths:
            if (t, ff) not in sines:
                cells.append("not run")
                continue
            own = " *(own class)*" if MODEL_CLASS[ff] == t else ""
            bad = sum(bool(c["unstable"]) for c in sines[(t, ff)])
            base = mean.get((t, "none"), math.nan)
            cells.append(f"{1e3 * math.degrees(mean[(t, ff)]):.0f} mdeg, "
                         f"x{mean[(t, ff)] / base:.2f} of PI, {bad} unstable "
                         f"({len(sines[(t, ff)])} runs){own}")
        lines.append(f"| {COMPENSATOR_NAMES.get(ff, ff)} | " + " | ".join(cells) + " |")
    ratios = cross_ratios(cases)
    lines += ["| NN / JA error ratio, mean over the pairs | "
              + " | ".join(f"{ratios[t]:.3f}" if t in ratios else "n/a" for t in truths) + " |"]
    if models is not None:
        lines += ["| identification [mA RMS]: the JA inverse's PSO training loss on one run, "
                  "the NN's error on its test split | "
                  + " | ".join(_error_cell(_fit_errors(models, t)) for t in truths) + " |"]
    return lines + [""]


def _pct(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:+.1f}"


def _pyplot():
    # heavy import: matplotlib, only to draw
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_sine(idx: dict, freqs, disps, out: Path) -> Path:
    """Error against dispersion per frequency and the relative improvement (fig. 8)."""
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    mean = np.zeros(len(disps))
    for f, col in zip(freqs, colours):
        ja = np.array([idx[("sine", "ja", d, f, 1.0)]["tracking_error_rad"] for d in disps])
        nn = np.array([idx[("sine", "nn", d, f, 1.0)]["tracking_error_rad"] for d in disps])
        top.semilogy(disps, np.degrees(ja), "--", color=col, marker="s", ms=3,
                     label=f"JA {f:g} Hz")
        top.semilogy(disps, np.degrees(nn), "-", color=col, marker="o", ms=3,
                     label=f"NN {f:g} Hz")
        imp = 100.0 * (ja - nn) / ja
        mean += imp / len(freqs)
        bottom.plot(disps, imp, ":", color=col, marker="o", ms=3, label=f"{f:g} Hz")
    bottom.plot(disps, mean, "k--", marker="^", label="mean over frequencies")
    top.set_ylabel("mean |error| [deg]")
    top.legend(ncol=3, fontsize=7)
    bottom.set_ylabel("improvement NN vs JA [%]")
    bottom.set_xlabel("dispersion [mA]")
    bottom.axhline(0.0, color="k", lw=0.5)
    bottom.legend(ncol=4, fontsize=7)
    for ax in (top, bottom):
        ax.grid(True, lw=0.3)
    fig.suptitle("Sine tracking error against dispersion (cf. ja_nn fig. 8)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_steps(idx: dict, kps, disps, out: Path) -> Path:
    """Rise-time and overshoot improvement against dispersion per Kp factor (figs. 9-10)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, title in ((axes[0], "rise_time_s", "63 % rise time (cf. fig. 9)"),
                           (axes[1], "overshoot_pct", "overshoot (cf. fig. 10)")):
        for k in kps:
            imp = [improvement(idx[("steps", "ja", d, 0.0, k)][key],
                               idx[("steps", "nn", d, 0.0, k)][key]) for d in disps]
            ax.plot(disps, imp, marker="o", ms=3, label=f"{k:g} Kp")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("dispersion [mA]")
        ax.set_ylabel("improvement NN vs JA [%]")
        ax.set_title(title)
        ax.grid(True, lw=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_linearisation(cases: list[tuple], timing, out: Path) -> Path:
    """Angle against reference for the nominal and a far case (fig. 7), rerun here."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(cases), figsize=(5 * len(cases), 4.4), squeeze=False)
    for ax, (d, f) in zip(axes[0], cases):
        for ff in ("ja", "nn"):
            rec = run_case(Case("sine", ff, d, f), timing)
            ref = rec.internals[:, rec.internal_channels.index("ref_angle")]
            ang = rec.sensors[:, rec.sensor_channels.index("encoder_angle")]
            ax.plot(np.degrees(ref), np.degrees(ang), lw=0.5, label=f"{ff.upper()}")
        ax.plot([-17, 17], [-17, 17], "k:", lw=0.6, label="ideal")
        ax.set_title(f"{d:g} mA, {f:g} Hz")
        ax.set_xlabel("reference [deg]")
        ax.set_ylabel("encoder angle [deg]")
        ax.grid(True, lw=0.3)
        ax.legend()
    fig.suptitle("Linearisation of the hysteretic plant (cf. ja_nn fig. 7)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _default(name: str):
    """Default of a :func:`train_nn_inverse` argument (what ``hyst_identify`` uses)."""
    return inspect.signature(train_nn_inverse).parameters[name].default


def _levels_text(nn: dict) -> str:
    """The amplitude levels of the training runs, as a clause (empty if not recorded)."""
    levels = nn.get("amplitude_levels_a")
    if levels is None or len(levels) == 0:
        return ""
    return (f"; {len(levels)} distinct amplitude levels over the runs, "
            f"{float(np.min(levels)):.3g}-{float(np.max(levels)):.3g} A")


def _nn_cap(nn: dict) -> str:
    """The epoch cap and patience of the training run (recorded, else the defaults)."""
    return str(int(nn["max_epochs"])) if "max_epochs" in nn else str(_default("max_epochs"))


def _identification_lines(models: Path, report_dir: Path) -> list[str]:
    lines = ["## Identification (`hyst_identify`)", ""]
    ja_path, nn_path = models / JA_FILE, models / NN_FILE
    if ja_path.exists():
        with np.load(ja_path) as f:
            ja = {k: f[k] for k in f.files}
        lines += [
            f"JA inverse (Sadowski form) fitted by PSO to the "
            f"{1e3 * float(ja['fit_dispersion_a']):g} mA run (every "
            f"{int(ja['fit_decimate'])}th sample, RK4 step {float(ja['fit_max_step']):g} rad): "
            f"{int(ja['pso_particles'])} particles, {int(ja['pso_evaluations'])} evaluations, "
            f"seed {int(ja['pso_seed'])}, {float(ja['fit_time_s']):.0f} s; loss = RMS current "
            f"error = **{1e3 * float(ja['loss_rms_a']):.2f} mA** (infinite for a model the "
            f"inverse rejects or a non-finite output).", "",
            "| parameter | fitted | search interval | scale |", "| --- | --- | --- | --- |"]
        for j, k in enumerate(JA_MODEL_KEYS):
            lines.append(f"| {k} | {float(ja[k]):.4g} | [{ja['search_low'][j]:.3g}, "
                         f"{ja['search_high'][j]:.3g}] | "
                         f"{'log' if ja['search_log'][j] else 'linear'} |")
        lines.append("")
    if nn_path.exists():
        with np.load(nn_path) as f:
            nn = {k: f[k] for k in f.files}
        freqs = sorted({float(f) for f in nn.get("run_frequency_hz", [1.0])})
        runs = int(nn["runs"]) if "runs" in nn else 11
        decimate = int(nn["nn_decimate"]) if "nn_decimate" in nn else 1
        limits = nn.get("lag_limit")
        count = 2.0 * math.pi / 6000
        lines += [
            f"NN inverse 5-{nn['w1'].shape[0]}-1 (tanh), trained with torch on "
            f"{int(nn['samples']):,} samples"
            + (f" (every {decimate}th sample)" if decimate > 1 else "")
            + f" of {runs} characterisation runs: the 11 dispersions, each at "
            f"{', '.join(f'{f:g}' for f in freqs)} Hz (open-loop stepped-amplitude sine, "
            f"five periods per amplitude{_levels_text(nn)}), "
            f"70/15/15 split by 0.25 s blocks, "
            f"seed {int(nn['seed'])}: {nn['train_loss'].size} epochs "
            f"({float(nn['seconds_per_epoch']):.1f} s each, "
            f"**{float(nn['train_time_s']):.0f} s** in all), weights of epoch "
            f"{int(nn['best_epoch'])} kept (the lowest validation loss; training stops "
            f"after {int(nn['patience']) if 'patience' in nn else _default('patience')} epochs without a better one or at the cap of "
            f"{_nn_cap(nn)} epochs); "
            f"RMS current error on the test split **{1e3 * float(nn['test_rms_a']):.2f} mA**."
            + ("" if limits is None else
               f" Lag limits (the largest one- and two-sample moves of the training data; "
               f"see `core/nn_inverse.py`): {limits[0]:.3g} and {limits[1]:.3g} rad "
               f"({limits[0] / count:.1f} and {limits[1] / count:.1f} encoder counts)."),
            ""]
    for png, alt in (("latm_fit_loops.png", "inverse models on the 25 mA data (fig. 5)"),
                     ("latm_nn_loss.png", "NN loss curves")):
        if (report_dir / png).exists():
            lines += [f"![{alt}]({png})", ""]
    return lines


def _tune_lines(tune_file: Path, p: LatmPiParams) -> list[str]:
    lines = ["## PI gains and their units", "",
             f"The PI acts on the angle error in rad and outputs a current demand in A. "
             f"The paper's Kp = 20, Ki = 3500 read as mV of command per degree of error "
             f"give kp = {p.pi.kp:.4g} A/rad and ki = {p.pi.ki:.4g} A/(rad s) on the 0.05 A/V "
             f"amplifier (the defaults; see `hyst_controller_node/core/pi_feedforward.py`). "
             f"Read as mA/deg (1.15 A/rad) or V/rad (1 A/rad) the loop gain exceeds 1 on "
             f"the steep part of this plant's loop (1-2.5 rad/A) and the steps can end in "
             f"a limit cycle with the one-sample delay (the table's empty cells).", ""]
    if not tune_file.exists():
        return lines + ["(`hyst_tune_latm` has not been run: no ITAE table.)", ""]
    t = json.loads(tune_file.read_text())
    m, mi = t["kp_multiples"], t["ki_multiples"]
    lines += [f"ITAE on twenty steps of {t['hold_s']:g} s at {t['dispersion_ma']:g} mA with "
              f"the {t['feedforward'].upper()} feedforward (`hyst_tune_latm`), rad s^2; rows "
              f"kp, columns ki, as multiples of the paper's gains read as mV/deg "
              f"(empty: unstable):", "",
              "| kp \\ ki | " + " | ".join(f"{v:g}x" for v in mi) + " |",
              "| --- |" + " --- |" * len(mi)]
    for mk, row in zip(m, t["itae"]):
        lines.append(f"| {mk:g}x | " + " | ".join("" if v is None else f"{v:.3g}" for v in row)
                     + " |")
    b = t["best"]
    stable_kp = [mk for mk, row in zip(m, t["itae"]) if any(v is not None for v in row)]
    unstable_kp = [mk for mk, row in zip(m, t["itae"]) if all(v is None for v in row)]
    lines += ["", f"Stable for some ki up to kp = {max(stable_kp):g}x "
              f"({max(stable_kp) * t['kp'][0] / m[0]:.3g} A/rad); "
              + (f"unstable for every ki at kp = {', '.join(f'{v:g}x' for v in unstable_kp)}."
                 if unstable_kp else "no kp of the grid is unstable for every ki.")]
    lines += ["", f"ITAE optimum on this bench: kp = {b['kp']:.4g} A/rad ({b['kp_multiple']:g}x), "
              f"ki = {b['ki']:.4g} A/(rad s) ({b['ki_multiple']:g}x)"
              + (" - at the edge of the grid, so the true optimum lies further out"
                 if b["kp_multiple"] in (m[0], m[-1]) or b["ki_multiple"] in (mi[0], mi[-1])
                 else "")
              + f", ITAE {b['itae']:.3g} against {t['itae'][m.index(1.0)][mi.index(1.0)]:.3g} "
              f"at the paper's gains (1x, 1x). The matrix below keeps the paper's gains "
              f"(the issue's defaults): the reading in mV/deg is the one that keeps the "
              f"paper's numbers stable on this bench and keeps their ratio Ki/Kp = 175/s "
              f"(a PI zero at 28 Hz), and the 0.5/1/1.5 Kp dispersion test stays relative "
              f"to the paper's Kp. This bench's optimum is an integral-dominated loop "
              f"(Ki/Kp = {b['ki'] / b['kp']:.0f}/s), far from the paper's ratio.", ""]
    return lines


#: The truth-sensitivity study's document and figures (``hyst_truth_sensitivity``), in the
#: report folder: ``<name>.md`` and ``<name>.json``.
SENSITIVITY_DOCUMENT = "latm_truth_sensitivity"


def sensitivity_shifts(truths: list[dict]) -> list[dict]:
    """How far each hybrid of the truth-sensitivity study moves the ratio from its base.

    Parameters
    ----------
    truths : list of dict
        The study's per-truth results (``truths`` of its ``.json``): ``name``
        (``A``, ``B``, ``<base>_<group>_of_<donor>``), ``matrix.ratio``,
        ``check`` (None: not checked).

    Returns
    -------
    list of dict
        One per hybrid whose base and donor ran: ``name``, ``base``,
        ``donor``, ``ratio``, ``shift`` (from the base's ratio), ``share``
        (of the way from the base's ratio to the donor's), ``in_tolerance``,
        ``unstable`` (its unstable matrix runs).
    """
    ratio = {t["name"]: t["matrix"]["ratio"] for t in truths}
    out = []
    for t in truths:
        base, _, rest = t["name"].partition("_")
        donor = rest.rpartition("_of_")[2]
        if not rest.endswith(f"_of_{donor}") or base not in ratio or donor not in ratio:
            continue
        r, r0, r1 = t["matrix"]["ratio"], ratio[base], ratio[donor]
        c = t.get("check")
        out.append({"name": t["name"], "base": base, "donor": donor, "ratio": r,
                    "shift": r - r0, "share": (r - r0) / (r1 - r0) if r1 != r0 else math.nan,
                    "in_tolerance": c is None or c["within"] == c["loops"],
                    "unstable": t["matrix"].get("unstable", 0)})
    return out


def _sensitivity_text(report_dir: Path) -> str:
    """The truth-sensitivity study's figures (its ``.json``), or "" when it has not run."""
    path = report_dir / f"{SENSITIVITY_DOCUMENT}.json"
    if not path.exists():
        return ""
    try:
        return _sensitivity_sentences(json.loads(path.read_text()))
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
        # a file cut short or of an older format: said in the report, not a traceback
        return (f"The truth-sensitivity study's figures ({path.name}) cannot be read "
                f"({type(e).__name__}: {e}); `hyst_truth_sensitivity --report-only "
                f"--report DIR` writes them again.")


def _sensitivity_sentences(saved: dict) -> str:
    """:func:`_sensitivity_text` from the study's parsed ``.json`` (KeyError: not its format)."""
    ratio = {t["name"]: t["matrix"]["ratio"] for t in saved["truths"]}
    if "A" not in ratio or "B" not in ratio:
        return ""
    shifts = sensitivity_shifts(saved["truths"])
    check = {t["name"]: t.get("check") for t in saved["truths"]}

    def loops(name: str) -> str:
        c = check[name]
        return f"{c['within']} of {c['loops']} loops within the tolerance" if c else "unchecked"

    text = (f"The truth-sensitivity study ({SENSITIVITY_DOCUMENT}.md, `{saved['command']}`: "
            f"each truth identified anew with the `{saved['budget']}` budget, then the quick "
            f"matrix) runs two calibrations and hybrids of them: NN/JA ratio "
            f"{ratio['A']:.3f} on truth A (the first calibration, {loops('A')}), "
            f"{ratio['B']:.3f} on truth B (the default truth, {loops('B')})")
    if "B_committed_models" in ratio:
        text += f", {ratio['B_committed_models']:.3f} on B with the installed models"
    text += "; " + "; ".join(
        f"{s['name']} {s['ratio']:.3f} ({100 * s['share']:.0f} % of the way from "
        f"{s['base']} to {s['donor']}"
        + ("" if s["in_tolerance"] else ", outside the loop tolerance")
        + (f", {s['unstable']} unstable runs" if s["unstable"] else "") + ")"
        for s in shifts) + "."
    moving = [s for s in shifts if math.isfinite(s["share"])]
    if moving:
        top = max(moving, key=lambda s: abs(s["share"]))
        text += (f" The largest single-group move: {top['name']}, "
                 f"{100 * top['share']:.0f} % of the gap.")
    outside = sum(not s["in_tolerance"] for s in shifts)
    if shifts:
        text += (f" {outside} of {len(shifts)} hybrids are outside the loop tolerance: "
                 + ("no single parameter group of one truth carried into the other keeps the "
                    "JA truth's loops." if outside == len(shifts) else
                    "the others keep the JA truth's loops."))
    if "family" in saved:
        text += " " + _family_sentence(saved["family"])
    return text


def _family_sentence(family: dict) -> str:
    """The truth-sensitivity study's family of valid truths (``--family``), in a sentence."""
    s = family["summary"]
    text = (f"Its family of valid truths: {s['members']} refits of `hyst_calibrate_truth`'s "
            f"fit from seeded starts around truth {family['start_from']} (seed "
            f"{family['seed']}, spread {family['start_spread']:g}, at most "
            f"{family['fit_evaluations']} evaluations), each kept only if every loop of its "
            f"check is within the tolerance: {s['kept']} kept, {len(s['rejected'])} rejected"
            + (f", {len(s['not_run'])} not run" if s["not_run"] else ""))
    if not s["kept"]:
        return text + "; no kept member, so the study gives no spread over valid truths."
    return text + (f"; NN/JA ratio over the kept members min {s['min']:.3f}, median "
                   f"{s['median']:.3f}, max {s['max']:.3f} (goal at most {GOAL_RATIO:g}"
                   + ("; every kept member misses it)." if s["min"] > GOAL_RATIO else
                      "; every kept member meets it)." if s["max"] <= GOAL_RATIO else
                      ")."))


def _not_met_text(cases: list[dict], models: Path, report_dir: Path | None = None) -> str:
    """What the cross-class table shows when the goal is not met, from its numbers.

    The NN/JA ratio on each truth and which way it moved from the control
    case to the default truth, each compensator's mean sine error on both,
    and the identification errors; then the truth-sensitivity study's
    figures (:func:`_sensitivity_text`) when ``report_dir`` holds them, else
    what the document does not show.
    """
    ratios = cross_ratios(cases)
    default = TRUTHS[0]
    others = [t for t in TRUTHS[1:] if t in ratios]
    if default not in ratios or not others:
        return ("The document holds no cross-class comparison (no other truth was run), so "
                "it does not show where the goal fails.")
    mean = mean_sine_errors(cases)
    name = {t: TRUTH_NAMES.get(t, t).split(" (")[0] for t in TRUTHS}
    parts = []
    for t in others:
        moved = ("lower" if ratios[default] < ratios[t] else
                 "higher" if ratios[default] > ratios[t] else "the same")
        parts.append(f"the NN/JA sine error ratio is {ratios[default]:.3f} on the "
                     f"{name[default]} truth against {ratios[t]:.3f} on the {name[t]} truth "
                     f"({moved} on the default truth)")
        for ff in ("ja", "nn"):
            if (t, ff) in mean and (default, ff) in mean:
                a, b = mean[(t, ff)], mean[(default, ff)]
                parts.append(f"the {ff.upper()} inverse's mean sine error "
                             f"{1e3 * math.degrees(a):.0f} mdeg on the {name[t]} truth, "
                             f"{1e3 * math.degrees(b):.0f} mdeg on the {name[default]} truth "
                             f"({100 * (b - a) / a:+.0f} %)")
        e_t, e_d = _fit_errors(models, t), _fit_errors(models, default)
        parts.append(f"the JA inverse's PSO training loss {1e3 * e_t['ja_loss_a']:.2f} -> "
                     f"{1e3 * e_d['ja_loss_a']:.2f} mA RMS and the NN's test-split error "
                     f"{1e3 * e_t['nn_test_a']:.2f} -> {1e3 * e_d['nn_test_a']:.2f} mA RMS "
                     f"({name[t]} -> {name[default]})")
    worse_everywhere = all(r > 1.0 for r in ratios.values())
    sensitivity = _sensitivity_text(report_dir) if report_dir is not None else ""
    return ("From the cross-class table: " + "; ".join(parts) + ". "
            + ("The NN's sine error is above the JA inverse's on average on every truth run "
               "(a ratio above 1 on each). " if worse_everywhere else "")
            + (sensitivity or "The document shows these numbers, one identification of each "
               "compensator per truth; it holds no run that varies one possible cause at a "
               "time, so it does not show why the ratio stays above the goal."))


def write_report(results: dict, report_dir: Path, tune_file: Path,
                 models: Path | None = None) -> Path:
    """Write ``report_dir/latm.md`` and its figures from a sweep's results.

    Parameters
    ----------
    results : dict
        ``results.json`` of ``hyst_sweep``.
    report_dir : Path
        Folder of the document and its figures.
    tune_file : Path
        ``tune.json`` of ``hyst_tune_latm`` (quoted when it exists).
    models : Path, optional
        Folder of the model files (default: the source tree's).
    """
    models = models or default_models_dir()
    report_dir.mkdir(parents=True, exist_ok=True)
    every = results["cases"]
    cases = [c for c in every if not c.get("cross", False)]
    idx = _index(cases)
    seen = [c for c in cases if not c["held_out"]]
    held = [c for c in cases if c["held_out"]]
    disps = sorted({c["dispersion_ma"] for c in seen})
    freqs = sorted({c["frequency_hz"] for c in seen if c["test"] == "sine"})
    kps = sorted({c["kp_factor"] for c in seen if c["test"] == "steps"})
    p = LatmPiParams()
    held_list = ", ".join(f"{d:g}" for d in sorted({c["dispersion_ma"] for c in held}))
    lines = [
        "# LATM: JA and NN inverse feedforward under dispersion (ja_nn paper)", "",
        f"Generated from the sweep `{results['command']}` (its `results.json`) by "
        f"`hyst_sweep --report-only --report docs/results`; do not edit by hand.", "",
        "## What ran", "",
        f"- {len(every)} closed-loop runs ({len(cases)} of the matrix on the default "
        f"truth, {len(every) - len(cases)} more for the cross-class table), "
        f"{results['samples']:,} samples at 0.1 ms, through "
        f"the batch path (the node graph's cores, bit for bit) on {results['jobs']} processes: "
        f"**{results['wall_s']:.0f} s** wall time "
        f"({results['us_per_sample_per_job']:.1f} us per sample per process)"
        + (f"; 1-minute load average {results['load_average'][0]:.1f} at the start and "
           f"{results['load_average'][1]:.1f} at the end on {results.get('cpus')} CPUs (the "
           f"sweep's own processes count in the second)." if results.get("load_average")
           else "."),
        f"- dispersions {', '.join(f'{d:g}' for d in disps)} mA; held out "
        f"{held_list or 'none'} mA.",
        f"- sines of 4, 8, 12, 16 deg amplitude at {', '.join(f'{f:g}' for f in freqs)} Hz, "
        f"{results['sine_periods_per_hz']:g} periods per amplitude per Hz; steps: twenty levels within +-16 deg, each held "
        f"**{results['step_hold_s']:g} s**"
        + (" (the paper: 5 s)" if results["step_hold_s"] != 5.0 else "")
        + f", at {', '.join(f'{k:g}' for k in kps)} Kp."
        + (" This is the reduced (`--quick`) matrix." if results.get("quick") else ""),
        f"- PI + feedforward (`controller: latm_pi`), kp = {p.pi.kp:.4g} A/rad, "
        f"ki = {p.pi.ki:.4g} A/(rad s), anti-windup by conditional integration.", ""]
    lines += _identification_lines(models, report_dir)
    lines += _tune_lines(tune_file, p)
    # sine tracking
    sine_png = plot_sine(idx, freqs, disps, report_dir / "latm_sine_error.png")
    lines += ["## Sine tracking (cf. fig. 8)", "",
              f"![sine tracking error]({sine_png.name})", "",
              "Mean absolute tracking error (encoder against reference) in mdeg, JA / NN, "
              "and the improvement of NN over JA in %; `!` marks an unstable run (command "
              "saturated for more than 5 % of the samples, or moving by more than 0.25 V "
              "per sample for more than 1 % of them: `hyst_experiments.analysis.latm_control`).",
              "",
              "| dispersion [mA] | " + " | ".join(f"{f:g} Hz JA / NN [mdeg] | {f:g} Hz impr. [%]"
                                                  for f in freqs) + " |",
              "| --- |" + " --- | --- |" * len(freqs)]
    ratios, unstable = [], []
    for d in disps:
        cells = []
        for f in freqs:
            ja, nn = idx[("sine", "ja", d, f, 1.0)], idx[("sine", "nn", d, f, 1.0)]
            ratios.append(nn["tracking_error_rad"] / ja["tracking_error_rad"])
            unstable += [c for c in (ja, nn) if c["unstable"]]
            cells.append(
                f"{1e3 * math.degrees(ja['tracking_error_rad']):.0f}{'!' if ja['unstable'] else ''}"
                f" / {1e3 * math.degrees(nn['tracking_error_rad']):.0f}"
                f"{'!' if nn['unstable'] else ''} | "
                f"{_pct(improvement(ja['tracking_error_rad'], nn['tracking_error_rad']))}")
        lines.append(f"| {d:g} | " + " | ".join(cells) + " |")
    per_f = {f: float(np.mean([improvement(idx[("sine", "ja", d, f, 1.0)]["tracking_error_rad"],
                                           idx[("sine", "nn", d, f, 1.0)]["tracking_error_rad"])
                               for d in disps])) for f in freqs}
    lines += ["", "| frequency [Hz] | " + " | ".join(f"{f:g}" for f in freqs) + " |",
              "| --- |" + " --- |" * len(freqs),
              "| mean improvement, ours [%] | " + " | ".join(_pct(per_f[f]) for f in freqs) + " |",
              "| paper [%] | " + " | ".join(PAPER["sine_improvement_pct"].get(f, "-")
                                           for f in freqs) + " |", "",
              f"Over the matrix: NN error / JA error averaged over every (frequency, "
              f"dispersion) pair = **{np.mean(ratios):.3f}** (goal <= {GOAL_RATIO:g}; the "
              f"paper's improvement of {PAPER['sine_overall']} is a ratio of 0.79-0.92); range "
              f"{min(ratios):.3f}-{max(ratios):.3f}. Unstable runs: "
              + (", ".join(f"{c['feedforward'].upper()} {c['dispersion_ma']:g} mA "
                           f"{c['frequency_hz']:g} Hz" for c in unstable) or "none")
              + " (the paper: the JA controller unstable at 10 Hz above 20 mA).", ""]
    timing = Timing(results["step_hold_s"], results["sine_periods_per_hz"])
    nominal = (25.0, 1.0) if 1.0 in freqs else (25.0, min(freqs))
    lin_png = plot_linearisation([nominal, (max(disps), max(freqs))], timing,
                                 report_dir / "latm_linearisation.png")
    lines += [f"![linearisation]({lin_png.name})", ""]
    # steps
    step_png = plot_steps(idx, kps, disps, report_dir / "latm_step_improvement.png")
    lines += ["## Steps (cf. figs. 9 and 10)", "", f"![step improvements]({step_png.name})", "",
              "Means over the dispersions of the per-run means over the twenty steps.", "",
              "| Kp factor | rise JA [ms] | rise NN [ms] | impr. [%] | paper [%] | "
              "overshoot JA [%] | overshoot NN [%] | impr. [%] | paper [%] | unstable |",
              "| --- |" + " --- |" * 9]
    for k in kps:
        ja = [idx[("steps", "ja", d, 0.0, k)] for d in disps]
        nn = [idx[("steps", "nn", d, 0.0, k)] for d in disps]
        rj, rn = (float(np.mean([c["rise_time_s"] for c in x])) for x in (ja, nn))
        oj, on = (float(np.mean([c["overshoot_pct"] for c in x])) for x in (ja, nn))
        bad = [f"{c['feedforward'].upper()} {c['dispersion_ma']:g}" for c in ja + nn
               if c["unstable"]]
        lines.append(f"| {k:g} | {1e3 * rj:.2f} | {1e3 * rn:.2f} | {_pct(improvement(rj, rn))} | "
                     f"{PAPER['rise_improvement_pct'].get(k, '-')} | {oj:.2f} | {on:.2f} | "
                     f"{_pct(improvement(oj, on))} | "
                     f"{PAPER['overshoot_improvement_pct'].get(k, '-')} | "
                     f"{', '.join(bad) or 'none'} |")
    # held out
    lines += ["", "## Held-out plants", "",
              "Dispersions never used in the JA fit or the NN training.", "",
              "| dispersion [mA] | test | JA | NN | impr. [%] |", "| --- | --- | --- | --- | --- |"]
    hidx = _index(held)
    for d in sorted({c["dispersion_ma"] for c in held}):
        for f in sorted({c["frequency_hz"] for c in held if c["test"] == "sine"}):
            ja, nn = hidx[("sine", "ja", d, f, 1.0)], hidx[("sine", "nn", d, f, 1.0)]
            lines.append(f"| {d:g} | sine {f:g} Hz, mean abs error [mdeg] | "
                         f"{1e3 * math.degrees(ja['tracking_error_rad']):.0f}"
                         f"{'!' if ja['unstable'] else ''} | "
                         f"{1e3 * math.degrees(nn['tracking_error_rad']):.0f}"
                         f"{'!' if nn['unstable'] else ''} | "
                         f"{_pct(improvement(ja['tracking_error_rad'], nn['tracking_error_rad']))} |")
        for k in sorted({c["kp_factor"] for c in held if c["test"] == "steps"}):
            ja, nn = hidx[("steps", "ja", d, 0.0, k)], hidx[("steps", "nn", d, 0.0, k)]
            lines.append(f"| {d:g} | steps {k:g} Kp, rise [ms] / overshoot [%] | "
                         f"{1e3 * ja['rise_time_s']:.2f} / {ja['overshoot_pct']:.2f} | "
                         f"{1e3 * nn['rise_time_s']:.2f} / {nn['overshoot_pct']:.2f} | "
                         f"{_pct(improvement(ja['rise_time_s'], nn['rise_time_s']))} / "
                         f"{_pct(improvement(ja['overshoot_pct'], nn['overshoot_pct']))} |")
    by_d = {d: float(np.mean([idx[("sine", "nn", d, f, 1.0)]["tracking_error_rad"]
                              / idx[("sine", "ja", d, f, 1.0)]["tracking_error_rad"]
                              for f in freqs])) for d in disps}
    wins = sum(r < 1.0 for r in ratios)
    held_ratios = [hidx[("sine", "nn", d, f, 1.0)]["tracking_error_rad"]
                   / hidx[("sine", "ja", d, f, 1.0)]["tracking_error_rad"]
                   for d in sorted({c["dispersion_ma"] for c in held})
                   for f in sorted({c["frequency_hz"] for c in held if c["test"] == "sine"})]
    mean_ratio = float(np.mean(ratios))
    held_mean = float(np.mean(held_ratios)) if held_ratios else math.nan
    goal_met = mean_ratio <= GOAL_RATIO and not unstable and held_mean <= GOAL_RATIO
    goal = [f"- Goal of issue 17 on this truth: NN/JA sine error ratio averaged over the "
            f"matrix **{mean_ratio:.3f}** (at most {GOAL_RATIO:g}), held-out plants "
            f"**{held_mean:.3f}**, {len(unstable)} unstable runs: "
            + ("**met**." if goal_met else
               "**not met**. " + _not_met_text(every, models, report_dir))]
    lines += [""] + cross_class_table(every, models)
    lines += ["## Reading the results", "",
              "- The matrix above runs on the default truth, a Preisach core behind the "
              "backlash (`hyst_plant.hysteresis.model: preisach`, calibrated to the JA "
              "truth's characterisation loops by `hyst_calibrate_truth`): no compensator on "
              "the bench is built from it, as the paper's motor was no JA model. The "
              "cross-class table shows how far each verdict depends on the plant's model: "
              "on the JA truth the JA inverse meets its own model class.",
              f"- The NN controller has the lower sine error in {wins} of {len(ratios)} "
              f"(frequency, dispersion) pairs. NN/JA error ratio by dispersion (mean over "
              f"the frequencies): " + ", ".join(f"{d:g} mA {r:.2f}" for d, r in by_d.items())
              + ".",
              *goal,
              "- Unstable runs by the criterion above: "
              + (", ".join(f"{c['feedforward'].upper()} {c['dispersion_ma']:g} mA "
                           f"{c['frequency_hz']:g} Hz" for c in unstable) or "none") + ".",
              ""]
    path = report_dir / "latm.md"
    path.write_text("\n".join(lines) + "\n")
    return path


__all__ = ["PAPER", "SENSITIVITY_DOCUMENT", "cross_ratios", "mean_sine_errors",
           "sensitivity_shifts", "improvement", "plot_sine", "plot_steps", "plot_linearisation",
           "write_report"]
