"""Properties of the Preisach hysteresis core (:mod:`hyst_plant_node.core.hysteresis.preisach`).

The classical model wipes out a minor loop once the input passes the
reversal point that opened it, its minor loops between the same two inputs
are congruent (the moving form's are not), a cycle between two inputs
closes, the state stays in ``[-1, 1]`` and moves with its input, the output
is odd for the symmetric density, the model is rate independent (the eddy
term off) and its memory stays within the bound. The Everett function is
checked against an independent two-dimensional quadrature of the density.
Random cases come from hypothesis (fixed examples, as in
``test_properties_hysteresis``).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from hyst_common.params import ParameterError
from hyst_plant_node.core.hysteresis.preisach import (MEMORY_CAPACITY, S_COUNT, S_FORGOTTEN,
                                                      S_P, STATE_SIZE, PreisachParams,
                                                      everett, preisach_advance,
                                                      preisach_initial_state, preisach_output,
                                                      preisach_sequence)

DERANDOMIZE = os.environ.get("HYST_HYPOTHESIS_RANDOM") != "1"
FAST = settings(max_examples=40, deadline=None, derandomize=DERANDOMIZE)

#: Relative tolerance of "the same output": two quadratures of one mass (the first
#: magnetisation curve and a sum of Everett terms) agree to about 1e-12.
SAME = 1e-10


@st.composite
def densities(draw) -> PreisachParams:
    """Valid classical parameters over wide ranges (fields in units of 1)."""
    return PreisachParams(saturation_output=draw(st.floats(0.1, 100.0)),
                          coercive_median=draw(st.floats(0.05, 5.0)),
                          coercive_log_sigma=draw(st.floats(0.05, 1.5)),
                          interaction_sigma=draw(st.floats(0.05, 5.0)),
                          reversible_gain=draw(st.floats(0.0, 10.0)),
                          reversible_field=draw(st.floats(0.5, 50.0)))


levels = st.floats(-10.0, 10.0)


def _path(points: list[float], per: int = 7) -> np.ndarray:
    """Piecewise-linear path through ``points`` from 0, ``per`` samples a segment."""
    knots = [0.0, *points]
    return np.concatenate([np.linspace(a, b, per + 1)[1:] for a, b in zip(knots, knots[1:])])


def _scale(p: PreisachParams) -> float:
    return p.saturation_output + p.reversible_gain


def test_everett_function_is_the_mass_of_the_density_on_the_triangle():
    """E(a, b) against scipy's 2-D quadrature of mu over {b <= beta <= alpha <= a}."""
    p = PreisachParams(coercive_median=1.0, coercive_log_sigma=0.5, interaction_sigma=0.7)

    def mu(beta: float, alpha: float) -> float:
        hc, hu = 0.5 * (alpha - beta), 0.5 * (alpha + beta)
        if hc <= 0.0:
            return 0.0
        fc = math.exp(-0.5 * (math.log(hc) / 0.5) ** 2) / (hc * 0.5 * math.sqrt(2 * math.pi))
        fu = math.exp(-0.5 * (hu / 0.7) ** 2) / (0.7 * math.sqrt(2 * math.pi))
        return 0.5 * fc * fu  # d(h_c) d(h_u) = d(alpha) d(beta) / 2

    for a, b in [(2.0, -2.0), (1.5, 0.3), (0.5, -3.0), (4.0, 1.0)]:
        ref, err = integrate.dblquad(mu, b, a, lambda al: b, lambda al: al,
                                     epsabs=1e-11, epsrel=1e-10)
        assert everett(a, b, p) == pytest.approx(ref, abs=1e-8)
    assert everett(1e6, -1e6, p) == pytest.approx(1.0, abs=1e-12)
    assert everett(1.0, 1.0, p) == 0.0


@FAST
@given(p=densities(), path=st.lists(levels, min_size=1, max_size=12))
def test_state_is_bounded_and_moves_with_its_input(p, path):
    x = _path(path)
    s = preisach_initial_state(p)
    prev_u, prev_p = 0.0, 0.0
    for u in x:
        s = preisach_advance(s, u, p)
        assert -1.0 - 1e-12 <= s[S_P] <= 1.0 + 1e-12
        assert (s[S_P] - prev_p) * (u - prev_u) >= -SAME
        assert abs(preisach_output(s, p)) <= _scale(p) * (1 + 1e-12)
        prev_u, prev_p = u, s[S_P]


