"""Inverse Jiles-Atherton model (Sadowski et al. 2002; ja_nn paper eq. 3-4, NOTES section 3).

The controller's own model of the LATM's hysteresis, run backwards: from a
desired angle ``theta`` to the current that produces it. With the direct
model's output ``theta = mu0 (H + M) + offset`` read as an induction
``B = theta - offset = mu0 (H + M)``:

* ``H = B / mu0 - M``, ``He = H + alpha M = B / mu0 + (alpha - 1) M``,
* ``Man = Ms L(He / a)``, ``dMan/dHe = Ms / a L'(He / a)``,
  ``L(x) = coth(x) - 1/x``,
* ``delta = sign(dB)`` (+1 rising, -1 falling: eq. 4),
* ``eta = Man - M + k c delta dMan/dHe``,
* ``dM/dB = eta / (mu0 (k delta - (alpha - 1) eta))`` (eq. 3),

and the current is ``i = H / ki``. As in the direct model, just after a
reversal (``(Man - M) delta <= 0``) only the reversible term acts
(``eta = k c delta dMan/dHe``: the irreversible clamp). For ``alpha < 1``
the denominator keeps the sign of ``delta``, so ``dM/dB`` lies in
``[0, 1 / (mu0 (1 - alpha)))``: the inverse is bounded for every input,
which makes it safe to run on any reference.

A move of ``B`` from ``B0`` to ``B1`` is integrated with the classical
fourth-order Runge-Kutta method in ``B``, in ``ceil(|B1 - B0| /
max_angle_step)`` equal steps (``delta`` fixed over the move): like the
direct model it is rate independent.

The Langevin function and its derivative use their Taylor series below
``|x| = 0.1`` (the closed forms cancel there): :mod:`hyst_common.special`,
shared with the plant's model without importing it (the controller never
imports plant code). The slope is one kernel (:func:`ja_inverse_slope_of`),
called by the RK4 kernel (:func:`ja_inverse_advance_of`: the RK4 loop
:func:`hyst_common.rk4.rk4_monotone_advance`, shared with the plant's model)
that the feedforward and the PSO fit's sequences run.

Model file (:func:`load_ja_model`): an ``.npz`` with ``format =
"hyst_ja_inverse"``, ``format_version = 1`` and one float64 scalar per
parameter of :data:`JA_MODEL_KEYS` (written by ``hyst_identify``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hyst_common.jit import kernel
from hyst_common.rk4 import rk4_monotone_advance
from hyst_common.special import langevin, langevin_derivative

from .model_files import ModelFileError, read_model_file

#: Format name and version of a JA-inverse model file.
JA_MODEL_FORMAT = "hyst_ja_inverse"
JA_MODEL_VERSION = 1
#: The eight parameters in a model file (ja_nn paper, section 3.2), SI units.
JA_MODEL_KEYS = ("ms", "a", "k", "c", "alpha", "ki", "mu0", "offset")

#: Entries of the constants array the kernels read (:data:`JA_MODEL_KEYS` order).
C_MS, C_A, C_K, C_C, C_ALPHA, C_KI, C_MU0, C_OFFSET = range(8)


class JaInverseModel(NamedTuple):
    """The eight JA parameters (SI units).

    Attributes
    ----------
    ms : float
        Saturation magnetisation, A/m.
    a : float
        Anhysteretic shape factor, A/m.
    k : float
        Pinning constant, A/m.
    c : float
        Reversibility factor.
    alpha : float
        Mean-field constant (must be < 1).
    ki : float
        Current gain ``H = ki i``, 1/m.
    mu0 : float
        Output gain, rad m/A.
    offset : float
        Output offset, rad.
    """

    ms: float
    a: float
    k: float
    c: float
    alpha: float
    ki: float
    mu0: float
    offset: float


def check_ja_model(p: JaInverseModel) -> str:
    """Why ``p`` is not a usable inverse model ("" when it is)."""
    for name, value in zip(JA_MODEL_KEYS, p):
        if not math.isfinite(value):
            return f"parameter {name!r} = {value!r} is not finite"
    for name in ("ms", "a", "k", "ki", "mu0"):
        if getattr(p, name) <= 0.0:
            return f"parameter {name!r} = {getattr(p, name)!r} must be > 0"
    if not 0.0 <= p.c < 1.0:
        return f"parameter 'c' = {p.c!r} must lie in [0, 1)"
    if not 0.0 <= p.alpha < 1.0:
        return f"parameter 'alpha' = {p.alpha!r} must lie in [0, 1)"
    return ""


@kernel
def ja_inverse_slope_of(b: float, m: float, delta: float, c: np.ndarray) -> float:
    """``dM/dB`` at ``(B, M)`` moving in ``delta`` (eq. 3 with the irreversible clamp).

    Parameters
    ----------
    b : float
        Induction ``B = theta - offset``, rad.
    m : float
        Magnetisation, A/m.
    delta : float
        +1 for a rising, -1 for a falling ``B``.
    c : numpy.ndarray
        Model parameters in :data:`JA_MODEL_KEYS` order (``np.array(model)``).

    Returns
    -------
    float
        ``dM/dB``, A/m per rad.
    """
    ms, a, k, alpha, mu0 = c[C_MS], c[C_A], c[C_K], c[C_ALPHA], c[C_MU0]
    x = (b / mu0 + (alpha - 1.0) * m) / a
    man = ms * langevin(x)
    rev = k * c[C_C] * delta * ms / a * langevin_derivative(x)
    eta = man - m + rev if (man - m) * delta > 0.0 else rev
    return eta / (mu0 * (k * delta + (1.0 - alpha) * eta))


@kernel
def ja_inverse_advance_of(b0: float, m0: float, b1: float, c: np.ndarray,
                          max_step: float) -> float:
    """Magnetisation after a monotone move of ``B`` from ``b0`` to ``b1`` (RK4 in ``B``).

    :func:`hyst_common.rk4.rk4_monotone_advance` with the slope
    :func:`ja_inverse_slope_of`.

    Parameters
    ----------
    b0, m0 : float
        Induction (rad) and magnetisation (A/m) at the start.
    b1 : float
        Induction at the end, rad.
    c : numpy.ndarray
        Model parameters in :data:`JA_MODEL_KEYS` order.
    max_step : float
        Largest ``B`` increment of one RK4 step, rad.

    Returns
    -------
    float
        Magnetisation at ``b1``, A/m.
    """
    return rk4_monotone_advance(ja_inverse_slope_of, b0, m0, b1, c, max_step, np.inf)


def ja_inverse_slope(b: float, m: float, delta: float, p: JaInverseModel) -> float:
    """:func:`ja_inverse_slope_of` with the model ``p``."""
    return ja_inverse_slope_of(b, m, delta, np.array(p, dtype=float))


def ja_inverse_advance(b0: float, m0: float, b1: float, p: JaInverseModel,
                       max_step: float) -> float:
    """:func:`ja_inverse_advance_of` with the model ``p``."""
    return ja_inverse_advance_of(b0, m0, b1, np.array(p, dtype=float), max_step)


@kernel
def ja_inverse_step_of(theta: float, c: np.ndarray, max_step: float,
                       state: np.ndarray) -> float:
    """Current that moves the model from ``state = [B, M]`` to the angle ``theta``, A.

    Parameters
    ----------
    theta : float
        Desired angle, rad.
    c : numpy.ndarray
        Model parameters in :data:`JA_MODEL_KEYS` order.
    max_step : float
        Largest ``B`` increment of one RK4 step, rad.
    state : numpy.ndarray, shape (2,)
        ``[B, M]`` before the sample (rad, A/m), advanced in place.
    """
    b = theta - c[C_OFFSET]
    m = ja_inverse_advance_of(state[0], state[1], b, c, max_step)
    state[0], state[1] = b, m
    return (b / c[C_MU0] - m) / c[C_KI]  # the current i = H / ki


@kernel
def _inverse_run(theta: np.ndarray, c: np.ndarray, max_step: float, state: np.ndarray,
                 out: np.ndarray) -> None:
    """The feedforward over ``theta`` from ``state = [B, M]`` (advanced in place)."""
    for j in range(theta.shape[0]):
        out[j] = ja_inverse_step_of(theta[j], c, max_step, state)


@kernel
def _inverse_runs(theta: np.ndarray, constants: np.ndarray, max_step: float, out: np.ndarray,
                  failed: np.ndarray) -> None:
    """:func:`_inverse_run` from demagnetised for each row of ``constants`` (a failure flagged)."""
    state = np.zeros(2)
    for p in range(constants.shape[0]):
        state[0] = 0.0
        state[1] = 0.0
        try:
            _inverse_run(theta, constants[p], max_step, state, out[p])
        except Exception:  # noqa: BLE001  (the form numba compiles; a division by zero)
            failed[p] = True


class JaInverse:
    """Stateful inverse JA feedforward: desired angle in, current out.

    Starts demagnetised at ``theta = offset`` (``B = 0``, ``M = 0``: zero current).

    Parameters
    ----------
    model : JaInverseModel
        Parameters.
    max_step : float
        Largest ``B`` increment of one integration step, rad.

    Attributes
    ----------
    constants : numpy.ndarray, shape (8,)
        The model in :data:`JA_MODEL_KEYS` order (what the kernels read).
    state : numpy.ndarray, shape (2,)
        ``[B, M]``, advanced in place by :func:`ja_inverse_step_of`.
    """

    def __init__(self, model: JaInverseModel, max_step: float) -> None:
        self.model = model
        self.max_step = max_step
        self.constants = np.array(model, dtype=float)
        self.state = np.zeros(2)

    def reset(self) -> None:
        """Back to the demagnetised state."""
        self.state.fill(0.0)

    @property
    def b(self) -> float:
        """Induction of the model's state, rad."""
        return float(self.state[0])

    @property
    def m(self) -> float:
        """Magnetisation of the model's state, A/m."""
        return float(self.state[1])

    def step(self, theta: float) -> float:
        """Current that moves the model to the angle ``theta`` (rad), A."""
        return ja_inverse_step_of(float(theta), self.constants, self.max_step, self.state)

    def run(self, theta: np.ndarray) -> np.ndarray:
        """Currents of :meth:`step` for a whole angle sequence, continuing from the state."""
        theta = np.ascontiguousarray(theta, dtype=float).ravel()
        out = np.empty(theta.shape)
        _inverse_run(theta, self.constants, self.max_step, self.state, out)
        return out


