"""Lambert-W parametric hysteresis operator (liu2014, section 2, as corrected in NOTES section 1).

The operator maps an input ``r`` (the coil current, A) to an output ``y`` (the
effective, "magnetising" current, A). Parameters: ``l1`` > 0, the half-width of
the loop (the asymptotes are ``y = r - l1`` and ``y = r + l1``), and ``l2`` > 0,
the smoothness (how fast a branch converges to its asymptote; large ``l2`` is
nearly non-smooth). From the last reversal point ``(r0, y0)``:

* rising input (asymptote ``y = r - l1``), ``n = l1 - r0 + y0``::

      y = r - l1 + W(l2*n*exp(l2*(n - (r - r0)))) / l2

* falling input (asymptote ``y = r + l1``), ``m = l1 + r0 - y0``::

      y = r + l1 - W(l2*m*exp(l2*(m + (r - r0)))) / l2

Both are one formula in the direction ``d`` (+1 rising, -1 falling)::

      q = l1 - d*(r0 - y0)
      y = r - d*l1 + d * omega(ln(l2*q) + l2*(q - d*(r - r0))) / l2

with ``W(a*exp(b)) = omega(ln(a) + b)`` evaluated by the Wright omega function
(:func:`hyst_common.special.wright_omega`), which never overflows, so ``l2``
up to 1e4 works. ``q <= 0`` means the reversal point is on (or beyond) the
asymptote the branch approaches: the output is the asymptote itself.

The paper prints the two formulas under the opposite directions. With that
assignment a branch moves away from its asymptote, and after a long enough run
the next branch no longer passes through its reversal point (the principal
``W`` cannot return ``l2*n < -1``); the tests check this.

Properties (checked by the tests): ``y(r0) = y0`` on every branch; on a
branch ``0 < dy/dr <= 1``, so the output is continuous and moves with the
input; a state inside the band ``r - l1 <= y <= r + l1`` stays inside it.

State
-----
The state of ``n`` independent operators is a float array of shape ``(5, n)``
(shape ``(5,)`` for one operator) with rows :data:`R0`, :data:`Y0` (last
reversal point), :data:`DIRECTION` (+1, -1, or 0 before the first move),
:data:`R_LAST`, :data:`Y_LAST` (last input and output). An input equal to the
last input keeps the state. A change of direction makes the last sample the
new reversal point.

The operator is one compiled kernel, :func:`lambert_w_advance` (a block of
successive inputs of every operator, the state advanced in place); the
plant's substep loop and :func:`lambert_w_step` (one sample, a new state) call
it.
"""

from __future__ import annotations

import math

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import param, parameter_set
from hyst_common.special import wright_omega

#: Row indices of the operator state.
R0, Y0, DIRECTION, R_LAST, Y_LAST = range(5)


@parameter_set
class LambertWParams:
    """Parameters of the Lambert-W hysteresis operator.

    Attributes
    ----------
    l1 : float
        Half-width of the loop, A: the asymptotes are ``y = r -/+ l1``.
    l2 : float
        Smoothness, 1/A: the rate of convergence of a branch to its asymptote.
    """

    l1: float = param(0.02, "half-width of the hysteresis loop (asymptotes y = r -/+ l1)",
                      "A", 1e-6, 10.0)
    l2: float = param(10.0, "smoothness: rate of convergence of a branch to its asymptote",
                      "1/A", 1e-3, 1e4)


def lambert_w_initial_state(r: float | np.ndarray = 0.0,
                            y: float | np.ndarray | None = None) -> np.ndarray:
    """State of operators at rest at input ``r`` with output ``y``.

    Parameters
    ----------
    r : float or array_like of shape (n,)
        Input, A. Default 0 (demagnetised, with ``y = 0``).
    y : float or array_like, optional
        Output, A; default ``r`` (the centre of the loop). Should lie inside
        the band ``r - l1 <= y <= r + l1`` for the band property to hold.

    Returns
    -------
    numpy.ndarray
        Shape ``(5,)`` for scalar ``r``, ``(5, n)`` otherwise; direction 0.
    """
    r_arr = np.asarray(r, dtype=float)
    y_arr = r_arr.copy() if y is None else np.broadcast_to(np.asarray(y, dtype=float), r_arr.shape)
    zero = np.zeros_like(r_arr)
    return np.stack([r_arr, y_arr, zero, r_arr, y_arr]).astype(float)


