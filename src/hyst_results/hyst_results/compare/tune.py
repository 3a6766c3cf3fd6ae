"""``hyst_compare --identify``: identify and tune every compensator for every plant.

For each plant of :data:`.cases.PLANTS` that has a tuning reference, with
the project's own identification commands on open-loop runs of *that*
plant (its scenario plus its overrides), then grid searches on the plant's
tuning reference (which is none of its test references):

1. ``hyst_identify_lssvm`` (:func:`~hyst_identification.lssvm_fit.identify_lssvm`):
   the LS-SVM inverse (55 stops, PSO 30 x 100) and the ARX design plant at
   the plant's own sample time -> ``<stem>_lssvm_inverse.npz``,
   ``<stem>_linear_plant.npz``;
2. ``lssvm_loop``: the incremental PID over ``pid_grid`` and the RST over
   ``rst_grid`` (designs failing :class:`~hyst_controller_node.core.rst.RstBounds`
   are not run), both with the LS-SVM feedforward; lowest RMSE wins;
3. ``hyst_design_phaser`` with the plant's :class:`~.cases.PhaserDesign` ->
   ``phaser_<stem>.npz`` (and its design page in ``docs/results``), then the
   phaser loop's PID over ``pid_grid`` with the variable phaser;
4. ``pseudo_control`` where it applies: ``b_hat`` and the estimator of the
   author's scenario (``pseudo_control_example``: the plant's input gain, the
   paper's adaptation rates), the law's ``lambda`` and ``K`` over ``pc_grid``,
   and its comparison PID over ``pid_grid``;
5. ``hyst_identify_operator`` (model validation of the (v, h[v]) network
   and the KP model, with the plant's ``operator_protocol``) ->
   ``operator_<stem>_*``.

The tuned values go into ``config/compare_<plant>_<controller>.yaml``
(complete scenarios: the plant preset, the tuned controller, the tuning
reference) and a summary into ``models/compare_identification.json`` (its
``runs``: when each plant was identified, and the wall time of that run; a
run of some plants, ``--identify-plants``, keeps the others' entries).
The scenarios name their model files as ``package://hyst_bringup/models/...``,
so run ``make setup`` before the comparison (``make compare`` does all).
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hyst_experiments.progress import ProgressBar
from hyst_experiments.scenarios import CONTROLLER, EXPERIMENT, load_scenario
from hyst_controller_node.core.registry import CONTROLLERS
from hyst_controller_node.core.rst import (RstBounds, RstDesignParams, check_design,
                                           design_rst, load_linear_plant, sensitivity_report)
from hyst_common.params import describe

from hyst_results.compare.cases import (PLANTS, SOURCE_CONFIG, SOURCE_MODELS, PlantCase, Variant, applies,
                    tuned_scenario_path, variants)
from hyst_results.compare.run import case_document, run_case
from hyst_identification.lssvm_fit import identify_lssvm
from hyst_identification.operator_nn import main as operator_main
from hyst_identification.phaser_design import main as design_main

#: Summary of the last ``--identify`` (read by the report).
SUMMARY_FILE = "compare_identification.json"
#: Scenario whose pseudo-control values (the paper's law gains, b_hat) are the starting point.
PSEUDO_CONTROL_SCENARIO = "pseudo_control_example"


def _model_ref(path: Path, models: Path) -> str:
    """How a tuned scenario names a model file: ``package://`` for the package's own folder."""
    if models.resolve() == SOURCE_MODELS.resolve():
        return f"package://hyst_bringup/models/{path.name}"
    return str(path)


def _shown(path: Path) -> Path:
    """``path`` relative to the working directory when it is below it (for the pages)."""
    try:
        return path.resolve().relative_to(Path.cwd().resolve())
    except ValueError:
        return path


def _pid_points(plant: PlantCase) -> list[dict[str, float]]:
    """The plant's PID grid as ``pid.*`` values."""
    return [{"pid.kp": kp, "pid.ki": ki, "pid.kd": kd}
            for kp, ki, kd in itertools.product(*plant.pid_grid)]


