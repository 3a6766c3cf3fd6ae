"""``hyst_truth_sensitivity``: which difference between two LATM truths moves the NN/JA verdict.

Two Preisach truths of the LATM that both match the JA truth's
characterisation loops (:mod:`hyst_identification.latm_truths`: A, the
first calibration, and B, the installed defaults) give opposite verdicts on
issue 17's goal. This command runs a family of truths (:data:`FAMILY`: A,
B, and B with one parameter group of A at a time, and A with B's mean field)
through the pipeline of the committed verdict, one truth after the other:

1. the characterisation-loop check against the JA truth
   (:func:`hyst_identification.calibrate_truth.check`: 22 batch runs);
2. the identification data set on that truth (the batch characterisation,
   :func:`hyst_identification.characterise.run_batch`: the 11 dispersions
   at 1 Hz with the staggered amplitudes), then ``hyst_identify``'s PSO JA
   fit on the 25 mA run and NN training on every run
   (:func:`hyst_identification.identify.identify_ja`, ``identify_nn``) with
   one budget for every truth (:data:`BUDGETS`), the model files into
   ``<out>/<truth>/models``;
3. the quick matrix on that truth with its own model files (the default
   truth's cases of ``latm_matrix_quick``,
   :func:`hyst_results.latm.run_matrix`): the NN/JA sine error ratio, the
   held-out ratio and each compensator's mean sine error.

The entry ``B_committed_models`` runs the quick matrix on B with the
installed model files (identified on B with ``hyst_identify``'s full
budget), so the reduced budget's effect is beside it. Each truth's figures
go to ``<out>/<truth>/result.json``; a rerun skips a truth whose file holds
the same parameters and budget (a study journal resumes a matrix cut
short). ``--report DIR`` writes ``DIR/latm_truth_sensitivity.md`` and the
figures of every truth run so far to ``DIR/latm_truth_sensitivity.json``
(what ``hyst_sweep``'s report of ``latm.md`` cites).

Exit code 0 when every selected truth ran, 1 when a run failed, 2 on bad
input (an unknown truth or budget, an output folder that cannot be written).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from hyst_common.console import console_main
from hyst_common.params import ParameterError, flatten
from hyst_experiments.scenarios import bags_root
from hyst_experiments.study.engine import add_scheduler_argument, dask_client
from hyst_identification import identify
from hyst_identification.calibrate_truth import DISPERSIONS_MA, TOLERANCE, check, loop_check
from hyst_identification.characterise import (DEFAULT_STAGGER_RANGE_A, amplitude_overrides,
                                              run_batch)
from hyst_identification.dataset import load_dataset
from hyst_identification.latm_truths import (COORDINATES, GROUPS, TRUTH_A_ORIGIN,
                                             fit_coordinates, hybrid, truth_a, truth_b)
from hyst_identification.preisach_calibration import preisach_overrides
from hyst_results.latm import TRUTHS, matrix_study, run_matrix
from hyst_results.latm_report import (SENSITIVITY_DOCUMENT, cross_ratios, mean_sine_errors,
                                      sensitivity_shifts)

#: Name of the document and of its figures' file (in the report folder).
DOCUMENT = SENSITIVITY_DOCUMENT
#: Each truth's figures, in its folder.
RESULT_FILE = "result.json"
#: Identification budgets (``hyst_identify``'s options): ``full`` is its defaults.
BUDGETS: dict[str, dict[str, int]] = {
    "full": {"particles": 40, "iterations": 150, "max_epochs": 60, "patience": 6,
             "nn_decimate": 1, "seed": 0},
    "reduced": {"particles": 40, "iterations": 150, "max_epochs": 20, "patience": 6,
                "nn_decimate": 4, "seed": 0},
}


@dataclass(frozen=True)
class TruthSpec:
    """One truth of the family.

    Attributes
    ----------
    name : str
        Its folder name and table label.
    description : str
        How it is built, as the document states it.
    params : callable
        Returns its :class:`~hyst_plant_node.core.latm.LatmPreisachParams`.
    identify : bool
        Identify the compensators on it (False: the installed model files).
    """

    name: str
    description: str
    params: Callable[[], Any]
    identify: bool = True


def _hybrid_spec(base: str, donor: str, group: str) -> TruthSpec:
    truths = {"A": truth_a, "B": truth_b}
    return TruthSpec(f"{base}_{group}_of_{donor}",
                     f"{base} with {donor}'s {group.replace('_', ' ')} "
                     f"({', '.join(GROUPS[group])})",
                     lambda: hybrid(truths[base](), truths[donor](), group))


#: The family, in the order it runs: A, B, the mean-field hybrid (the likeliest cause), B
#: with the installed models, then B with each other group of A, and A with B's mean field.
FAMILY: tuple[TruthSpec, ...] = (
    TruthSpec("A", f"truth A: {TRUTH_A_ORIGIN}", truth_a),
    TruthSpec("B", "truth B: the installed defaults of `LatmPreisachParams` "
              "(docs/models/latm_preisach.md)", truth_b),
    _hybrid_spec("B", "A", "mean_field"),
    TruthSpec("B_committed_models", "truth B with the installed model files (identified "
              "on B by `hyst_identify`'s full budget; the loop check is B's)", truth_b,
              identify=False),
    *(_hybrid_spec("B", "A", g) for g in GROUPS if g != "mean_field"),
    _hybrid_spec("A", "B", "mean_field"),
)


def family(names: list[str] | None = None) -> list[TruthSpec]:
    """The family's entries named, in the order given (all, in :data:`FAMILY`'s order, when
    ``names`` is None; a name given twice counts once).

    Raises
    ------
    KeyError
        An unknown name (the message lists the known ones).
    """
    by_name = {s.name: s for s in FAMILY}
    for n in names or []:
        if n not in by_name:
            raise KeyError(f"unknown truth {n!r} (known: {', '.join(by_name)})")
    return list(FAMILY) if names is None else [by_name[n] for n in dict.fromkeys(names)]


def run_key(spec: TruthSpec, budget: dict[str, int]) -> dict:
    """What a truth's cached result must match: its parameters, the budget, the models."""
    return {"params": flatten(spec.params()), "budget": dict(budget),
            "identify": spec.identify}


