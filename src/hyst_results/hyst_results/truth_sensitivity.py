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

``--family N --seed S`` then runs a family of valid truths: member ``k``
(0 to N-1, folder ``family_<T>_s<S>_<k>``) is ``hyst_calibrate_truth``'s fit
(:func:`hyst_identification.calibrate_truth.fit`, the JA truth's
characterisation loops only) from the seeded start
:func:`~hyst_identification.calibrate_truth.seeded_start` ``(S, k,
--start-spread)`` around truth ``T`` (``--start-from``: A, the fit's own
start, or B, its result) with at most ``--fit-evaluations`` evaluations
(the fits run as tasks, each cached in its folder's ``calibration.json`` as
it ends; the cache key holds the start's draw and the budget, not N, so a
smaller N reuses the first members);
no compensator runs before a member's parameters are fixed. A member is
kept only if its fit ends with a parameter set and its loop check (step 1)
has every loop within :data:`~hyst_identification.calibrate_truth.TOLERANCE`;
a rejected member's ``result.json`` says why and nothing more runs on it. A
kept member runs steps 2 and 3 like every truth. The report gives each
member's start, fit, loop check and ratio, and the minimum, median and
maximum ratio over the kept members (:func:`family_summary`).

Exit code 0 when every selected truth ran, 1 when a run failed (a rejected
member is no failure), 2 on bad input (an unknown truth or budget, a family
option out of range, an output folder that cannot be written).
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
from hyst_experiments.study.engine import add_scheduler_argument, dask_client, run_tasks
from hyst_identification import identify
from hyst_identification.calibrate_truth import (DISPERSIONS_MA, TOLERANCE, check, loop_check,
                                                 seeded_fit, seeded_start)
from hyst_identification.characterise import (DEFAULT_STAGGER_RANGE_A, amplitude_overrides,
                                              run_batch)
from hyst_identification.dataset import load_dataset
from hyst_identification.latm_truths import (COORDINATES, GROUPS, TRUTH_A_ORIGIN,
                                             fit_coordinates, hybrid, truth_a, truth_b,
                                             truth_from)
from hyst_identification.preisach_calibration import preisach_overrides
from hyst_results.latm import TRUTHS, matrix_study, run_matrix
from hyst_results.latm_report import (SENSITIVITY_DOCUMENT, cross_ratios, mean_sine_errors,
                                      sensitivity_shifts)

