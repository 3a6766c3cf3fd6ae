"""The nodes publish their loop timing on /diagnostics; the summary shows it."""

from __future__ import annotations

import json
import subprocess

import pytest

from hyst_recorder.bag.reader import final_statuses

pytestmark = pytest.mark.ros


def test_wallclock_run_publishes_period_jitter_and_execution_time(tmp_path):
    sets = ["hyst_plant.sample_time_s=0.002", "hyst_controller.sample_time_s=0.002",
            "hyst_plant.duration_s=0.4",
            # the mode's behaviour, not the missed-command limit (test_lossless has that):
            # a loaded machine may miss more than the default 10 % here
            "hyst_plant.bench.max_missed_fraction=1.0"]
    proc = subprocess.run(
        ["hyst_experiment", "reluctance_force_tracking", "--clock", "wallclock",
         "--bags-dir", str(tmp_path), "--run-name", "run", "--json"]
        + [a for s in sets for a in ("--set", s)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    plant = final_statuses(tmp_path / "run")["hyst_plant"]
    ticks = int(plant["ticks"])
    assert 150 <= ticks <= 200  # one per sample after the first
    v = {k: float(plant[k]) for k in ("period_mean_s", "period_min_s", "period_max_s",
                                       "jitter_p50_s", "jitter_p99_s", "jitter_max_s",
                                       "exec_min_s", "exec_mean_s", "exec_max_s")}
    # paced: never faster than the sample time; the ticks span the loop's wall time
    # (longer than ticks x 2 ms when a loaded machine made the loop skip ticks)
    assert v["period_mean_s"] >= 0.0019
    assert v["period_mean_s"] * (ticks - 1) <= summary["loop_wall_s"]
    assert v["period_min_s"] <= v["period_mean_s"] <= v["period_max_s"]
    assert 0.0 <= v["jitter_p50_s"] <= v["jitter_p99_s"] <= v["jitter_max_s"]
    assert 0.0 < v["exec_min_s"] <= v["exec_mean_s"] <= v["exec_max_s"]
    # the summary carries the same figures, and the controller's step time
    assert summary["timing"]["plant"]["exec_max_s"] == v["exec_max_s"]
    c = summary["timing"]["controller"]
    assert 0.0 < c["exec_min_s"] <= c["exec_mean_s"] <= c["exec_max_s"]
    # the plant's loop thread and the controller's sample thread say how they were
    # scheduled (SCHED_FIFO where permitted, else the normal scheduler and why)
    ctrl = final_statuses(tmp_path / "run")["hyst_controller"]
    for status in (plant, ctrl):
        assert status["scheduling"].startswith(("SCHED_FIFO 80", "SCHED_OTHER ("))


def test_lockstep_run_reports_the_controller_step_time(tmp_path):
    proc = subprocess.run(
        ["hyst_experiment", "reluctance_force_tracking", "--bags-dir", str(tmp_path),
         "--run-name", "run", "--set", "hyst_plant.duration_s=0.1"],
        capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "controller step   min" in proc.stdout
    assert "loop period" not in proc.stdout  # the plant's tick timing is wall-clock only