def cached(folder: Path, key: dict) -> dict | None:
    """The truth's result in ``folder`` if it was computed for ``key``, else None.

    A file that cannot be read or parsed (a run killed while writing it, an
    older format) is no finished truth: None, and the truth runs again.
    """
    path = folder / RESULT_FILE
    try:
        result = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return result if isinstance(result, dict) and result.get("key") == key else None


def loop_summary(rows: list[dict], tolerance: float = TOLERANCE) -> dict:
    """The loop check's count within ``tolerance`` and its worst loop."""
    within, worst = loop_check(rows, tolerance)
    return {"loops": len(rows), "within": within, "tolerance": tolerance,
            "worst": worst}


def _scalars(path: Path, keys: tuple[str, ...]) -> dict[str, float]:
    with np.load(path) as f:
        return {k: float(f[k]) for k in keys if k in f.files}


def identify_on(spec: TruthSpec, folder: Path, budget: dict[str, int], *,
                scheduler: str | None, workers: int | None) -> tuple[Path, dict]:
    """The data set on the truth and ``hyst_identify``'s two identifications; the models folder."""
    p = spec.params()
    levels = amplitude_overrides(list(DISPERSIONS_MA), [], "staggered",
                                 *DEFAULT_STAGGER_RANGE_A)
    t0 = time.monotonic()
    dataset = run_batch(folder, list(DISPERSIONS_MA), [1.0], preisach_overrides(flatten(p)),
                        levels, scheduler=scheduler, workers=workers)
    t_data = time.monotonic() - t0
    models = folder / "models"
    models.mkdir(parents=True, exist_ok=True)
    argv = ["--models-dir", str(models), *(f"--{k.replace('_', '-')}={v}"
                                           for k, v in budget.items())]
    if scheduler:
        argv.append(f"--scheduler={scheduler}")
    if workers:
        argv.append(f"--workers={workers}")
    args = identify.build_parser().parse_args(argv)
    data = load_dataset(dataset)
    identify.identify_ja(data, models, args)
    identify.identify_nn(data, models, args)
    return models, {"dataset_s": t_data, **model_figures(models)}


