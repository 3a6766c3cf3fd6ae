"""Wall-clock mode: a fixed-rate loop paced by the monotonic clock, counters in the bag."""

from __future__ import annotations

import json
import subprocess

import pytest

from hyst_recorder.bag import read_channel_vectors, read_messages
from hyst_common import topics

pytestmark = pytest.mark.ros


def test_wallclock_run_paces_to_real_time_and_reports_its_counters(tmp_path):
    # 2 ms sampling: a rate this machine sustains with margin, so the test is
    # about the mode's behaviour, not about speed (that is `make bench`)
    sets = ["hyst_plant.sample_time_s=0.002", "hyst_controller.sample_time_s=0.002",
            "hyst_plant.duration_s=0.6",
            # the mode's behaviour, not the missed-command limit (test_lossless has that):
            # a loaded machine may miss more than the default 10 % here
            "hyst_plant.bench.max_missed_fraction=1.0"]
    proc = subprocess.run(
        ["hyst_experiment", "reluctance_force_tracking", "--clock", "wallclock",
         "--bags-dir", str(tmp_path), "--run-name", "run", "--json"]
        + [a for s in sets for a in ("--set", s)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["clock_mode"] == "wallclock" and summary["state"] == "finished"
    assert summary["steps"] == 300
    assert set(summary["counters"]) >= {"missed_commands", "overruns", "stale_commands"}
    # paced by the wall clock, not as fast as possible
    assert summary["loop_wall_s"] >= 0.9 * summary["sim_time_s"]
    bag = tmp_path / "run"
    assert len(read_channel_vectors(bag, topics.SENSORS)) == 300
    assert not list(read_messages(bag, [topics.CLOCK])), "no /clock in wall-clock mode"
