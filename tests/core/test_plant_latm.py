"""LATM bench: backlash semantics, the simulator's chain, sensors, and rate independence."""

import math

import numpy as np
import pytest

from hyst_common.params import ParameterError, build
from hyst_common.topics import AMP_VOLTAGE, CURRENT_CLAMP, ENCODER_ANGLE
from hyst_plant_node.core.backlash import play, play_sequence
from hyst_plant_node.core.hysteresis.jiles_atherton import ja_sequence
from hyst_plant_node.core.hysteresis.preisach import preisach_sequence
from hyst_plant_node.core.latm import LatmPlantParams, LatmSimulator
from hyst_plant_node.core.registry import PLANT_MODELS

GAIN = 0.05  # A/V, the amplifier's default


def make(**values) -> LatmSimulator:
    return LatmSimulator(build(LatmPlantParams, values))


def run(sim: LatmSimulator, volts) -> tuple[np.ndarray, np.ndarray]:
    ys, zs = [], []
    for v in volts:
        ys.append(sim.measure())
        zs.append(sim.truth())
        sim.advance(np.array([v]))
    return np.array(ys), np.array(zs)


def column(sim, z, name):
    return z[:, sim.truth_channels.index(name)]


# -- backlash ------------------------------------------------------------------
def test_backlash_holds_inside_the_band_and_follows_outside():
    w = 0.05
    x = np.concatenate([np.linspace(0, 0.2, 50), np.linspace(0.2, 0.16, 20),
                        np.linspace(0.16, -0.1, 60), np.linspace(-0.1, 0.0, 30)])
    y = play_sequence(x, w)
    assert np.all(np.abs(x - y) <= w / 2 + 1e-15)
    dy = np.diff(y, prepend=0.0)
    moved = dy != 0.0
    # the output only moves when the input drags it at the band edge
    np.testing.assert_allclose(np.abs(x - y)[moved], w / 2, atol=1e-15)
    # after the reversal at 0.2 the output holds while the input goes back by w
    top = y[49]
    assert top == pytest.approx(0.2 - w / 2)
    assert np.all(y[50:70] == top)  # 0.2 -> 0.16: inside the band
    falling = x[70:130]
    inside = falling >= top - w / 2
    assert np.all(y[70:130][inside] == top)
    np.testing.assert_allclose(y[70:130][~inside], falling[~inside] + w / 2)
    np.testing.assert_array_equal(play_sequence(x, 0.0), x)  # zero width: identity
    assert play(0.0, 0.01, 0.025) == 0.0 and play(0.0, 0.03, 0.025) == pytest.approx(0.005)


# -- the simulator -------------------------------------------------------------
def test_channels_defaults_and_registry():
    sim = make()
    assert sim.sensor_channels == (ENCODER_ANGLE, CURRENT_CLAMP)
    assert sim.command_channels == (AMP_VOLTAGE,)
    assert len(sim.truth()) == len(sim.truth_channels)
    assert sim.dt_ns == 100_000 and sim.n_samples == 250_000
    assert PLANT_MODELS["latm"].simulator is LatmSimulator
    with pytest.raises(ParameterError, match="backlash.width_a"):
        build(LatmPlantParams, {"backlash.width_a": 2.0})


@pytest.mark.parametrize("model", ["ja", "preisach"])
def test_chain_amplifier_backlash_core_and_sensors(model):
    sim = make(**{"backlash.width_a": 0.03, "hysteresis.model": model})
    t = np.arange(15000) * 1e-4
    volts = 0.4 * np.sin(2 * math.pi * t) / GAIN
    y, z = run(sim, volts)
    i_a, i_m = column(sim, z, "amplifier_current"), column(sim, z, "motor_current")
    # amplifier: 10 kHz lag, one sample of delay; the current follows g*u closely
    np.testing.assert_allclose(i_a[2:], GAIN * volts[:-2], atol=2e-3 * 0.4)
    assert np.all(np.abs(i_a - i_m) <= 0.015 + 1e-15)  # the backlash band
    # the core on the motor current, exactly as the core computes it
    if model == "ja":
        theta_eq, _, _ = ja_sequence(i_m, sim.params.hysteresis.ja)
    else:
        theta_eq = preisach_sequence(i_m, sim.params.hysteresis.preisach)
        assert "preisach_state" in sim.truth_channels
    np.testing.assert_allclose(column(sim, z, "equilibrium_angle"), theta_eq, atol=1e-12)
    # encoder: whole counts of 2 pi / 6000, within half a count of the true angle
    q = 2 * math.pi / 6000
    counts = y[:, 0] / q
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert np.max(np.abs(y[:, 0] - column(sim, z, "true_angle"))) <= q / 2 + 1e-12
    # current clamp: the amplifier output plus 0.2 mA rms noise
    err = y[:, 1] - i_a
    assert np.std(err) == pytest.approx(2e-4, rel=0.1)


