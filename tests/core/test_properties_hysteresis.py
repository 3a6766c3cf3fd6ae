"""Property-based tests (hypothesis) of the rate-independent hysteresis operators.

The Prandtl-Ishlinskii model and the backlash sum (weighted sums of play
operators) keep their bands, move with their input no faster than their
total weight allows, forget a minor loop once the input returns to the
reversal point that opened it (wiping out) and forget everything after a
move longer than their widest play (saturation). The Bouc-Wen model keeps
its hysteretic variable inside ``(A / (beta + gamma))^(1/n)``, moves it with
the input, and its output stays within ``w`` times that bound of the input.
Random but valid parameters: the whole declared ranges, with the
cross-parameter rules of each set.
"""

from __future__ import annotations

import math
import os

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from hyst_common.params import ParameterError
from hyst_plant_node.core.hysteresis import (HYSTERESIS_MODELS, BacklashSumParams,
                                             BoucWenParams, HysteresisParams,
                                             PrandtlIshlinskiiParams, hysteresis_sequence)
from hyst_plant_node.core.hysteresis.backlash_sum import (backlash_half_widths,
                                                          backlash_sum_advance,
                                                          backlash_sum_initial_state,
                                                          backlash_sum_output,
                                                          backlash_sum_sequence, backlash_widths)
from hyst_plant_node.core.hysteresis.bouc_wen import (bouc_wen_advance, bouc_wen_initial_state,
                                                      bouc_wen_sequence)
from hyst_plant_node.core.hysteresis.prandtl_ishlinskii import (pi_advance, pi_initial_state,
                                                                pi_output, pi_sequence)

#: Fixed examples in the test suite (reproducible); random ones when the reliability
#: report (hyst_reliability) sets HYST_HYPOTHESIS_RANDOM=1 for its repetitions.
DERANDOMIZE = os.environ.get("HYST_HYPOTHESIS_RANDOM") != "1"
FAST = settings(max_examples=60, deadline=None, derandomize=DERANDOMIZE)

inputs = st.floats(-200.0, 200.0)
paths = st.lists(inputs, min_size=1, max_size=40)


@st.composite
def pi_params(draw) -> PrandtlIshlinskiiParams:
    n = draw(st.integers(1, 12))
    r = sorted(draw(st.lists(st.floats(0.0, 1e2), min_size=n, max_size=n)))
    w = draw(st.lists(st.floats(0.0, 1e3), min_size=n, max_size=n))
    return PrandtlIshlinskiiParams(thresholds=tuple(r), weights=tuple(w))


@st.composite
def backlash_params(draw) -> BacklashSumParams:
    a, b = sorted(draw(st.lists(st.floats(0.0, 1e2), min_size=2, max_size=2)))
    return BacklashSumParams(n_operators=draw(st.integers(1, 60)), width_min=a, width_max=b,
                             total_weight=draw(st.floats(1e-6, 1e6)))


def z_bound(p: BoucWenParams) -> float:
    """``z_max = (A / (beta + gamma))^(1/n)``, V."""
    return (p.a_gain / (p.beta + p.gamma)) ** (1.0 / p.exponent)


def bouc_wen_stiffness(p: BoucWenParams) -> float:
    """Largest |d(dz/dx)/dz| on |z| <= z_max: n (beta + |gamma|) z_max^(n-1) [1/V]."""
    return p.exponent * (p.beta + abs(p.gamma)) * z_bound(p) ** (p.exponent - 1.0)


@st.composite
def bouc_wen_params(draw) -> BoucWenParams:
    """Valid parameters: the whole ranges (any max_input_step, however coarse)."""
    beta = draw(st.floats(1e-3, 1e3))
    gamma = draw(st.floats(-1.0, 1.0)) * beta
    assume(beta + gamma > 0.0)
    p = BoucWenParams(z_weight=draw(st.floats(0.0, 1.0)), a_gain=draw(st.floats(1e-6, 1e3)),
                      beta=beta, gamma=gamma, exponent=draw(st.floats(1.0, 10.0)),
                      max_input_step=draw(st.floats(1e-6, 1e3)))
    # the step the model takes is at most 0.5 / stiffness (resolved, stable); keep the
    # cost of a move of 10 z_max to at most 2000 of them
    step = min(p.max_input_step, 0.5 / bouc_wen_stiffness(p))
    assume(10.0 * z_bound(p) / step <= 2000.0)
    return p


