"""Rate-independent hysteresis operators, selectable as the core of a plant (no rclpy).

Every hysteresis model of the bench lives in this package. The two current-driven
cores of the magnetic plants, :mod:`.lambert_w` (the liu2014 operator) and
:mod:`.jiles_atherton` (the JA model, the LATM's control-case truth and the
reluctance actuator's ``ja`` option), keep their block kernels (many cores
advanced in place over a block of substep currents) for those plants; the
Preisach model serves both: the dispatch below and its kernel
:func:`.preisach.preisach_advance_of`, which the LATM plant calls.

Four models, each a frozen parameter set plus state-passing functions
(state in, state out; the state is a float array, Bouc-Wen's the pair ``(x, z)``;
the model bodies are compiled kernels, :mod:`hyst_common.jit`):

:mod:`.prandtl_ishlinskii`
    weighted sum of play operators (``prandtl_ishlinskii``);
:mod:`.bouc_wen`
    Bouc-Wen differential model, integrated in the input (``bouc_wen``);
:mod:`.backlash_sum`
    sum of backlash operators with spread dead-bands, example 2 of the
    hysteretic-operator paper (``backlash_sum``).

:class:`HysteresisParams` selects one by name (parameter ``model``) and holds
the parameters of all four; :func:`hysteresis_initial_state`,
:func:`hysteresis_advance` and :func:`hysteresis_output` dispatch on it. All
of them take the input in the unit of the amplifier output (V) and return an
output in the same unit; every model is exact for an input that is monotone
between the instants it is evaluated at. The plant that uses them is
:mod:`..hysteretic_stage`.
"""

from __future__ import annotations

from typing import Union

import numpy as np

from hyst_common.params import group, param, parameter_set

from .backlash_sum import (BacklashSumParams, backlash_half_widths, backlash_sum_advance,
                           backlash_sum_initial_state, backlash_sum_output)
from .bouc_wen import BoucWenParams, bouc_wen_advance, bouc_wen_initial_state, bouc_wen_output
from .prandtl_ishlinskii import (PrandtlIshlinskiiParams, pi_advance, pi_initial_state,
                                 pi_output)
from .preisach import PreisachParams, preisach_advance, preisach_initial_state, preisach_output

PRANDTL_ISHLINSKII = "prandtl_ishlinskii"
BOUC_WEN = "bouc_wen"
BACKLASH_SUM = "backlash_sum"
PREISACH = "preisach"
#: The selectable models, by name.
HYSTERESIS_MODELS: tuple[str, ...] = (PRANDTL_ISHLINSKII, BOUC_WEN, BACKLASH_SUM, PREISACH)


@parameter_set
class HysteresisParams:
    """Which hysteresis model, and the parameters of each (group ``hysteresis``).

    Attributes
    ----------
    model : str
        One of :data:`HYSTERESIS_MODELS`.
    prandtl_ishlinskii, bouc_wen, backlash_sum, preisach
        Parameters of each model (only the selected one is used).
    """

    model: str = param(PRANDTL_ISHLINSKII, "hysteresis model", choices=HYSTERESIS_MODELS)
    prandtl_ishlinskii: PrandtlIshlinskiiParams = group(PrandtlIshlinskiiParams)
    bouc_wen: BoucWenParams = group(BoucWenParams)
    backlash_sum: BacklashSumParams = group(BacklashSumParams)
    preisach: PreisachParams = group(PreisachParams)


#: A model's state: a float array (the plays' outputs) or the pair ``(x, z)`` (Bouc-Wen).
HysteresisState = Union[np.ndarray, tuple[float, float]]


def hysteresis_initial_state(p: HysteresisParams, x0: float = 0.0) -> HysteresisState:
    """Virgin state of the selected model at input ``x0`` (V; the backlash sum starts at 0).

    Parameters
    ----------
    p : HysteresisParams
        Selection and parameters.
    x0 : float, optional
        Initial input, V.
    """
    if p.model == PRANDTL_ISHLINSKII:
        return pi_initial_state(p.prandtl_ishlinskii, x0)
    if p.model == BOUC_WEN:
        return bouc_wen_initial_state(p.bouc_wen, x0)
    if p.model == PREISACH:
        return preisach_initial_state(p.preisach, x0)
    return backlash_sum_initial_state(p.backlash_sum)


def hysteresis_advance(state: HysteresisState, x: float, p: HysteresisParams,
                       dt: float = 0.0) -> HysteresisState:
    """State of the selected model after its input moved (monotonically) to ``x``.

    Parameters
    ----------
    state : HysteresisState
        State before (not modified).
    x : float
        New input, V.
    p : HysteresisParams
        Selection and parameters.
    dt : float, optional
        Time since the last input, s: the rate-dependent (eddy) term of the
        Preisach model; the rate-independent models ignore it (0: off).
    """
    if p.model == PRANDTL_ISHLINSKII:
        return pi_advance(state, x, p.prandtl_ishlinskii)
    if p.model == BOUC_WEN:
        return bouc_wen_advance(state, x, p.bouc_wen)
    if p.model == PREISACH:
        return preisach_advance(state, x, p.preisach, dt)
    return backlash_sum_advance(state, x, backlash_half_widths(p.backlash_sum))


def hysteresis_output(state: HysteresisState, p: HysteresisParams) -> float:
    """Output of the selected model in a state, V."""
    if p.model == PRANDTL_ISHLINSKII:
        return pi_output(state, p.prandtl_ishlinskii)
    if p.model == BOUC_WEN:
        return bouc_wen_output(state, p.bouc_wen)
    if p.model == PREISACH:
        return preisach_output(state, p.preisach)
    return backlash_sum_output(state, p.backlash_sum)


def hysteresis_sequence(x: np.ndarray, p: HysteresisParams, x0: float = 0.0) -> np.ndarray:
    """Output of the selected model for a whole input sequence, from its virgin state.

    Parameters
    ----------
    x : array_like, shape (N,)
        Input samples, V.
    p : HysteresisParams
        Selection and parameters.
    x0 : float, optional
        Initial input, V.
    """
    s = hysteresis_initial_state(p, x0)
    out = np.empty(len(x))
    for k, v in enumerate(np.asarray(x, dtype=float).tolist()):
        s = hysteresis_advance(s, v, p)
        out[k] = hysteresis_output(s, p)
    return out


__all__ = ["PRANDTL_ISHLINSKII", "BOUC_WEN", "BACKLASH_SUM", "PREISACH",
           "HYSTERESIS_MODELS", "HysteresisParams", "HysteresisState", "PrandtlIshlinskiiParams",
           "BoucWenParams", "BacklashSumParams", "PreisachParams",
           "hysteresis_initial_state", "hysteresis_advance", "hysteresis_output",
           "hysteresis_sequence"]
