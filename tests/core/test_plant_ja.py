"""Jiles-Atherton direct model: Langevin numerics, closed and symmetric loops, bounds,
positive susceptibility after reversals, independence of the sample time."""

import math

import numpy as np
import pytest

from hyst_common.params import ParameterError
from hyst_plant_node.core.hysteresis.jiles_atherton import (SERIES_LIMIT, JilesAthertonParams,
                                                            ja_advance, ja_sequence, ja_slope,
                                                            langevin, langevin_derivative)

P = JilesAthertonParams()


def sine(dt: float, periods: int = 3, amplitude: float = 0.5, f: float = 1.0):
    t = np.arange(int(round(periods / f / dt)) + 1) * dt
    return t, amplitude * np.sin(2.0 * math.pi * f * t)


def random_reversals(n: int, seed: int, scale: float) -> np.ndarray:
    """A piecewise-linear current with reversals at random levels."""
    rng = np.random.default_rng(seed)
    levels = scale * rng.uniform(-1.0, 1.0, n)
    return np.concatenate([np.linspace(a, b, 60, endpoint=False)
                           for a, b in zip(levels[:-1], levels[1:])])


def test_langevin_series_matches_closed_form_and_small_x_limits():
    for x in (SERIES_LIMIT * (1 - 1e-9), SERIES_LIMIT * (1 + 1e-9)):
        closed = 1.0 / math.tanh(x) - 1.0 / x
        assert langevin(x) == pytest.approx(closed, rel=1e-12)
        closed_d = 1.0 / x ** 2 - 1.0 / math.sinh(x) ** 2
        assert langevin_derivative(x) == pytest.approx(closed_d, rel=1e-9)
    assert langevin(1e-8) == pytest.approx(1e-8 / 3, rel=1e-12)
    assert langevin(0.0) == 0.0 and langevin_derivative(0.0) == pytest.approx(1.0 / 3.0)
    assert langevin(-2.0) == -langevin(2.0)
    assert langevin(1e4) == pytest.approx(1.0 - 1e-4)
    assert langevin_derivative(800.0) == pytest.approx(1.0 / 800.0 ** 2)
    # the derivative is the slope of the function
    for x in (0.05, 0.5, 3.0):
        num = (langevin(x + 1e-6) - langevin(x - 1e-6)) / 2e-6
        assert langevin_derivative(x) == pytest.approx(num, rel=1e-6)


def test_major_loop_closes_after_one_period():
    _, i = sine(1e-4)
    theta, _, _ = ja_sequence(i, P)
    n = 10000  # one period
    height = theta.max() - theta.min()
    assert height > math.radians(35.0)
    # from the second period on, the loop repeats: it closed after the first
    np.testing.assert_allclose(theta[2 * n:3 * n], theta[n:2 * n], atol=1e-9 * height)
    assert abs(theta[2 * n] - theta[n]) < 1e-9 * height


def test_symmetric_input_gives_a_symmetric_loop():
    _, i = sine(1e-4)
    theta, _, _ = ja_sequence(i, P)
    n, half = 10000, 5000
    # odd symmetry: half a period later, the output is mirrored
    np.testing.assert_allclose(theta[2 * n + half:3 * n], -theta[2 * n:2 * n + half],
                               atol=1e-9)


def test_magnetisation_stays_below_saturation():
    i = random_reversals(30, seed=1, scale=5.0)  # H up to 7.5e4 A/m, 75 a
    _, _, m = ja_sequence(i, JilesAthertonParams(max_field_step=20.0))
    assert np.max(np.abs(m)) < P.ms
    assert np.max(np.abs(m)) > 0.95 * P.ms  # deep saturation was reached


def test_no_negative_susceptibility_after_reversals():
    i = random_reversals(40, seed=2, scale=0.5)
    _, h, m = ja_sequence(i, P)
    dh, dm = np.diff(h), np.diff(m)
    moving = dh != 0.0
    assert np.all(dm[moving] * dh[moving] >= 0.0)
    # the clamp is what keeps it so: just after a reversal from the positive tip,
    # (Man - M) * delta < 0 and the unclamped law would give a negative slope
    _, h_tip, m_tip = ja_sequence(np.linspace(0.0, 0.5, 2000), P)
    h0, m0 = h_tip[-1], m_tip[-1]
    x = (h0 + P.alpha * m0) / P.a
    man = P.ms * langevin(x)
    dman = P.ms / P.a * langevin_derivative(x)
    assert man - m0 > 0.0  # on the rising branch M lags behind Man
    eta = man - m0 - P.k * P.c * dman  # falling: delta = -1
    assert eta / (-P.k - P.alpha * eta) < 0.0  # unclamped slope
    assert ja_slope(h0, m0, -1.0, P) > 0.0