#: Absolute floor of the rounding tolerances: subnormal weights round to zero.
TINY = 1e-300


def _close(a: float, b: float, scale: float) -> bool:
    return abs(a - b) <= 1e-9 * (1.0 + scale)


# -- Prandtl-Ishlinskii ------------------------------------------------------------

@FAST
@given(p=pi_params(), x=paths)
def test_pi_stays_in_its_band_and_moves_with_its_input(p, x):
    """|y - W x| <= sum w_i r_i; 0 <= dy/dx <= W (W = sum w_i) between samples."""
    y = pi_sequence(np.array(x), p)
    assert np.all(np.isfinite(y))
    big_w = sum(p.weights)
    band = sum(w * r for w, r in zip(p.weights, p.thresholds))
    scale = big_w * (1.0 + max(abs(v) for v in x))
    x_prev, y_prev = 0.0, 0.0
    for xk, yk in zip(x, y.tolist()):
        assert abs(yk - big_w * xk) <= band + 1e-12 * scale + TINY
        dx, dy = xk - x_prev, yk - y_prev
        assert dy * dx >= -(1e-12 * scale + TINY) * abs(dx)
        assert abs(dy) <= big_w * abs(dx) + 1e-12 * scale + TINY
        x_prev, y_prev = xk, yk


@FAST
@given(p=pi_params(), history=paths, turn=inputs, peak_frac=st.floats(0.0, 1.0),
       inner=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=10))
def test_pi_wipes_out_a_minor_loop_at_its_reversal_point(p, history, turn, peak_frac, inner):
    """After any history, a turn at L, a reversal at P and a minor loop inside [L, P]:
    back at P the state is exactly the state first reached at P."""
    peak = turn + peak_frac * 100.0
    s = pi_initial_state(p)
    for v in [*history, turn, peak]:
        s = pi_advance(s, v, p)
    at_peak = s
    for f in inner:  # inner loop: every value in [turn, peak]
        s = pi_advance(s, turn + f * (peak - turn), p)
    s = pi_advance(s, peak, p)
    assert np.array_equal(s, at_peak)


@FAST
@given(p=pi_params(), h1=paths, h2=paths, top=st.floats(0.0, 50.0))
def test_pi_forgets_its_history_after_a_move_longer_than_its_widest_play(p, h1, h2, top):
    """Rising past every earlier input by 2 r_max: the output no longer depends on the past."""
    high = max(max(h1), max(h2), 0.0) + 2.0 * max(p.thresholds) + top
    outs = []
    for h in (h1, h2):
        s = pi_initial_state(p)
        for v in [*h, high]:
            s = pi_advance(s, v, p)
        outs.append(pi_output(s, p))
    assert outs[0] == outs[1]
    expected = sum(w * (high - r) for w, r in zip(p.weights, p.thresholds))
    assert _close(outs[0], expected, abs(expected))


# -- backlash sum ------------------------------------------------------------------

@FAST
@given(p=backlash_params(), v=paths)
def test_backlash_sum_stays_in_its_band_and_moves_with_its_input(p, v):
    """From the zero state: |H - c N v| <= c sum d_i/2 and 0 <= dH/dv <= c N."""
    h = backlash_sum_sequence(np.array(v), p)
    assert np.all(np.isfinite(h))
    c = p.total_weight / p.n_operators
    band = c * float(np.sum(backlash_widths(p))) / 2.0
    scale = p.total_weight * (1.0 + max(abs(x) for x in v))
    v_prev, h_prev = 0.0, 0.0
    for vk, hk in zip(v, h.tolist()):
        assert abs(hk - p.total_weight * vk) <= band + 1e-12 * scale
        dv, dh = vk - v_prev, hk - h_prev
        assert dh * dv >= -1e-12 * scale * abs(dv)
        assert abs(dh) <= p.total_weight * abs(dv) + 1e-12 * scale
        v_prev, h_prev = vk, hk


@FAST
@given(p=backlash_params(), history=paths, turn=inputs, peak_frac=st.floats(-1.0, 1.0),
       inner=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=10))
