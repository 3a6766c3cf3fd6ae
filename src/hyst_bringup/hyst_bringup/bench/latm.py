"""``hyst_bench_latm``: cost of the LATM test matrix and of the NN training.

Prints

* the batch path's cost per sample (plant + controller + loop) for each
  feedforward, measured now on a 1 Hz sine at 25 mA (``--samples`` samples),
  and the full matrix's size and its wall time on ``--jobs`` processes
  estimated from that cost;
* the wall time of the last sweep (``results.json`` of ``hyst_sweep``) and
  the NN training time recorded in the model file (``hyst_identify``);
* with ``--epoch``: the time of one training epoch on the data set, measured
  now.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from hyst_bringup.results.latm import Case, case_overrides, matrix, run_case
from hyst_bringup.scenarios import bags_root


def batch_cost_us(feedforward: str, samples: int) -> float:
    """Wall time per sample of the batch path on a 1 Hz sine at 25 mA, us."""
    t0 = time.perf_counter()
    rec = run_case(Case("sine", feedforward, 25.0, 1.0),
                   extra=[f"hyst_plant.duration_s={samples * 1e-4!r}"])
    return 1e6 * (time.perf_counter() - t0) / len(rec.t_ns)


def matrix_samples(quick: bool) -> int:
    """Samples of the full (or quick) matrix."""
    cases, timing = matrix(quick)
    total = 0
    for c in cases:
        _, sets = case_overrides(c, timing)
        duration = float(next(s for s in sets if s.startswith("hyst_plant.duration_s="))
                         .split("=")[1])
        total += round(duration / 1e-4)
    return total


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_bench_latm``."""
    p = argparse.ArgumentParser(prog="hyst_bench_latm", description=__doc__.split("\n\n")[0])
    p.add_argument("--samples", type=int, default=20000)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--epoch", action="store_true", help="time one NN training epoch")
    args = p.parse_args(argv)
    costs = {ff: batch_cost_us(ff, args.samples) for ff in ("none", "ja", "nn")}
    for ff, c in costs.items():
        print(f"batch path, feedforward {ff:>4}: {c:6.1f} us per sample")
    n = matrix_samples(False)
    per = float(np.mean([costs["ja"], costs["nn"]]))
    print(f"full matrix: {len(matrix(False)[0])} runs, {n:,} samples: about "
          f"{n * per * 1e-6 / args.jobs / 60:.1f} min on {args.jobs} processes "
          f"(quick: {matrix_samples(True):,} samples)")
    results = bags_root() / "latm_sweep" / "results.json"
    if results.exists():
        r = json.loads(results.read_text())
        print(f"last sweep ({r['command']}): {r['wall_s']:.1f} s wall, {r['samples']:,} "
              f"samples, {r['jobs']} processes, {r['us_per_sample_per_job']:.1f} us per "
              f"sample per process")
    from hyst_bringup.identification.identify import NN_FILE, default_dataset, default_models_dir
    nn_file = default_models_dir() / NN_FILE
    if nn_file.exists():
        with np.load(nn_file) as f:
            print(f"NN training (recorded in {nn_file.name}): {float(f['train_time_s']):.1f} s, "
                  f"{f['train_loss'].size} epochs, {float(f['seconds_per_epoch']):.2f} s per "
                  f"epoch, {int(f['samples']):,} samples")
    if args.epoch:
        from hyst_bringup.identification.dataset import load_dataset
        from hyst_bringup.identification.nn_train import dataset_features, train_nn_inverse
        x, y = dataset_features(load_dataset(default_dataset()))
        tr = train_nn_inverse(x, y, max_epochs=1, verbose=False)
        print(f"NN training, one epoch measured now: {tr.train_time_s:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