def grid_search(controller: str, plant: PlantCase, base: dict[str, Any],
                grid: list[dict[str, Any]], folder: Path) -> tuple[dict[str, Any], list[dict]]:
    """Run ``base`` + each grid point on the plant's tuning reference; the best point and all rows.

    Returns
    -------
    best : dict
        The grid point with the smallest RMSE (empty when none ran).
    rows : list of dict
        ``{"values": point, "rmse": ..., "status": ...}`` per point.
    """
    ref = plant.tuning_reference
    rows = []
    for point in grid:
        row = run_case(Variant("tuning", controller), plant, ref, folder,
                       values={**base, **point})
        rows.append({"values": point, "rmse": row["rmse"], "status": row["status"],
                     "reason": row["reason"][:160]})
    ok = [r for r in rows if r["status"] == "ok" and r["rmse"] is not None]
    best = min(ok, key=lambda r: r["rmse"])["values"] if ok else {}
    return best, rows


def tune_lssvm_loop(plant: PlantCase, models: Path, folder: Path, quick: bool,
                    reuse: bool = False) -> dict:
    """Steps 1-2 of the module docstring."""
    pso = dict(particles=4, iterations=2, support_vectors=60) if quick else {}
    files = (models / f"{plant.model_stem}_lssvm_inverse.npz",
             models / f"{plant.model_stem}_linear_plant.npz")
    if reuse and all(f.exists() for f in files):
        meta = np.load(files[0])
        ident = {"lssvm_file": files[0], "plant_file": files[1],
                 "rms_v": {k: float(meta[f"rms_{k}_v"]) for k in ("train", "validation", "test")},
                 "sample_time_s": load_linear_plant(files[1]).sample_time_s}
    else:
        ident = identify_lssvm(plant.scenario, plant.override_list(), models,
                               stem=plant.model_stem, progress=False, **pso)
    base = {"memory_input": "measurement", "feedforward_lead_samples": 2,
            "model_file": str(ident["lssvm_file"]), "plant_model_file": str(ident["plant_file"])}
    pid_grid = [{"law": "pid", "compensation": "lssvm", **point} for point in _pid_points(plant)]
    if quick:
        pid_grid = pid_grid[:2]
    pid, pid_rows = grid_search("lssvm_loop", plant, base, pid_grid, folder)
    design_plant = load_linear_plant(ident["plant_file"])
    rst_grid, designs = [], []
    fs, zs = plant.rst_grid
    for f, z in itertools.product(fs, zs):
        c = design_rst(design_plant, RstDesignParams(natural_frequency_hz=f, damping=z))
        bad = check_design(c, RstBounds())
        rep = sensitivity_report(c)
        designs.append({"natural_frequency_hz": f, "damping": z, "accepted": not bad,
                        "why": "; ".join(bad), "modulus_margin": rep.modulus_margin,
                        "delay_margin_s": rep.delay_margin_s})
        if not bad:
            rst_grid.append({"law": "rst", "compensation": "lssvm",
                             "rst.natural_frequency_hz": f, "rst.damping": z})
    rst, rst_rows = grid_search("lssvm_loop", plant, base, rst_grid[:2] if quick else rst_grid,
                                folder)
    values = {**base, "model_file": _model_ref(ident["lssvm_file"], models),
              "plant_model_file": _model_ref(ident["plant_file"], models)}
    values.update({k: v for k, v in pid.items() if k.startswith("pid.")})
    values.update({k: v for k, v in rst.items() if k.startswith("rst.")})
    return {"values": values, "identification": {
        "lssvm_rms_v": ident["rms_v"], "design_plant_sample_time_s": ident["sample_time_s"],
        "design_plant_delay": int(design_plant.delay)},
        "pid": {"best": pid, "rows": pid_rows}, "rst": {"best": rst, "rows": rst_rows,
                                                         "designs": designs}}


def tune_phaser(plant: PlantCase, models: Path, docs: Path | None, folder: Path,
                quick: bool, reuse: bool = False) -> dict:
    """Step 3 of the module docstring."""
    d = plant.phaser
    out = _shown(models / f"phaser_{plant.model_stem}.npz")
    argv = ["--scenario", plant.scenario]
    for s in plant.override_list():
        argv += ["--set", s]
    argv += ["--amplitudes", *(f"{a:g}" for a in d.amplitudes_v), "--centre", f"{d.centre_v:g}",
             "--frequency", f"{d.frequency_hz:g}", "--band", *(f"{b:g}" for b in d.band_hz),
             "--out", str(out)]
    if docs is not None:
        suffix = "" if plant.model_stem == "piezo" else f"_{plant.model_stem}"
        argv += ["--report", str(_shown(docs / f"phaser_design{suffix}.md"))]
    if not (reuse and out.exists()):
        with contextlib.redirect_stdout(io.StringIO()):
            design_main(argv)
    base = {"feedforward": plant.feedforward, "phaser.model_file": str(out),
            "phaser.mode": "variable", "phaser.amplitude_source": "reversal",
            "phaser.magnitude_of": "feedforward"}
    grid = _pid_points(plant)
    if quick:
        grid = grid[:2]
    best, rows = grid_search("phaser", plant, base, grid, folder)
    values = {**base, "phaser.model_file": _model_ref(out, models), **best}
    values.pop("phaser.mode")
    return {"values": values, "identification": {"phaser_file": out.name,
                                                 "design_command": "hyst_design_phaser "
                                                 + " ".join(argv)},
            "pid": {"best": best, "rows": rows}}