@FAST
@given(p=densities(), top=st.floats(1.0, 10.0), turn=st.floats(0.05, 0.95),
       inner=st.floats(0.05, 0.95), below=st.floats(0.0, 1.0))
def test_wiping_out_forgets_a_minor_loop_at_its_reversal_point(p, top, turn, inner, below):
    """0 -> top -> m -> M -> (falls past m): below m the minor loop is forgotten."""
    m = -top + turn * 2 * top
    big_m = m + inner * (top - m)
    end = m - below * (m + top) - 1e-3
    direct = _path([top, end], per=40)
    minor = _path([top, m, big_m, end], per=40)
    y_direct = preisach_sequence(direct, p)
    y_minor = preisach_sequence(minor, p)
    assert y_minor[-1] == pytest.approx(y_direct[-1], abs=SAME * _scale(p))
    # ... and the stored sequences agree: the minor loop left nothing behind
    s_a = preisach_initial_state(p)
    for u in direct:
        s_a = preisach_advance(s_a, u, p)
    s_b = preisach_initial_state(p)
    for u in minor:
        s_b = preisach_advance(s_b, u, p)
    assert s_a[S_COUNT] == s_b[S_COUNT]


def _minor_loop(p: PreisachParams, history: list[float], lo: float, hi: float) -> np.ndarray:
    """Outputs of the loop lo -> hi -> lo after ``history`` and a fall to ``lo`` (from its start)."""
    pre = _path([*history, lo], per=30)
    loop = np.concatenate([np.linspace(lo, hi, 31)[1:], np.linspace(hi, lo, 31)[1:]])
    y = preisach_sequence(np.concatenate([pre, loop]), p)
    return y[len(pre):] - y[len(pre) - 1]


@FAST
@given(p=densities(), lo=st.floats(-3.0, 2.0), span=st.floats(0.2, 3.0),
       far=st.floats(4.0, 10.0))
def test_minor_loops_between_the_same_inputs_are_congruent(p, lo, span, far):
    hi = lo + span
    a = _minor_loop(p, [far], lo, hi)               # from the major descending branch
    b = _minor_loop(p, [-far, hi + 0.5], lo, hi)    # from a minor descending branch
    np.testing.assert_allclose(a, b, rtol=0, atol=SAME * 10 * _scale(p))


def test_minor_loops_of_the_moving_model_are_not_congruent():
    classic = PreisachParams(coercive_median=1.0, coercive_log_sigma=0.4, interaction_sigma=1.0,
                             reversible_gain=0.0)
    moving = PreisachParams(coercive_median=1.0, coercive_log_sigma=0.4, interaction_sigma=1.0,
                            reversible_gain=0.0, mean_field=0.8)
    lo, hi = -0.5, 0.5
    for p, congruent in ((classic, True), (moving, False)):
        a = _minor_loop(p, [6.0], lo, hi)
        b = _minor_loop(p, [-6.0, hi + 0.5], lo, hi)
        diff = np.max(np.abs(a - b)) / p.saturation_output
        assert (diff < 1e-10) == congruent, diff
    # the moving form is still exact for monotone moves: splitting them changes nothing
    x = _path([4.0, -1.0, 2.0, -4.0], per=20)
    fine = _path([4.0, -1.0, 2.0, -4.0], per=60)
    np.testing.assert_allclose(preisach_sequence(fine, moving)[2::3], preisach_sequence(x, moving),
                               rtol=0, atol=1e-10 * moving.saturation_output)


@FAST
@given(p=densities(), history=st.lists(levels, max_size=6), lo=st.floats(-5.0, 4.0),
       span=st.floats(0.1, 5.0))
