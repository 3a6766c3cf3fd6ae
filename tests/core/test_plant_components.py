"""Amplifier, force law, stage integration and sensors of the plant core."""

import math

import numpy as np
import pytest

from hyst_common.params import ParameterError
from hyst_plant_node.core.amplifier import (AmplifierParams, amplifier_step, decay_powers,
                                            substep_currents)
from hyst_plant_node.core.reluctance import (ActuatorParams, integrate_stage, reluctance_force,
                                             stage_gaps, stage_travel)
from hyst_plant_node.core.sensors import lowpass_factor, quantise, sensor_reading


def test_force_law_values():
    k = 7.73e-6
    assert reluctance_force(2.0, 0.4e-3, k) == pytest.approx(7.73e-6 * 4 / 0.16e-6)
    assert reluctance_force(-2.0, 0.4e-3, k) == reluctance_force(2.0, 0.4e-3, k)  # attracts only
    # about 200 N at the 0.4 mm gap needs about 2.03 A of magnetising current
    assert reluctance_force(2.034, 0.4e-3, k) == pytest.approx(200.0, rel=1e-3)
    np.testing.assert_allclose(reluctance_force(np.array([0.0, 1.0]), np.array([1e-4, 2e-4]), k),
                               [0.0, k / 4e-8])


def test_stage_geometry_keeps_the_default_move_inside_both_gaps():
    p = ActuatorParams()
    assert stage_gaps(0.0, p) == (400e-6, 50e-6)
    g1, g2 = stage_gaps(350e-6, p)
    assert g1 == pytest.approx(50e-6) and g2 == pytest.approx(400e-6)
    x_min, x_max = stage_travel(p)
    assert x_min == pytest.approx(-45e-6) and x_max == pytest.approx(395e-6)
    with pytest.raises(ParameterError, match="gap2_0_m"):
        ActuatorParams(gap2_0_m=4e-6)


def test_amplifier_step_response_equals_closed_form():
    p = AmplifierParams(bandwidth_hz=800.0, transconductance_a_per_v=0.3)
    dt = 0.5e-3
    u = np.array([2.0, -5.0])
    i = np.zeros(2)
    for k in range(1, 21):
        i = amplifier_step(i, u, p, dt)
        closed = 0.3 * u * (1.0 - math.exp(-2 * math.pi * 800.0 * k * dt))
        np.testing.assert_allclose(i, closed, rtol=1e-12, atol=1e-15)
    # substep block equals repeated single steps over the substep
    h = dt / 7
    block = np.empty((7, 2))
    for j, i0 in enumerate((0.1, 0.0)):
        substep_currents(i0, u[j], decay_powers(p, h, 7), p.transconductance_a_per_v,
                         p.voltage_limit_v, p.current_limit_a, block[:, j])
    i = np.array([0.1, 0.0])
    for s in range(7):
        i = amplifier_step(i, u, p, h)
        np.testing.assert_allclose(block[s], i, rtol=1e-12, atol=1e-15)


def test_amplifier_ideal_mode_and_clamps():
    ideal = AmplifierParams(ideal=True, transconductance_a_per_v=0.5, current_limit_a=3.0)
    np.testing.assert_array_equal(amplifier_step(np.zeros(3), np.array([1.0, -2.0, 9.0]), ideal,
                                                 1e-4), [0.5, -1.0, 3.0])
    # voltage clamp: 25 V acts as 10 V
    lag = AmplifierParams(current_limit_a=100.0, transconductance_a_per_v=1.0)
    np.testing.assert_allclose(amplifier_step(np.zeros(1), np.array([25.0]), lag, 1.0), [10.0])
    # current clamp, also inside a substep block (which stays monotone)
    lag = AmplifierParams(current_limit_a=2.0, transconductance_a_per_v=1.0)
    block = np.empty(10)
    substep_currents(0.0, 10.0, decay_powers(lag, 1e-4, 10), 1.0, lag.voltage_limit_v, 2.0, block)
    assert block.max() == 2.0 and np.all(np.diff(block) >= 0.0)
    with pytest.raises(ParameterError, match="bandwidth_hz"):
        AmplifierParams(bandwidth_hz=-1.0)


def test_encoder_quantisation_rounds_to_nearest():
    res = 1e-9
    x = np.array([0.0, 0.4e-9, 0.6e-9, -0.6e-9, 123.4567e-9, 350e-6])
    np.testing.assert_allclose(quantise(x, res), [0.0, 0.0, 1e-9, -1e-9, 123e-9, 350e-6],
                               rtol=0, atol=1e-18)
    assert quantise(0.123, 0.0) == 0.123  # resolution 0: unchanged
    # noise enters before quantisation
    np.testing.assert_allclose(sensor_reading(np.array([1.0, 1.0]), np.array([1.0, -2.0]),
                                              np.array([0.1, 0.0]), np.array([0.01, 0.0])),
                               [1.1, 1.0])


def test_accelerometer_lowpass_step_response():
    f, h = 2000.0, 5e-5
    beta = lowpass_factor(f, h)
    z = 0.0
    for s in range(1, 41):
        z += beta * (1.0 - z)
        assert z == pytest.approx(1.0 - math.exp(-2 * math.pi * f * s * h), rel=1e-12)


def test_stage_integration_is_exact_for_constant_force_and_holds_at_the_stop():
    p = ActuatorParams()
    x_min, x_max = stage_travel(p)
    h, n = 1e-5, 50
    # coil 1 alone at a tiny current: force nearly constant, x = a t^2 / 2
    y1 = np.full(n, 0.01)
    x, v, acc = integrate_stage(0.0, 0.0, 0.0, y1, np.zeros(n), h, p.k, p.gap1_0_m, p.gap2_0_m,
                                10.0, 0.0, x_min, x_max, 1.0)
    a0 = reluctance_force(0.01, 400e-6, p.k) / 10.0
    assert x == pytest.approx(0.5 * a0 * (n * h) ** 2, rel=1e-6)
    assert v == pytest.approx(a0 * n * h, rel=1e-6)
    assert acc == pytest.approx(a0, rel=1e-6)  # beta = 1: the filter follows at once
    # a strong pull on coil 2 drives the stage into the lower stop, where it stays
    x, v, _ = integrate_stage(0.0, 0.0, 0.0, np.zeros(2000), np.full(2000, 0.5), h, p.k, p.gap1_0_m,
                              p.gap2_0_m, 10.0, 0.0, x_min, x_max, 1.0)
    assert x == x_min and v == 0.0