def model_figures(models: Path) -> dict[str, float]:
    """The identification figures of a models folder's JA and NN files (their provenance)."""
    ja = _scalars(models / identify.JA_FILE, ("loss_rms_a", "fit_time_s", "pso_evaluations"))
    nn = _scalars(models / identify.NN_FILE, ("test_rms_a", "train_time_s", "best_epoch",
                                               "samples"))
    return {"ja_loss_a": ja.get("loss_rms_a", math.nan),
            "ja_fit_s": ja.get("fit_time_s", math.nan),
            "pso_evaluations": ja.get("pso_evaluations", math.nan),
            "nn_test_a": nn.get("test_rms_a", math.nan),
            "nn_train_s": nn.get("train_time_s", math.nan),
            "nn_best_epoch": nn.get("best_epoch", math.nan),
            "nn_samples": nn.get("samples", math.nan)}


def matrix_figures(cases: list[dict]) -> dict:
    """The quick matrix's figures on the default truth's cases (``results.json`` entries)."""
    default = TRUTHS[0]
    held = {}
    for c in cases:
        if c["test"] == "sine" and c["held_out"]:
            held.setdefault((c["dispersion_ma"], c["frequency_hz"]), {})[c["feedforward"]] = \
                c["tracking_error_rad"]
    held_ratios = [v["nn"] / v["ja"] for v in held.values() if "nn" in v and "ja" in v]
    means = mean_sine_errors(cases)
    return {"ratio": cross_ratios(cases).get(default, math.nan),
            "held_out_ratio": float(np.mean(held_ratios)) if held_ratios else math.nan,
            "mean_error_rad": {ff: means[(default, ff)] for t, ff in means if t == default},
            "unstable": sum(bool(c.get("unstable")) for c in cases),
            "cases": len(cases)}


def run_quick_matrix(spec: TruthSpec, folder: Path, models: Path | None, *,
                     scheduler: str | None, workers: int | None) -> dict:
    """The default truth's cases of the quick matrix on the truth, with the given models."""
    sets = preisach_overrides(flatten(spec.params()))[1:]  # the parts select the model
    if models is not None:
        sets += [f"hyst_controller.ja_model_file={models / identify.JA_FILE}",
                 f"hyst_controller.nn_model_file={models / identify.NN_FILE}"]
    study = matrix_study(True, None, sets)
    study = dataclasses.replace(study, cases=tuple(
        c for c in study.cases if c.labels.get("truth", TRUTHS[0]) == TRUTHS[0]))
    with dask_client(scheduler, workers) as client:
        cases, _ = run_matrix(study, folder / "matrix", client)
    return matrix_figures(cases)