#: Name of the document and of its figures' file (in the report folder).
DOCUMENT = SENSITIVITY_DOCUMENT
#: Each truth's figures, in its folder.
RESULT_FILE = "result.json"
#: A family member's calibration, in its folder.
CALIBRATION_FILE = "calibration.json"
#: Default standard deviation of a family member's start around its truth, in the
#: fit's coordinates (logarithms; the logit of the mean field's fraction of its bound).
START_SPREAD = 0.2
#: Default evaluation budget of a family member's fit (``hyst_calibrate_truth``'s).
FIT_EVALUATIONS = 200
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
    require_loops : bool
        Reject it, and run nothing after the loop check, unless every loop
        is within the tolerance (the family's members).
    """

    name: str
    description: str
    params: Callable[[], Any]
    identify: bool = True
    require_loops: bool = False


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
    """What a truth's cached result must match: its parameters, the budget, the models
    (and, for a family member, that it is rejected outside the tolerance)."""
    key = {"params": flatten(spec.params()), "budget": dict(budget), "identify": spec.identify}
    if spec.require_loops:
        key["require_loops"] = True
    return key


def cached(folder: Path, key: dict, name: str = RESULT_FILE) -> dict | None:
    """The file ``name`` in ``folder`` if it was computed for ``key``, else None.

    A file that cannot be read or parsed (a run killed while writing it, an
    older format) is no finished truth: None, and the truth runs again.
    """
    path = folder / name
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


def _write_json(path: Path, value: dict) -> None:
    """Write ``value`` to ``path`` whole (a kill leaves the old file or none, never half)."""
    partial = path.with_name(f"{path.name}.partial")
    partial.write_text(json.dumps(value, indent=1))
    os.replace(partial, path)


def member_name(key: dict) -> str:
    """A family member's name and folder, from its :func:`calibration_key`."""
    return f"family_{key['start_from']}_s{key['seed']}_{key['member']}"


#: The truths a family's starts may be drawn around (``--start-from``).
START_TRUTHS: dict[str, Callable[[], Any]] = {"A": truth_a, "B": truth_b}


def start_centre(name: str) -> tuple[float, ...]:
    """The fit coordinates (:data:`COORDINATES`) of a truth of :data:`START_TRUTHS`."""
    values = fit_coordinates(START_TRUTHS[name]())
    return tuple(values[c] for c in COORDINATES)


def calibration_key(seed: int, member: int, spread: float, evaluations: int,
                    start_from: str) -> dict:
    """What a member's cached calibration must match: how its start is drawn, the budget."""
    return {"seed": seed, "member": member, "start_from": start_from,
            "centre": list(start_centre(start_from)), "start_spread": spread,
            "fit_evaluations": evaluations, "dispersions_ma": list(DISPERSIONS_MA)}


def calibrate_member(job: tuple[int, int, float, int, str]) -> dict:
    """``hyst_calibrate_truth``'s fit from a member's seeded start (a Dask task).

    Parameters
    ----------
    job : tuple
        ``(seed, member, spread, evaluations, start_from)``.

    Returns
    -------
    dict
        ``key`` (:func:`calibration_key`) and
        :func:`~hyst_identification.calibrate_truth.seeded_fit`'s figures:
        ``start`` (coordinates), the fit's ``params`` (flattened),
        ``evaluations``, ``status``, ``seconds``, and its core-loop errors
        ``cost``, ``worst``, ``worst_scaled``.
    """
    seed, member, spread, evaluations, start_from = job
    return {"key": calibration_key(*job),
            **seeded_fit(seed, member, spread, evaluations, start_centre(start_from))}


def calibrate_family(out: Path, seed: int, members: int, spread: float, evaluations: int,
                     start_from: str = "A", *, scheduler: str | None = None,
                     workers: int | None = None, run: bool = True) -> list[dict | None]:
    """Every member's calibration: from its ``calibration.json``, else fitted (``run``).

    The fits not cached run as tasks; each is written to its member's folder
    as it ends, so a run cut short keeps the fits done. A fit that raised is
    a calibration holding its ``error`` (the member is rejected); with
    ``run`` False a member not yet fitted is None.
    """
    jobs = [(seed, k, spread, evaluations, start_from) for k in range(members)]
    found = [cached(out / member_name(calibration_key(*job)), calibration_key(*job),
                    CALIBRATION_FILE) for job in jobs]
    todo = [job for job, c in zip(jobs, found) if c is None]
    if run and todo:
        def keep(index: int, calibration: dict) -> None:
            folder = out / member_name(calibration_key(*todo[index]))
            folder.mkdir(parents=True, exist_ok=True)
            _write_json(folder / CALIBRATION_FILE, calibration)

        def failed(failure) -> None:
            job = todo[failure.index]
            keep(failure.index, {"key": calibration_key(*job),
                                 "start": dict(zip(COORDINATES, seeded_start(
                                     *job[:3], start_centre(start_from)))),
                                 "error": failure.error})

        run_tasks(calibrate_member, todo, label="hyst_truth_sensitivity fits", unit="fit",
                  scheduler=scheduler, workers=workers, on_result=keep, on_failure=failed)
        found = [cached(out / member_name(calibration_key(*job)), calibration_key(*job),
                        CALIBRATION_FILE) for job in jobs]
    return found


def member_spec(calibration: dict) -> TruthSpec:
    """The truth of a member's calibration (rejected unless its loops are within tolerance)."""
    key = calibration["key"]
    params = truth_from(calibration["params"])
    return TruthSpec(member_name(key),
                     f"`hyst_calibrate_truth`'s fit from the seeded start (seed {key['seed']}, "
                     f"member {key['member']}: each fit coordinate of truth "
                     f"{key['start_from']} moved by a normal draw of standard deviation "
                     f"{key['start_spread']:g}), at most "
                     f"{key['fit_evaluations']} evaluations",
                     lambda: params, require_loops=True)


def family_summary(members: list[dict]) -> dict:
    """Counts and the NN/JA ratio's minimum, median and maximum over the kept members.

    Parameters
    ----------
    members : list of dict
        Each member's ``calibration`` and ``result`` (None: not run yet).

    Returns
    -------
    dict
        ``members``, ``kept``, ``rejected`` (name and reason each),
        ``not_run``, ``ratios`` (of the kept, by name), and ``min``,
        ``median``, ``max`` of their ratios (NaN when none was kept).
    """
    rejected, not_run, ratios = [], [], {}
    for m in members:
        name = member_name(m["calibration"]["key"])
        r = m["result"]
        if r is None:
            not_run.append(name)
        elif r.get("rejected"):
            rejected.append({"name": name, "reason": r["rejected"]})
        else:
            ratios[name] = r["matrix"]["ratio"]
    values = list(ratios.values())
    stats = ({"min": float(np.min(values)), "median": float(np.median(values)),
              "max": float(np.max(values))} if values else
             {"min": math.nan, "median": math.nan, "max": math.nan})
    return {"members": len(members), "kept": len(ratios), "rejected": rejected,
            "not_run": not_run, "ratios": ratios, **stats}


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
    if spec.require_loops and check_result["within"] < check_result["loops"]:
        w = check_result["worst"]
        result = {"name": spec.name, "description": spec.description, "key": key,
                  "coordinates": fit_coordinates(spec.params()), "check": check_result,
                  "rejected": f"loop check: {check_result['within']} of "
                              f"{check_result['loops']} loops within "
                              f"{100 * check_result['tolerance']:g} %, worst "
                              f"{100 * w['difference']:.1f} % ({w['dispersion_ma']:g} mA, "
                              f"{w['amplitude_a']:g} A)",
                  "seconds": {"check": t_check}, "load_average": load + [os.getloadavg()[0]],
                  "cpus": os.cpu_count()}
        _write_json(folder / RESULT_FILE, result)
        return result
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
    _write_json(folder / RESULT_FILE, result)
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


def _family_lines(family: dict, by_name: dict[str, dict]) -> list[str]:
    """The family's section of the document: each member, then the ratio's spread."""
    summary = family["summary"]
    lines = ["## A family of valid truths", "",
             f"{summary['members']} refits of `hyst_calibrate_truth`'s fit (the JA truth's "
             f"characterisation loops only; no compensator runs before a member's parameters "
             f"are fixed), member k from the start `seeded_start({family['seed']}, k, "
             f"{family['start_spread']:g})` around truth {family['start_from']} "
             f"(`hyst_identification.calibrate_truth`: each coordinate of the fit vector "
             f"moved by a draw of numpy's `default_rng([{family['seed']}, k])` of standard "
             f"deviation {family['start_spread']:g}; "
             + ("A is the fit's own start" if family["start_from"] == "A" else
                "B is the fit's result from A, the installed truth")
             + f"), at most {family['fit_evaluations']} evaluations "
             f"(`least_squares`' max_nfev). A member is kept only if its loop check has "
             f"every loop within {100 * TOLERANCE:g} %; a kept member runs the pipeline "
             f"above with the same budget.", "",
             "| member | start: " + " / ".join(COORDINATES) + " | fit: evaluations, "
             "status, s; core loops worst [%], worst over budget | fitted: "
             + " / ".join(COORDINATES) + " | loops within tolerance; worst | verdict | "
             "NN/JA ratio | held-out ratio | unstable | time [s] |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for m in family["members"]:
        c, r = m["calibration"], m["result"]
        name = member_name(c["key"])
        start = (" / ".join(f"{c['start'][k]:.4g}" for k in COORDINATES)
                 if "start" in c else "")
        if "params" in c:
            fitted = fit_coordinates(truth_from(c["params"]))
            fit_cell = (f"{c['evaluations']}, {c['status']}, {c['seconds']:.0f}; "
                        f"{100 * c['worst']:.1f}, {c['worst_scaled']:.2f}")
            fitted_cell = " / ".join(f"{fitted[k]:.4g}" for k in COORDINATES)
        else:
            fit_cell = c.get("error", "not fitted yet")
            fitted_cell = ""
        if r is None:
            lines.append(f"| {name} | {start} | {fit_cell} | {fitted_cell} | | not run yet "
                         f"| | | | |")
            continue
        check = _check_cell(r["check"]) if r.get("check") else ""
        if r.get("rejected"):
            lines.append(f"| {name} | {start} | {fit_cell} | {fitted_cell} | {check} | "
                         f"rejected: {r['rejected']} | | | | |")
            continue
        mx = r["matrix"]
        lines.append(f"| {name} | {start} | {fit_cell} | {fitted_cell} | {check} | kept | "
                     f"**{mx['ratio']:.3f}** | {mx['held_out_ratio']:.3f} | "
                     f"{mx['unstable']} of {mx['cases']} | {sum(r['seconds'].values()):.0f} |")
    lines += ["", "Fit status: `least_squares`' (0: stopped at the evaluation budget; 1-4: "
              "converged). Core loops: the fit's own figures on the cores (largest relative "
              "error, and the largest error over its budget: above 1 leaves the check "
              "likely to fail); the loop check is the batch path's.", ""]
    reasons = "; ".join(f"{x['name']}: {x['reason']}" for x in summary["rejected"])
    text = (f"- {summary['members']} members: {summary['kept']} kept, "
            f"{len(summary['rejected'])} rejected" + (f" ({reasons})" if reasons else "")
            + (f", {len(summary['not_run'])} not run ({', '.join(summary['not_run'])})"
               if summary["not_run"] else "") + ".")
    if summary["kept"]:
        text += (f" NN/JA ratio over the kept members: min **{summary['min']:.3f}**, median "
                 f"**{summary['median']:.3f}**, max **{summary['max']:.3f}** (goal of issue "
                 f"17: at most 0.85)")
        text += "".join(f"; truth {n} {by_name[n]['matrix']['ratio']:.3f}" for n in ("B", "A")
                        if n in by_name)
        text += "."
    return lines + [text, ""]


def write_report(results: list[dict], not_run: list[str], budget_name: str,
                 report_dir: Path, command: str, family: dict | None = None) -> Path:
    """Write ``DIR/latm_truth_sensitivity.md`` and ``.json`` from the truths' results.

    ``family`` (``--family``): ``seed``, ``start_from``, ``start_spread``,
    ``fit_evaluations``, ``members`` (each ``calibration`` and ``result``) and ``summary``
    (:func:`family_summary`); its section follows the truths'.
    """
    report_dir.mkdir(parents=True, exist_ok=True)
    budget = BUDGETS[budget_name]
    saved = {"command": command, "budget": budget_name, "budget_options": budget,
             "truths": results, "not_run": not_run}
    if family is not None:
        saved["family"] = family
    (report_dir / f"{DOCUMENT}.json").write_text(json.dumps(saved, indent=1))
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
    if family is not None:
        lines += _family_lines(family, by_name)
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
    p.add_argument("--family", type=int, metavar="N",
                   help="after the truths, a family of N refits of hyst_calibrate_truth's "
                   "fit from seeded starts, each kept only if its loop check passes")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the family's starts (default 0; member k draws from "
                   "numpy's default_rng([seed, k]))")
    p.add_argument("--start-from", choices=tuple(START_TRUTHS), default="A",
                   help="truth the starts are drawn around: A (the calibration's own "
                   "start) or B (its result, the installed truth); default A")
    p.add_argument("--start-spread", type=float, default=START_SPREAD,
                   help="standard deviation of a start's move in the fit's coordinates "
                   f"(default {START_SPREAD:g})")
    p.add_argument("--fit-evaluations", type=int, default=FIT_EVALUATIONS,
                   metavar="N", help="evaluations of each member's fit (least_squares' "
                   f"max_nfev; default {FIT_EVALUATIONS})")
    return p


def run_family(out: Path, args: argparse.Namespace, budget: dict[str, int]
               ) -> tuple[list[dict], int]:
    """Calibrate the family's members, then run each kept one (``--report-only``: read them).

    Returns
    -------
    members : list of dict
        Per member: ``calibration`` and ``result`` (None: not run).
    code : int
        1 when a member's pipeline failed (a rejection is no failure), else 0.
    """
    calibrations = calibrate_family(out, args.seed, args.family, args.start_spread,
                                    args.fit_evaluations, args.start_from,
                                    scheduler=args.scheduler,
                                    workers=args.workers, run=not args.report_only)
    members, code = [], 0
    for k, calibration in enumerate(calibrations):
        key = calibration_key(args.seed, k, args.start_spread, args.fit_evaluations,
                              args.start_from)
        name = member_name(key)
        if calibration is None:  # --report-only, not fitted yet
            members.append({"calibration": {"key": key}, "result": None})
            continue
        if "error" in calibration:
            result = {"name": name, "rejected": f"calibration: {calibration['error']}"}
        else:
            spec = member_spec(calibration)
            result = cached(out / name, run_key(spec, budget))
            if result is None and not args.report_only:
                try:
                    result = run_truth(spec, out, budget, scheduler=args.scheduler,
                                       workers=args.workers)
                except (ParameterError, ValueError, RuntimeError) as e:
                    print(f"hyst_truth_sensitivity: {name}: {e}", file=sys.stderr)
                    code = 1
        if result is not None:
            print(f"hyst_truth_sensitivity: {name}: " + (
                f"rejected ({result['rejected']})" if result.get("rejected") else
                f"NN/JA ratio {result['matrix']['ratio']:.3f}, held out "
                f"{result['matrix']['held_out_ratio']:.3f}"), file=sys.stderr)
        members.append({"calibration": calibration, "result": result})
    return members, code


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
    for option, value, least in (("--family", args.family, 1), ("--seed", args.seed, 0),
                                 ("--fit-evaluations", args.fit_evaluations, 1)):
        if value is not None and value < least:
            print(f"hyst_truth_sensitivity: {option} {value}: must be at least {least}",
                  file=sys.stderr)
            return 2
    if not (math.isfinite(args.start_spread) and 0.0 < args.start_spread <= 2.0):
        print(f"hyst_truth_sensitivity: --start-spread {args.start_spread:g}: must lie in "
              f"(0, 2]", file=sys.stderr)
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
        except (ParameterError, ValueError, RuntimeError) as e:
            # a run faulted, a matrix case failed, a stage refused the truth (the options
            # were checked above): that truth failed, the others still run and are reported
            print(f"hyst_truth_sensitivity: {spec.name}: {e}", file=sys.stderr)
            code = 1
            continue
        m = results[-1]["matrix"]
        print(f"hyst_truth_sensitivity: {spec.name}: NN/JA ratio {m['ratio']:.3f}, held out "
              f"{m['held_out_ratio']:.3f}", file=sys.stderr)
    members = None
    if args.family:
        members, failed = run_family(out, args, budget)
        code = code or failed
    if args.report:
        ran = {r["name"] for r in results}
        family_report = None if members is None else {
            "seed": args.seed, "start_from": args.start_from, "start_spread": args.start_spread,
            "fit_evaluations": args.fit_evaluations, "members": members,
            "summary": family_summary(members)}
        try:
            path = write_report(results, [s.name for s in FAMILY if s.name not in ran],
                                args.budget, args.report.resolve(), command.strip(),
                                family_report)
        except OSError as e:  # a full disk: the results stay in the cache (--report-only)
            print(f"hyst_truth_sensitivity: cannot write the report in {args.report}: "
                  f"{e.strerror or e}", file=sys.stderr)
            return 1
        print(f"hyst_truth_sensitivity: report {path}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
