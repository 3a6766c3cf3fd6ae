"""Run a study: its cases on the engine, into its table, resumable.

:func:`run_study` skips the cases the study's table already holds,
submits the others (:func:`hyst_experiments.study.engine.map_tasks`),
keeps each row the moment its case ends, reports a failed case with its
parameters and traceback (to stderr and ``failures.jsonl``) and goes on,
and writes ``table.parquet`` and ``table.csv`` at the end, also after
Ctrl-C: a re-run picks up where it stopped.
"""

from __future__ import annotations

import json
import sys
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hyst_experiments.study.cases import run_case
from hyst_experiments.study.engine import TaskFailure, map_tasks
from hyst_experiments.study.spec import Study
from hyst_experiments.study.table import StudyTable

FAILURES = "failures.jsonl"


@dataclass
class StudyOutcome:
    """What a run of a study did.

    Attributes
    ----------
    rows : list of dict
        The table, a row per finished case in the study's order.
    ran, skipped : int
        Cases run now, cases the table held already.
    failures : list of dict
        ``{case_index, case_id, scenario, values, error, traceback}`` of each failed case.
    wall_s : float
        Wall time of the cases run now.
    """

    rows: list[dict[str, Any]]
    ran: int
    skipped: int
    failures: list[dict[str, Any]] = field(default_factory=list)
    wall_s: float = 0.0


def run_study(study: Study, out: Path, client: Any, progress: bool = True) -> StudyOutcome:
    """Run a study's missing cases on ``client`` (a Dask client); its table into ``out``."""
    out = Path(out)
    with StudyTable(out) as table:
        todo = [c for c in study.cases if c.case_id not in table]
        skipped = len(study.cases) - len(todo)
        if skipped and progress:
            print(f"hyst_study: {study.name}: {skipped} of {len(study.cases)} cases in "
                  f"{out} already; running {len(todo)}", file=sys.stderr)
        failures: list[dict[str, Any]] = []

        def failed(f: TaskFailure) -> None:
            case = todo[f.index]
            record = {"case_index": case.index, "case_id": case.case_id,
                      "scenario": case.scenario, "values": dict(case.values),
                      "error": f.error, "traceback": f.traceback}
            failures.append(record)
            with open(out / FAILURES, "a") as fh:
                fh.write(json.dumps(record) + "\n")
            print(f"hyst_study: case {case.index} failed ({case.scenario}, "
                  f"{json.dumps(dict(case.values))}): {f.error}\n"
                  + textwrap.indent(f.traceback.rstrip(), "    "), file=sys.stderr)

        t0 = time.monotonic()
        try:
            map_tasks(client, run_case, todo, label=f"hyst_study {study.name}",
                      key_prefix=f"study-{study.name}",
                      on_result=lambda j, row: table.append(row), on_failure=failed,
                      note=lambda j, row: f"case {todo[j].index}", progress=progress,
                      args=(study.metrics, study.graph, out / "bags"))
        finally:
            rows = table.write(c.case_id for c in study.cases)
        return StudyOutcome(rows=rows, ran=len(todo) - len(failures), skipped=skipped,
                            failures=failures, wall_s=time.monotonic() - t0)


__all__ = ["FAILURES", "StudyOutcome", "run_study"]
