"""``hyst_study STUDY.yaml``: run a study and write its table and plots.

The study file (:mod:`hyst_experiments.study.spec`) is checked whole before
any case runs. The cases run on Dask distributed
(:mod:`hyst_experiments.study.engine`): a local cluster of one worker per
core, or the cluster at ``--scheduler`` / ``$DASK_SCHEDULER_ADDRESS``. Into
``--out`` (default ``bags/studies/<study>``): ``table.parquet`` and
``table.csv`` (a row per case: its parameters, labels and metrics),
``rows.jsonl`` (the journal a re-run resumes from), ``failures.jsonl``,
the plots the study asks for (``plots/``) and, for ``graph: true``, the
bags (``bags/<case_id>``).

Exit codes: 0 every case has its row; 1 some cases failed (each reported
with its parameters and traceback; a re-run retries them); 2 a bad study
file or option (one line naming the key; nothing ran); 130 interrupted
(the finished cases are kept: a re-run resumes).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hyst_common.console import console_main
from hyst_common.params import ParameterError
from hyst_experiments.scenarios import bags_root
from hyst_experiments.study.engine import add_scheduler_argument, dask_client
from hyst_experiments.study.plots import study_plots
from hyst_experiments.study.run import run_study
from hyst_experiments.study.spec import load_study
from hyst_experiments.study.table import StudyBusy


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_study", description=__doc__.split("\n\n")[0],
                                epilog="exit codes: 0 done, 1 some cases failed, "
                                       "2 bad study or option, 130 interrupted")
    p.add_argument("study", type=Path, help="the study file (YAML)")
    p.add_argument("--out", type=Path, help="the study's folder (default bags/studies/<study>)")
    add_scheduler_argument(p)
    p.add_argument("--check", action="store_true",
                   help="check the study and print its case count; run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_study``."""
    args = build_parser().parse_args(argv)
    try:
        study = load_study(args.study)
    except (ParameterError, FileNotFoundError) as e:
        print(f"hyst_study: {e}", file=sys.stderr)
        return 2
    if args.check:
        print(f"{study.name}: {len(study.cases)} cases, parameters "
              f"{', '.join(study.parameters)}; metrics {study.metrics}"
              f"{' (node graph)' if study.graph else ''}")
        return 0
    out = (args.out or bags_root() / "studies" / study.name).resolve()
    try:
        with dask_client(args.scheduler, args.workers) as client:
            outcome = run_study(study, out, client, progress=not args.quiet)
    except StudyBusy as e:
        print(f"hyst_study: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hyst_study: interrupted; the finished cases are in {out} (run again to "
              "resume)", file=sys.stderr)
        return 130
    for path in study_plots(outcome.rows, study.plots, out / "plots", study.name):
        print(f"hyst_study: plot {path}", file=sys.stderr)
    print(f"hyst_study: {study.name}: {outcome.ran} cases run in {outcome.wall_s:.1f} s, "
          f"{outcome.skipped} from before, {len(outcome.failures)} failed; "
          f"{len(outcome.rows)} rows -> {out / 'table.parquet'}", file=sys.stderr)
    return 1 if outcome.failures else 0


if __name__ == "__main__":
    sys.exit(main())