@kernel
def branch_coefficients(r0: float, y0: float, direction: float, l1: float,
                        l2: float) -> tuple[float, float, float, float]:
    """Coefficients ``(a, b, c, e)`` of the branch ``y = r + a + b*omega(c + e*(r - r0))``.

    The one place where the branch formula lives (see the module docstring).

    Parameters
    ----------
    r0, y0 : float
        Reversal point, A.
    direction : float
        +1 (rising), -1 (falling); 0 gives ``y = r`` (callers replace it).
    l1 : float
        Loop half-width, A.
    l2 : float
        Smoothness, 1/A.

    Returns
    -------
    tuple of float
        ``a = -d*l1``, ``b = d/l2``, ``c = ln(l2*q) + l2*q``, ``e = -d*l2``
        with ``q = l1 - d*(r0 - y0)``; ``b = c = e = 0`` when ``q <= 0`` (on
        the asymptote) or ``d = 0``.
    """
    q = l1 - direction * (r0 - y0)
    if q > 0.0 and direction != 0.0:
        return -direction * l1, direction / l2, math.log(l2 * q) + l2 * q, -direction * l2
    return -direction * l1, 0.0, 0.0, 0.0


@kernel
def lambert_w_advance(x: np.ndarray, r: np.ndarray, l1: float, l2: float,
                      y: np.ndarray) -> None:
    """Advance independent operators over a block of successive inputs (in place).

    Parameters
    ----------
    x : numpy.ndarray, shape (5, n)
        Operator states (see the module docstring), advanced in place to the
        state after the last row of ``r``.
    r : numpy.ndarray, shape (S, n)
        ``S`` successive inputs of each operator, A.
    l1 : float
        Loop half-width, A (shared by all operators).
    l2 : float
        Smoothness, 1/A.
    y : numpy.ndarray, shape (S, n)
        Filled with the outputs, A.
    """
    for j in range(x.shape[1]):
        r0, y0, d = x[R0, j], x[Y0, j], x[DIRECTION, j]
        r_last, y_last = x[R_LAST, j], x[Y_LAST, j]
        a, b, c, e = branch_coefficients(r0, y0, d, l1, l2)
        for s in range(r.shape[0]):
            ri = r[s, j]
            if ri != r_last:  # an input equal to the last keeps the state
                step = 1.0 if ri > r_last else -1.0
                if step != d:  # a reversal: the last sample is the new reversal point
                    r0, y0, d = r_last, y_last, step
                    a, b, c, e = branch_coefficients(r0, y0, d, l1, l2)
                y_last = ri + a + b * wright_omega(c + e * (ri - r0))
                r_last = ri
            y[s, j] = y_last
        x[R0, j], x[Y0, j], x[DIRECTION, j] = r0, y0, d
        x[R_LAST, j], x[Y_LAST, j] = r_last, y_last


def lambert_w_step(x: np.ndarray, r: np.ndarray | float,
                   p: LambertWParams) -> tuple[np.ndarray, np.ndarray]:
    """Advance independent operators by one input sample (:func:`lambert_w_advance`).

    Parameters
    ----------
    x : numpy.ndarray, shape (5, n) or (5,)
        Operator states (see module docstring); not changed.
    r : array_like, shape (n,) or scalar
        New inputs, A.
    p : LambertWParams
        Operator parameters (shared by all operators).

    Returns
    -------
    x_new : numpy.ndarray
        New states, same shape as ``x``.
    y : numpy.ndarray
        Outputs, A, shape ``(n,)`` (or ``()`` for ``x`` of shape (5,)).
    """
    x = np.asarray(x, dtype=float)
    x_new = x.reshape(5, -1).copy()
    r_row = np.broadcast_to(np.asarray(r, dtype=float), x_new[0].shape).reshape(1, -1)
    y = np.empty_like(r_row)
    lambert_w_advance(x_new, np.ascontiguousarray(r_row), p.l1, p.l2, y)
    return x_new.reshape(x.shape), y.reshape(x.shape[1:])


__all__ = ["R0", "Y0", "DIRECTION", "R_LAST", "Y_LAST", "LambertWParams",
           "lambert_w_initial_state", "branch_coefficients", "lambert_w_advance",
           "lambert_w_step"]