def run_truth(spec: TruthSpec, out: Path, budget: dict[str, int], *,
              scheduler: str | None = None, workers: int | None = None) -> dict:
    """Run (or resume) one truth of the family; its result (also in its ``result.json``)."""
    folder = out / spec.name
    key = run_key(spec, budget)
    done = cached(folder, key)
    if done is not None:
        print(f"hyst_truth_sensitivity: {spec.name}: from {folder / RESULT_FILE}",
              file=sys.stderr)
        return done
    folder.mkdir(parents=True, exist_ok=True)
    load = [os.getloadavg()[0]]
    t0 = time.monotonic()
    check_result = None
    if spec.identify:
        rows = check(spec.params(), list(DISPERSIONS_MA), scheduler=scheduler, workers=workers)
        check_result = loop_summary(rows)
    t_check = time.monotonic() - t0
    if spec.identify:
        models, ident = identify_on(spec, folder, budget, scheduler=scheduler, workers=workers)
    else:
        models, ident = None, model_figures(identify.default_models_dir())
    t_ident = time.monotonic() - t0 - t_check
    matrix = run_quick_matrix(spec, folder, models, scheduler=scheduler, workers=workers)
    load.append(os.getloadavg()[0])
    result = {"name": spec.name, "description": spec.description, "key": key,
              "coordinates": fit_coordinates(spec.params()), "check": check_result,
              "identification": ident, "matrix": matrix,
              "seconds": {"check": t_check, "identification": t_ident,
                          "matrix": time.monotonic() - t0 - t_check - t_ident},
              "load_average": load, "cpus": os.cpu_count()}
    partial = folder / f"{RESULT_FILE}.partial"  # renamed whole: a kill leaves no result
    partial.write_text(json.dumps(result, indent=1))
    os.replace(partial, folder / RESULT_FILE)
    return result


def _mdeg(rad: float) -> str:
    return f"{1e3 * math.degrees(rad):.0f}"


def _check_cell(c: dict | None) -> str:
    if c is None:
        return "B's"
    w = c["worst"]
    text = (f"{c['within']} of {c['loops']}; worst {100 * w['difference']:.1f} % "
            f"({w['dispersion_ma']:g} mA, {w['amplitude_a']:g} A)")
    if c["within"] < c["loops"]:
        text += " **outside the calibration tolerance**"
    return text


def _gap_lines(results: dict[str, dict]) -> list[str]:
    """How far each hybrid moves the ratio from its base towards its donor, from the figures."""
    if "A" not in results or "B" not in results:
        return ["- A or B has not run, so no hybrid is compared with them."]
    r_a, r_b = results["A"]["matrix"]["ratio"], results["B"]["matrix"]["ratio"]
    lines = [f"- Quick-matrix NN/JA ratio: A {r_a:.3f}, B {r_b:.3f} (the same budget): "
             f"a gap of {r_a - r_b:+.3f} from B to A."]
    shifts = sensitivity_shifts(list(results.values()))
    lines += [f"- {s['name']}: ratio {s['ratio']:.3f}, {s['shift']:+.3f} from {s['base']}, "
              f"{100 * s['share']:.0f} % of the way from {s['base']} to {s['donor']}"
              + ("" if s["in_tolerance"] else " (outside the calibration tolerance)")
              + (f"; {s['unstable']} unstable runs of {results[s['name']]['matrix']['cases']}"
                 if s["unstable"] else "") + "."
              for s in shifts]
    outside = [s["name"] for s in shifts if not s["in_tolerance"]]
    if shifts:
        lines.append(f"- {len(outside)} of {len(shifts)} hybrids are outside the calibration "
                     f"tolerance" + (f" ({', '.join(outside)}): their loops are not the JA "
                                     f"truth's, so their ratios are those of truths the "
                                     f"calibration rejects." if outside else "."))
    if "B_committed_models" in results:
        full = results["B_committed_models"]["matrix"]["ratio"]
        ident = {k: results[k]["identification"] for k in ("B", "B_committed_models")}
        lines.append(f"- The budget: B's ratio {r_b:.3f} with this budget against {full:.3f} "
                     f"with the installed models (full budget), {r_b - full:+.3f}; the JA "
                     f"inverse's PSO loss {1e3 * ident['B']['ja_loss_a']:.2f} against "
                     f"{1e3 * ident['B_committed_models']['ja_loss_a']:.2f} mA, the NN's "
                     f"test-split error {1e3 * ident['B']['nn_test_a']:.2f} against "
                     f"{1e3 * ident['B_committed_models']['nn_test_a']:.2f} mA.")
    return lines


