"""Lambert-W hysteresis operator: the properties of NOTES section 1.

The compiled kernel is held to a readable reference here (the module
docstring's formulas with ``scipy.special.wrightomega``, one sample at a time).
"""

import math

import numpy as np
import pytest
from scipy.special import lambertw, wrightomega

from hyst_common.params import ParameterError, build
from hyst_plant_node.core.hysteresis.lambert_w import (DIRECTION, R0, Y0, Y_LAST,
                                                       LambertWParams, lambert_w_advance,
                                                       lambert_w_initial_state, lambert_w_step)

PARAMS = [LambertWParams(0.02, 10.0), LambertWParams(0.02, 1e4), LambertWParams(0.5, 0.3),
          LambertWParams(1e-3, 300.0)]


def random_input(seed: int, n: int = 400, scale: float = 0.2) -> np.ndarray:
    """Random walk with reversals of all sizes and some repeated values."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(0.0, scale, n) * rng.choice([0.0, 0.05, 1.0], n, p=[0.1, 0.3, 0.6])
    return np.cumsum(steps)


def reference_branch(r, r0: float, y0: float, d: float, p: LambertWParams):
    """``y = r - d*l1 + d*omega(ln(l2*q) + l2*(q - d*(r - r0)))/l2``, ``q = l1 - d*(r0 - y0)``."""
    q = p.l1 - d * (r0 - y0)
    if q <= 0.0 or d == 0.0:
        return r - d * p.l1
    return r - d * p.l1 + d * wrightomega(math.log(p.l2 * q) + p.l2 * (q - d * (r - r0))) / p.l2


def reference_sequence(r: np.ndarray, p: LambertWParams, x0: np.ndarray):
    """The operator sample by sample, as the module docstring states it."""
    r0, y0, d, r_last, y_last = (float(v) for v in x0)
    ys = []
    for rk in r.tolist():
        if rk != r_last:
            step = 1.0 if rk > r_last else -1.0
            if step != d:
                r0, y0, d = r_last, y_last, step
            y_last, r_last = float(reference_branch(rk, r0, y0, d, p)), rk
        ys.append(y_last)
    return np.array(ys), np.array([r0, y0, d, r_last, y_last])


def sequence(r: np.ndarray, p: LambertWParams, x0: np.ndarray | None = None):
    """Outputs of one operator for a whole input sequence (one kernel call) and its end state."""
    x = (lambert_w_initial_state(0.0) if x0 is None else x0).reshape(5, 1).copy()
    block = np.ascontiguousarray(r, dtype=float).reshape(-1, 1)
    y = np.empty_like(block)
    lambert_w_advance(x, block, p.l1, p.l2, y)
    return y[:, 0], x[:, 0]


def per_sample(r: np.ndarray, p: LambertWParams, x: np.ndarray | None = None):
    """Outputs and the state after every sample, stepping one sample at a time."""
    x = lambert_w_initial_state(0.0) if x is None else x
    ys, states = [], []
    for rk in r:
        x, y = lambert_w_step(x, rk, p)
        ys.append(float(y))
        states.append(x)
    return np.array(ys), states


@pytest.mark.parametrize("p", PARAMS)
def test_every_branch_passes_through_its_reversal_point(p):
    r = random_input(1)
    _, states = per_sample(r, p)
    points = {(float(s[R0]), float(s[Y0]), float(s[DIRECTION])) for s in states}
    assert len(points) > 50
    for r0, y0, d in points:
        assert float(reference_branch(r0, r0, y0, d, p)) == pytest.approx(y0, abs=1e-12)
        if d != 0.0:  # the kernel from that reversal point, one step away
            x = np.array([r0, y0, d, r0, y0])
            r1 = r0 + d * 1e-9
            _, y = lambert_w_step(x, r1, p)
            assert float(y) == pytest.approx(float(reference_branch(r1, r0, y0, d, p)),
                                             abs=1e-13)


@pytest.mark.parametrize("p", PARAMS)
def test_output_is_continuous_and_moves_with_the_input(p):
    # on every branch 0 < dy/dr <= 1: no jump at a reversal, no overshoot
    r = random_input(2)
    y, _ = per_sample(r, p)
    dr = np.diff(np.concatenate(([0.0], r)))
    dy = np.diff(np.concatenate(([0.0], y)))
    moving = dr != 0.0
    ratio = dy[moving] / dr[moving]
    assert ratio.min() >= -1e-9 and ratio.max() <= 1.0 + 1e-9
    assert np.all(dy[~moving] == 0.0)


@pytest.mark.parametrize("p", PARAMS)
def test_long_rise_and_fall_converge_to_the_asymptotes(p):
    span = 40.0 / p.l2 + 4.0 * p.l1
    rise = np.linspace(0.0, span, 2001)
    y, x = sequence(rise, p)
    assert y[-1] == pytest.approx(span - p.l1, abs=1e-9)
    fall = np.linspace(span, -span, 4001)[1:]
    y, _ = sequence(fall, p, x)
    assert y[-1] == pytest.approx(-span + p.l1, abs=1e-9)


@pytest.mark.parametrize("p", PARAMS)
def test_minor_loops_stay_between_the_asymptotes(p):
    # a major excursion first, then random minor loops inside it
    span = 40.0 / p.l2 + 4.0 * p.l1
    r = np.concatenate((np.linspace(0, span, 200), np.linspace(span, -span, 400),
                        0.5 * span * np.tanh(random_input(3, 2000))))
    y, _ = sequence(r, p)
    assert np.all(y >= r - p.l1 - 1e-12)
    assert np.all(y <= r + p.l1 + 1e-12)


def test_repeated_inputs_keep_the_state():
    p = PARAMS[0]
    x = lambert_w_initial_state(0.0)
    for rk in (0.1, 0.2, 0.15):
        x, _ = lambert_w_step(x, rk, p)
    x_again, y = lambert_w_step(x, 0.15, p)
    np.testing.assert_array_equal(x_again, x)
    assert float(y) == x[Y_LAST]
    # after the repeat, turning upwards makes the repeated sample the reversal point
    x_next, _ = lambert_w_step(x_again, 0.16, p)
    assert x_next[R0] == 0.15 and x_next[DIRECTION] == 1.0


@pytest.mark.parametrize("p", PARAMS)
@pytest.mark.parametrize("seed", [4, 5])
def test_the_kernel_equals_the_reference(p, seed):
    r = random_input(seed, 600)
    x0 = lambert_w_initial_state(0.01, 0.0)
    y_ref, x_ref = reference_sequence(r, p, x0)
    y_seq, x_end = sequence(r, p, x0)
    np.testing.assert_allclose(y_seq, y_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(x_end, x_ref, rtol=0, atol=1e-12)
    y_step, states = per_sample(r, p, x0)  # one kernel call per sample: the same bits
    np.testing.assert_array_equal(y_step, y_seq)
    np.testing.assert_array_equal(states[-1], x_end)


def test_operators_advanced_together_are_independent():
    p = PARAMS[1]
    x = lambert_w_initial_state(np.array([0.0, 0.05, -0.02]))
    block = np.concatenate([np.linspace([0.0, 0.05, -0.02], [0.3, 0.05, -0.5], 11)[1:],
                            np.linspace([0.3, 0.05, -0.5], [0.1, 0.2, -0.5], 11)[1:],
                            np.full((10, 3), [0.1, 0.2, -0.5])])
    y = np.empty_like(block)
    lambert_w_advance(x, block, p.l1, p.l2, y)
    for j, r0 in enumerate((0.0, 0.05, -0.02)):
        y_j, x_j = sequence(block[:, j], p, lambert_w_initial_state(r0))
        np.testing.assert_array_equal(y[:, j], y_j)
        np.testing.assert_array_equal(x[:, j], x_j)


def test_large_smoothness_does_not_overflow():
    p = LambertWParams(0.02, 1e4)
    y, _ = sequence(np.concatenate((np.linspace(0, 3, 50), np.linspace(3, -3, 50))), p)
    assert np.all(np.isfinite(y))
    assert y[49] == pytest.approx(3 - 0.02, abs=1e-12)


def paper_assignment_step(x, r, l1, l2):
    """One step with the formulas under the directions the paper prints (uncorrected)."""
    r0, y0, d, r_last, y_last = x
    step = np.sign(r - r_last)
    if step != d:
        r0, y0, d = r_last, y_last, step
    if d > 0:  # the paper's eq. (2) for a rising input
        m = l1 + r0 - y0
        y = r + y0 - r0 + m - lambertw(l2 * m * np.exp(l2 * (m + r - r0))).real / l2
    else:  # the paper's eq. (3) for a falling input
        n = l1 - r0 + y0
        y = r + y0 - r0 - n + lambertw(l2 * n * np.exp(l2 * (n - r + r0))).real / l2
    return np.array([r0, y0, d, r, y]), y


def test_paper_assignment_diverges_and_misses_the_reversal_point():
    l1, l2 = 0.02, 10.0
    x = lambert_w_initial_state(0.0)
    for rk in np.linspace(0.0, 1.0, 101)[1:]:
        x, y = paper_assignment_step(x, rk, l1, l2)
    # the rising branch moved away from its asymptote y = r - l1 (left the band)
    assert y < 1.0 - l1 - 0.5
    # the falling branch after this reversal does not start at the reversal point
    x_fall, y_fall = paper_assignment_step(x, 1.0 - 1e-9, l1, l2)
    assert abs(y_fall - y) > 0.5
    # the corrected operator on the same input stays continuous
    x, y_c = lambert_w_step(lambert_w_initial_state(0.0), 1.0, LambertWParams(l1, l2))
    _, y_c_fall = lambert_w_step(x, 1.0 - 1e-9, LambertWParams(l1, l2))
    assert abs(float(y_c_fall) - float(y_c)) < 1e-8


def test_parameter_ranges():
    with pytest.raises(ParameterError, match="l2"):
        LambertWParams(0.02, 2e4)
    with pytest.raises(ParameterError, match="'hysteresis.l1'"):
        from hyst_plant_node.core.plant import ReluctancePlantParams
        build(ReluctancePlantParams, {"hysteresis.l1": 0.0})
