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
(``scipy.special.wrightomega``), which never overflows, so ``l2`` up to 1e4
works. ``q <= 0`` means the reversal point is on (or beyond) the asymptote the
branch approaches: the output is the asymptote itself.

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
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import wrightomega

from hyst_interfaces.params import param, parameter_set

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


def _evaluate(r: np.ndarray, r0: np.ndarray | float, a: np.ndarray | float,
              b: np.ndarray | float, c: np.ndarray | float, e: np.ndarray | float) -> np.ndarray:
    """``r + a + b*omega(c + e*(r - r0))`` elementwise (see :func:`branch_coefficients`)."""
    return r + a + b * wrightomega(c + e * (r - r0))


def lambert_w_branch(r: np.ndarray | float, r0: float, y0: float, direction: float,
                     p: LambertWParams) -> np.ndarray:
    """Output on the branch leaving the reversal point ``(r0, y0)`` in ``direction``.

    Parameters
    ----------
    r : array_like
        Inputs, A.
    r0, y0 : float
        Reversal point, A.
    direction : float
        +1 (rising branch) or -1 (falling branch).
    p : LambertWParams
        Operator parameters.

    Returns
    -------
    numpy.ndarray
        Outputs ``y``, A.
    """
    coefficients = branch_coefficients(r0, y0, direction, p.l1, p.l2)
    return _evaluate(np.asarray(r, dtype=float), r0, *coefficients)


def _turn(r0: float, y0: float, d: float, r_last: float, y_last: float,
          r: float) -> tuple[float, float, float]:
    """Reversal point and direction for a move from ``r_last`` to ``r``."""
    if r > r_last:
        step = 1.0
    elif r < r_last:
        step = -1.0
    else:
        return r0, y0, d
    if step != d:
        return r_last, y_last, step
    return r0, y0, d


def _advance(x: np.ndarray, r: np.ndarray, r_end: list[float],
             p: LambertWParams) -> tuple[np.ndarray, np.ndarray]:
    """Shared body of the per-sample and block forms; ``x`` is (5, n), ``r`` (..., n)."""
    r0s, y0s, ds, r_lasts, y_lasts = x.tolist()
    l1, l2 = p.l1, p.l2
    rows: list[list[float]] = [[], [], [], [], [], [], []]
    for j, r_new in enumerate(r_end):
        r0, y0, d = _turn(r0s[j], y0s[j], ds[j], r_lasts[j], y_lasts[j], r_new)
        for row, value in zip(rows, (r0, y0, d, *branch_coefficients(r0, y0, d, l1, l2))):
            row.append(value)
    r0v, _, _, a, b, c, e = np.array(rows)
    y = _evaluate(r, r0v, a, b, c, e)
    first = r.reshape(-1, len(r_end))[0].tolist()
    if any(f == last for f, last in zip(first, r_lasts)):
        y = np.where(r == x[R_LAST], x[Y_LAST], y)  # inputs repeating the last keep the state
    return np.array([rows[0], rows[1], rows[2], r_end, y.reshape(-1, len(r_end))[-1].tolist()]), y


