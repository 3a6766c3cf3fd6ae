"""``hyst_benchmark_latm``: cost of the LATM test matrix and of the NN training.

Prints (and :func:`measure` returns as rows for ``docs/PERFORMANCE.md``)

* the batch path's cost per sample (plant + controller + loop, no ROS) for
  each feedforward, measured now on a 1 Hz sine at 25 mA (``--samples``
  samples) and, for the JA and NN feedforwards, on the matrix's steps case
  at 25 mA (5 s holds; its first ``--step-samples`` samples: the first
  steps with their settling and their holds); CPU time of this process, so
  other load on the machine inflates it less than wall time would;
* the same for the JA and NN feedforwards on a 10 Hz sine (the matrix's
  fastest, where the JA models take the most integration steps);
* the full matrix's size and its wall time on ``--workers`` processes
  estimated from those costs, each kind of run weighted by its share of the
  matrix's samples (steps at the steps cost; sines at the mean of the 1 Hz
  and 10 Hz costs);
* the wall time of the last sweep (``results.json`` of ``hyst_sweep``, with
  the machine's load average during it) against the 10-minute target;
* the NN training time recorded in the model file (``hyst_identify``), per
  epoch and scaled to an epoch of 2.75 million samples, against the
  5-minute target, and its peak memory;
* with ``--epoch``: the time of one training epoch on the data set, measured
  now.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np

from hyst_experiments.batch import run_batch, scenario_cores
from hyst_results.latm import Case, Timing, case_overrides, matrix
from hyst_experiments.scenarios import bags_root, load_scenario
from hyst_common.console import console_main
from hyst_identification.dataset import load_dataset
from hyst_identification.identify import NN_FILE, default_dataset, default_models_dir
from hyst_identification.nn_train import dataset_features, train_nn_inverse

#: Issue 7's targets.
SWEEP_TARGET_S = 600.0
TRAINING_TARGET_S = 300.0
PAPER_SAMPLES = 2_750_000


def batch_cost_us(feedforward: str, samples: int, test: str = "sine",
                  frequency_hz: float = 1.0) -> float:
    """CPU time per sample of the batch path, us.

    ``test`` ``sine``: a sine of ``frequency_hz`` at 25 mA; ``steps``: the
    matrix's steps case at 25 mA (5 s holds); the first ``samples`` samples
    of each.
    """
    case = Case(test, feedforward, 25.0, frequency_hz if test == "sine" else 0.0)
    scenario = load_scenario(*case_overrides(case, Timing(), [
        f"hyst_plant.duration_s={samples * 1e-4!r}"]))
    run_batch(*scenario_cores(scenario)[:2], 10, truth=False)  # untimed: loads the kernels
    sim, controller, _ = scenario_cores(scenario)
    t0 = time.process_time()
    rec = run_batch(sim, controller, samples, truth=False)
    return 1e6 * (time.process_time() - t0) / len(rec.t_ns)


def matrix_samples(quick: bool, test: str | None = None) -> int:
    """Samples of the full (or quick) matrix (``test``: of its ``sine`` or ``steps`` runs only)."""
    cases, timing = matrix(quick)
    total = 0
    for c in cases:
        if test is not None and c.test != test:
            continue
        _, sets = case_overrides(c, timing)
        duration = float(next(s for s in sets if s.startswith("hyst_plant.duration_s="))
                         .split("=")[1])
        total += round(duration / 1e-4)
    return total


def _row(figure: str, value: Any, unit: str, target: float | None = None,
         note: str = "") -> dict[str, Any]:
    met = None if target is None or value is None else bool(value <= target)
    return {"figure": figure, "value": value, "unit": unit, "target": target,
            "target_met": met, "note": note}


def measure(samples: int = 20000, jobs: int = 2,
            step_samples: int = 100000) -> list[dict[str, Any]]:
    """The LATM figures of issue 7 as rows (plain JSON types).

    Parameters
    ----------
    samples : int
        Samples of each sine cost measurement.
    jobs : int
        Processes the matrix estimate assumes.
    step_samples : int
        Samples of each steps cost measurement.

    Returns
    -------
    list of dict
        ``figure``, ``value``, ``unit``, ``target`` (or None), ``target_met``
        (or None), ``note``.
    """
    rows = []
    costs = {ff: batch_cost_us(ff, samples) for ff in ("none", "ja", "nn")}
    for ff, c in costs.items():
        rows.append(_row(f"LATM batch path, feedforward {ff} (1 Hz, 25 mA)", round(c, 2),
                         "us per sample (CPU)", 20.0 if ff == "nn" else None,
                         "plant + latm_pi + loop bookkeeping, no ROS"))
    steps = {ff: batch_cost_us(ff, step_samples, "steps") for ff in ("ja", "nn")}
    for ff, c in steps.items():
        rows.append(_row(f"LATM batch path, feedforward {ff} (5 s steps, 25 mA)", round(c, 2),
                         "us per sample (CPU)", 20.0 if ff == "nn" else None,
                         f"the first {step_samples:,} samples of the matrix's steps case"))
    fast = {ff: batch_cost_us(ff, samples, frequency_hz=10.0) for ff in ("ja", "nn")}
    for ff, c in fast.items():
        rows.append(_row(f"LATM batch path, feedforward {ff} (10 Hz, 25 mA)", round(c, 2),
                         "us per sample (CPU)", note="the fastest sine of the matrix"))
    n = matrix_samples(False)
    n_steps, n_sine = matrix_samples(False, "steps"), matrix_samples(False, "sine")
    sine = float(np.mean([costs["ja"], costs["nn"], fast["ja"], fast["nn"]]))
    per = (n_steps * float(np.mean([steps["ja"], steps["nn"]])) + n_sine * sine) / n
    rows.append(_row("LATM matrix, estimated from the measured costs",
                     round(n * per * 1e-6 / jobs, 1), "s", SWEEP_TARGET_S,
                     f"{len(matrix(False)[0])} runs, {n:,} samples ({n_steps:,} of steps at the "
                     f"steps cost, {n_sine:,} of sines at the mean of the 1 Hz and 10 Hz costs: "
                     f"{per:.2f} us per sample), {jobs} processes"))
    results = bags_root() / "latm_sweep" / "results.json"
    if results.exists():
        r = json.loads(results.read_text())
        load = r.get("load_average")
        rows.append(_row("LATM matrix, last sweep (wall)", round(r["wall_s"], 1), "s",
                         SWEEP_TARGET_S if not r.get("quick") else None,
                         f"`{r['command']}`: {r['samples']:,} samples, {r['jobs']} processes, "
                         f"{r['us_per_sample_per_job']:.1f} us per sample per process"
                         + (f", load average {load[0]:.1f} -> {load[1]:.1f}" if load else "")))
    nn_file = default_models_dir() / NN_FILE
    if nn_file.exists():
        with np.load(nn_file) as f:
            train_s, epochs = float(f["train_time_s"]), int(f["train_loss"].size)
            per_epoch, n_samples = float(f["seconds_per_epoch"]), int(f["samples"])
            rss = float(f["train_peak_rss_mib"]) if "train_peak_rss_mib" in f.files else None
        rows.append(_row("NN training (recorded in the model file)", round(train_s, 1), "s",
                         None, f"{epochs} epochs of {n_samples:,} samples, "
                         f"{per_epoch:.2f} s per epoch"))
        scaled = train_s * PAPER_SAMPLES / n_samples
        rows.append(_row("NN training scaled to 2.75 M samples", round(scaled, 1), "s",
                         TRAINING_TARGET_S, "same epochs, time proportional to the samples"))
        if rss is not None:
            rows.append(_row("NN training peak memory (process RSS)", round(rss, 1), "MiB"))
    return rows


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_benchmark_latm``."""
    p = argparse.ArgumentParser(prog="hyst_benchmark_latm", description=__doc__.split("\n\n")[0])
    p.add_argument("--samples", type=int, default=20000, help="samples of each sine run")
    p.add_argument("--step-samples", type=int, default=100000,
                   help="samples of each steps run (default 100000: 10 s)")
    p.add_argument("--workers", type=int, default=2, help="processes the estimate assumes")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.add_argument("--epoch", action="store_true", help="time one NN training epoch")
    args = p.parse_args(argv)
    rows = measure(args.samples, args.workers, args.step_samples)
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        for r in rows:
            target = "" if r["target"] is None else (
                f"  (target <= {r['target']:g}: {'met' if r['target_met'] else 'NOT met'})")
            print(f"{r['figure']}: {r['value']} {r['unit']}{target}"
                  + (f"; {r['note']}" if r["note"] else ""))
    if args.epoch:
        x, y = dataset_features(load_dataset(default_dataset()))
        tr = train_nn_inverse(x, y, max_epochs=1, verbose=False)
        print(f"NN training, one epoch of {len(y):,} samples measured now: "
              f"{tr.train_time_s:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
