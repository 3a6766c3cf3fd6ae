"""One case of a study: run it (batch path or node graph) and make its row.

:func:`run_case` is what a Dask worker calls: it loads the case's scenario
(the same checks as every run), runs it on the batch path
(:func:`hyst_experiments.batch.run_batch`) or through the node graph
(:func:`run_graph`: ``hyst_experiment`` in composed mode, its bag kept in
the study's folder), and returns the row: the case's columns, its
parameters, labels and metrics. A row holds nothing that depends on where
or when it ran, so a seeded case gives the same row on any worker.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any

from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.scenarios import load_scenario
from hyst_experiments.study.metrics import CaseSignals, resolve_metrics
from hyst_experiments.study.spec import Case


def graph_command(scenario: str, overrides: list[str], bags_dir: Path, name: str,
                  extra_args: list[str] = ()) -> list[str]:
    """The command of a graph run: ``hyst_experiment`` composed, on the events
    executor, its bag ``bags_dir/name`` and its JSON summary on stdout."""
    return ["hyst_experiment", scenario, *[a for o in overrides for a in ("--set", o)],
            *extra_args, "--launch", "composed", "--executor", "events",
            "--bags-dir", str(bags_dir), "--run-name", name, "--json"]


def run_graph_command(cmd: list[str], log: Path) -> tuple[int, dict[str, Any] | None]:
    """Run a graph run's command (:func:`graph_command`); its exit code and JSON summary.

    The three nodes share one process with discovery off, so no other run on
    the machine reaches them (the runner reserves a domain for each run). The
    run's stderr goes to ``log`` (kept: the caller removes it when the run is
    clean); the summary is None when the run printed none. Lines before and
    after the summary (a node's) are left out.
    """
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as fh:
        proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=fh, text=True)
    start = proc.stdout.find("{\n")  # the summary, after any line a node printed
    start = start if start >= 0 else proc.stdout.find("{")
    try:
        summary = json.JSONDecoder().raw_decode(proc.stdout, start)[0] if start >= 0 else None
    except json.JSONDecodeError:
        summary = None
    return proc.returncode, summary if isinstance(summary, dict) else None


def run_graph(scenario: str, overrides: list[str], bags_dir: Path, name: str,
              extra_args: list[str] = ()) -> Path:
    """Run a scenario through the node graph (composed, lockstep) and return its bag.

    Raises
    ------
    RuntimeError
        When the run does not end ``finished``; names the command and the
        log kept beside the bag.
    """
    cmd = graph_command(scenario, overrides, bags_dir, name, extra_args)
    log = bags_dir / f"{name}.stderr.log"  # kept beside the bag when the run failed
    code, summary = run_graph_command(cmd, log)
    state = summary.get("state") if summary else None
    if code != 0 or state != "finished":
        why = (f"exited with {code}" if code != 0 else
               "no summary on stdout" if state is None else f"ended in state {state}")
        raise RuntimeError(f"{name}: {' '.join(cmd)} {why}; its stderr: {log}")
    log.unlink()
    return bags_dir / name


def run_case(case: Case, metrics: str, graph: bool = False,
             bags_dir: Path | None = None) -> dict[str, Any]:
    """Run one case and return its row.

    Parameters
    ----------
    case : Case
        The case (its scenario and values).
    metrics : str
        Metric set name or ``module:function``.
    graph : bool, optional
        Through the node graph, its bag in ``bags_dir/<case_id>``.
    bags_dir : Path, optional
        Folder of the bags of graph runs (a graph run whose finished bag is
        there already is analysed, not rerun; an unfinished one is renamed
        ``<case_id>.incompleteN`` and the case runs again).
    """
    fn = resolve_metrics(metrics)
    scenario = load_scenario(case.scenario, case.overrides)
    if graph:
        if bags_dir is None:
            raise ValueError("a graph case needs a bags folder")
        bag = bags_dir / case.case_id
        if not (bag / "metadata.yaml").exists():
            if bag.exists():  # the bag of a run cut short (a killed worker): kept aside
                n = 1
                while bag.with_name(f"{bag.name}.incomplete{n}").exists():
                    n += 1
                bag.rename(bag.with_name(f"{bag.name}.incomplete{n}"))
            run_graph(case.scenario, case.overrides, bags_dir, case.case_id)
        signals = CaseSignals(bag=bag)
    else:
        sim, controller, n = scenario_cores(scenario)
        rec = run_batch(sim, controller, n, truth=getattr(fn, "uses_truth", True))
        signals = CaseSignals.from_record(rec)
    row: dict[str, Any] = {"case_id": case.case_id, "case_index": case.index,
                           "part": case.part, "scenario": case.scenario,
                           **case.values, **case.labels}
    for k, v in fn(signals, scenario).items():
        row.setdefault(k, v)
    return row


__all__ = ["graph_command", "run_case", "run_graph", "run_graph_command"]
