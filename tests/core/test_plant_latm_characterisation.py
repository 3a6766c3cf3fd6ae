"""The open-loop characterisation signal and the LATM characterisation loop without ROS."""

import math

import numpy as np
import pytest

from hyst_experiments.batch import run_batch
from hyst_controller_node.core.latm_open_loop import OpenLoopSine, OpenLoopSineParams, stepped_sine
from hyst_controller_node.core.registry import CONTROLLERS
from hyst_common.params import ParameterError, build
from hyst_plant_node.core.latm import LatmPlantParams, LatmSimulator


def test_stepped_sine_segments_and_voltage():
    p = OpenLoopSineParams(amplitudes_a=(0.1, 0.3), periods_per_amplitude=2, start_s=0.5)
    assert p.signal_duration_s == 4.0
    assert stepped_sine(0.4, p) == (0.0, 0.0)
    i, a = stepped_sine(0.75, p)
    assert a == 0.1 and i == pytest.approx(0.1)
    assert stepped_sine(2.75, p) == pytest.approx((0.3, 0.3))
    assert stepped_sine(4.6, p) == (0.0, 0.0)
    # a boundary that rounds a little early still belongs to the next amplitude
    assert stepped_sine(0.5 + 2.0 * (1 - 1e-15), p)[1] == 0.3
    driver = OpenLoopSine(p)
    u, internals = driver.step(0.75, np.array([0.0, 0.0]))
    assert u[0] == pytest.approx(0.1 / 0.05)
    np.testing.assert_allclose(internals, [0.1, 0.1, 2.0])
    assert CONTROLLERS["open_loop_sine"].driver is OpenLoopSine
    with pytest.raises(ParameterError, match="amplitudes_a.*element 1"):
        OpenLoopSineParams(amplitudes_a=(0.1, 0.7))  # 0.7 A needs 14 V
    with pytest.raises(ParameterError, match="at least one"):
        OpenLoopSineParams(amplitudes_a=())


def test_characterisation_loop_plays_whole_periods_per_amplitude():
    ctl = OpenLoopSineParams(amplitudes_a=(0.25, 0.5), periods_per_amplitude=1)
    plant = build(LatmPlantParams, {"duration_s": ctl.signal_duration_s,
                                    "backlash.width_a": 0.05})
    rec = run_batch(LatmSimulator(plant), OpenLoopSine(ctl), LatmSimulator(plant).n_samples)
    amplitude = rec.internals[:, rec.internal_channels.index("ref_amplitude")]
    assert len(rec.t_ns) == 20000
    assert np.count_nonzero(amplitude == 0.25) == np.count_nonzero(amplitude == 0.5) == 10000
    truth = dict(zip(rec.truth_channels, rec.truth.T))
    # the 50 mA backlash lowers the motor current's peak by 25 mA
    assert np.max(truth["motor_current"]) == pytest.approx(0.5 - 0.025, abs=1e-3)
    assert np.max(np.degrees(truth["true_angle"])) == pytest.approx(20.0, abs=1.0)
    assert math.isclose(np.max(rec.commands), 10.0, rel_tol=1e-6)


def test_batch_path_without_truth_records_the_same_samples():
    ctl = OpenLoopSineParams(amplitudes_a=(0.3,), periods_per_amplitude=1, frequency_hz=10.0)
    plant = build(LatmPlantParams, {"duration_s": 0.1, "backlash.width_a": 0.02})
    full = run_batch(LatmSimulator(plant), OpenLoopSine(ctl), 1000)
    lean = run_batch(LatmSimulator(plant), OpenLoopSine(ctl), 1000, truth=False)
    assert lean.truth.shape == (0, len(full.truth_channels))
    for a, b in ((full.sensors, lean.sensors), (full.commands, lean.commands),
                 (full.internals, lean.internals), (full.t_ns, lean.t_ns)):
        np.testing.assert_array_equal(a, b)


def test_batch_characterisation_data_set(tmp_path):
    """hyst_characterise --batch: one run per (dispersion, frequency), the 1 Hz run as named."""
    from hyst_identification.characterise import main
    from hyst_identification.dataset import load_dataset

    sets = ["--set", "hyst_controller.amplitudes_a=[0.3]", "--set",
            "hyst_controller.periods_per_amplitude=1"]
    assert main(["--batch", "--bags-dir", str(tmp_path), "--name", "b", "--workers", "1",
                 "--dispersions-ma", "0", "20", "--frequencies-hz", "1", "10"] + sets) == 0
    data = load_dataset(tmp_path / "b" / "dataset.npz")
    assert list(data["run_name"]) == ["d00mA", "d00mA_f10Hz", "d20mA", "d20mA_f10Hz"]
    np.testing.assert_array_equal(data["run_frequency_hz"], [1.0, 10.0, 1.0, 10.0])
    np.testing.assert_array_equal(np.diff(data["run_start"]), [10000, 1000, 10000])
    assert data["angle"].size == 22000