def test_same_loop_for_two_sample_times():
    _, i_fine = sine(5e-5, periods=2)
    _, i_coarse = sine(1e-3, periods=2)
    theta_fine, _, _ = ja_sequence(i_fine, P)
    theta_coarse, _, _ = ja_sequence(i_coarse, P)
    np.testing.assert_allclose(theta_fine[::20], theta_coarse, atol=1e-8)


def test_a_split_move_equals_one_move():
    m_once = ja_advance(0.0, 0.0, 5000.0, P)
    m_split = ja_advance(2500.0, ja_advance(0.0, 0.0, 2500.0, P), 5000.0, P)
    assert m_split == pytest.approx(m_once, rel=1e-9)
    assert ja_advance(123.0, 4.5, 123.0, P) == 4.5


def test_parameter_rules_name_the_parameters():
    with pytest.raises(ParameterError, match="'alpha'.*must be < 1"):
        JilesAthertonParams(alpha=0.01)  # alpha Ms / 3a = 4
    with pytest.raises(ParameterError, match="'k'.*must exceed"):
        JilesAthertonParams(alpha=2e-4, k=100.0)
    with pytest.raises(ParameterError, match="c"):
        JilesAthertonParams(c=1.5)


def test_ja_as_the_reluctance_core_hysteresis():
    from hyst_common.params import build
    from hyst_plant_node.core.hysteresis.jiles_atherton import JaCoreParams
    from hyst_plant_node.core.plant import ReluctancePlantParams
    from hyst_plant_node.core.simulator import PlantSimulator

    values = {"configuration": "fixed_target", "noise_enabled": False,
              "amplifier.ideal": True}
    lw = PlantSimulator(build(ReluctancePlantParams, values))
    ja = PlantSimulator(build(ReluctancePlantParams, {**values, "hysteresis.model": "ja"}))
    volts = np.concatenate([np.linspace(0, 8, 400), np.linspace(8, 2, 300)])
    ys = {}
    for name, sim in (("lw", lw), ("ja", ja)):
        out = []
        for v in volts:
            sim.advance(np.array([v]))
            out.append(sim.truth()[sim.truth_channels.index("coil1_magnetising_current")])
        ys[name] = np.array(out)
    r = 0.3 * volts
    theta, _, _ = ja_sequence(r, JaCoreParams())
    # one sample of computation delay; then y is the core's output
    np.testing.assert_allclose(ys["ja"][1:], theta[:-1], atol=1e-12)
    assert not np.allclose(ys["ja"], ys["lw"])
    assert abs(theta[np.argmin(abs(r[:400] - 2.0))] - 2.0) < 0.01  # y(2 A) = 2 A on the rise


def test_one_declaration_of_the_ja_fields_with_the_reluctance_core_s_values():
    from hyst_common.params import describe
    from hyst_plant_node.core.hysteresis.jiles_atherton import JaCoreParams, ja_preset

    latm, core = describe(JilesAthertonParams), describe(JaCoreParams)
    assert [i.name for i in core] == [i.name for i in latm]
    assert all((i.low, i.high) == (j.low, j.high) for i, j in zip(core, latm))
    by_name = {i.name: i for i in core}
    assert (by_name["ki"].doc, by_name["ki"].default) == ("current gain H = ki * r", 1000.0)
    assert (by_name["offset"].doc, by_name["offset"].unit) == ("output offset", "A")
    assert {i.name: i.doc for i in latm}["offset"] == "output offset Delta"
    assert by_name["max_field_step"].default == P.max_field_step
    with pytest.raises(ParameterError):  # the base's validate() still applies
        JaCoreParams(alpha=0.01)
    with pytest.raises(TypeError, match="no field mu"):
        ja_preset(current="i", output="y", output_unit="A", gain_unit="A", mu=1.0)
