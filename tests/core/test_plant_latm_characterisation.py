"""The open-loop characterisation signal and the LATM characterisation loop without ROS."""

import math

import numpy as np
import pytest

from hyst_bringup.batch import run_direct
from hyst_controller_node.core.open_loop import OpenLoopSine, OpenLoopSineParams, stepped_sine
from hyst_controller_node.core.registry import CONTROLLERS
from hyst_interfaces.params import ParameterError, build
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
    rec = run_direct(LatmSimulator(plant), OpenLoopSine(ctl), LatmSimulator(plant).n_samples)
    amplitude = rec.internals[:, rec.internal_channels.index("ref_amplitude")]
    assert len(rec.t_ns) == 20000
    assert np.count_nonzero(amplitude == 0.25) == np.count_nonzero(amplitude == 0.5) == 10000
    truth = dict(zip(rec.truth_channels, rec.truth.T))
    # the 50 mA backlash lowers the motor current's peak by 25 mA
    assert np.max(truth["motor_current"]) == pytest.approx(0.5 - 0.025, abs=1e-3)
    assert np.max(np.degrees(truth["true_angle"])) == pytest.approx(20.0, abs=1.0)
    assert math.isclose(np.max(rec.commands), 10.0, rel_tol=1e-6)
