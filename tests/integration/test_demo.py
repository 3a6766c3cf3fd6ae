"""``hyst_demo`` (``make demo``): the stage move without and with the MNN, from its bags."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from hyst_experiments import demo
from hyst_experiments.analysis.reluctance import stage_signals
from hyst_recorder.bag import read_channel_vectors
from hyst_common import topics

pytestmark = pytest.mark.ros

#: A shorter run: the move ends at 0.1 s, so 50 ms of the stop segment remain.
SHORT = ["--set", "hyst_plant.duration_s=0.15"]


def _demo(bags, *args):
    return subprocess.run(["hyst_demo", "--bags-dir", str(bags), *args],
                          capture_output=True, text=True, timeout=240)


def test_demo_runs_both_cases_and_compares_them_from_the_bags(tmp_path):
    proc = _demo(tmp_path, "--json", *SHORT)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["exit_codes"] == {"without MNN": 0, "with MNN": 0}
    none, mnn = out["runs"]["without MNN"], out["runs"]["with MNN"]
    bags = sorted(p for p in tmp_path.iterdir() if p.is_dir())
    assert [p.name.rsplit("_", 1)[1] for p in bags] == ["mnn", "none"]
    for figures in (none, mnn):
        assert figures["state"] == "finished" and figures["steps"] == 300
        s = stage_signals(Path(figures["bag"]))
        assert figures["max_abs_error_m"] == np.abs(s["error"]).max()
        ref = read_channel_vectors(figures["bag"], topics.INTERNALS).column("ref_position")
        assert ref.size == 300
    # the bench's point: the compensator cuts the error by an order of magnitude
    assert none["max_abs_error_m"] / mnn["max_abs_error_m"] > 5
    assert none["rms_error_m"] / mnn["rms_error_m"] > 5
    figure = Path(out["figure"])
    assert figure.parent == tmp_path and figure.read_bytes()[:4] == b"\x89PNG"


def test_demo_table_and_its_ratios():
    row = {"state": "finished", "fault": "", "steps": 800, "commands": 800,
           **{r.key: 2e-6 for r in demo.ROWS}}
    other = {**row, "max_abs_error_m": 1e-6, "stop_settling_after_segment_start_s": None}
    lines = demo.side_by_side([row, other], ["without MNN", "with MNN"]).splitlines()
    assert lines[0].split() == ["without", "MNN", "with", "MNN", "ratio"]
    by_label = {line[:36].strip(): line[36:].split() for line in lines[1:]}
    assert by_label["max |error| [um]"] == ["2.000", "1.000", "2.0"]
    assert by_label["RMS error [um]"] == ["2.000", "2.000", "1.0"]
    assert by_label["settled to 1 um after the move [ms]"] == ["0.0", "not", "settled", "-"]
    assert demo.ratio(1.0, 0.0) is None and demo.ratio(None, 1.0) is None


def test_demo_stops_after_an_invalid_parameter_with_the_runners_code(tmp_path):
    proc = _demo(tmp_path, "--set", "hyst_controller.pid.kp=-5")
    assert proc.returncode == 2
    assert "without MNN  no bag (exit code 2" in proc.stdout
    assert "pid.kp" in proc.stdout and "with MNN" not in proc.stdout
    assert not list(tmp_path.iterdir())
