"""The hysteretic stage plant: travel, resonance, resolution, command range, scaling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_common.params import ParameterError, build
from hyst_plant_node.core.hysteresis import HYSTERESIS_MODELS, hysteresis_sequence
from hyst_plant_node.core.hysteretic_stage import (CreepParams, HystereticStageParams,
                                                   HystereticStageSimulator,
                                                   StageAmplifierParams, StageDynamicsParams,
                                                   StageHysteresisParams, creep_advance,
                                                   creep_constants, stage_discretisation,
                                                   static_gain)
from hyst_plant_node.core.registry import PLANT_MODELS


def _run(sim, u_of_t):
    ys, zs = [], []
    for k in range(sim.n_samples):
        ys.append(sim.measure())
        zs.append(sim.truth())
        sim.advance(np.array([u_of_t(k * sim.params.sample_time_s)]))
    return np.array(ys), np.array(zs)


NO_CREEP = CreepParams(gains=(0.0,), time_constants_s=(1.0,))


def test_registered():
    assert PLANT_MODELS["hysteretic_stage"].simulator is HystereticStageSimulator


@pytest.mark.parametrize("model", HYSTERESIS_MODELS)
def test_travel_is_0_to_35_um_over_the_drive_range(model):
    """Two 1 Hz cycles over -20 .. 120 V: the second spans exactly the 35 um travel (no creep)."""
    p = HystereticStageParams(duration_s=2.0, noise_enabled=False,
                              hysteresis=StageHysteresisParams(model=model), creep=NO_CREEP)
    sim = HystereticStageSimulator(p)
    _, z = _run(sim, lambda t: 50.0 - 70.0 * math.cos(2 * math.pi * t))
    y = z[500:, 0]  # second cycle (2 ms samples)
    assert y.min() == pytest.approx(0.0, abs=0.05e-6)
    assert y.max() == pytest.approx(35e-6, abs=0.05e-6)
    # hysteresis: the rising branch lies below the falling one at mid range (the default
    # backlash widths, 0.02 .. 1 V, are narrow on a 140 V range: a thin loop; the Preisach
    # density is centred at 0 V, so its loop is widest low in the range, thinner at 50 V)
    i_up, i_down = 500 + 125 + 1, 500 + 375 + 1  # truth lags the command by one sample
    width = z[i_down, 0] - z[i_up, 0]
    assert width > {"backlash_sum": 0.1e-6, "preisach": 0.5e-6}.get(model, 2e-6)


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
    assert z[-1, 3] == pytest.approx(0.5 + z[-1, 5] + z[-1, 6], abs=1e-12)  # K (H + C) + y0


def test_piezo_preset_is_preisach_with_creep():
    """The preset's truth: Preisach hysteresis plus creep elements from 0.1 s to 100 s."""
    p = HystereticStageParams()
    assert p.hysteresis.model == "preisach"
    assert min(p.creep.time_constants_s) == pytest.approx(0.1)
    assert max(p.creep.time_constants_s) == pytest.approx(100.0)
    assert all(c > 0.0 for c in p.creep.gains)


def test_creep_per_decade_is_1_to_3_percent():
    """After a 0 -> 100 V step and a 300 s hold the displacement grows 1-3 % of the step per decade."""
    p = HystereticStageParams(sample_time_s=0.01, duration_s=300.0, noise_enabled=False)
    sim = HystereticStageSimulator(p)
    _, z = _run(sim, lambda t: 100.0)
    y = z[:, 3]  # equilibrium_displacement; sample k is at t = 0.01 k, the step acts from k = 2
    t = (np.arange(len(y)) - 2) * 0.01
    step = y[3] - y[0]  # the hysteresis' immediate response (and one sample of creep)
    at = {s: y[np.argmin(np.abs(t - s))] for s in (0.1, 1.0, 10.0, 100.0)}
    for t0, t1 in ((0.1, 1.0), (1.0, 10.0), (10.0, 100.0)):
        per_decade = (at[t1] - at[t0]) / step
        assert 0.01 <= per_decade <= 0.03, (t0, t1, per_decade)


def test_zero_creep_gains_give_the_hysteresis_loops():
    """Creep gains 0: the equilibrium displacement is K H[x] + y0 of the hysteresis model alone."""
    for model in HYSTERESIS_MODELS:
        p = HystereticStageParams(duration_s=3.0, noise_enabled=False,
                                  hysteresis=StageHysteresisParams(model=model),
                                  creep=CreepParams(gains=(0.0, 0.0, 0.0),
                                                    time_constants_s=(0.1, 1.0, 10.0)))
        sim = HystereticStageSimulator(p)
        _, z = _run(sim, lambda t: 50.0 + 20.0 * t * math.sin(2 * math.pi * t))
        k, y0 = static_gain(p)
        expected = k * hysteresis_sequence(z[:, 4], p.hysteresis) + y0
        np.testing.assert_allclose(z[:, 3], expected, rtol=0, atol=1e-15)
        assert np.all(z[:, 6] == 0.0)
        with_creep = HystereticStageSimulator(HystereticStageParams(
            duration_s=3.0, noise_enabled=False, hysteresis=StageHysteresisParams(model=model)))
        _, zc = _run(with_creep, lambda t: 50.0 + 20.0 * t * math.sin(2 * math.pi * t))
        assert np.max(np.abs(zc[:, 3] - z[:, 3])) > 1e-8  # the creep changes the loops


def test_creep_element_is_exact_for_a_ramp():
    """One element against the closed form of tau z' = c h - z for h rising linearly."""
    dt, tau, c = 0.002, 0.05, 0.3
    gains, decays, ramps = creep_constants(CreepParams(gains=(c,), time_constants_s=(tau,)), dt)
    z = np.zeros(1)
    for k in range(100):
        creep_advance(z, k * dt, (k + 1) * dt, gains, decays, ramps)
    t = 100 * dt
    assert z[0] == pytest.approx(c * (t - tau * (1.0 - math.exp(-t / tau))), rel=1e-12)


def test_creep_needs_one_time_constant_per_gain():
    with pytest.raises(ParameterError, match="creep.gains"):
        build(HystereticStageParams, {"creep.gains": (0.1, 0.1), "creep.time_constants_s": (1.0,)})
