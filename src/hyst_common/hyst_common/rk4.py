"""Classical fourth-order Runge-Kutta over a monotone move, sub-stepped: one kernel.

The Jiles-Atherton direct model (the plant's, in ``H``), its inverse (the
controller's, in ``B``) and the Bouc-Wen model (the plant's, ``z`` in its
input, clipped to its bound) integrate ``dm/dx`` over a monotone move of
their input ``x`` the same way and differ only in the slope. The loop is
written once here, in :func:`rk4_monotone_advance`, which takes the slope
kernel as an argument. It is inlined into each compiled caller (numba IR
inlining), so the slope is a constant of the caller and called directly,
not through a pointer, and the caller stays cacheable. The plant and the
controller packages both import it from here (the controller never imports
plant code).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from .jit import kernel


@kernel(inline=True)
def rk4_monotone_advance(slope: Callable[[float, float, float, Any], float],
                         x0: float, m0: float, x1: float, c: Any, max_step: float,
                         m_bound: float) -> float:
    """State ``m`` after a monotone move of the input from ``x0`` to ``x1``.

    Classical RK4 in ``x`` over ``n = ceil(|x1 - x0| / max_step)`` (at least
    one) equal steps, with the direction ``delta = sign(x1 - x0)`` fixed over
    the move, the state clipped to ``[-m_bound, m_bound]`` after each step.

    Parameters
    ----------
    slope : kernel
        ``slope(x, m, delta, c) -> dm/dx``, a compiled kernel (:func:`~hyst_common.jit.kernel`).
    x0, m0 : float
        Input and state at the start.
    x1 : float
        Input at the end.
    c : numpy.ndarray or tuple of float
        The model's constants, passed on to ``slope``.
    max_step : float
        Largest input increment of one RK4 step (> 0).
    m_bound : float
        Bound of ``|m|`` (``numpy.inf``: none; a finite state is then
        unchanged by the clip, bit for bit).

    Returns
    -------
    float
        The state at ``x1`` (``m0`` if ``x1 == x0``).
    """
    dx = x1 - x0
    if dx == 0.0:
        return m0
    delta = 1.0 if dx > 0.0 else -1.0
    n = max(1, math.ceil(abs(dx) / max_step))
    step = dx / n
    half = 0.5 * step
    sixth = step / 6.0
    m = m0
    for j in range(n):
        x = x0 + j * step
        s1 = slope(x, m, delta, c)
        s2 = slope(x + half, m + half * s1, delta, c)
        s3 = slope(x + half, m + half * s2, delta, c)
        s4 = slope(x + step, m + step * s3, delta, c)
        m = min(max(m + sixth * (s1 + 2.0 * s2 + 2.0 * s3 + s4), -m_bound), m_bound)
    return m


__all__ = ["rk4_monotone_advance"]