def tune_pseudo_control(plant: PlantCase, folder: Path, quick: bool) -> dict:
    """Step 4 of the module docstring."""
    sc = load_scenario(PSEUDO_CONTROL_SCENARIO)
    names = {i.name for i in describe(CONTROLLERS["pseudo_control"].params)}
    base = {k: v for k, v in sc.resolved[CONTROLLER].items()
            if k in names and not k.startswith(("reference.", "io.", "pid."))
            and k not in ("sample_time_s", "law")}
    grid = [{"law": "pid", **point} for point in _pid_points(plant)]
    if quick:
        grid = grid[:2]
    best, rows = grid_search("pseudo_control", plant, base, grid, folder)
    lams, ks = plant.pc_grid
    pc_grid = [{"law": "pseudo_control", "law_gains.lambda_": lam, "law_gains.k_gain": k}
               for lam, k in itertools.product(lams, ks)]
    if quick:
        pc_grid = pc_grid[:2]
    pc, pc_rows = grid_search("pseudo_control", plant, base, pc_grid, folder)
    values = {**base, **{k: v for k, v in best.items() if k.startswith("pid.")},
              **{k: v for k, v in pc.items() if k.startswith("law_gains.")}}
    return {"values": values, "pid": {"best": best, "rows": rows},
            "pseudo_control": {"best": pc, "rows": pc_rows},
            "note": f"b_hat and the estimator's settings from {PSEUDO_CONTROL_SCENARIO} (b_hat "
                    "the plant's input gain; the paper's rates, online estimator from a seeded "
                    "start); lambda and K tuned"}


def identify_operator(plant: PlantCase, models: Path, quick: bool, reuse: bool = False) -> dict:
    """Step 5 of the module docstring."""
    f, n = plant.operator_protocol
    argv = ["--scenario", plant.scenario, "--name", f"operator_{plant.model_stem}",
            "--out", str(models), "--frequency", f"{f:g}", "--samples", str(n)]
    for s in plant.override_list():
        argv += ["--set", s]
    if quick:
        argv += ["--epochs", "20", "--samples", str(min(n, 400))]
    if not (reuse and (models / f"operator_{plant.model_stem}_identification.json").exists()):
        with contextlib.redirect_stdout(io.StringIO()):
            operator_main(argv)
    report = json.loads((models / f"operator_{plant.model_stem}_identification.json")
                        .read_text())
    return {"file": f"operator_{plant.model_stem}_identification.json",
            "frequency_hz": report["frequency_hz"], "samples": report["samples_per_run"],
            "nn": report["nn"]["validation"], "kp": report["kp"]["validation"]}


_HEADER = """# Tuned scenario of the comparison (docs/results/compare.md): controller
# `{controller}` on the plant `{plant}` ({description}).
# Written by `hyst_compare --identify` (src/hyst_results/hyst_results/compare/tune.py);
# do not edit by hand. Model files identified on open-loop runs of this plant;
# gains chosen on the tuning reference below ("{tuning}"), which is none of the
# comparison's test references. `hyst_compare` takes the controller values from
# here and sets the reference, channels and command range of each case.
"""


def write_tuned_scenario(controller: str, plant: PlantCase, values: dict[str, Any],
                         config: Path) -> Path:
    """The tuned scenario file (plant preset + tuned controller + tuning reference)."""
    doc = case_document(Variant("tuned", controller), plant, plant.tuning_reference, values)
    doc[EXPERIMENT]["ros__parameters"].update(
        description=f"Comparison tuning: {controller} on {plant.name}, "
                    f"{plant.tuning_reference.name}",
        tracking_reference="/controller/internals:ref_displacement",
        tracking_output="/bench/truth:true_displacement")
    path = tuned_scenario_path(controller, plant, config)
    path.write_text(_HEADER.format(controller=controller, plant=plant.name,
                                   description=plant.description,
                                   tuning=plant.tuning_reference.name)
                    + yaml.safe_dump(doc, sort_keys=False))
    load_scenario(str(path))  # it must load as a scenario
    return path