def lambert_w_step(x: np.ndarray, r: np.ndarray | float,
                   p: LambertWParams) -> tuple[np.ndarray, np.ndarray]:
    """Advance independent operators by one input sample.

    Parameters
    ----------
    x : numpy.ndarray, shape (5, n) or (5,)
        Operator states (see module docstring).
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
    x2 = x.reshape(5, -1)
    r2 = np.broadcast_to(np.asarray(r, dtype=float), x2[0].shape)
    x_new, y = _advance(x2, r2, r2.tolist(), p)
    return x_new.reshape(x.shape), y.reshape(x.shape[1:])


def lambert_w_monotone_block(x: np.ndarray, r: np.ndarray,
                             p: LambertWParams) -> tuple[np.ndarray, np.ndarray]:
    """Advance independent operators over a block of inputs monotone per operator.

    Equal (to rounding) to calling :func:`lambert_w_step` row by row, with one
    vectorised Wright-omega call. Precondition: each column of ``r``, preceded
    by the last input of the state, is monotone (non-strictly), as the substep
    currents of a first-order amplifier within one sample are. Then the
    direction of the whole column is that of its last entry, a reversal can
    only happen at its first move, and entries equal to the last input are the
    leading ones, which keep the state.

    Parameters
    ----------
    x : numpy.ndarray, shape (5, n)
        Operator states.
    r : numpy.ndarray, shape (S, n)
        ``S`` successive inputs of each operator, A.
    p : LambertWParams
        Operator parameters.

    Returns
    -------
    x_new : numpy.ndarray, shape (5, n)
        States after the last row.
    y : numpy.ndarray, shape (S, n)
        Outputs, A.
    """
    return _advance(x, r, r[-1].tolist(), p)


def lambert_w_monotone_lists(x: tuple[tuple[float, ...], ...], r: list[list[float]],
                             l1: float, l2: float
                             ) -> tuple[tuple[tuple[float, ...], ...], list[list[float]]]:
    """:func:`lambert_w_monotone_block` on plain floats: the plant's per-sample form.

    The same arithmetic, operation for operation, as
    :func:`lambert_w_monotone_block` (so the results are bit-identical), with
    the state and inputs as Python floats and one Wright-omega call for every
    operator's inputs together; no numpy arrays are made for the state. Same
    precondition: each input column, preceded by the last input of the state,
    is monotone (non-strictly).

    Parameters
    ----------
    x : tuple of 5 tuples of float
        Operator states, ``x[row][j]`` for the rows :data:`R0` ... :data:`Y_LAST`
        (the layout of the ``(5, n)`` array state).
    r : list of n lists of float
        Successive inputs of each operator (one list per operator), A.
    l1 : float
        Loop half-width, A.
    l2 : float
        Smoothness, 1/A.

    Returns
    -------
    x_new : tuple of 5 tuples of float
        States after the last input.
    y : list of n lists of float
        Outputs, A, one list per operator.
    """
    if len(r) == 1:
        return _monotone_list_one(x, r[0], l1, l2)
    if len(r) == 2:
        return _monotone_list_two(x, r[0], r[1], l1, l2)
    # more operators than the plant's one or two: the general bookkeeping
    r0s, y0s, ds, r_lasts, y_lasts = x
    turns = [_turn(r0s[j], y0s[j], ds[j], r_lasts[j], y_lasts[j], column[-1])
             for j, column in enumerate(r)]
    coefficients = [branch_coefficients(r0, y0, d, l1, l2) for r0, y0, d in turns]
    args: list[float] = []
    for (r0, _, _), (_, _, c, e), column in zip(turns, coefficients, r):
        args += [c + e * (ri - r0) for ri in column]
    omega = wrightomega(args).tolist()  # one call for every operator
    y: list[list[float]] = []
    start = 0
    for column, (a, b, _, _), r_last, y_last in zip(r, coefficients, r_lasts, y_lasts):
        stop = start + len(column)
        yj = [ri + a + b * w for ri, w in zip(column, omega[start:stop])]
        if column[0] == r_last:
            _hold_leading(column, yj, r_last, y_last)
        y.append(yj)
        start = stop
    r0_new, y0_new, d_new = zip(*turns)
    x_new = (r0_new, y0_new, d_new, tuple([c[-1] for c in r]), tuple([yj[-1] for yj in y]))
    return x_new, y


def _hold_leading(column: list[float], y: list[float], r_last: float, y_last: float) -> None:
    """Leading inputs that repeat the state's last input keep its output (in place)."""
    for s, ri in enumerate(column):
        if ri != r_last:
            break
        y[s] = y_last


def _monotone_list_one(x: tuple[tuple[float, ...], ...], column: list[float], l1: float,
                       l2: float) -> tuple[tuple[tuple[float, ...], ...], list[list[float]]]:
    """:func:`lambert_w_monotone_lists` of one operator (the same arithmetic, less bookkeeping)."""
    (r0_old,), (y0_old,), (d_old,), (r_last,), (y_last,) = x
    r0, y0, d = _turn(r0_old, y0_old, d_old, r_last, y_last, column[-1])
    a, b, c, e = branch_coefficients(r0, y0, d, l1, l2)
    omega = wrightomega([c + e * (ri - r0) for ri in column]).tolist()
    y = [ri + a + b * w for ri, w in zip(column, omega)]
    if column[0] == r_last:
        _hold_leading(column, y, r_last, y_last)
    return ((r0,), (y0,), (d,), (column[-1],), (y[-1],)), [y]


