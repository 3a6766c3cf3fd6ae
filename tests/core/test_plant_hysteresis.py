"""Hysteresis operators of the hysteretic stage: PI, Bouc-Wen, backlash sum, Preisach."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_common.params import ParameterError
from hyst_plant_node.core.backlash import play_sequence
from hyst_plant_node.core.hysteresis import (BACKLASH_SUM, BOUC_WEN, HYSTERESIS_MODELS,
                                             PRANDTL_ISHLINSKII, PREISACH, HysteresisParams,
                                             hysteresis_sequence)
from hyst_plant_node.core.hysteresis.backlash_sum import (BacklashSumParams, backlash_sum_sequence,
                                                          backlash_widths)
from hyst_plant_node.core.hysteresis.bouc_wen import BoucWenParams, bouc_wen_sequence
from hyst_plant_node.core.hysteresis.prandtl_ishlinskii import (PrandtlIshlinskiiParams,
                                                                pi_sequence)

RANGE = {PRANDTL_ISHLINSKII: (-20.0, 120.0), BOUC_WEN: (-20.0, 120.0), BACKLASH_SUM: (-1.0, 1.0),
         PREISACH: (-20.0, 120.0)}


def _cycles(lo: float, hi: float, n: int = 3, per: int = 400) -> np.ndarray:
    t = np.arange(n * per) / per
    return 0.5 * (lo + hi) - 0.5 * (hi - lo) * np.cos(2.0 * math.pi * t)


@pytest.mark.parametrize("model", HYSTERESIS_MODELS)
def test_rate_independent(model):
    """The same path sampled twice as densely gives the same output at the common samples."""
    p = HysteresisParams(model=model)
    lo, hi = RANGE[model]
    x = _cycles(lo, hi, per=200)
    fine = _cycles(lo, hi, per=400)
    np.testing.assert_allclose(hysteresis_sequence(fine, p)[::2], hysteresis_sequence(x, p),
                               atol=1e-6 * (hi - lo))


@pytest.mark.parametrize("model", HYSTERESIS_MODELS)
def test_counter_clockwise_loop_and_periodic_after_first_cycle(model):
    """Ascending branch below descending branch; the second and third cycles coincide."""
    p = HysteresisParams(model=model)
    lo, hi = RANGE[model]
    per = 400
    x = _cycles(lo, hi, per=per)
    y = hysteresis_sequence(x, p)
    # PI and backlash: exactly periodic; Bouc-Wen: converging (within 1e-3 of the range)
    tol = 1e-3 if model == BOUC_WEN else 1e-9
    np.testing.assert_allclose(y[2 * per:], y[per:2 * per], atol=tol * (hi - lo))
    up, down = y[per + per // 4], y[per + 3 * per // 4]  # both at the middle input
    assert x[per + per // 4] == pytest.approx(x[per + 3 * per // 4])
    assert down - up > 0.05 * (y[per:].max() - y[per:].min())


def test_pi_is_weighted_plays_and_exact_major_branch():
    p = PrandtlIshlinskiiParams(thresholds=(0.0, 1.0, 2.0), weights=(0.5, 0.3, 0.2))
    x = _cycles(-5.0, 5.0, per=50)
    expected = sum(w * play_sequence(x, 2.0 * r) for r, w in zip(p.thresholds, p.weights))
    np.testing.assert_allclose(pi_sequence(x, p), expected, rtol=0, atol=1e-12)
    # ascending branch from x_min = -5: y = sum w (x_min + r) + sum_{x-x_min > 2r} w (x-x_min-2r)
    xs = np.concatenate([np.linspace(0, -5, 11), np.linspace(-5, 5, 101)])
    y = pi_sequence(xs, p)[11:]
    branch = [sum(w * (-5 + r) + (w * (v + 5 - 2 * r) if v + 5 > 2 * r else 0.0)
                  for r, w in zip(p.thresholds, p.weights)) for v in xs[11:]]
    np.testing.assert_allclose(y, branch, atol=1e-12)


def test_pi_wiping_out():
    """A minor loop inside the major one is forgotten once the input passes its start."""
    p = PrandtlIshlinskiiParams()
    a = np.concatenate([np.linspace(0, 100, 101), np.linspace(100, 0, 101)])
    minor = np.concatenate([np.linspace(0, 100, 101), np.linspace(100, 60, 41),
                            np.linspace(60, 80, 21), np.linspace(80, 0, 81)])
    ya, ym = pi_sequence(a, p), pi_sequence(minor, p)
    # inside the minor loop the paths differ ...
    assert a[101 + 30] == minor[142 + 10] == 70.0
    assert abs(ya[101 + 30] - ym[142 + 10]) > 1e-3
    # ... below its start (60 V) on the way down again they agree
    np.testing.assert_array_equal(a[142:], minor[184:])
    np.testing.assert_allclose(ya[142:], ym[184:], atol=1e-12)


def test_pi_parameter_checks():
    with pytest.raises(ParameterError, match="same, non-zero length"):
        PrandtlIshlinskiiParams(thresholds=(0.0, 1.0), weights=(1.0,))
    with pytest.raises(ParameterError, match="ascending"):
        PrandtlIshlinskiiParams(thresholds=(1.0, 0.0), weights=(1.0, 1.0))
    with pytest.raises(ParameterError, match="weights"):
        PrandtlIshlinskiiParams(thresholds=(0.0,), weights=(-1.0,))


def test_backlash_sum_is_the_papers_operators():
    p = BacklashSumParams()
    d = backlash_widths(p)
    assert len(d) == 50 and d[0] == pytest.approx(0.02) and d[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(np.diff(d), (1.0 - 0.02) / 49)
    v = 0.1 * math.pi * (np.sin(2 * np.linspace(0, 10, 1001)) - np.cos(np.linspace(0, 10, 1001)))
    expected = sum(play_sequence(v, w) for w in d) / 50
    np.testing.assert_allclose(backlash_sum_sequence(v, p), expected, atol=1e-12)
    # total_weight = N: the paper's plain sum
    np.testing.assert_allclose(backlash_sum_sequence(v, BacklashSumParams(total_weight=50.0)),
                               50 * expected, atol=1e-10)
    # after a reversal the output holds until the input has moved back by the smallest width
    up = np.concatenate([np.linspace(0, 1, 11), [1.0 - 0.019]])
    y = backlash_sum_sequence(up, p)
    assert y[-1] == y[-2]


def test_bouc_wen_saturation_and_closed_form():
    """n = 1, gamma = 0, beta > 0 on a rise from rest: z = A (1 - exp(-beta x)) / beta."""
    p = BoucWenParams(z_weight=1.0, a_gain=1.0, beta=0.1, gamma=0.0, exponent=1.0,
                      max_input_step=0.01)
    x = np.linspace(0, 60, 61)
    z = bouc_wen_sequence(x, p)
    np.testing.assert_allclose(x - z, (1 - np.exp(-0.1 * x)) / 0.1, rtol=1e-8)
    with pytest.raises(ParameterError, match="bounded loops"):
        BoucWenParams(beta=0.01, gamma=-0.02)


@pytest.mark.parametrize("a_gain, exponent", [(1.0, 3.0), (2.0, 3.0), (5.0, 2.0)])
def test_bouc_wen_stiff_shape_with_a_coarse_step_stays_bounded(a_gain, exponent):
    """The step shrinks with the stiffness: no overshoot beyond z_max = (A / beta)^(1/n)."""
    p = BoucWenParams(z_weight=1.0, a_gain=a_gain, beta=1.0, gamma=0.0, exponent=exponent,
                      max_input_step=2.0)
    z_max = a_gain ** (1.0 / exponent)
    x = np.array([2.0, -2.0, 4.0, -6.0, 6.0])
    z = x - bouc_wen_sequence(x, p)
    assert np.all(np.abs(z) <= z_max * (1 + 1e-9))
    assert abs(z[-1]) == pytest.approx(z_max, rel=1e-3)  # saturated after a long rise
