"""``hyst_characterise`` through the node graph (shortened): bags, samples, data set.

The default command runs 5 amplitudes x 5 periods at 11 dispersions; here two
dispersions, two amplitudes and one period each keep the test short. The
bags are read back, the graph's samples are compared with the batch loop bit
for bit, and the exported data set is checked against its documented format.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from hyst_experiments.analysis.latm import metrics
from hyst_recorder.bag import read_channel_vectors
from hyst_experiments.batch import run_batch, scenario_cores
from hyst_identification.dataset import load_dataset
from hyst_experiments.scenarios import load_scenario
from hyst_common import topics

pytestmark = pytest.mark.ros

SETS = ["hyst_controller.amplitudes_a=[0.25,0.5]", "hyst_controller.periods_per_amplitude=1"]
SAMPLES_PER_AMPLITUDE = 10000  # one 1 Hz period at 0.1 ms


@pytest.fixture(scope="module")
def characterised(tmp_path_factory):
    bags = tmp_path_factory.mktemp("bags")
    cmd = ["hyst_characterise", "--bags-dir", str(bags), "--name", "short", "--workers", "2",
           "--dispersions-ma", "0", "50"] + [a for s in SETS for a in ("--set", s)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return bags / "short"


def test_bags_hold_the_expected_samples_per_amplitude(characterised):
    for name, width in (("d00mA", 0.0), ("d50mA", 0.05)):
        m = metrics(characterised / name)
        assert m["dispersion_a"] == width
        assert m["samples"] == 2 * SAMPLES_PER_AMPLITUDE
        assert [lp["amplitude_a"] for lp in m["loops"]] == [0.25, 0.5]
        assert all(lp["samples"] == SAMPLES_PER_AMPLITUDE for lp in m["loops"])
    wide, narrow = metrics(characterised / "d50mA"), metrics(characterised / "d00mA")
    # the backlash widens the loop by its width and lowers it (the 0.5 A period is a
    # settled loop; the only 0.25 A period starts on the virgin curve)
    w, n = wide["loops"][1], narrow["loops"][1]
    assert w["width_a"] - n["width_a"] == pytest.approx(0.05, abs=0.004)
    for w, n in zip(wide["loops"], narrow["loops"]):
        assert w["height_rad"] < n["height_rad"]


def test_graph_samples_equal_the_batch_loop(characterised):
    overrides = SETS + ["hyst_plant.duration_s=2.0", "hyst_plant.backlash.width_a=0.05"]
    sim, controller, n = scenario_cores(load_scenario("latm_characterise", overrides))
    direct = run_batch(sim, controller, n)
    for topic, values in ((topics.SENSORS, direct.sensors), (topics.TRUTH, direct.truth),
                          (topics.COMMAND, direct.commands)):
        recorded = read_channel_vectors(characterised / "d50mA", topic)
        np.testing.assert_array_equal(recorded.t_ns, direct.t_ns)
        np.testing.assert_array_equal(recorded.values.view(np.int64), values.view(np.int64))


def test_dataset_export(characterised):
    data = load_dataset(characterised / "dataset.npz")
    n = 4 * SAMPLES_PER_AMPLITUDE
    for key in ("current", "angle", "direction", "dispersion_a", "amplitude_a", "t_s"):
        assert data[key].shape == (n,), key
    np.testing.assert_array_equal(data["run_start"], [0, n // 2])
    np.testing.assert_array_equal(data["run_dispersion_a"], [0.0, 0.05])
    assert list(data["run_name"]) == ["d00mA", "d50mA"]
    assert set(np.unique(data["direction"]).tolist()) == {-1, 1}
    assert data["direction"].dtype == np.int8
    np.testing.assert_array_equal(data["dispersion_a"][n // 2:], 0.05)
    assert float(data["sample_time_s"]) == 1e-4
    assert abs(np.max(data["current"]) - 0.5) < 2e-3
    q = 2 * np.pi / 6000
    np.testing.assert_allclose(data["angle"] / q, np.round(data["angle"] / q), atol=1e-6)
    sensors = read_channel_vectors(characterised / "d50mA", topics.SENSORS)
    np.testing.assert_array_equal(data["angle"][n // 2:], sensors.column("encoder_angle"))
