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
``|x| = 0.1`` (the closed forms cancel there). They repeat the plant's
:mod:`hyst_plant_node.core.jiles_atherton` on purpose: the controller may not
import the plant, and a real controller carries its own model code.

Model file (:func:`load_ja_model`): an ``.npz`` with ``format =
"hyst_ja_inverse"``, ``format_version = 1`` and one float64 scalar per
parameter of :data:`JA_MODEL_KEYS` (written by ``hyst_identify``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .model_files import ModelFileError, read_model_file

#: Format name and version of a JA-inverse model file.
JA_MODEL_FORMAT = "hyst_ja_inverse"
JA_MODEL_VERSION = 1
#: The eight parameters in a model file (ja_nn paper, section 3.2), SI units.
JA_MODEL_KEYS = ("ms", "a", "k", "c", "alpha", "ki", "mu0", "offset")

_SERIES_LIMIT = 0.1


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


def _langevin(x: float) -> float:
    if abs(x) < _SERIES_LIMIT:
        x2 = x * x
        return x * (1.0 / 3.0 - x2 * (1.0 / 45.0 - x2 * (2.0 / 945.0 - x2 / 4725.0)))
    return 1.0 / math.tanh(x) - 1.0 / x


def _langevin_derivative(x: float) -> float:
    if abs(x) < _SERIES_LIMIT:
        x2 = x * x
        return 1.0 / 3.0 - x2 * (1.0 / 15.0 - x2 * (2.0 / 189.0 - x2 / 675.0))
    inv = 1.0 / x
    if abs(x) > 300.0:
        return inv * inv
    s = 1.0 / math.sinh(x)
    return inv * inv - s * s


def ja_inverse_slope(b: float, m: float, delta: float, p: JaInverseModel) -> float:
    """``dM/dB`` at ``(B, M)`` moving in ``delta`` (eq. 3 with the irreversible clamp).

    Parameters
    ----------
    b : float
        Induction ``B = theta - offset``, rad.
    m : float
        Magnetisation, A/m.
    delta : float
        +1 for a rising, -1 for a falling ``B``.
    p : JaInverseModel
        Model parameters.

    Returns
    -------
    float
        ``dM/dB``, A/m per rad.
    """
    x = (b / p.mu0 + (p.alpha - 1.0) * m) / p.a
    man = p.ms * _langevin(x)
    rev = p.k * p.c * delta * p.ms / p.a * _langevin_derivative(x)
    eta = man - m + rev if (man - m) * delta > 0.0 else rev
    return eta / (p.mu0 * (p.k * delta + (1.0 - p.alpha) * eta))


def ja_inverse_advance(b0: float, m0: float, b1: float, p: JaInverseModel,
                       max_step: float) -> float:
    """Magnetisation after a monotone move of ``B`` from ``b0`` to ``b1`` (RK4 in ``B``).

    Parameters
    ----------
    b0, m0 : float
        Induction (rad) and magnetisation (A/m) at the start.
    b1 : float
        Induction at the end, rad.
    p : JaInverseModel
        Model parameters.
    max_step : float
        Largest ``B`` increment of one RK4 step, rad.

    Returns
    -------
    float
        Magnetisation at ``b1``, A/m.
    """
    db = b1 - b0
    if db == 0.0:
        return m0
    delta = 1.0 if db > 0.0 else -1.0
    n = max(1, math.ceil(abs(db) / max_step))
    step = db / n
    half = 0.5 * step
    sixth = step / 6.0
    # ja_inverse_slope with the parameters read once per move and written out for the four
    # slopes of a step (no call per slope): the same operations in the same order
    # (bit-identical, tested)
    mu0, am1, a, ms = p.mu0, p.alpha - 1.0, p.a, p.ms
    rev_gain = p.k * p.c * delta * p.ms / p.a
    kd, one_minus_alpha = p.k * delta, 1.0 - p.alpha
    tanh, sinh, lim = math.tanh, math.sinh, _SERIES_LIMIT
    m = m0
    for j in range(n):
        b = b0 + j * step
        b_half = b + half
        # s1 = ja_inverse_slope(b, m)
        x = (b / mu0 + am1 * m) / a
        if -lim < x < lim:
            x2 = x * x
            man = ms * (x * (1.0 / 3.0 - x2 * (1.0 / 45.0 - x2 * (2.0 / 945.0 - x2 / 4725.0))))
            rev = rev_gain * (1.0 / 3.0 - x2 * (1.0 / 15.0 - x2 * (2.0 / 189.0 - x2 / 675.0)))
        else:
            inv = 1.0 / x
            man = ms * (1.0 / tanh(x) - inv)
            if x > 300.0 or x < -300.0:
                rev = rev_gain * (inv * inv)
            else:
                sh = 1.0 / sinh(x)
                rev = rev_gain * (inv * inv - sh * sh)
        d = man - m
        eta = d + rev if d * delta > 0.0 else rev
        s1 = eta / (mu0 * (kd + one_minus_alpha * eta))
        m2 = m + half * s1
        # s2 = ja_inverse_slope(b + step/2, m + step/2 s1)
        x = (b_half / mu0 + am1 * m2) / a
        if -lim < x < lim:
            x2 = x * x
            man = ms * (x * (1.0 / 3.0 - x2 * (1.0 / 45.0 - x2 * (2.0 / 945.0 - x2 / 4725.0))))
            rev = rev_gain * (1.0 / 3.0 - x2 * (1.0 / 15.0 - x2 * (2.0 / 189.0 - x2 / 675.0)))
        else:
            inv = 1.0 / x
            man = ms * (1.0 / tanh(x) - inv)
            if x > 300.0 or x < -300.0:
                rev = rev_gain * (inv * inv)
            else:
                sh = 1.0 / sinh(x)
                rev = rev_gain * (inv * inv - sh * sh)
        d = man - m2
        eta = d + rev if d * delta > 0.0 else rev
        s2 = eta / (mu0 * (kd + one_minus_alpha * eta))
        m3 = m + half * s2
        # s3 = ja_inverse_slope(b + step/2, m + step/2 s2)
        x = (b_half / mu0 + am1 * m3) / a
        if -lim < x < lim:
            x2 = x * x
            man = ms * (x * (1.0 / 3.0 - x2 * (1.0 / 45.0 - x2 * (2.0 / 945.0 - x2 / 4725.0))))
            rev = rev_gain * (1.0 / 3.0 - x2 * (1.0 / 15.0 - x2 * (2.0 / 189.0 - x2 / 675.0)))
        else:
            inv = 1.0 / x
            man = ms * (1.0 / tanh(x) - inv)
            if x > 300.0 or x < -300.0:
                rev = rev_gain * (inv * inv)
            else:
                sh = 1.0 / sinh(x)
                rev = rev_gain * (inv * inv - sh * sh)
        d = man - m3
        eta = d + rev if d * delta > 0.0 else rev
        s3 = eta / (mu0 * (kd + one_minus_alpha * eta))
        b4, m4 = b + step, m + step * s3
        # s4 = ja_inverse_slope(b + step, m + step s3)
        x = (b4 / mu0 + am1 * m4) / a
        if -lim < x < lim:
            x2 = x * x
            man = ms * (x * (1.0 / 3.0 - x2 * (1.0 / 45.0 - x2 * (2.0 / 945.0 - x2 / 4725.0))))
            rev = rev_gain * (1.0 / 3.0 - x2 * (1.0 / 15.0 - x2 * (2.0 / 189.0 - x2 / 675.0)))
        else:
            inv = 1.0 / x
            man = ms * (1.0 / tanh(x) - inv)
            if x > 300.0 or x < -300.0:
                rev = rev_gain * (inv * inv)
            else:
                sh = 1.0 / sinh(x)
                rev = rev_gain * (inv * inv - sh * sh)
        d = man - m4
        eta = d + rev if d * delta > 0.0 else rev
        s4 = eta / (mu0 * (kd + one_minus_alpha * eta))
        m += sixth * (s1 + 2.0 * s2 + 2.0 * s3 + s4)
    return m


def ja_inverse_current(b: float, m: float, p: JaInverseModel) -> float:
    """Current ``i = (B / mu0 - M) / ki`` of the state ``(B, M)``, A."""
    return (b / p.mu0 - m) / p.ki


class JaInverse:
    """Stateful inverse JA feedforward: desired angle in, current out.

    Starts demagnetised at ``theta = offset`` (``B = 0``, ``M = 0``: zero current).

    Parameters
    ----------
    model : JaInverseModel
        Parameters.
    max_step : float
        Largest ``B`` increment of one integration step, rad.
    """

    def __init__(self, model: JaInverseModel, max_step: float) -> None:
        self.model = model
        self.max_step = max_step
        self.reset()

    def reset(self) -> None:
        """Back to the demagnetised state."""
        self.b = 0.0
        self.m = 0.0

    def step(self, theta: float) -> float:
        """Current that moves the model to the angle ``theta`` (rad), A."""
        b = theta - self.model.offset
        if b - self.b != 0.0:  # ja_inverse_advance keeps m when the move is zero
            self.m = ja_inverse_advance(self.b, self.m, b, self.model, self.max_step)
        self.b = b
        return ja_inverse_current(b, self.m, self.model)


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
    inv = JaInverse(model, max_step)
    return np.array([inv.step(v) for v in np.asarray(theta, dtype=float).tolist()])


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
           "check_ja_model", "ja_inverse_slope", "ja_inverse_advance", "ja_inverse_current",
           "JaInverse", "ja_inverse_sequence", "save_ja_model", "load_ja_model"]
