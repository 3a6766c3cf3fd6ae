"""Backlash (play operator): the emulated dispersion of the LATM bench (ja_nn paper, 2.2).

A play operator of width ``w`` maps an input ``x`` to an output ``y`` that
holds while the input moves inside the band ``[y - w/2, y + w/2]`` and is
dragged by the input at the band's edge::

    y_k = min(max(y_{k-1}, x_k - w/2), x_k + w/2)

This is the exact operator for an input that is monotone between the
samples it is evaluated at (the output only depends on the input's
extremes). ``w = 0`` is the identity. After a reversal the output holds
until the input has moved back by ``w``, so a backlash before a hysteretic
motor widens its loop by ``w`` and lowers its height (the output peaks at
``x_max - w/2``), as the paper's figure 2 shows. Widths 0 to 50 mA in 5 mA
steps make the paper's 11 dispersion data sets.
"""

from __future__ import annotations

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import param, parameter_set


@parameter_set
class BacklashParams:
    """Width of the play band (the emulated dispersion).

    Attributes
    ----------
    width_a : float
        Full width ``w`` of the play band, A: after a reversal the output
        holds until the input has moved back by ``w``.
    """

    width_a: float = param(0.0, "full width of the backlash play band (dispersion)", "A",
                           0.0, 1.0)


@kernel
def play(y: float, x: float, half_width: float) -> float:
    """One step of the play operator.

    Parameters
    ----------
    y : float
        Previous output.
    x : float
        New input (same unit as ``y``).
    half_width : float
        Half the band width, ``w/2`` (>= 0).

    Returns
    -------
    float
        New output ``min(max(y, x - w/2), x + w/2)``.
    """
    lower = x - half_width
    if y < lower:
        return lower
    upper = x + half_width
    if y > upper:
        return upper
    return y


def play_sequence(x: np.ndarray, width: float, y0: float = 0.0) -> np.ndarray:
    """Play operator applied to a whole input sequence.

    Parameters
    ----------
    x : array_like, shape (N,)
        Input samples.
    width : float
        Full band width ``w``.
    y0 : float, optional
        Output before the first sample.

    Returns
    -------
    numpy.ndarray, shape (N,)
        Output samples.
    """
    out = np.empty(len(x))
    _play_all(np.asarray(x, dtype=float), 0.5 * width, float(y0), out)
    return out


@kernel
def plays_update(state: np.ndarray, x: float, half_widths: np.ndarray) -> None:
    """A bank of play operators driven by one input: :func:`play` of each, in place.

    Parameters
    ----------
    state : numpy.ndarray, shape (n,)
        Outputs of the plays; advanced in place.
    x : float
        New input (same unit).
    half_widths : numpy.ndarray, shape (n,)
        Half band width of each play (>= 0).
    """
    for i in range(state.shape[0]):
        state[i] = play(state[i], x, half_widths[i])


@kernel
def plays_advance(state: np.ndarray, x: float, half_widths: np.ndarray) -> np.ndarray:
    """:func:`plays_update` into a new array (``state`` is not changed).

    Parameters
    ----------
    state : numpy.ndarray, shape (n,)
        Outputs of the plays before.
    x : float
        New input (same unit).
    half_widths : numpy.ndarray, shape (n,)
        Half band width of each play (>= 0).

    Returns
    -------
    numpy.ndarray, shape (n,)
        Outputs of the plays after.
    """
    out = state.copy()
    plays_update(out, x, half_widths)
    return out


@kernel
def weighted_sum(weights: np.ndarray, values: np.ndarray) -> float:
    """``sum_i weights[i] * values[i]``, added in index order (as Python's ``sum`` would)."""
    total = 0.0
    for i in range(values.shape[0]):
        total += weights[i] * values[i]
    return total


@kernel
def plain_sum(values: np.ndarray) -> float:
    """``sum_i values[i]``, added in index order (as Python's ``sum`` would)."""
    total = 0.0
    for i in range(values.shape[0]):
        total += values[i]
    return total


@kernel
def _play_all(x: np.ndarray, half_width: float, y: float, out: np.ndarray) -> None:
    for j in range(x.shape[0]):
        y = play(y, x[j], half_width)
        out[j] = y


__all__ = ["BacklashParams", "play", "play_sequence", "plays_update", "plays_advance", "weighted_sum", "plain_sum"]