def identify_all(folder: Path, *, config: Path = SOURCE_CONFIG, models: Path = SOURCE_MODELS,
                 docs: Path | None = None, plants: list[str] | None = None,
                 quick: bool = False, reuse: bool = False) -> dict[str, Any]:
    """Run steps 1-5 for every plant with a tuning reference; write the files and the summary.

    ``reuse``: keep the model files already in ``models`` (tune only).
    """
    t0 = time.perf_counter()
    config.mkdir(parents=True, exist_ok=True)
    models.mkdir(parents=True, exist_ok=True)
    summary: dict[str, Any] = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                               "quick": quick, "plants": {}}
    chosen = [p for p in PLANTS
              if p.tuning_reference is not None and not (plants and p.name not in plants)]
    controllers = ("lssvm_loop", "phaser", "pseudo_control")
    todo = {p.name: [c for c in controllers if any(applies(v, p)[0] for v in _variants_of(c))]
            for p in chosen}
    with ProgressBar("hyst_compare --identify", sum(len(c) + 1 for c in todo.values()),
                     unit="step") as bar:
        for plant in chosen:
            per: dict[str, Any] = {"tuning_reference": plant.tuning_reference.name}
            steps = {"lssvm_loop": lambda: tune_lssvm_loop(plant, models, folder, quick, reuse),
                     "phaser": lambda: tune_phaser(plant, models, docs, folder, quick, reuse),
                     "pseudo_control": lambda: tune_pseudo_control(plant, folder, quick)}
            for controller in todo[plant.name]:
                t1 = time.perf_counter()
                res = steps[controller]()
                res["wall_s"] = time.perf_counter() - t1
                res["scenario"] = write_tuned_scenario(controller, plant, res["values"],
                                                       config).name
                per[controller] = res
                bar.write(f"{plant.name:22s} {controller:16s} tuned in {res['wall_s']:.0f} s "
                          f"-> {res['scenario']}", file=sys.stdout)
                bar.advance(f"{plant.name} {controller}")
            per["operator_identification"] = identify_operator(plant, models, quick, reuse)
            bar.advance(f"{plant.name} operator models")
            summary["plants"][plant.name] = per
    summary["wall_s"] = time.perf_counter() - t0
    if plants:  # a partial run keeps the other plants of the last summary, and their run
        summary = merged_summary(load_summary(models), summary)
    else:
        summary["runs"] = [_run_of(summary)]
    (models / SUMMARY_FILE).write_text(json.dumps(summary, indent=1, default=str) + "\n")
    return summary


def _run_of(summary: dict[str, Any]) -> dict[str, Any]:
    """The ``runs`` entry of a summary written by one run (its date, time and plants;
    ``unknown`` for a date or time an older summary lacks)."""
    return {"date": summary.get("date", "unknown"), "wall_s": summary.get("wall_s", "unknown"),
            "quick": summary.get("quick", False), "plants": list(summary["plants"])}


def merged_summary(previous: dict[str, Any], summary: dict[str, Any]) -> dict[str, Any]:
    """The summary of a run of some plants over the last one: its plants replace theirs.

    The ``runs`` list says when each plant was identified: the earlier runs
    with the plants still theirs (those of a summary without ``runs`` taken
    as one run at its date), then this one.
    """
    new = list(summary["plants"])
    kept = {k: v for k, v in previous.get("plants", {}).items() if k not in new}
    earlier = previous.get("runs") or ([_run_of(previous)] if previous.get("plants") else [])
    earlier = [{**r, "plants": [k for k in r["plants"] if k in kept]} for r in earlier]
    return {**summary, "plants": {**kept, **summary["plants"]},
            "runs": [r for r in earlier if r["plants"]] + [_run_of(summary)]}


def _variants_of(controller: str) -> list[Variant]:
    return [v for v in variants() if v.controller == controller]


def load_summary(models: Path = SOURCE_MODELS) -> dict[str, Any]:
    """The summary of the last ``--identify`` (empty when there is none)."""
    path = models / SUMMARY_FILE
    return json.loads(path.read_text()) if path.exists() else {}
