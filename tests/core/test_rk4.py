"""The one RK4 sub-stepping kernel (hyst_common.rk4) and its callers (JA, JA inverse, Bouc-Wen)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_common.jit import kernel
from hyst_common.rk4 import rk4_monotone_advance
from hyst_controller_node.core.ja_inverse import ja_inverse_advance_of
from hyst_plant_node.core.hysteresis.bouc_wen import BoucWenParams, bouc_wen_z
from hyst_plant_node.core.hysteresis.jiles_atherton import ja_advance_of


@kernel
def _growth_slope(x: float, m: float, delta: float, c: np.ndarray) -> float:
    """``dm/dx = c[0] * m`` (solution ``m0 exp(c[0] (x - x0))``)."""
    return c[0] * m


@kernel
def _advance_growth(x0: float, m0: float, x1: float, c: np.ndarray, max_step: float) -> float:
    return rk4_monotone_advance(_growth_slope, x0, m0, x1, c, max_step, np.inf)


@pytest.mark.parametrize("x1", [2.0, -1.5])
def test_rk4_matches_the_exponential_to_fourth_order(x1: float) -> None:
    c = np.array([0.7])
    exact = math.exp(0.7 * x1)
    coarse = abs(_advance_growth(0.0, 1.0, x1, c, 0.1) - exact)
    fine = abs(_advance_growth(0.0, 1.0, x1, c, 0.05) - exact)
    assert coarse < 1e-5
    assert 12.0 < coarse / fine < 20.0  # halving the step: error / 16


def test_no_move_keeps_the_state() -> None:
    assert _advance_growth(0.3, 1.25, 0.3, np.array([0.7]), 0.1) == 1.25


@kernel
def _advance_growth_bounded(x0: float, m0: float, x1: float, c: np.ndarray,
                            bound: float) -> float:
    return rk4_monotone_advance(_growth_slope, x0, m0, x1, c, 0.1, bound)


def test_the_state_is_clipped_to_its_bound_after_each_step() -> None:
    c = np.array([0.7])
    assert _advance_growth_bounded(0.0, 1.0, 2.0, c, 2.0) == 2.0
    assert _advance_growth_bounded(0.0, -1.0, 2.0, c, 1.5) == -1.5
    assert _advance_growth_bounded(0.0, 1.0, 2.0, c, np.inf) == _advance_growth(
        0.0, 1.0, 2.0, c, 0.1)


def test_the_ja_kernels_that_pass_their_slope_stay_cacheable() -> None:
    """Inlined, the slope argument leaves no run-time address in the callers."""
    c_plant = np.array([1.2e6, 1000.0, 550.0, 0.25, 2e-5, 1.5e4, 3.4e-7, 0.0, 2.0])
    assert ja_advance_of(0.0, 0.0, 100.0, c_plant) > 0.0
    assert ja_inverse_advance_of(0.0, 0.0, 0.01, c_plant[:8], 1e-4) > 0.0
    bw = BoucWenParams()
    z_max, h_max = bw.step_bounds
    assert 0.0 < bouc_wen_z(0.0, 0.0, 50.0, bw.a_gain, bw.beta, bw.gamma, bw.exponent, z_max,
                            h_max) <= z_max
    if not hasattr(ja_advance_of, "overloads"):
        pytest.skip("NUMBA_DISABLE_JIT: nothing compiled")
    for dispatcher in (ja_advance_of, ja_inverse_advance_of, bouc_wen_z, _advance_growth):
        for result in dispatcher.overloads.values():
            assert not result.library.has_dynamic_globals, dispatcher
