"""LATM closed loop: the node graph equals the batch path; ``hyst_sweep`` end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hyst_experiments import runner as experiment
from hyst_experiments.analysis.latm_control import metrics, plots
from hyst_recorder.bag import read_channel_vectors
from hyst_experiments.batch import run_batch, scenario_cores
from hyst_results import latm as sweep
from hyst_results import latm_sweep
from hyst_experiments.scenarios import load_scenario
from hyst_common import topics

pytestmark = pytest.mark.ros


def _graph_equals_batch(tmp_path, capsys, scenario: str, overrides: list[str]) -> dict:
    args = [scenario, "--launch", "composed", "--executor", "events", "--bags-dir",
            str(tmp_path), "--run-name", "run", "--json"] \
        + [a for o in overrides for a in ("--set", o)]
    assert experiment.main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["state"] == "finished"
    sim, controller, n = scenario_cores(load_scenario(scenario, overrides))
    direct = run_batch(sim, controller, n)
    for topic, values, names in [
            (topics.SENSORS, direct.sensors, direct.sensor_channels),
            (topics.TRUTH, direct.truth, direct.truth_channels),
            (topics.COMMAND, direct.commands, direct.command_channels),
            (topics.INTERNALS, direct.internals, direct.internal_channels)]:
        recorded = read_channel_vectors(tmp_path / "run", topic)
        assert recorded.names == names, topic
        np.testing.assert_array_equal(recorded.t_ns, direct.t_ns, err_msg=topic)
        np.testing.assert_array_equal(recorded.values.view(np.int64), values.view(np.int64),
                                      err_msg=topic)
    assert len(direct.t_ns) == n == summary["steps"]
    return metrics(tmp_path / "run")


@pytest.mark.parametrize("feedforward", ["ja", "nn"])
def test_nominal_sine_graph_equals_batch_path(tmp_path, capsys, feedforward):
    """25 mA, 1 Hz, first 0.5 s of the nominal case (the whole 8 s run: the slow test)."""
    m = _graph_equals_batch(tmp_path, capsys, "latm_sine", [
        f"hyst_controller.feedforward={feedforward}", "hyst_plant.duration_s=0.5"])
    assert not m["unstable"] and m["tracking_error_rad"] < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("feedforward", ["ja", "nn"])
def test_whole_nominal_sine_graph_equals_batch_path(tmp_path, capsys, feedforward):
    case = sweep.Case("sine", feedforward, 25.0, 1.0)
    scenario, sets = sweep.case_overrides(case, sweep.Timing())
    m = _graph_equals_batch(tmp_path, capsys, scenario, sets)
    assert m == {k: v for k, v in sweep.case_metrics(case).items() if k in m}


def test_steps_scenario_through_the_graph(tmp_path, capsys):
    m = _graph_equals_batch(tmp_path, capsys, "latm_steps", [
        "hyst_controller.reference.hold_s=0.1", "hyst_plant.duration_s=1.01"])
    assert m["steps"] == 10 and m["steps_not_risen"] == 0 and not m["unstable"]
    (png,) = plots(tmp_path / "run", tmp_path / "plots")
    assert png.stat().st_size > 10000


def test_quick_sweep_and_its_report(tmp_path):
    out, docs = tmp_path / "sweep", tmp_path / "docs"
    assert latm_sweep.main(["--quick", "--out", str(out), "--report", str(docs)]) == 0
    results = json.loads((out / "results.json").read_text())
    cases, _ = sweep.matrix(quick=True)
    # 24 of the matrix, 24 more for the cross-class table (PI alone on the Preisach truth,
    # the three compensators on the JA truth: 6 sines each)
    assert len(results["cases"]) == len(cases) == 48
    assert sum(c["cross"] for c in results["cases"]) == 24
    assert {c["truth"] for c in results["cases"]} == {"preisach", "ja"}
    for c in results["cases"]:
        assert c["fault"] is None
        key = "tracking_error_rad" if c["test"] == "sine" else "rise_time_s"
        assert np.isfinite(c[key]) and c[key] > 0.0
    text = (docs / "latm.md").read_text()
    assert "reduced (`--quick`) matrix" in text and "Held-out plants" in text
    table = text[text.index("## Cross-class table"):]
    assert table.count("runs) *(own class)*") == 1 and "PI alone" in table
    for png in ("latm_sine_error.png", "latm_step_improvement.png", "latm_linearisation.png"):
        assert (docs / png).stat().st_size > 10000
    # a case of the sweep equals the same case run alone (the pool changes nothing)
    alone = sweep.case_metrics(sweep.Case(**{k: results["cases"][0][k] for k in (
        "test", "feedforward", "dispersion_ma", "frequency_hz", "kp_factor", "held_out")}),
        sweep.Timing(results["step_hold_s"], results["sine_periods_per_hz"]))
    assert alone == results["cases"][0]


@pytest.mark.slow
def test_full_sweep(tmp_path):
    out = tmp_path / "sweep"
    assert latm_sweep.main(["--out", str(out), "--report", str(tmp_path / "docs")]) == 0
    results = json.loads((out / "results.json").read_text())
    assert len(results["cases"]) == len(sweep.matrix(quick=False)[0])
