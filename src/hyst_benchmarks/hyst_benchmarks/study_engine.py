"""``hyst_benchmark_study``: the study engine's overhead on the LATM matrix.

Runs the cases of the shipped study ``latm_matrix`` (``--quick``:
``latm_matrix_quick``) twice, one process per core each time:

* directly: one child process per core (``python -m
  hyst_benchmarks.study_engine --child``) takes the next case from this
  process over its stdin as soon as it is free and calls
  :func:`hyst_experiments.study.cases.run_case` on it (what the engine's
  workers call), its row back as JSON;
* on the engine: ``hyst_study``'s path (:func:`hyst_experiments.study.run.run_study`
  on a :class:`distributed.LocalCluster` of a single-threaded worker per
  core, into a fresh table: the cluster's start, the task traffic, the
  journal and the Parquet/CSV writes included).

Both in the study's order, both from a cold start (the children's and
the workers' imports included). The overhead is ``engine wall / direct
wall - 1``, target at most :data:`OVERHEAD_TARGET`; the two tables must
hold the same rows, bit for bit.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from hyst_common.console import console_main

#: Issue 19's target: the engine costs at most 10 % over the direct calls.
OVERHEAD_TARGET = 0.10


def _child(study_name: str) -> int:
    """A direct worker: case indices on stdin, one JSON row per line on stdout."""
    from hyst_experiments.study.cases import run_case
    from hyst_experiments.study.spec import load_study
    from hyst_experiments.study.table import plain
    study = load_study(study_name)
    print("ready", flush=True)
    for line in sys.stdin:
        row = run_case(study.cases[int(line)], study.metrics, study.graph)
        print(json.dumps({k: plain(v) for k, v in row.items()}), flush=True)
    return 0


def run_direct(study_name: str, n_cases: int, processes: int) -> tuple[float, list[dict]]:
    """Wall time and rows of every case called directly in ``processes`` children."""
    todo: queue.Queue[int] = queue.Queue()
    for j in range(n_cases):
        todo.put(j)
    rows: list[dict | None] = [None] * n_cases
    errors: list[str] = []

    def drive() -> None:
        proc = subprocess.Popen([sys.executable, "-m", "hyst_benchmarks.study_engine",
                                 "--child", study_name], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, text=True)
        try:
            if proc.stdout.readline().strip() != "ready":
                errors.append("a child did not start")
                return
            while True:
                try:
                    j = todo.get_nowait()
                except queue.Empty:
                    return
                proc.stdin.write(f"{j}\n")
                proc.stdin.flush()
                line = proc.stdout.readline()
                if not line:
                    errors.append(f"a child died on case {j}")
                    return
                rows[j] = json.loads(line)
        finally:
            proc.stdin.close()
            proc.wait()

    t0 = time.monotonic()
    threads = [threading.Thread(target=drive) for _ in range(processes)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.monotonic() - t0
    if errors or any(r is None for r in rows):
        raise RuntimeError(f"direct run incomplete: {errors}")
    return wall, rows


def run_engine(study_name: str, processes: int) -> tuple[float, list[dict]]:
    """Wall time and rows of the study on a fresh local cluster of ``processes`` workers."""
    from hyst_experiments.study.engine import dask_client
    from hyst_experiments.study.run import run_study
    from hyst_experiments.study.spec import load_study
    study = load_study(study_name)
    with tempfile.TemporaryDirectory(prefix="hyst_benchmark_study_") as tmp:
        t0 = time.monotonic()
        with dask_client(workers=processes) as client:
            outcome = run_study(study, Path(tmp) / "study", client, progress=False)
        wall = time.monotonic() - t0
    if outcome.failures:
        raise RuntimeError(f"{len(outcome.failures)} cases failed on the engine")
    return wall, outcome.rows


def measure(quick: bool = False, processes: int | None = None) -> list[dict[str, Any]]:
    """The engine's overhead as rows (``figure``, ``value``, ``unit``, ``target``,
    ``target_met``, ``note``) for ``docs/PERFORMANCE.md``."""
    from hyst_experiments.study.spec import load_study
    from hyst_experiments.study.table import same_rows
    name = "latm_matrix_quick" if quick else "latm_matrix"
    n = len(load_study(name).cases)
    processes = processes or os.cpu_count() or 1
    load0 = os.getloadavg()[0]
    direct_s, direct_rows = run_direct(name, n, processes)
    engine_s, engine_rows = run_engine(name, processes)
    load1 = os.getloadavg()[0]
    overhead = engine_s / direct_s - 1.0
    same = same_rows(engine_rows, direct_rows)
    note = (f"`{name}`: {n} cases, {processes} processes each way; direct {direct_s:.1f} s, "
            f"engine {engine_s:.1f} s; rows {'identical' if same else 'DIFFERENT'}; load "
            f"average {load0:.1f} -> {load1:.1f}")
    return [{"figure": "study engine overhead on the LATM matrix (Dask against direct calls)",
             "value": round(100 * overhead, 1), "unit": "%",
             "target": 100 * OVERHEAD_TARGET, "target_met": overhead <= OVERHEAD_TARGET and same,
             "note": note, "direct_s": direct_s, "engine_s": engine_s, "cases": n,
             "processes": processes, "rows_identical": same}]


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_benchmark_study``."""
    p = argparse.ArgumentParser(prog="hyst_benchmark_study", description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="the quick matrix (a smoke run)")
    p.add_argument("--processes", type=int, help="processes each way (default: one per core)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.add_argument("--child", metavar="STUDY", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        return _child(args.child)
    rows = measure(args.quick, args.processes)
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        for r in rows:
            print(f"{r['figure']}: {r['value']} {r['unit']} (target <= {r['target']:g}: "
                  f"{'met' if r['target_met'] else 'NOT met'}); {r['note']}")
    return 0 if all(r["target_met"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
