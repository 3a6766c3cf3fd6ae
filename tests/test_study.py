"""Studies (issue 19): the study file's checks, and the engine on a real Dask cluster.

The cluster tests start a ``dask scheduler`` and two ``dask worker`` processes
on localhost (free ports, each in a process group of its own, killed at the
end) and run the quick LATM matrix on them: the rows equal, bit for bit,
those of the same cases called in this process; a worker killed in the
middle of a study leaves a complete, identical table (Dask runs its cases
again on the other worker), and a study resumed from a partial table runs
only the missing cases.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from hyst_experiments.study.cases import run_case
from hyst_experiments.study.cli import main as hyst_study
from hyst_experiments.study.spec import load_study, parse_study
from hyst_experiments.study.table import JOURNAL, PARQUET, read_rows, same_rows, to_arrow

QUICK = "latm_matrix_quick"


def _write(tmp_path: Path, doc: dict, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


SHORT_SINE = {"hyst_plant.duration_s": 0.05}


@pytest.mark.parametrize("part, key", [
    ({"scenario": "latm_sine", "grid": {"hyst_plant.backlash.widht_a": [0.01]}},
     "study.grid.hyst_plant.backlash.widht_a[0]"),
    ({"scenario": "latm_sine", "grid": {"hyst_plant.backlash.width_a": [0.01, 7.0]}},
     "study.grid.hyst_plant.backlash.width_a[1]"),
    ({"scenario": "latm_sine", "grid": {}}, "study.grid"),
    ({"scenario": "latm_sine", "grid": {"hyst_plant.backlash.width_a": []}},
     "study.grid.hyst_plant.backlash.width_a"),
    ({"scenario": "latm_sine", "samples": {"count": 3, "ranges": {
        "hyst_plant.backlash.width_a": {"low": 0.0, "high": 9.0}}}},
     "study.samples.ranges.hyst_plant.backlash.width_a (high end 9.0)"),
    ({"scenario": "latm_sine", "samples": {"count": 3, "ranges": {
        "hyst_plant.mechanics.nothing": {"relative": 0.2}}}},
     "study.samples.ranges.hyst_plant.mechanics.nothing"),
    ({"scenario": "latm_sine", "grid": {"hyst_plant.seed": [1]}, "repeat": 2}, "repeat"),
    ({"scenario": "no_such_scenario", "grid": {"hyst_plant.seed": [1]}}, "study.scenario"),
    ({"scenario": "latm_sine", "samples": {"count": True, "ranges": {
        "hyst_plant.backlash.width_a": {"low": 0.0, "high": 0.01}}}}, "study.samples.count"),
    ({"scenario": "latm_sine", "samples": {"count": 2, "seed": -1, "ranges": {
        "hyst_plant.backlash.width_a": {"low": 0.0, "high": 0.01}}}}, "study.samples.seed"),
    ({"scenario": "latm_sine", "samples": {"count": 2, "ranges": {
        "hyst_plant.backlash.width_a": {"relative": 1.0}}}},
     "study.samples.ranges.hyst_plant.backlash.width_a.relative"),
    ({"scenario": "latm_sine", "samples": {"count": 2, "cnt": 1, "ranges": {
        "hyst_plant.backlash.width_a": {"low": 0.0, "high": 0.01}}}}, "study.samples.cnt"),
    ({"parts": [{"scenario": "latm_sine", "grid": {"hyst_plant.seed": [1]}, "sed": 1}]},
     "parts[0].sed"),
])
def test_a_bad_study_fails_before_any_case_runs_naming_the_key(tmp_path, capsys, part, key):
    path = _write(tmp_path, {"metrics": "latm_tracking", **part})
    out = tmp_path / "out"
    assert hyst_study([str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path}: {key}:" in err, err
    assert not out.exists()  # nothing ran, nothing written


def test_a_bad_metric_set_and_a_bad_file_fail_with_one_line(tmp_path, capsys):
    path = _write(tmp_path, {"metrics": "nonsense", "scenario": "latm_sine",
                             "grid": {"hyst_plant.seed": [1]}})
    assert hyst_study([str(path), "--check"]) == 2
    assert "metrics: no metric set 'nonsense'" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("parts: [\n")
    assert hyst_study([str(bad)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_grid_zipped_axes_seeds_and_seeded_samples(tmp_path):
    doc = {"metrics": "latm_tracking", "parts": [{
        "scenario": "latm_sine", "set": SHORT_SINE, "labels": {"kind": "a"},
        "grid": {"hyst_controller.feedforward": ["ja", "nn"],
                 "hyst_controller.reference.frequency_hz, hyst_plant.duration_s":
                     [[1.0, 0.05], [2.0, 0.04]]},
        "samples": {"count": 3, "seed": 5, "seed_parameter": "hyst_plant.seed",
                    "ranges": {"hyst_plant.backlash.width_a": {"low": 0.0, "high": 0.06},
                               "hyst_plant.amplifier.transconductance_a_per_v":
                                   {"relative": 0.2}}},
        "seeds": {"parameter": "hyst_controller.pi.kp_factor", "values": [1.0, 1.5]}}]}
    study = parse_study(doc, tmp_path / "s.yaml")
    assert len(study.cases) == 2 * 2 * 3 * 2
    assert [c.index for c in study.cases] == list(range(24))
    widths = [c.values["hyst_plant.backlash.width_a"] for c in study.cases]
    assert all(0.0 <= w <= 0.06 for w in widths) and len(set(widths)) == 3
    gains = {c.values["hyst_plant.amplifier.transconductance_a_per_v"] for c in study.cases}
    assert all(0.04 <= g <= 0.06 for g in gains)
    assert {c.values["hyst_plant.seed"] for c in study.cases} == {0, 1, 2}
    # sample i draws from (seed, i): a study of more samples starts with the same ones
    doc["parts"][0]["samples"]["count"] = 4
    more = parse_study(doc, tmp_path / "s.yaml")
    assert {c.case_id for c in study.cases} < {c.case_id for c in more.cases}
    assert study.cases[0].labels == {"kind": "a"}


def test_a_case_gives_the_same_row_twice_and_a_table_round_trips_exactly(tmp_path):
    study = parse_study({"metrics": "latm_tracking", "scenario": "latm_sine",
                         "set": SHORT_SINE, "grid": {"hyst_plant.backlash.width_a": [0.0137]}},
                        tmp_path / "s.yaml")
    a = run_case(study.cases[0], study.metrics)
    assert a == run_case(study.cases[0], study.metrics)
    import pyarrow.parquet as pq
    pq.write_table(to_arrow([a]), tmp_path / "t.parquet")
    assert same_rows(read_rows(tmp_path / "t.parquet"), [a])
    assert a["hyst_plant.backlash.width_a"] == 0.0137 and a["dispersion_ma"] == 13.7


def test_a_failing_case_is_reported_and_the_study_goes_on(tmp_path, capsys):
    doc = {"metrics": "tracking", "parts": [
        {"scenario": "latm_sine", "set": SHORT_SINE, "grid": {"hyst_plant.seed": [1, 2]}},
        {"scenario": "latm_sine", "set": {**SHORT_SINE, "hyst_experiment.tracking_output":
                                          "/bench/sensors:no_such_channel"},
         "grid": {"hyst_plant.seed": [3]}}]}
    path = _write(tmp_path, doc)
    out = tmp_path / "out"
    assert hyst_study([str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "case 2 failed (latm_sine, " in err and "no_such_channel" in err
    assert "Traceback" not in err and "metrics.py" in err  # the worker's frames, indented
    rows = read_rows(out / PARQUET)
    assert [r["hyst_plant.seed"] for r in rows] == [1, 2]
    (failure,) = [json.loads(line) for line in (out / "failures.jsonl").read_text().splitlines()]
    assert failure["case_index"] == 2 and failure["values"]["hyst_plant.seed"] == 3


# --- a real cluster on localhost ------------------------------------------------------------

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(cmd: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


def _profiled_and_settings(dask_worker):
    import dask
    from hyst_experiments.study.engine import LOCAL_CLUSTER_CONFIG
    return ("profile" in dask_worker.periodic_callbacks,
            {k: dask.config.get(k) for k in LOCAL_CLUSTER_CONFIG})


def test_the_local_cluster_runs_with_its_rarer_book_keeping():
    from hyst_experiments.study.engine import LOCAL_CLUSTER_CONFIG, dask_client
    with dask_client(workers=1) as client:
        (outcome,) = client.run(_profiled_and_settings).values()
    assert outcome == (False, LOCAL_CLUSTER_CONFIG)  # no profiler sampling every 10 ms


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """``tcp://127.0.0.1:PORT``, a scheduler and two single-threaded workers."""
    from distributed import Client
    logs = tmp_path_factory.mktemp("dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _start(["dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                        "--no-dashboard"], logs / "scheduler.log")
    workers = [_start(["dask", "worker", address, "--nworkers", "1", "--nthreads", "1",
                       "--no-dashboard", "--name", f"w{i}", "--host", "127.0.0.1",
                       "--local-directory", str(logs / f"w{i}")], logs / f"worker{i}.log")
               for i in range(2)]
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout="5s") as c:
                    c.wait_for_workers(2, timeout=60)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        yield {"address": address, "workers": workers}
    finally:
        for p in workers + [scheduler]:
            _kill(p)


