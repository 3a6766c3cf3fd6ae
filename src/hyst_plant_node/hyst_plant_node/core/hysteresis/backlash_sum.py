"""A sum of backlash operators: the hysteresis of example 2 of the hysteretic-operator paper.

The paper simulates the hysteresis of its example plant as ``N = 50``
backlash operators whose dead-band widths ``d_i`` are evenly spread over
``[0.02, 1]``, all starting at zero::

    u = H[v] = sum_i c u_i,   u_i: holds inside [v - d_i/2, v + d_i/2], dragged at its edges

(the paper's ``u_i = v - d_i/2`` while ``v`` rises and pushes it,
``v + d_i/2`` while it falls, unchanged otherwise). Each operator is
:func:`..backlash.play` with half width ``d_i / 2``. The paper sums the
operators (``c = 1``); the bench scales the sum by ``c = total_weight / N``
so that ``total_weight = N`` is the paper's plain sum and the default
``total_weight = 1`` is their mean (a hysteresis of unit slope far from a
reversal; the plant's static gain then sets the output scale).

Units: the paper's are normalised; the bench calls the input unit V (the
amplifier output) and documents the plant in normalised units
(``docs/models/backlash_sum.md``).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, param, parameter_set

from ..backlash import plain_sum, plays_advance


@parameter_set
class BacklashSumParams:
    """Number, dead-band widths and weight of the backlash operators.

    Attributes
    ----------
    n_operators : int
        ``N``.
    width_min, width_max : float
        Dead-band widths ``d_1`` and ``d_N`` (evenly spread in between), input unit.
    total_weight : float
        Sum of the operator weights (each ``total_weight / N``); ``N``: the paper's plain sum.
    """

    n_operators: int = param(50, "number of backlash operators N", "", 1, 10000)
    width_min: float = param(0.02, "smallest dead-band width d_1", "V", 0.0, 1e4)
    width_max: float = param(1.0, "largest dead-band width d_N", "V", 0.0, 1e4)
    total_weight: float = param(1.0, "sum of the operator weights (N: the paper's plain sum)",
                                "", 1e-6, 1e6)

    def validate(self) -> None:
        """``width_min <= width_max``."""
        if self.width_min > self.width_max:
            raise ParameterError(
                f"parameter 'width_min' = {self.width_min!r} must not exceed "
                f"'width_max' = {self.width_max!r}")

    @cached_property
    def half_widths(self) -> np.ndarray:
        """Half widths ``d_i / 2`` of the operators, a read-only float array."""
        half = 0.5 * backlash_widths(self)
        half.flags.writeable = False
        return half


def backlash_widths(p: BacklashSumParams) -> np.ndarray:
    """Dead-band widths ``d_i``, evenly spread over ``[width_min, width_max]``."""
    return np.linspace(p.width_min, p.width_max, p.n_operators)


def backlash_half_widths(p: BacklashSumParams) -> np.ndarray:
    """Half widths ``d_i / 2`` of the operators (what :func:`..backlash.play` takes; read-only,
    computed once per parameter set)."""
    return p.half_widths


def backlash_sum_initial_state(p: BacklashSumParams) -> np.ndarray:
    """All operator outputs at zero (the paper's initial state)."""
    return np.zeros(p.n_operators)


def backlash_sum_advance(state: np.ndarray, v: float, half_widths: np.ndarray) -> np.ndarray:
    """Operator outputs after the input moved (monotonically) to ``v``.

    Parameters
    ----------
    state : numpy.ndarray, shape (N,)
        Operator outputs ``u_i`` before (not modified: the state after is a new array).
    v : float
        New input.
    half_widths : numpy.ndarray, shape (N,)
        ``d_i / 2`` (:func:`backlash_half_widths`, computed once).
    """
    return plays_advance(state, float(v), half_widths)


def backlash_sum_weight(p: BacklashSumParams) -> float:
    """``c = total_weight / N``, the weight of each operator."""
    return p.total_weight / p.n_operators


@kernel
def backlash_sum_output_of(state: np.ndarray, weight: float) -> float:
    """``H = c * sum_i u_i`` of the operator outputs ``state`` (``c``: :func:`backlash_sum_weight`)."""
    return weight * plain_sum(state)


def backlash_sum_output(state: np.ndarray, p: BacklashSumParams) -> float:
    """``H = (total_weight / N) * sum_i u_i`` (:func:`backlash_sum_output_of`)."""
    return backlash_sum_output_of(state, backlash_sum_weight(p))


def backlash_sum_sequence(v: np.ndarray, p: BacklashSumParams) -> np.ndarray:
    """Output for a whole input sequence, from the zero state.

    Parameters
    ----------
    v : array_like, shape (M,)
        Input samples.
    p : BacklashSumParams
        Model parameters.
    """
    half = backlash_half_widths(p)
    s = backlash_sum_initial_state(p)
    out = np.empty(len(v))
    for k, x in enumerate(np.asarray(v, dtype=float).tolist()):
        s = backlash_sum_advance(s, x, half)
        out[k] = backlash_sum_output(s, p)
    return out


__all__ = ["BacklashSumParams", "backlash_widths", "backlash_half_widths", "backlash_sum_weight",
           "backlash_sum_output_of",
           "backlash_sum_initial_state", "backlash_sum_advance", "backlash_sum_output",
           "backlash_sum_sequence"]
