"""Prandtl-Ishlinskii (PI) hysteresis: a weighted sum of play operators.

The output is a weighted superposition of play (backlash) operators of
thresholds ``r_i >= 0`` (half widths of the play bands)::

    y = sum_i w_i * P_{r_i}[x],    P_r: y_k = min(max(y_{k-1}, x_k - r), x_k + r)

The play of threshold 0 is the identity, so ``w_0`` with ``r_0 = 0`` is the
linear part of the model. With positive weights the model is rate
independent, its loops are counter-clockwise (the output lags the input) and
it has the wiping-out and congruency properties; the ascending branch of the
major loop from a reversal at ``x_min`` is
``y = sum_i w_i (x_min + r_i) + sum_{i: x - x_min > 2 r_i} w_i (x - x_min - 2 r_i)``.
Each play is exact for an input that is monotone between the samples it is
evaluated at (see :mod:`..backlash`, whose :func:`~..backlash.play` it
reuses), so the sampled model is exact for a piecewise-monotone input.

Units: the input is the amplifier's output voltage (V, or the normalised
unit of a normalised bench); the thresholds share its unit; the weights are
dimensionless, so the output has the input's unit too and the stage model
scales it to metres.

Defaults: ten plays with thresholds 0, 7, ..., 63 V (up to 45 % of the 140 V
drive span of the LS-SVM paper's piezo stage) and weights decaying from 0.55
for the linear play: a bench choice with a loop width of about 15 % of the
travel over the full range, typical of a stack piezo in open loop (the
figure is printed by ``hyst_compare --plants``).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from hyst_common.params import ParameterError, param, parameter_set

from ..backlash import plays_advance, weighted_sum


@parameter_set
class PrandtlIshlinskiiParams:
    """Thresholds and weights of the play operators.

    Attributes
    ----------
    thresholds : tuple of float
        Play thresholds ``r_i`` (half widths of the bands), input unit (V);
        ascending, the first usually 0 (the linear part).
    weights : tuple of float
        Weights ``w_i`` (dimensionless), one per threshold.
    """

    thresholds: tuple = param((0.0, 7.0, 14.0, 21.0, 28.0, 35.0, 42.0, 49.0, 56.0, 63.0),
                              "play thresholds r_i (half band widths), ascending", "V",
                              0.0, 1e4)
    weights: tuple = param((0.55, 0.09, 0.08, 0.07, 0.06, 0.05, 0.04, 0.03, 0.02, 0.01),
                           "weights w_i of the plays (one per threshold)", "", 0.0, 1e3)

    def validate(self) -> None:
        """Same number of thresholds and weights (at least one); thresholds ascending."""
        object.__setattr__(self, "thresholds", tuple(float(r) for r in self.thresholds))
        object.__setattr__(self, "weights", tuple(float(w) for w in self.weights))
        if not self.thresholds or len(self.thresholds) != len(self.weights):
            raise ParameterError(
                f"parameters 'thresholds' ({len(self.thresholds)}) and 'weights' "
                f"({len(self.weights)}) must have the same, non-zero length")
        if any(b < a for a, b in zip(self.thresholds, self.thresholds[1:])):
            raise ParameterError("parameter 'thresholds' must be ascending")

    @cached_property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Thresholds and weights as read-only float arrays (what the kernels take)."""
        r, w = np.array(self.thresholds, dtype=float), np.array(self.weights, dtype=float)
        r.flags.writeable = w.flags.writeable = False
        return r, w


def pi_initial_state(p: PrandtlIshlinskiiParams, x0: float = 0.0) -> np.ndarray:
    """Plays at rest at ``x0`` (virgin state: every play output equals ``x0``).

    Parameters
    ----------
    p : PrandtlIshlinskiiParams
        Model parameters.
    x0 : float, optional
        Initial input, V.
    """
    return np.full(len(p.thresholds), float(x0))


def pi_advance(state: np.ndarray, x: float, p: PrandtlIshlinskiiParams) -> np.ndarray:
    """Play outputs after the input moved (monotonically) to ``x``.

    Parameters
    ----------
    state : numpy.ndarray, shape (n,)
        Play outputs before, V (not modified: the state after is a new array).
    x : float
        New input, V.
    p : PrandtlIshlinskiiParams
        Model parameters.
    """
    return plays_advance(state, float(x), p.arrays[0])


def pi_output(state: np.ndarray, p: PrandtlIshlinskiiParams) -> float:
    """Model output ``sum_i w_i y_i`` of a state, V."""
    return weighted_sum(p.arrays[1], state)


def pi_sequence(x: np.ndarray, p: PrandtlIshlinskiiParams, x0: float = 0.0) -> np.ndarray:
    """Output of the model for a whole input sequence (from the virgin state at ``x0``).

    Parameters
    ----------
    x : array_like, shape (N,)
        Input samples, V.
    p : PrandtlIshlinskiiParams
        Model parameters.
    x0 : float, optional
        Input of the virgin state, V.
    """
    s = pi_initial_state(p, x0)
    out = np.empty(len(x))
    for k, v in enumerate(np.asarray(x, dtype=float).tolist()):
        s = pi_advance(s, v, p)
        out[k] = pi_output(s, p)
    return out


__all__ = ["PrandtlIshlinskiiParams", "pi_initial_state", "pi_advance", "pi_output",
           "pi_sequence"]