def _monotone_list_two(x: tuple[tuple[float, ...], ...], col1: list[float], col2: list[float],
                       l1: float, l2: float
                       ) -> tuple[tuple[tuple[float, ...], ...], list[list[float]]]:
    """:func:`lambert_w_monotone_lists` of two operators (the same arithmetic, unrolled)."""
    (r0a, r0b), (y0a, y0b), (da, db), (r_lasta, r_lastb), (y_lasta, y_lastb) = x
    r0a, y0a, da = _turn(r0a, y0a, da, r_lasta, y_lasta, col1[-1])
    r0b, y0b, db = _turn(r0b, y0b, db, r_lastb, y_lastb, col2[-1])
    aa, ba, ca, ea = branch_coefficients(r0a, y0a, da, l1, l2)
    ab, bb, cb, eb = branch_coefficients(r0b, y0b, db, l1, l2)
    args = [ca + ea * (ri - r0a) for ri in col1]
    args += [cb + eb * (ri - r0b) for ri in col2]
    omega = wrightomega(args).tolist()  # one call for both operators
    n1 = len(col1)
    y1 = [ri + aa + ba * w for ri, w in zip(col1, omega)]
    y2 = [ri + ab + bb * w for ri, w in zip(col2, omega[n1:])]
    if col1[0] == r_lasta:
        _hold_leading(col1, y1, r_lasta, y_lasta)
    if col2[0] == r_lastb:
        _hold_leading(col2, y2, r_lastb, y_lastb)
    return ((r0a, r0b), (y0a, y0b), (da, db), (col1[-1], col2[-1]), (y1[-1], y2[-1])), [y1, y2]


def lambert_w_sequence(r: np.ndarray, p: LambertWParams,
                       x0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Output of one operator for a whole input sequence.

    The input is split into monotone runs (samples that repeat the previous
    value keep the state and are filled afterwards); each run is evaluated with
    one vectorised Wright-omega call. Equal (to ~1e-12) to
    :func:`lambert_w_step` sample by sample.

    Parameters
    ----------
    r : array_like, shape (N,)
        Input sequence, A.
    p : LambertWParams
        Operator parameters.
    x0 : numpy.ndarray, shape (5,), optional
        Initial state; default :func:`lambert_w_initial_state` at ``r = 0``.

    Returns
    -------
    y : numpy.ndarray, shape (N,)
        Output sequence, A.
    x_end : numpy.ndarray, shape (5,)
        State after the last sample.
    """
    r = np.asarray(r, dtype=float).ravel()
    x = lambert_w_initial_state(0.0) if x0 is None else np.asarray(x0, dtype=float).reshape(5)
    r0, y0, d, r_last, y_last = (float(v) for v in x)
    if r.size == 0:
        return np.empty(0), x.copy()
    previous = np.concatenate(([r_last], r[:-1]))
    step_dir = np.sign(r - previous)
    moving_idx = np.flatnonzero(step_dir != 0.0)
    if moving_idx.size == 0:
        return np.full(r.shape, y_last), x.copy()
    run_dir = step_dir[moving_idx]
    cuts = np.flatnonzero(np.diff(run_dir) != 0.0) + 1
    starts = np.concatenate(([0], cuts))
    ends = np.concatenate((cuts, [moving_idx.size]))
    r_moving = r[moving_idx]
    y_moving = np.empty(moving_idx.size)
    for first, stop in zip(starts.tolist(), ends.tolist()):
        if run_dir[first] != d:
            r0 = float(previous[moving_idx[first]])
            y0 = float(y_moving[first - 1]) if first > 0 else y_last
            d = float(run_dir[first])
        y_moving[first:stop] = lambert_w_branch(r_moving[first:stop], r0, y0, d, p)
    # samples that repeat the previous input keep the previous output
    source = np.full(r.size, -1)
    source[moving_idx] = np.arange(moving_idx.size)
    source = np.maximum.accumulate(source)
    y = np.where(source >= 0, y_moving[np.maximum(source, 0)], y_last)
    return y, np.array([r0, y0, d, r[-1], y[-1]])
