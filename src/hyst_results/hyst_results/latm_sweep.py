"""``hyst_sweep``: the ja_nn test matrix on the LATM bench, and docs/results/latm.md.

Runs the matrix of :mod:`hyst_results.latm` (``--quick``: its small matrix,
for tests) in ``--jobs`` processes. The results (every case's metrics, the
matrix, the wall time) go to ``<out>/results.json``; ``--report DIR`` writes
``DIR/latm.md`` and its figures from that file
(:func:`hyst_results.latm_report.write_report`; ``--report-only``: no runs).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from hyst_common.console import console_main
from hyst_experiments.scenarios import bags_root
from hyst_results.latm import Timing, matrix, run_matrix
from hyst_results.latm_report import write_report


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="the small matrix (tests)")
    p.add_argument("--step-hold-s", type=float, help="hold time of each step "
                   "(default 5 s, --quick 0.2 s)")
    p.add_argument("--jobs", type=int, default=2, help="processes (default 2)")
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
        cases, timing = matrix(args.quick)
        if args.step_hold_s is not None:
            timing = Timing(args.step_hold_s, timing.sine_periods_per_hz)
        load_before = os.getloadavg()[0]
        t0 = time.monotonic()
        results = run_matrix(cases, timing, max(1, args.jobs), args.set)
        wall = time.monotonic() - t0
        load_after = os.getloadavg()[0]
        samples = sum(r["samples"] for r in results)
        out.mkdir(parents=True, exist_ok=True)
        results_file.write_text(json.dumps({
            "command": command, "quick": args.quick, "step_hold_s": timing.step_hold_s,
            "sine_periods_per_hz": timing.sine_periods_per_hz, "jobs": args.jobs,
            "overrides": args.set, "wall_s": wall, "samples": samples,
            "load_average": [load_before, load_after], "cpus": os.cpu_count(),
            "us_per_sample_per_job": 1e6 * wall * args.jobs / samples, "cases": results},
            indent=1))
        print(f"hyst_sweep: {len(cases)} runs, {samples} samples in {wall:.1f} s "
              f"({1e6 * wall * args.jobs / samples:.1f} us per sample per process) -> "
              f"{results_file}", file=sys.stderr)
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