def test_a_cycle_between_two_inputs_closes(p, history, lo, span):
    hi = lo + span
    pre = _path([*history, hi + 1.0, lo], per=10)
    cycles = np.tile(np.concatenate([np.linspace(lo, hi, 26)[1:], np.linspace(hi, lo, 26)[1:]]),
                     3)
    y = preisach_sequence(np.concatenate([pre, cycles]), p)[len(pre) - 1:]
    # back at lo after each cycle: the same output as before the first
    for k in (50, 100, 150):
        assert y[k] == pytest.approx(y[0], abs=SAME * _scale(p))
    np.testing.assert_allclose(y[101:151], y[51:101], rtol=0, atol=SAME * _scale(p))


@FAST
@given(p=densities(), path=st.lists(levels, min_size=1, max_size=12))
def test_output_is_odd_for_the_symmetric_density(p, path):
    x = _path(path)
    np.testing.assert_allclose(preisach_sequence(-x, p), -preisach_sequence(x, p), rtol=0,
                               atol=SAME * _scale(p))


@FAST
@given(p=densities(), path=st.lists(levels, min_size=1, max_size=10),
       split=st.integers(2, 5))
def test_rate_independent_with_the_eddy_term_off(p, path, split):
    """A monotone move split into pieces gives the same output; dt changes nothing."""
    coarse = _path(path, per=6)
    fine = _path(path, per=6 * split)
    y = preisach_sequence(coarse, p)
    np.testing.assert_allclose(preisach_sequence(fine, p)[split - 1::split], y, rtol=0,
                               atol=SAME * _scale(p))
    np.testing.assert_array_equal(preisach_sequence(coarse, p, dt=1e-4), y)


def test_eddy_term_is_rate_dependent_and_small_at_low_frequency():
    base = dict(coercive_median=1.0, coercive_log_sigma=0.4, interaction_sigma=1.0,
                reversible_gain=0.0)
    still, eddy = PreisachParams(**base), PreisachParams(**base, eddy_coefficient=1e-3)

    def loop_error(f_hz: float) -> float:
        n = 2000
        dt = 1.0 / (f_hz * n)
        u = 3.0 * np.sin(2 * np.pi * np.arange(3 * n) / n)
        return float(np.max(np.abs(preisach_sequence(u, eddy, dt=dt)
                                   - preisach_sequence(u, still, dt=dt))))

    slow, fast = loop_error(0.5), loop_error(50.0)
    assert slow < 0.02 * still.saturation_output
    assert fast > 10 * slow


def test_memory_stays_within_its_bound():
    """A slowly decaying oscillation stores every reversal until the bound, then forgets pairs."""
    p = PreisachParams(coercive_median=1.0, interaction_sigma=1.0)
    amplitudes = 5.0 * 0.995 ** np.arange(400)
    turns = [a * (-1) ** k for k, a in enumerate(amplitudes)]
    # |dy/du| <= 2 saturation max f_u + reversible_gain / reversible_field (Lipschitz)
    slope = (2 * p.saturation_output / (p.interaction_sigma * math.sqrt(2 * math.pi))
             + p.reversible_gain / p.reversible_field)
    s = preisach_initial_state(p)
    u_prev, y_prev = 0.0, preisach_output(s, p)
    for u in _path(turns, per=4):
        s = preisach_advance(s, u, p)
        assert s.shape == (STATE_SIZE,) and 0 <= s[S_COUNT] <= MEMORY_CAPACITY
        y = preisach_output(s, p)
        assert abs(y - y_prev) <= slope * abs(u - u_prev) * (1 + 1e-9)  # no jump at the bound
        u_prev, y_prev = u, y
    assert s[S_COUNT] == MEMORY_CAPACITY - 1 or s[S_COUNT] == MEMORY_CAPACITY
    assert s[S_FORGOTTEN] > 0
    # below the bound nothing is forgotten
    s = preisach_initial_state(p)
    for u in _path(turns[:MEMORY_CAPACITY - 1], per=4):
        s = preisach_advance(s, u, p)
    assert s[S_FORGOTTEN] == 0 and s[S_COUNT] == MEMORY_CAPACITY - 2


def test_moving_model_must_be_well_posed():
    with pytest.raises(ParameterError, match="mean_field"):
        PreisachParams(interaction_sigma=1.0, mean_field=2.0)
