"""``hyst_sweep``: the ja_nn test matrix on the LATM bench, and docs/results/latm.md.

Runs the matrix's study (the shipped ``latm_matrix``; ``--quick``:
``latm_matrix_quick``, for tests) on the Dask engine
(:mod:`hyst_experiments.study`: a local cluster of a worker per core, or
``--scheduler``). The study's table (``table.parquet``, ``table.csv``) and
its journal go to ``<out>``, so an interrupted sweep resumes; the results
(every case's metrics, the matrix, the wall time) go to
``<out>/results.json``; ``--report DIR`` writes ``DIR/latm.md`` and its
figures from that file (:func:`hyst_results.latm_report.write_report`;
``--report-only``: no runs).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from hyst_common.console import console_main
from hyst_common.params import ParameterError
from hyst_experiments.scenarios import bags_root
from hyst_experiments.study.engine import add_scheduler_argument, dask_client, scheduler_address
from hyst_results.latm import QUICK, SINE_PERIODS_PER_HZ, STEP_HOLD_S, matrix_study, run_matrix
from hyst_results.latm_report import write_report


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="the small matrix (tests)")
    p.add_argument("--step-hold-s", type=float, help="hold time of each step "
                   "(default 5 s, --quick 0.2 s)")
    add_scheduler_argument(p)
    p.add_argument("--out", type=Path, help="results folder (default bags/latm_sweep)")
    p.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                   help="override a scenario parameter in every case (repeatable)")
    p.add_argument("--report", type=Path, metavar="DIR", help="write DIR/latm.md")
    p.add_argument("--report-only", action="store_true", help="no runs: report the results")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_sweep``."""
    args = build_parser().parse_args(argv)
    out = (args.out or bags_root() / "latm_sweep").resolve()
    results_file = out / "results.json"
    command = "hyst_sweep " + " ".join(argv if argv is not None else sys.argv[1:])
    if not args.report_only:
        try:
            study = matrix_study(args.quick, args.step_hold_s, args.set)
        except ParameterError as e:
            print(f"hyst_sweep: {e}", file=sys.stderr)
            return 2
        q = QUICK if args.quick else {"step_hold_s": STEP_HOLD_S,
                                      "sine_periods_per_hz": SINE_PERIODS_PER_HZ}
        step_hold_s = q["step_hold_s"] if args.step_hold_s is None else args.step_hold_s
        load_before = os.getloadavg()[0]
        with dask_client(args.scheduler, args.workers) as client:
            workers = sum(client.nthreads().values())
            t0 = time.monotonic()
            try:
                results, outcome = run_matrix(study, out, client)
            except RuntimeError as e:  # failed cases, each reported above
                print(f"hyst_sweep: {e}", file=sys.stderr)
                return 1
            wall = time.monotonic() - t0
        load_after = os.getloadavg()[0]
        samples = sum(r["samples"] for r in results)
        results_file.write_text(json.dumps({
            "command": command, "quick": args.quick, "step_hold_s": step_hold_s,
            "sine_periods_per_hz": q["sine_periods_per_hz"], "jobs": workers,
            "scheduler": scheduler_address(args.scheduler) or "local",
            "cases_run": outcome.ran, "cases_resumed": outcome.skipped,
            "overrides": args.set, "wall_s": wall, "samples": samples,
            "load_average": [load_before, load_after], "cpus": os.cpu_count(),
            "us_per_sample_per_job": 1e6 * wall * workers / samples, "cases": results},
            indent=1))
        print(f"hyst_sweep: {len(results)} runs ({outcome.skipped} from before), {samples} "
              f"samples in {wall:.1f} s on {workers} workers -> {results_file}",
              file=sys.stderr)
    if args.report:
        if not results_file.exists():
            print(f"hyst_sweep: no results {results_file}", file=sys.stderr)
            return 2
        path = write_report(json.loads(results_file.read_text()), args.report.resolve(),
                            out / "tune.json")
        print(f"hyst_sweep: report {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