def test_determinism_and_safe_state():
    volts = 5.0 * np.sin(np.arange(3000) * 1e-3)
    y_a, z_a = run(make(seed=4), volts)
    y_b, z_b = run(make(seed=4), volts)
    np.testing.assert_array_equal(y_a, y_b)
    np.testing.assert_array_equal(z_a, z_b)
    sim = make()
    sim.advance(np.array([11.0]))
    assert sim.safe_state and "voltage limit" in sim.fault and sim.bad_commands == 1
    for _ in range(5):
        sim.advance(np.array([5.0]))
    assert sim.truth()[sim.truth_channels.index("amp_applied_voltage")] == 0.0


def branch_angle(sim, z, volts, grid):
    """Angle on the rising and falling branch of the last period, at the currents of grid."""
    i_a = column(sim, z, "amplifier_current")
    theta = column(sim, z, "true_angle")
    direction = np.sign(np.diff(volts, prepend=volts[0]))
    out = []
    for d in (1.0, -1.0):
        sel = direction == d
        order = np.argsort(i_a[sel])
        out.append(np.interp(grid, i_a[sel][order], theta[sel][order]))
    return np.concatenate(out)


def loop_at(f_hz: float, amplitude: float = 0.5):
    sim = make(noise_enabled=False)
    n_period = int(round(1.0 / f_hz / 1e-4))
    k = np.arange(2 * n_period)
    volts = amplitude * np.sin(2 * math.pi * f_hz * k * 1e-4) / GAIN
    _, z = run(sim, volts)
    last = slice(n_period, 2 * n_period)
    grid = np.linspace(-0.9 * amplitude, 0.9 * amplitude, 200)
    return branch_angle(sim, z[last], volts[last], grid)


#: Largest angle difference between the 7.5 Hz and the 0.5 Hz loop (at the full 0.5 A).
RATE_TOLERANCE_RAD = math.radians(0.5)


def test_loop_is_rate_independent_below_10_hz():
    slow, fast = loop_at(0.5), loop_at(7.5)
    diff = np.max(np.abs(fast - slow))
    assert diff < RATE_TOLERANCE_RAD
    # the rotor lag is what is left: a visible but small difference, not zero
    assert diff > math.radians(0.05)


# -- the compiled RK4 is the reference arithmetic, bit for bit ------------------
def _reference_advance(h0, m0, h1, p):
    """RK4 through ja_slope, as the model is written in its docstring."""
    from hyst_plant_node.core.hysteresis.jiles_atherton import ja_slope

    dh = h1 - h0
    if dh == 0.0:
        return m0
    delta = 1.0 if dh > 0.0 else -1.0
    n = max(1, math.ceil(abs(dh) / p.max_field_step))
    step, m = dh / n, m0
    for j in range(n):
        h = h0 + j * step
        s1 = ja_slope(h, m, delta, p)
        s2 = ja_slope(h + 0.5 * step, m + 0.5 * step * s1, delta, p)
        s3 = ja_slope(h + 0.5 * step, m + 0.5 * step * s2, delta, p)
        s4 = ja_slope(h + step, m + step * s3, delta, p)
        m += step / 6.0 * (s1 + 2.0 * s2 + 2.0 * s3 + s4)
    return m


def test_the_compiled_rk4_is_the_reference_arithmetic_bit_for_bit():
    from hyst_plant_node.core.hysteresis.jiles_atherton import JilesAthertonParams, ja_advance

    p = JilesAthertonParams()
    rng = np.random.default_rng(5)
    h, m = 0.0, 0.0
    for h1 in (7000.0 * np.sin(np.linspace(0, 20, 1500)) + rng.uniform(-40, 40, 1500)).tolist():
        got = ja_advance(h, m, h1, p)
        assert got == _reference_advance(h, m, h1, p)
        h, m = h1, got