def test_backlash_sum_wipes_out_a_minor_loop_at_its_reversal_point(p, history, turn,
                                                                  peak_frac, inner):
    """Either direction: back at the reversal point the operators are where they were."""
    peak = turn + peak_frac * 100.0
    half = backlash_half_widths(p)
    s = backlash_sum_initial_state(p)
    for v in [*history, turn, peak]:
        s = backlash_sum_advance(s, v, half)
    at_peak = s
    for f in inner:
        s = backlash_sum_advance(s, turn + f * (peak - turn), half)
    s = backlash_sum_advance(s, peak, half)
    assert np.array_equal(s, at_peak)


@FAST
@given(p=backlash_params(), h1=paths, h2=paths, depth=st.floats(0.0, 50.0))
def test_backlash_sum_forgets_its_history_after_a_fall_past_every_band(p, h1, h2, depth):
    low = min(min(h1), min(h2), 0.0) - p.width_max - depth
    outs = []
    half = backlash_half_widths(p)
    for h in (h1, h2):
        s = backlash_sum_initial_state(p)
        for v in [*h, low]:
            s = backlash_sum_advance(s, v, half)
        outs.append(backlash_sum_output(s, p))
    assert outs[0] == outs[1]
    expected = p.total_weight * (low + float(np.mean(backlash_widths(p))) / 2.0)
    assert _close(outs[0], expected, abs(expected))


def test_backlash_sum_rejects_a_band_range_upside_down():
    try:
        BacklashSumParams(width_min=2.0, width_max=1.0)
    except ParameterError as e:
        assert "width_min" in str(e) and "width_max" in str(e)
    else:
        raise AssertionError("width_min > width_max accepted")


# -- Bouc-Wen ----------------------------------------------------------------------

@FAST
@given(p=bouc_wen_params(), k=st.lists(st.floats(-5.0, 5.0), min_size=1, max_size=30))
def test_bouc_wen_variable_stays_bounded_and_moves_with_its_input(p, k):
    """|z| <= (A / (beta + gamma))^(1/n); dz dx >= 0; |y - x| <= w z_max.

    Inputs in units of z_max (moves of up to 10 z_max: into saturation and back).
    """
    z_max = z_bound(p)
    x = [z_max * v for v in k]
    s = bouc_wen_initial_state(p)
    for xk in x:
        x_old, z_old = s
        s = bouc_wen_advance(s, xk, p)
        z = s[1]
        assert math.isfinite(z) and s[0] == xk
        assert abs(z) <= z_max * (1.0 + 1e-6) + 1e-12
        assert (z - z_old) * (xk - x_old) >= -1e-9 * z_max * abs(xk - x_old)
    y = bouc_wen_sequence(np.array(x), p)
    assert np.all(np.isfinite(y))
    assert np.all(np.abs(y - np.array(x)) <= p.z_weight * z_max * (1.0 + 1e-6) + 1e-9)


def test_bouc_wen_with_a_coarse_in_range_step_stays_bounded():
    """Found by hypothesis: one Runge-Kutta step of 2 V overshot to z = -1.33 (z_max = 1)."""
    p = BoucWenParams(z_weight=0.0, a_gain=1.0, beta=1.0, gamma=0.0, exponent=3.0,
                      max_input_step=2.0)
    _, z = bouc_wen_advance(bouc_wen_initial_state(p), 2.0, p)
    assert abs(z) <= 1.0 + 1e-6


@settings(max_examples=30, deadline=None, derandomize=DERANDOMIZE)
@given(model=st.sampled_from(HYSTERESIS_MODELS), x=paths)
def test_every_selectable_model_is_finite_and_returns_to_a_reversal_point(model, x):
    """The dispatching front end: finite outputs; a wiped-out minor loop for the play sums."""
    p = HysteresisParams(model=model)
    y = hysteresis_sequence(np.array(x), p)
    assert y.shape == (len(x),) and np.all(np.isfinite(y))
    if model != "bouc_wen":  # Bouc-Wen has no exact wiping-out property
        lo, hi = -50.0, 80.0
        y2 = hysteresis_sequence(np.array([*x, lo, hi, 10.0, 40.0, hi]), p)
        y3 = hysteresis_sequence(np.array([*x, lo, hi]), p)
        assert y2[-1] == y3[-1]