def ja_inverse_sequence(theta: np.ndarray, model: JaInverseModel,
                        max_step: float) -> np.ndarray:
    """Currents of :class:`JaInverse` for a whole angle sequence (from demagnetised).

    Parameters
    ----------
    theta : array_like, shape (N,)
        Angles, rad.
    model : JaInverseModel
        Parameters.
    max_step : float
        Largest ``B`` increment of one integration step, rad.

    Returns
    -------
    numpy.ndarray, shape (N,)
        Currents, A.
    """
    return JaInverse(model, max_step).run(theta)


def ja_inverse_sequences(theta: np.ndarray, constants: np.ndarray,
                         max_step: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`ja_inverse_sequence` for several models on one angle sequence, one compiled call.

    Each row's currents are those :func:`ja_inverse_sequence` gives for that
    model, bit for bit (the same kernel, from the demagnetised state).

    Parameters
    ----------
    theta : array_like, shape (N,)
        Angles, rad.
    constants : array_like, shape (P, 8)
        One model per row, in :data:`JA_MODEL_KEYS` order (``np.array(models)``).
    max_step : float
        Largest ``B`` increment of one integration step, rad.

    Returns
    -------
    currents : numpy.ndarray, shape (P, N)
        Currents, A (a failed row holds what was computed before it failed).
    failed : numpy.ndarray of bool, shape (P,)
        Whether the row's run raised (a division by zero in the model).
    """
    theta = np.ascontiguousarray(theta, dtype=float).ravel()
    constants = np.ascontiguousarray(constants, dtype=float).reshape(-1, len(JA_MODEL_KEYS))
    out = np.empty((constants.shape[0], theta.shape[0]))
    failed = np.zeros(constants.shape[0], dtype=np.bool_)
    _inverse_runs(theta, constants, max_step, out, failed)
    return out, failed


def save_ja_model(path: Path, model: JaInverseModel, **extra: np.ndarray) -> Path:
    """Write a model file (``extra``: provenance arrays, e.g. the fit's loss)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, format=np.array(JA_MODEL_FORMAT), format_version=np.int64(JA_MODEL_VERSION),
             **{k: np.float64(v) for k, v in zip(JA_MODEL_KEYS, model)}, **extra)
    return path


def load_ja_model(path: str | Path) -> JaInverseModel:
    """Read and validate a JA-inverse model file.

    Raises
    ------
    ModelFileError
        If the file is missing, of another format or version, lacks a
        parameter, holds a non-scalar, or its parameters are not usable.
    """
    data = read_model_file(path, JA_MODEL_FORMAT, JA_MODEL_VERSION,
                           {k: () for k in JA_MODEL_KEYS})
    model = JaInverseModel(*(float(data[k]) for k in JA_MODEL_KEYS))
    why = check_ja_model(model)
    if why:
        raise ModelFileError(f"JA model file {path}: {why}")
    return model


__all__ = ["JA_MODEL_FORMAT", "JA_MODEL_VERSION", "JA_MODEL_KEYS", "JaInverseModel",
           "check_ja_model", "ja_inverse_slope_of", "ja_inverse_advance_of", "ja_inverse_slope",
           "ja_inverse_advance", "ja_inverse_step_of",
           "JaInverse", "ja_inverse_sequence", "ja_inverse_sequences", "save_ja_model",
           "load_ja_model"]