@pytest.fixture(scope="module")
def in_process_rows():
    """The quick matrix's rows, each case called in this process (no Dask)."""
    study = load_study(QUICK)
    return [run_case(c, study.metrics) for c in study.cases]


def test_quick_matrix_on_a_cluster_equals_the_in_process_run(cluster, in_process_rows,
                                                              tmp_path):
    out = tmp_path / "out"
    assert hyst_study([QUICK, "--out", str(out), "--scheduler", cluster["address"],
                       "--quiet"]) == 0
    rows = read_rows(out / PARQUET)
    assert len(rows) == 48
    assert same_rows([{k: v for k, v in r.items() if v is not None} for r in rows],
                     [{k: v for k, v in r.items()} for r in in_process_rows])


def test_a_worker_killed_mid_study_leaves_a_complete_identical_table(cluster,
                                                                      in_process_rows,
                                                                      tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    # resumed: the journal of an interrupted run already holds four cases
    (out / JOURNAL).write_text("".join(json.dumps(r) + "\n" for r in in_process_rows[:4])
                               + '{"case_id": "torn')
    env = {**os.environ, "DASK_SCHEDULER_ADDRESS": cluster["address"]}
    proc = subprocess.Popen(["hyst_study", QUICK, "--out", str(out), "--quiet"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while len((out / JOURNAL).read_text().splitlines()) < 4 + 3:
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.1)
        _kill(cluster["workers"][0])  # with its cases in flight
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "44 cases run" in err and "4 from before" in err
    rows = read_rows(out / PARQUET)
    assert same_rows([{k: v for k, v in r.items() if v is not None} for r in rows],
                     in_process_rows)


@pytest.mark.parametrize("quick", [True, False])
def test_the_shipped_latm_matrix_is_the_matrix_of_hyst_results(quick):
    """Every case of the study file sets what ``case_overrides`` of its matrix case sets."""
    from hyst_experiments.scenarios import parse_override
    from hyst_results.latm import case_overrides, matrix, matrix_study, study_case
    study = matrix_study(quick)
    cases, timing = matrix(quick)
    assert len(study.cases) == len(cases) == (48 if quick else 516)
    for c in study.cases:
        scenario, sets = case_overrides(study_case(c), timing)
        assert scenario == c.scenario
        expected = {f"{s}.{n}": v for s, n, v in map(parse_override, sets)}
        assert {k: c.values[k] for k in expected} == expected


def test_the_pso_evaluates_its_particles_as_tasks_with_the_same_result():
    """fit_ja_inverse on the engine (one worker) = the same PSO evaluated in this process."""
    import numpy as np

    from hyst_controller_node.core.ja_inverse import JA_MODEL_KEYS
    from hyst_identification.ja_fit import fit_ja_inverse, particles_loss
    from hyst_identification.pso import pso_minimise
    t = np.linspace(0.0, 1.0, 400)
    angle = 0.2 * np.sin(2 * np.pi * t)
    data = {"angle": angle, "current": 0.3 * np.sin(2 * np.pi * t + 0.2),
            "run_dispersion_a": np.array([0.025]), "run_frequency_hz": np.array([1.0]),
            "run_start": np.array([0])}
    fit = fit_ja_inverse(data, decimate=4, particles=4, iterations=2, workers=1,
                         verbose=False)
    local = {"angle": angle[::4], "current": data["current"][::4], "max_step": 1e-3}
    alone = pso_minimise(lambda x: particles_loss(x, local),
                         len(JA_MODEL_KEYS), particles=4, iterations=2, seed=0)
    assert fit.loss_a == alone.loss and np.array_equal(fit.pso.x, alone.x)


@pytest.mark.slow  # a node-graph run (tests/integration hold graph = batch for the default run)
def test_a_graph_study_records_a_bag_per_case_with_the_batch_paths_rows(tmp_path):
    """``graph: true``: each case through the node graph, its bag kept; the same rows."""
    part = {"metrics": "latm_tracking", "scenario": "latm_sine",
            "set": {"hyst_plant.duration_s": 0.03}, "grid": {"hyst_plant.seed": [4]}}
    graph = _write(tmp_path, {**part, "graph": True}, "graph.yaml")
    out = tmp_path / "out"
    assert hyst_study([str(graph), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    (row,) = read_rows(out / PARQUET)
    assert (out / "bags" / row["case_id"] / "metadata.yaml").exists()
    batch = parse_study(part, tmp_path / "batch.yaml")
    assert same_rows([{k: v for k, v in row.items() if v is not None}],
                     [run_case(batch.cases[0], batch.metrics)])


def test_the_graph_summary_is_read_with_lines_before_and_after_it(tmp_path):
    import sys

    from hyst_experiments.study.cases import run_graph_command
    script = ("import json; print('a node line {x}'); "
              "print(json.dumps({'state': 'finished', 'n': [1, 2]}, indent=2)); "
              "print('a line after the summary')")
    code, summary = run_graph_command([sys.executable, "-c", script], tmp_path / "run.log")
    assert code == 0 and summary == {"state": "finished", "n": [1, 2]}
    code, summary = run_graph_command([sys.executable, "-c", "print('no summary')"],
                                      tmp_path / "run.log")
    assert summary is None
