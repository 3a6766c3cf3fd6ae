"""Invalid scenarios and parameters fail at start, name what is wrong, write nothing."""

from __future__ import annotations

import subprocess

import pytest

pytestmark = pytest.mark.ros


def _experiment(tmp_path, *args):
    return subprocess.run(["hyst_experiment", *args, "--bags-dir", str(tmp_path / "bags")],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("override, words", [
    ("hyst_plant.amplifier.bandwidth_hz=-1", ["amplifier.bandwidth_hz", "[1, 1e+06] Hz"]),
    ("hyst_controller.pid.kp=fast", ["pid.kp", "float"]),
    ("hyst_plant.bandwidth=3", ["unknown parameter", "bandwidth"]),
    ("hyst_controller.reference.times_s=[0.0, 1.0]", ["unknown parameter"]),
    ("hyst_nobody.x=1", ["unknown section", "hyst_nobody"]),
])
def test_experiment_rejects_bad_parameters_before_starting(tmp_path, override, words):
    proc = _experiment(tmp_path, "reluctance_stage_move", "--set", override)
    assert proc.returncode == 2, proc.stderr
    for w in words:
        assert w in proc.stderr
    assert not list((tmp_path / "bags").glob("*")), "nothing may be written"


def test_experiment_rejects_malformed_yaml(tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text("hyst_plant:\n  ros__parameters: [1, 2\n")
    proc = _experiment(tmp_path, str(bad))
    assert proc.returncode == 2 and "not valid YAML" in proc.stderr


def test_unknown_scenario_lists_the_known_ones(tmp_path):
    proc = _experiment(tmp_path, "no_such_scenario")
    assert proc.returncode == 2 and "reluctance_stage_move" in proc.stderr


def test_node_rejects_out_of_range_parameter_at_start():
    proc = subprocess.run(["plant_node", "--ros-args", "-p", "amplifier.bandwidth_hz:=-5.0"],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert "amplifier.bandwidth_hz" in proc.stderr and "[1, 1e+06] Hz" in proc.stderr