def write_report(results: list[dict], not_run: list[str], budget_name: str,
                 report_dir: Path, command: str) -> Path:
    """Write ``DIR/latm_truth_sensitivity.md`` and ``.json`` from the truths' results."""
    report_dir.mkdir(parents=True, exist_ok=True)
    budget = BUDGETS[budget_name]
    (report_dir / f"{DOCUMENT}.json").write_text(json.dumps(
        {"command": command, "budget": budget_name, "budget_options": budget,
         "truths": results, "not_run": not_run}, indent=1))
    by_name = {r["name"]: r for r in results}
    lines = [
        "# LATM: which difference between two Preisach truths moves the NN/JA verdict", "",
        f"Generated by `{command}`; do not edit by hand "
        "(`hyst_results.truth_sensitivity`; the figures also in "
        f"`{DOCUMENT}.json`).", "",
        "## What ran", "",
        "Each truth through the pipeline of the committed verdict: the characterisation-loop "
        "check against the JA truth (`hyst_calibrate_truth`'s check, 55 loops, tolerance "
        f"{100 * TOLERANCE:g} %); the identification data set on the truth (the batch "
        "characterisation, 11 dispersions at 1 Hz, staggered amplitudes); `hyst_identify`'s "
        "PSO JA fit on the 25 mA run and NN training on the 11 runs; the default truth's "
        "cases of the quick matrix (`latm_matrix_quick`: 0, 25, 50 mA, 2.5 and 10 Hz, "
        "held out 37.5 mA) with the truth's own model files.", "",
        f"Identification budget `{budget_name}` for every identified truth: "
        + ", ".join(f"`--{k.replace('_', '-')} {v}`" for k, v in budget.items())
        + (" (`hyst_identify`'s defaults)." if budget == BUDGETS["full"] else
           " (`hyst_identify`'s defaults: " + ", ".join(
               f"`--{k.replace('_', '-')} {v}`" for k, v in BUDGETS["full"].items()
               if budget.get(k) != v) + "); `B_committed_models` is B with the installed "
           "model files, identified on B with the full budget."), "",
        "Hybrids take a parameter group in the fit's coordinates "
        "(`hyst_identification.latm_truths`): the mean field as its fraction kappa of the "
        "well-posedness bound, so taking the interaction sigma keeps the truth's kappa.", "",
        "Run: " + ", ".join(f"`{r['name']}`" for r in results) + "."
        + (" Not run: " + ", ".join(f"`{n}`" for n in not_run) + "." if not_run else ""), "",
        "## Truths", "",
        "| truth | how built | " + " | ".join(COORDINATES) + " |",
        "| --- | --- |" + " --- |" * len(COORDINATES)]
    for r in results:
        lines.append(f"| {r['name']} | {r['description']} | "
                     + " | ".join(f"{r['coordinates'][c]:.4g}" for c in COORDINATES) + " |")
    lines += ["", "mean_field_fraction: kappa = mean_field * 2 max f_u (the moving model is "
              "well posed below 1); the mean field in A is kappa pi interaction_sigma / 2 "
              "(Lorentzian).", "",
              "## Results", "",
              "| truth | loops within tolerance; worst | JA PSO loss [mA] | NN test error [mA] "
              "(epoch kept) "
              "| NN/JA ratio | held-out ratio | JA / NN / PI mean sine error [mdeg] | "
              "unstable | time [s] | load |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in results:
        i, m = r["identification"], r["matrix"]
        e = m["mean_error_rad"]
        lines.append(
            f"| {r['name']} | {_check_cell(r['check'])} | {1e3 * i['ja_loss_a']:.2f} | "
            f"{1e3 * i['nn_test_a']:.2f} (epoch {i.get('nn_best_epoch', math.nan):g}) | "
            f"**{m['ratio']:.3f}** | {m['held_out_ratio']:.3f} | "
            f"{_mdeg(e.get('ja', math.nan))} / {_mdeg(e.get('nn', math.nan))} / "
            f"{_mdeg(e.get('none', math.nan))} | {m['unstable']} of {m['cases']} | "
            f"{sum(r['seconds'].values()):.0f} | "
            f"{r['load_average'][0]:.1f}-{r['load_average'][1]:.1f} on {r['cpus']} |")
    lines += ["", "NN/JA ratio: the NN inverse's mean absolute sine error over the JA "
              "inverse's, averaged over the quick matrix's (dispersion, frequency) pairs, as "
              "in `latm.md` (goal of issue 17: at most 0.85 on the full matrix). Load: the "
              "1-minute load average at the start and the end of the truth's runs. Epoch kept: "
              "the NN's epoch of the lowest validation loss; at the epoch cap the training "
              f"was still improving (cap {budget['max_epochs']} with this budget).", "",
              "## Reading", "", *_gap_lines(by_name), ""]
    path = report_dir / f"{DOCUMENT}.md"
    path.write_text("\n".join(lines))
    return path


def _writable(folder: Path) -> str:
    """Why ``folder`` cannot hold the results ("" when it can)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        return f"cannot create {folder}: {e.strerror}"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"{folder} is not writable"
    return ""


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_truth_sensitivity",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--truths", nargs="+", metavar="NAME",
                   help="truths to run, in this order, of: "
                   + ", ".join(s.name for s in FAMILY) + " (default: all, in that order)")
    p.add_argument("--budget", default="reduced",
                   help="identification budget: " + ", ".join(
                       f"{k} ({', '.join(f'{o} {v}' for o, v in b.items())})"
                       for k, b in BUDGETS.items()) + " (default reduced)")
    p.add_argument("--out", type=Path,
                   help="results folder (default bags/latm_truth_sensitivity)")
    add_scheduler_argument(p)
    p.add_argument("--report", type=Path, metavar="DIR",
                   help="write DIR/latm_truth_sensitivity.md and .json")
    p.add_argument("--report-only", action="store_true",
                   help="no runs: report the truths whose results are there")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_truth_sensitivity``."""
    args = build_parser().parse_args(argv)
    try:
        specs = family(args.truths)
    except KeyError as e:
        print(f"hyst_truth_sensitivity: {e.args[0]}", file=sys.stderr)
        return 2
    if args.budget not in BUDGETS:
        print(f"hyst_truth_sensitivity: unknown budget {args.budget!r} (known: "
              f"{', '.join(BUDGETS)})", file=sys.stderr)
        return 2
    out = (args.out or bags_root() / "latm_truth_sensitivity").resolve()
    for folder in [out] + ([args.report.resolve()] if args.report else []):
        why = _writable(folder)
        if why:
            print(f"hyst_truth_sensitivity: {why}", file=sys.stderr)
            return 2
    budget = BUDGETS[args.budget]
    command = "hyst_truth_sensitivity " + " ".join(argv if argv is not None else sys.argv[1:])
    results, code = [], 0
    for spec in specs:
        if args.report_only:
            done = cached(out / spec.name, run_key(spec, budget))
            if done is not None:
                results.append(done)
            continue
        try:
            results.append(run_truth(spec, out, budget, scheduler=args.scheduler,
                                     workers=args.workers))
        except (ParameterError, ValueError) as e:
            print(f"hyst_truth_sensitivity: {spec.name}: {e}", file=sys.stderr)
            return 2
        except RuntimeError as e:  # a run faulted or a matrix case failed
            print(f"hyst_truth_sensitivity: {spec.name}: {e}", file=sys.stderr)
            code = 1
            continue
        m = results[-1]["matrix"]
        print(f"hyst_truth_sensitivity: {spec.name}: NN/JA ratio {m['ratio']:.3f}, held out "
              f"{m['held_out_ratio']:.3f}", file=sys.stderr)
    if args.report:
        ran = {r["name"] for r in results}
        path = write_report(results, [s.name for s in FAMILY if s.name not in ran],
                            args.budget, args.report.resolve(), command.strip())
        print(f"hyst_truth_sensitivity: report {path}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
