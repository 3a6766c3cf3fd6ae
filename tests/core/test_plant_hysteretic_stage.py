"""The hysteretic stage plant: travel, resonance, resolution, command range, scaling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_common.params import ParameterError, build
from hyst_plant_node.core.hysteresis import HYSTERESIS_MODELS, HysteresisParams
from hyst_plant_node.core.hysteretic_stage import (HystereticStageParams,
                                                   HystereticStageSimulator,
                                                   StageAmplifierParams, StageDynamicsParams,
                                                   stage_discretisation)
from hyst_plant_node.core.registry import PLANT_MODELS


def _run(sim, u_of_t):
    ys, zs = [], []
    for k in range(sim.n_samples):
        ys.append(sim.measure())
        zs.append(sim.truth())
        sim.advance(np.array([u_of_t(k * sim.params.sample_time_s)]))
    return np.array(ys), np.array(zs)


def test_registered():
    assert PLANT_MODELS["hysteretic_stage"].simulator is HystereticStageSimulator


@pytest.mark.parametrize("model", HYSTERESIS_MODELS)
def test_travel_is_0_to_35_um_over_the_drive_range(model):
    """Two 1 Hz cycles over -20 .. 120 V: the second spans exactly the 35 um travel."""
    p = HystereticStageParams(duration_s=2.0, noise_enabled=False,
                              hysteresis=HysteresisParams(model=model))
    sim = HystereticStageSimulator(p)
    _, z = _run(sim, lambda t: 50.0 - 70.0 * math.cos(2 * math.pi * t))
    y = z[500:, 0]  # second cycle (2 ms samples)
    assert y.min() == pytest.approx(0.0, abs=0.05e-6)
    assert y.max() == pytest.approx(35e-6, abs=0.05e-6)
    # hysteresis: the rising branch lies below the falling one at mid range (the default
    # backlash widths, 0.02 .. 1 V, are narrow on a 140 V range: a thin loop)
    i_up, i_down = 500 + 125 + 1, 500 + 375 + 1  # truth lags the command by one sample
    width = z[i_down, 0] - z[i_up, 0]
    assert width > (0.1e-6 if model == "backlash_sum" else 2e-6)


def test_resonance_is_2100_hz():
    dyn = StageDynamicsParams()
    dt = 1e-6  # resolve the resonance; the eigenvalues of phi are exp(s dt)
    phi, _, _ = stage_discretisation(dyn, 1e7, dt)
    ev = np.linalg.eigvals(np.array(phi).reshape(3, 3))
    s = np.log(ev.astype(complex)) / dt
    osc = s[np.abs(s.imag) > 0]
    wn = np.abs(osc[0])
    assert wn / (2 * math.pi) == pytest.approx(2100.0, rel=1e-6)
    assert -osc[0].real / wn == pytest.approx(0.05, rel=1e-6)


def test_step_response_rings_at_the_resonance():
    """A small step, sampled at 10 us: the oscillation period is that of 2100 Hz (damped)."""
    p = HystereticStageParams(sample_time_s=1e-5, duration_s=0.01, noise_enabled=False,
                              delay_samples=0)
    sim = HystereticStageSimulator(p)
    _, z = _run(sim, lambda t: 1.0)
    y = z[:, 0] - z[-1, 0]
    crossings = np.nonzero(np.diff(np.sign(y[5:])) != 0)[0]
    period = 2 * np.mean(np.diff(crossings)) * 1e-5
    fd = 2100.0 * math.sqrt(1 - 0.05 ** 2)
    assert 1 / period == pytest.approx(fd, rel=0.02)


def test_readings_are_multiples_of_the_resolution_and_noisy():
    sim = HystereticStageSimulator(HystereticStageParams(duration_s=0.2))
    y, z = _run(sim, lambda t: 30.0)
    q = y[:, 0] / 1e-10
    np.testing.assert_allclose(q, np.round(q), atol=1e-6)
    err = y[20:, 0] - z[20:, 2]
    assert 1e-11 < np.std(err) < 1e-10  # 0.03 nm noise + 0.1 nm quantisation


@pytest.mark.parametrize("bad", [-20.5, 120.5, float("nan"), float("inf")])
def test_out_of_range_command_latches_the_safe_state(bad):
    sim = HystereticStageSimulator(HystereticStageParams(duration_s=0.1))
    sim.advance(np.array([50.0]))
    sim.advance(np.array([bad]))
    assert sim.safe_state and sim.bad_commands == 1 and "drive_voltage" in sim.fault
    for _ in range(3):
        sim.advance(np.array([100.0]))
    assert sim.truth()[-1] == 0.0  # 0 V applied


def test_amplifier_lag_and_range_checks():
    p = HystereticStageParams(amplifier=StageAmplifierParams(lag_enabled=True, bandwidth_hz=50.0),
                              delay_samples=0, duration_s=0.1, noise_enabled=False)
    sim = HystereticStageSimulator(p)
    sim.advance(np.array([100.0]))
    x = sim.truth()[4]
    assert x == pytest.approx(100.0 * (1 - math.exp(-2 * math.pi * 50.0 * 2e-3)))
    with pytest.raises(ParameterError, match="command_min_v"):
        StageAmplifierParams(command_min_v=10.0, command_max_v=5.0)
    with pytest.raises(ParameterError, match="hysteresis.model"):
        build(HystereticStageParams, {"hysteresis.model": "no_such_model"})


def test_gain_scaling():
    p = build(HystereticStageParams, {"stage.scaling": "gain", "stage.gain_m_per_v": 1.0,
                                      "stage.offset_m": 0.5, "noise_enabled": False,
                                      "sensor.resolution_m": 0.0, "duration_s": 0.1})
    sim = HystereticStageSimulator(p)
    assert sim.truth()[0] == pytest.approx(0.5)
    _, z = _run(sim, lambda t: 10.0)
    assert z[-1, 3] == pytest.approx(0.5 + z[-1, 5], abs=1e-12)  # y_eq = K H + y0
