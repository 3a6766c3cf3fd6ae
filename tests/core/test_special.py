"""The kernels' special functions against reference implementations.

Wright omega against ``scipy.special.wrightomega`` (within 1e-14 relative on
[-50, 50], and beyond); the Langevin function and its derivative against
``mpmath`` at 100 digits, on both sides of the series limit. Just below the
limit the truncated series is off by up to 6e-13 (``L``) and 6e-12 (``L'``)
relative, just above it the closed forms lose about 3e-14 to cancellation;
elsewhere both are within a few ulps.
"""

import math

import mpmath
import numpy as np
import pytest
from scipy.special import wrightomega

from hyst_common.special import (LANGEVIN_SERIES_LIMIT, langevin, langevin_derivative,
                                     wright_omega)


def _grid() -> np.ndarray:
    rng = np.random.default_rng(18)
    edges = [-50.0, -2.0, 1.0, 0.0, 50.0, np.nextafter(-2.0, -3.0), np.nextafter(1.0, 0.0)]
    return np.concatenate([np.linspace(-50.0, 50.0, 20001), rng.uniform(-50.0, 50.0, 20000),
                           edges])


def test_wright_omega_matches_scipy_on_minus_50_to_50():
    x = _grid()
    ref = wrightomega(x)
    got = np.array([wright_omega(float(v)) for v in x])
    np.testing.assert_allclose(got, ref, rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("x", [-1e3, -60.0, -50.5, 60.0, 1e5, 1e19, 1e21, 1e300])
def test_wright_omega_matches_scipy_beyond(x):
    assert wright_omega(x) == pytest.approx(float(wrightomega(x)), rel=1e-14, abs=0.0)


def test_wright_omega_solves_its_equation_and_edges():
    for x in (-10.0, -1.0, 0.0, 0.5, 3.0, 40.0):
        w = wright_omega(x)
        assert w + math.log(w) == pytest.approx(x, rel=1e-15, abs=1e-15)
    assert wright_omega(math.inf) == math.inf
    assert wright_omega(-math.inf) == 0.0
    assert math.isnan(wright_omega(math.nan))


def _langevin_reference(x: float) -> tuple[float, float]:
    with mpmath.workdps(100):
        xm = mpmath.mpf(x)
        return (float(mpmath.coth(xm) - 1 / xm),
                float(1 / xm**2 - 1 / mpmath.sinh(xm) ** 2))


@pytest.mark.parametrize("x", [1e-8, 1e-3, 0.05, 0.0999, LANGEVIN_SERIES_LIMIT, 0.1001,
                               0.3, 1.0, 7.5, 40.0, 299.0, 301.0, 1e4])
def test_langevin_and_derivative_match_mpmath(x):
    value, slope = _langevin_reference(x)
    near_limit = 0.5 * LANGEVIN_SERIES_LIMIT <= x <= 2.0 * LANGEVIN_SERIES_LIMIT
    rel_value, rel_slope = (1e-12, 1e-11) if near_limit else (4e-15, 4e-15)
    for sign in (1.0, -1.0):
        assert langevin(sign * x) == pytest.approx(sign * value, rel=rel_value, abs=0.0)
        assert langevin_derivative(sign * x) == pytest.approx(slope, rel=rel_slope, abs=0.0)


def test_langevin_at_zero():
    assert langevin(0.0) == 0.0
    assert langevin_derivative(0.0) == 1.0 / 3.0
