"""``hyst_benchmark_pso``: wall and CPU time of ``hyst_identify``'s PSO JA fit.

Runs the real fit (:func:`hyst_identification.ja_fit.fit_ja_inverse` with
``hyst_identify``'s settings: the 25 mA run of the characterisation data
set, 40 particles, 150 iterations, seed 0, on a local Dask cluster of one
worker per core) and reports its wall time, its CPU time (this process and
its descendants, the cluster's workers, sampled while it runs:
:class:`hyst_benchmarks.study_engine.CpuSampler`), the machine's load
average before and after, and issue 18's target (under 60 s wall).
``--quick`` runs 10 iterations (a smoke run; no verdict on the target).

The data set is ``hyst_characterise``'s (``bags/latm_characterisation/
dataset.npz``, or ``--dataset``); without one the row says so
(``hyst_characterise --batch --dispersions-ma 25`` writes the run it needs).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from hyst_benchmarks.study_engine import CpuSampler, child_pids
from hyst_common.console import console_main
from hyst_experiments.study.engine import positive_int
from hyst_identification.dataset import load_dataset
from hyst_identification.identify import default_dataset
from hyst_identification.ja_fit import fit_ja_inverse

#: Issue 18's target: the PSO JA fit under 60 s.
PSO_FIT_TARGET_S = 60.0

#: PSO iterations of a ``--quick`` run.
QUICK_ITERATIONS = 10


def measure(quick: bool = False, dataset: Path | None = None,
            workers: int | None = None) -> dict[str, Any]:
    """Time one PSO JA fit as ``hyst_identify`` runs it (plain JSON types).

    Parameters
    ----------
    quick : bool
        :data:`QUICK_ITERATIONS` iterations instead of the fit's 150 (no verdict).
    dataset : Path, optional
        The characterisation data set (default ``hyst_identify``'s).
    workers : int, optional
        Worker processes of the local cluster (default: one per core).

    Returns
    -------
    dict
        ``figure``, ``dataset``, and either ``error`` (no data set) or
        ``wall_s``, ``cpu_s``, ``particles``, ``iterations``,
        ``evaluations``, ``loss_a``, ``workers``, ``load_average`` (1 min,
        before and after), ``target_s`` and ``target_met`` (None for a quick run).
    """
    path = Path(dataset) if dataset is not None else default_dataset()
    row: dict[str, Any] = {"figure": "PSO JA fit (hyst_identify, 25 mA run)", "dataset": str(path),
                           "target_s": PSO_FIT_TARGET_S}
    if not path.exists():
        return {**row, "error": f"no data set {path} (hyst_characterise --batch "
                                "--dispersions-ma 25 writes it)"}
    try:
        data = load_dataset(path)
    except ValueError as e:  # cut short, another format
        return {**row, "error": str(e)}
    settings = {"iterations": QUICK_ITERATIONS} if quick else {}  # else the fit's own defaults
    load0 = os.getloadavg()[0]
    sampler = CpuSampler(child_pids)
    t0 = time.monotonic()
    fit = fit_ja_inverse(data, workers=workers, verbose=False, **settings)
    wall = time.monotonic() - t0
    cpu = sampler.stop()
    iterations = fit.pso.history.size - 1
    return {**row, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
            "particles": fit.pso.evaluations // (iterations + 1), "iterations": int(iterations),
            "evaluations": int(fit.pso.evaluations), "loss_a": fit.loss_a,
            "workers": workers or os.cpu_count() or 1,
            "load_average": [load0, os.getloadavg()[0]],
            "target_met": None if quick else bool(wall < PSO_FIT_TARGET_S)}


def pso_fit_line(r: dict[str, Any]) -> str:
    """The row as one line of text (the report's and this tool's)."""
    if "error" in r:
        return f"{r['figure']}: not measured: {r['error']}"
    verdict = ("a quick run: no verdict" if r["target_met"] is None
               else "met" if r["target_met"] else "NOT met")
    return (f"{r['figure']}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU (this process and "
            f"the cluster's {r['workers']} workers); {r['particles']} particles x "
            f"{r['iterations']} iterations ({r['evaluations']:,} losses), rms "
            f"{1e3 * r['loss_a']:.3f} mA; load average {r['load_average'][0]:.1f} -> "
            f"{r['load_average'][1]:.1f}; target < {r['target_s']:g} s wall: {verdict}")


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_benchmark_pso``."""
    p = argparse.ArgumentParser(prog="hyst_benchmark_pso", description=__doc__.split("\n\n")[0],
                                epilog="exit codes: 0 measured; 2 no data set")
    p.add_argument("--dataset", type=Path, help="characterisation data set (.npz; default "
                   "bags/latm_characterisation/dataset.npz)")
    p.add_argument("--workers", type=positive_int, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--quick", action="store_true",
                   help=f"{QUICK_ITERATIONS} iterations (a smoke run, no verdict)")
    p.add_argument("--json", action="store_true", help="print the row as JSON")
    args = p.parse_args(argv)
    row = measure(args.quick, args.dataset, args.workers)
    print(json.dumps(row, indent=1) if args.json else pso_fit_line(row))
    return 2 if "error" in row else 0


if __name__ == "__main__":
    sys.exit(main())
