"""hyst_benchmark_study: the engine's overhead row (the quick matrix; the full one is make bench)."""

from __future__ import annotations

import pytest

from hyst_benchmarks import study_engine
from hyst_benchmarks.report import study_engine_lines
from hyst_experiments.study.spec import load_study


def test_the_slices_deal_every_case_once():
    parts = study_engine.deal(10, 4)
    assert parts == [[0, 4, 8], [1, 5, 9], [2, 6], [3, 7]]
    assert study_engine.deal(3, 8) == [[0], [1], [2]]


def test_cpu_between_counts_new_processes_from_their_start():
    assert study_engine.cpu_between({1: 2.0, 2: 5.0}, {1: 3.5, 3: 1.0}) == 2.5


def test_cpu_seconds_counts_this_process_and_only_the_given_processes():
    import os
    import subprocess
    import sys
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        assert set(study_engine.cpu_seconds()) == {os.getpid()}
        assert set(study_engine.cpu_seconds([other.pid])) == {os.getpid(), other.pid}
        assert other.pid in study_engine.child_pids()
    finally:
        other.kill()
        other.wait()


def test_the_sampler_charges_a_process_that_ended_and_its_replacement():
    """A worker that dies mid-block keeps its CPU time; the one started in its place counts."""
    import subprocess
    import sys
    import time
    burn = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.4: pass"
    workers: list[subprocess.Popen] = []
    sampler = study_engine.CpuSampler(lambda: [w.pid for w in workers if w.poll() is None],
                                      period_s=0.05)
    for _ in range(2):  # the first ends before the second (its replacement) starts
        workers.append(subprocess.Popen([sys.executable, "-c", burn]))
        workers[-1].wait()
        time.sleep(0.1)
    cpu = sampler.stop()
    # each burned 0.4 s (plus its start-up), the last sample before its end missing at most
    # a period of it: more than one of them alone (read at the stop only, neither counts)
    assert cpu >= 0.5


def test_environment_is_restored():
    import os
    os.environ.pop("HYST_TEST_ENV_A", None)
    os.environ["HYST_TEST_ENV_B"] = "b"
    with study_engine.environment({"HYST_TEST_ENV_A": 1, "HYST_TEST_ENV_B": "x"}):
        assert os.environ["HYST_TEST_ENV_A"] == "1" and os.environ["HYST_TEST_ENV_B"] == "x"
    assert "HYST_TEST_ENV_A" not in os.environ and os.environ.pop("HYST_TEST_ENV_B") == "b"


def _times(slices: list[float], start: float, stop: float, cpu: float) -> study_engine.PathTimes:
    return study_engine.PathTimes(start_wall=start, stop_wall=stop, slice_wall=slices,
                                  start_cpu=0.0, stop_cpu=0.0, slice_cpu=[cpu])


def test_the_row_sums_both_paths_with_their_start_and_stop_and_renders_side_by_side():
    direct = _times([100.0, 50.0], 0.0, 0.5, 290.0)
    engine = _times([104.0, 49.0], 1.5, 2.0, 300.0)
    row = study_engine.overhead_row("latm_matrix", 10, 2, direct, engine, True, (3.0, 4.5))
    assert row["direct_s"] == 150.5 and row["engine_s"] == 156.5
    assert row["value"] == round(100 * (156.5 / 150.5 - 1), 1) and row["target_met"]
    assert row["slice_overhead_pct"] == [4.0, -2.0] and row["cpu_overhead_pct"] == 3.4
    assert row["engine_start_stop_s"] == 3.5 and row["load_average"] == [3.0, 4.5]
    text = "\n".join(study_engine_lines([row]))
    assert "| direct | 150.5 | 0.5 | 290.0 |" in text and "| engine | 156.5 | 3.5 | 300.0 |" in text
    assert "+4.0, -2.0 %" in text and "load average 3.0 -> 4.5" in text and "met" in text
    assert not study_engine.overhead_row("latm_matrix", 10, 2, direct, engine, False,
                                         (3.0, 4.5))["target_met"]  # different rows


@pytest.mark.slow  # the quick matrix twice, about a minute on 2 cores
def test_the_overhead_row_compares_identical_rows():
    (row,) = study_engine.measure(quick=True, slices=4)
    assert row["rows_identical"] and row["cases"] == len(load_study("latm_matrix_quick").cases)
    assert row["slices"] == 4 and len(row["slice_overhead_pct"]) == 4 and row["processes"] >= 1
    assert row["direct_s"] > 0 and row["engine_s"] > 0
    assert row["direct_cpu_s"] > 0 and row["engine_cpu_s"] > 0
    assert row["value"] == round(100 * (row["engine_s"] / row["direct_s"] - 1), 1)
    assert row["target"] == 10.0
    # against the unrounded figures (the value is rounded to 0.1 %)
    assert row["target_met"] == (row["engine_s"] / row["direct_s"] - 1
                                 <= study_engine.OVERHEAD_TARGET and row["rows_identical"])


def test_a_pool_that_fails_to_start_leaves_no_cluster_open(monkeypatch):
    import contextlib
    import multiprocessing

    import distributed  # noqa: F401  (its settings in dask.config, as dask_client imports it)

    from hyst_experiments.study import engine
    closed = []

    class FakeClient:
        def run(self, fn):
            return {}

    @contextlib.contextmanager
    def fake_client(workers=None):
        try:
            yield FakeClient()
        finally:
            closed.append(workers)

    class NoPool:
        def Pool(self, processes):
            raise OSError("no processes")

    monkeypatch.setattr(engine, "dask_client", fake_client)
    monkeypatch.setattr(multiprocessing, "get_context", lambda method: NoPool())
    with pytest.raises(OSError, match="no processes"):
        study_engine.measure(quick=True, processes=2, slices=4)
    assert closed == [2]


def _failed_case() -> study_engine.CaseFailed:
    return study_engine.CaseFailed("directly", 3, "latm_bench", {"hyst_plant.seed": 2},
                                   "ValueError: bad")


def test_a_failed_case_is_one_line_naming_it_and_exit_1(monkeypatch, capsys):
    def fail(*args, **kw):
        raise _failed_case()

    monkeypatch.setattr(study_engine, "measure", fail)
    assert study_engine.main(["--quick"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['hyst_benchmark_study: case 3 (latm_bench, {"hyst_plant.seed": 2}) failed '
                   'directly: ValueError: bad']


def test_hyst_benchmark_keeps_the_other_figures_and_exits_1_when_a_case_failed(
        monkeypatch, tmp_path, capsys):
    from hyst_benchmarks import report
    monkeypatch.setattr(report, "run_all",
                        lambda quick, log: {"study_engine_failed": str(_failed_case())})
    monkeypatch.setattr(report, "render", lambda out, *a: "report\n")
    assert report.main(["--quick", "--output", str(tmp_path / "PERFORMANCE.md")]) == 1
    assert (tmp_path / "PERFORMANCE.md").read_text() == "report\n"
    assert "case 3 (latm_bench" in capsys.readouterr().err
