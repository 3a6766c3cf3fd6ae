"""``hyst_compare``: every hysteresis compensator on every plant it applies to, and compare.md.

A newcomer reads, in order:

* :mod:`.cases`: what is compared (plants with their test and tuning
  references, compensators, the applicability rule, where a tuned
  compensator's values come from);
* :mod:`.tune`: ``hyst_compare --identify``, the identification and tuning
  of every compensator for every plant with the project's own commands,
  written as ``config/compare_<plant>_<controller>.yaml`` and model files;
* :mod:`.run`: one case through the batch path and its metrics;
* :mod:`.report`: ``docs/results/compare.md``.

``hyst_compare --identify`` writes the tuned scenarios and model files into a
new folder ``./compare_<UTC time>/{config,models}`` (``--config-dir`` /
``--models-dir``: those folders), and into the package's own ``config/`` and
``models/`` (the committed files the comparison reads by default) only with
``--install``. ``make compare`` runs ``hyst_compare --identify --install --docs
docs/results``, ``make setup`` (the new model files into the installed share
folder) and ``hyst_compare --report docs/results``. ``--plants`` prints the
plants' open-loop figures, ``--quick`` runs a reduced set (short runs, two
references) for tests. Results go to ``<out>/results.json``; ``--report
DIR`` writes ``DIR/compare.md`` from them (``--report-only``: no runs).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from hyst_identification.model_output import new_folder
from hyst_experiments.study.engine import add_scheduler_argument, run_tasks
from hyst_common.console import console_main

from hyst_results.compare.cases import (PLANTS, SOURCE_CONFIG, SOURCE_MODELS, PlantCase, RefCase, Variant,
                    applies, is_siso_loop, tuning, variants)
from hyst_results.compare.report import PAPER_FIGURES, rankings, report
from hyst_results.compare.run import case_scenario, plant_figures, run_case
from hyst_results.compare.tune import identify_all, load_summary

__all__ = ["PLANTS", "PAPER_FIGURES", "PlantCase", "RefCase", "Variant", "applies",
           "case_scenario", "identify_all", "is_siso_loop", "main", "plant_figures",
           "rankings", "report", "run_all", "run_case", "tuning", "variants"]


def _run_case(item: tuple) -> dict:
    """A task of :func:`run_all`: :func:`run_case` of one (variant, plant, reference)."""
    return run_case(*item)


def run_all(folder: Path, *, quick: bool = False, only: list[str] | None = None,
            config: Path = SOURCE_CONFIG, models: Path = SOURCE_MODELS,
            scheduler: str | None = None, workers: int | None = None) -> dict:
    """Every compensator on every plant it applies to, with its tuned values; the results.

    The cases are tasks on the Dask engine (``scheduler``, ``workers``:
    :func:`hyst_experiments.study.engine.dask_client`).
    """
    t0 = time.perf_counter()
    appl = []
    figures = {p.name: plant_figures(p, folder) for p in PLANTS}
    plan = []  # (variant, plant, tuned name, values, references) of the applicable pairs
    for v in variants():
        if only is not None and v.name not in only:
            continue
        for p in PLANTS:
            ok, why = applies(v, p)
            name, values = tuning(v.controller, p, config) if ok else ("", {})
            appl.append({"variant": v.name, "controller": v.controller, "plant": p.name,
                         "applies": ok, "reason": why, "tuned": bool(name)})
            if ok:
                plan.append((v, p, name, values, p.references[:2] if quick else p.references))
    untuned: dict[int, dict] = {}
    work = []  # the cases to run: a Dask task each
    for v, p, name, values, refs in plan:
        for ref in refs:
            if not name:
                untuned[len(work) + len(untuned)] = {
                    "variant": v.name, "controller": v.controller, "plant": p.name,
                    "reference": ref.name, "tuning": "", "status": "untuned",
                    "reason": f"no tuned scenario compare_{p.name}_{v.controller}.yaml (run "
                    "hyst_compare --identify)", "rmse": None, "mae": None, "max_error": None,
                    "samples": 0, "wall_s": 0.0}
                continue
            dur = min(ref.duration_s, p.settle_s + 1.0) if quick else None
            work.append((v, p, ref, folder, dur, values, name))

    def done(j: int, row: dict) -> None:
        print(f"{row['variant']:40s} {row['plant']:22s} {row['reference']:36s} "
              f"{row['status']:10s} rmse={row['rmse']} ({row['wall_s']:.1f} s)")

    ran = iter(run_tasks(_run_case, work, label="hyst_compare", unit="case",
                         scheduler=scheduler, workers=workers, on_result=done,
                         note=lambda j, row: f"{row['variant']} on {row['plant']}"))
    rows = [untuned[k] if k in untuned else next(ran) for k in range(len(work) + len(untuned))]
    return {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "quick": quick,
            "wall_s": time.perf_counter() - t0, "plants": figures, "applicability": appl,
            "cases": rows, "identification": load_summary(models)}


@console_main
def main(argv: list[str] | None = None) -> int:
    """Command line of ``hyst_compare``."""
    ap = argparse.ArgumentParser(prog="hyst_compare", description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="bags/compare", help="folder of results.json")
    ap.add_argument("--report", default=None, help="write DIR/compare.md")
    ap.add_argument("--report-only", action="store_true", help="report from results.json")
    ap.add_argument("--quick", action="store_true", help="reduced set for tests")
    ap.add_argument("--plants", action="store_true", help="print the plants' figures, exit")
    ap.add_argument("--only", nargs="*", default=None, help="compensator names to run")
    ap.add_argument("--identify", action="store_true",
                    help="identify and tune every compensator for every plant, write the "
                         "tuned scenarios and model files (into a new folder "
                         "./compare_<UTC time>, --install: the package's config/ and "
                         "models/), exit")
    ap.add_argument("--install", action="store_true",
                    help=f"with --identify: write into {SOURCE_CONFIG} and {SOURCE_MODELS} "
                         "(replaces the committed files)")
    ap.add_argument("--identify-plants", nargs="*", default=None,
                    help="with --identify: only these plants")
    ap.add_argument("--reuse-models", action="store_true",
                    help="with --identify: keep the model files already there, tune only")
    ap.add_argument("--docs", type=Path, default=None,
                    help="with --identify: folder of the phaser design pages")
    ap.add_argument("--config-dir", type=Path, default=None,
                    help="folder of the tuned scenarios (default: the source config/; "
                         "--identify: a new folder)")
    ap.add_argument("--models-dir", type=Path, default=None,
                    help="folder of the model files (default: the source models/; "
                         "--identify: a new folder)")
    add_scheduler_argument(ap)
    args = ap.parse_args(argv)
    if args.install and (not args.identify or args.config_dir or args.models_dir):
        ap.error("--install goes with --identify, without --config-dir and --models-dir")
    if args.identify and args.reuse_models and not (args.install or args.models_dir):
        ap.error("--reuse-models needs the models to reuse: --install or --models-dir")
    if args.identify and not args.install:
        fresh = None if args.config_dir and args.models_dir else new_folder(Path.cwd(),
                                                                             "compare")
        args.config_dir = args.config_dir or fresh / "config"
        args.models_dir = args.models_dir or fresh / "models"
    args.config_dir = args.config_dir or SOURCE_CONFIG
    args.models_dir = args.models_dir or SOURCE_MODELS
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results_path = out / "results.json"
    with tempfile.TemporaryDirectory(prefix="hyst_compare_") as tmp:
        folder = Path(tmp)
        if args.plants:
            for p in PLANTS:
                print(p.name, json.dumps(plant_figures(p, folder)))
            return 0
        if args.identify:
            identify_all(folder, config=args.config_dir, models=args.models_dir,
                         docs=args.docs, plants=args.identify_plants, quick=args.quick,
                         reuse=args.reuse_models)
            if args.models_dir.resolve() == SOURCE_MODELS.resolve():
                print("hyst_compare: run `make setup` before the comparison (new model files)")
            else:
                print(f"hyst_compare: tuned scenarios in {args.config_dir}, model files in "
                      f"{args.models_dir}; compare with them: hyst_compare --config-dir "
                      f"{args.config_dir} --models-dir {args.models_dir}")
            return 0
        if args.report_only:
            results = json.loads(results_path.read_text())
        else:
            results = run_all(folder, quick=args.quick, only=args.only,
                              config=args.config_dir, models=args.models_dir,
                              scheduler=args.scheduler, workers=args.workers)
            results_path.write_text(json.dumps(results, indent=1, default=str))
    if args.report:
        print(report(results, Path(args.report)))
    errors = sum(r["status"] == "error" for r in results["cases"])
    if errors:  # a case that raised is a lost result, not a verdict on its compensator
        print(f"hyst_compare: {errors} of {len(results['cases'])} cases ended in an error "
              "(see the table)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
