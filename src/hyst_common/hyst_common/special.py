"""Special functions the compiled kernels need, written as kernels themselves.

The plant's and the controller's cores both use them, and the controller
never imports plant code, so they live here (each is checked against a
reference implementation in ``tests/core/test_special.py``).

* :func:`wright_omega`: the Wright omega function ``omega(x)``, the solution
  ``w`` of ``w + ln(w) = x`` (real ``x``), so that ``W(a e^b) = omega(ln a +
  b)`` for the principal Lambert W without forming ``a e^b``. The algorithm of
  Lawrence, Corless and Jeffrey (ACM TOMS 38(3), 2012), the one
  ``scipy.special.wrightomega`` implements: a starting value on three
  intervals, then one or two Fritsch-Shafer-Crowley steps.
* :func:`langevin` and :func:`langevin_derivative`: ``L(x) = coth(x) - 1/x``
  and ``L'(x)``, with their Taylor series below :data:`LANGEVIN_SERIES_LIMIT`
  (where the closed forms cancel).
"""

from __future__ import annotations

import math

from .jit import kernel

#: Below this ``|x|`` the Langevin function and its derivative use their series
#: (the next term is below 1e-16 relative there).
LANGEVIN_SERIES_LIMIT = 0.1

#: Second Fritsch-Shafer-Crowley step when the first one's error estimate exceeds it.
_FSC_TOLERANCE = 2.220446049250313e-16  # the double epsilon


@kernel
def _fsc_step(x: float, w: float) -> tuple[float, float, float]:
    """One Fritsch-Shafer-Crowley step for ``w + ln w = x``: ``(w_new, residual, w + 1)``."""
    r = x - w - math.log(w)
    wp1 = w + 1.0
    t = 2.0 * wp1 * (wp1 + 2.0 / 3.0 * r)
    e = r / wp1 * (t - r) / (t - 2.0 * r)
    return w * (1.0 + e), r, wp1


@kernel
def wright_omega(x: float) -> float:
    """Wright omega function of a real argument.

    Parameters
    ----------
    x : float
        Argument (any float; NaN gives NaN, ``-inf`` gives 0, ``+inf`` gives ``+inf``).

    Returns
    -------
    float
        ``omega(x) > 0`` with ``omega + ln(omega) = x``.
    """
    if math.isnan(x):
        return x
    if math.isinf(x):
        return x if x > 0.0 else 0.0
    if x < -50.0:  # omega = e^x (1 - e^x + ...): e^x is exact to double precision
        return math.exp(x)
    if x > 1e20:  # omega = x - ln x + ...: x is exact to double precision
        return x
    if x < -2.0:
        w = math.exp(x)
    elif x < 1.0:
        w = math.exp(2.0 * (x - 1.0) / 3.0)
    else:
        w = math.log(x)
        w = x - w + w / x
    w, r, wp1 = _fsc_step(x, w)
    if abs((2.0 * w * w - 8.0 * w - 1.0) * abs(r) ** 4) >= _FSC_TOLERANCE * 72.0 * abs(wp1) ** 6:
        w, r, wp1 = _fsc_step(x, w)
    return w


@kernel
def langevin(x: float) -> float:
    """Langevin function ``L(x) = coth(x) - 1/x`` (its series near 0).

    Parameters
    ----------
    x : float
        Argument.
    """
    if abs(x) < LANGEVIN_SERIES_LIMIT:
        x2 = x * x
        return x * (1.0 / 3.0 - x2 * (1.0 / 45.0 - x2 * (2.0 / 945.0 - x2 / 4725.0)))
    return 1.0 / math.tanh(x) - 1.0 / x


@kernel
def langevin_derivative(x: float) -> float:
    """``L'(x) = 1/x^2 - 1/sinh^2(x)`` (its series near 0).

    Parameters
    ----------
    x : float
        Argument.
    """
    if abs(x) < LANGEVIN_SERIES_LIMIT:
        x2 = x * x
        return 1.0 / 3.0 - x2 * (1.0 / 15.0 - x2 * (2.0 / 189.0 - x2 / 675.0))
    inv = 1.0 / x
    if abs(x) > 300.0:  # 1/sinh^2 below 1e-260
        return inv * inv
    s = 1.0 / math.sinh(x)
    return inv * inv - s * s


__all__ = ["LANGEVIN_SERIES_LIMIT", "wright_omega", "langevin", "langevin_derivative"]
