"""Krasnosel'skii-Pokrovskii (KP) operator model of hysteresis: the comparison model.

The hysteretic-operator paper compares its (v, h[v]) network with a KP model
of 210 operators (validation max error 0.0363 against 0.0267). Here a
discrete KP model on the normalised input ``x = (v - v_offset) / v_scale``:
``L`` thresholds ``q_1 < ... < q_L`` evenly spread over [-1, 1] give the
``L (L + 1) / 2`` pairs ``(p1, p2) = (q_i, q_j)``, ``i <= j`` (``L = 20``:
210 operators). Operator ``k`` of the pair is a relay with ramps of width
``a`` (the threshold spacing) around its switching inputs ``p1`` (down) and
``p2`` (up), kept between the two ramps::

    R(s) = clip(2 s / a, -1, 1)
    k    = clip(k_prev, R(x - p2), R(x - p1))          (per sample)

which moves ``k`` up the ascending ramp when ``x`` rises past ``p2``, down the
descending ramp when it falls past ``p1``, and holds it in between (its
memory). Start: the demagnetised state, ``k = +1`` where ``(p1 + p2) / 2 <
x_0``, else ``-1``, then the rule above. Output::

    y = c_0 + c_1 x + sum_k mu_k k

with ``c`` and ``mu`` fitted by (ridge-regularised) least squares in
:func:`fit_kp_model`.

Model file (:func:`load_kp_model`): ``.npz``, ``format = "hyst_kp_model"``,
``format_version = 1``, ``p1`` (K,), ``p2`` (K,), ``mu`` (K,), ``c`` (2,),
``ramp`` (1,), ``v_offset`` (1,), ``v_scale`` (1,).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from .model_files import ModelFileError, read_model_file


def input_normalisation(v: np.ndarray, offset: float | None = None,
                        scale: float | None = None) -> tuple[float, float]:
    """Offset and scale that map ``v`` onto [-1, 1]: its centre and half range (given ones kept).

    Parameters
    ----------
    v : numpy.ndarray
        Input record, V.
    offset, scale : float, optional
        Values to keep instead of the computed ones, V.
    """
    if offset is None:
        offset = 0.5 * (float(np.max(v)) + float(np.min(v)))
    if scale is None:
        scale = max(0.5 * (float(np.max(v)) - float(np.min(v))), 1e-12)
    return float(offset), float(scale)

KP_MODEL_FORMAT = "hyst_kp_model"
KP_MODEL_VERSION = 1


class KpModel(NamedTuple):
    """A KP model (float64 arrays).

    Attributes
    ----------
    p1, p2 : numpy.ndarray, shape (K,)
        Down and up switching inputs of each operator (normalised, ``p1 <= p2``).
    mu : numpy.ndarray, shape (K,)
        Operator weights, unit of the output.
    c : numpy.ndarray, shape (2,)
        Offset and linear coefficient, unit of the output.
    ramp : float
        Ramp width ``a`` (normalised input).
    v_offset, v_scale : float
        Input normalisation, V.
    """

    p1: np.ndarray
    p2: np.ndarray
    mu: np.ndarray
    c: np.ndarray
    ramp: float
    v_offset: float
    v_scale: float


def kp_grid(levels: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Pairs ``p1 <= p2`` of ``levels`` thresholds over [-1, 1], and the ramp width."""
    q = np.linspace(-1.0, 1.0, levels)
    i, j = np.triu_indices(levels)
    return q[i], q[j], float(q[1] - q[0]) if levels > 1 else 1.0


def kp_states(p1: np.ndarray, p2: np.ndarray, ramp: float, x: np.ndarray) -> np.ndarray:
    """Operator outputs for a normalised input sequence (fresh start), shape (N, K)."""
    x = np.asarray(x, dtype=float)
    out = np.empty((x.size, p1.size))
    if x.size == 0:
        return out
    k = np.where(0.5 * (p1 + p2) < x[0], 1.0, -1.0)
    g = 2.0 / ramp
    for n, xn in enumerate(x):
        k = np.minimum(np.maximum(k, np.clip(g * (xn - p2), -1.0, 1.0)),
                       np.clip(g * (xn - p1), -1.0, 1.0))
        out[n] = k
    return out


def _regressors(model_p1, model_p2, ramp, x) -> np.ndarray:
    return np.column_stack((np.ones_like(x), x, kp_states(model_p1, model_p2, ramp, x)))


def fit_kp_model(v: np.ndarray, y: np.ndarray, levels: int = 20, ridge: float = 1e-6,
                 v_offset: float | None = None, v_scale: float | None = None,
                 start: int = 0) -> KpModel:
    """Least-squares KP model of the output ``y`` for the input ``v``.

    Parameters
    ----------
    v, y : array_like, shape (N,)
        Input (V) and output (any unit) of one contiguous record.
    levels : int
        Thresholds ``L`` (``L (L + 1) / 2`` operators; 20 gives 210).
    ridge : float
        Ridge weight relative to the mean diagonal of the normal matrix.
    v_offset, v_scale : float, optional
        Input normalisation; default: the centre and half range of ``v``.
    start : int
        First sample fitted (the operators run from sample 0).
    """
    v = np.asarray(v, dtype=float)
    y = np.asarray(y, dtype=float)
    v_offset, v_scale = input_normalisation(v, v_offset, v_scale)
    p1, p2, ramp = kp_grid(levels)
    a = _regressors(p1, p2, ramp, (v - v_offset) / v_scale)[start:]
    y = y[start:]
    ata = a.T @ a
    lam = ridge * np.trace(ata) / ata.shape[0]
    theta = np.linalg.solve(ata + lam * np.eye(ata.shape[0]), a.T @ y)
    return KpModel(p1, p2, theta[2:], theta[:2], ramp, float(v_offset), float(v_scale))


def kp_simulate(model: KpModel, v: np.ndarray) -> np.ndarray:
    """Modelled output for the input sequence ``v`` (V), fresh start, shape (N,)."""
    x = (np.asarray(v, dtype=float) - model.v_offset) / model.v_scale
    return _regressors(model.p1, model.p2, model.ramp, x) @ np.concatenate((model.c, model.mu))


def save_kp_model(path: Path, model: KpModel, **extra: np.ndarray) -> Path:
    """Write a KP model file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, format=np.array(KP_MODEL_FORMAT), format_version=np.int64(KP_MODEL_VERSION),
             p1=model.p1, p2=model.p2, mu=model.mu, c=model.c, ramp=np.array([model.ramp]),
             v_offset=np.array([model.v_offset]), v_scale=np.array([model.v_scale]), **extra)
    return path


def load_kp_model(path: str | Path) -> KpModel:
    """Read and validate a KP model file.

    Raises
    ------
    ModelFileError
        On a format, version or shape mismatch, ``p1 > p2``, or a
        non-positive ramp or scale.
    """
    data = read_model_file(path, KP_MODEL_FORMAT, KP_MODEL_VERSION, {
        "p1": (None,), "p2": (None,), "mu": (None,), "c": (2,), "ramp": (1,),
        "v_offset": (1,), "v_scale": (1,)})
    k = data["p1"].shape[0]
    for key in ("p2", "mu"):
        if data[key].shape != (k,):
            raise ModelFileError(f"model file {path}: array {key!r} has shape "
                                 f"{data[key].shape}, expected ({k},) like 'p1'")
    if np.any(data["p1"] > data["p2"]):
        raise ModelFileError(f"model file {path}: some operator has p1 > p2")
    for key in ("ramp", "v_scale"):
        if data[key][0] <= 0.0:
            raise ModelFileError(f"model file {path}: {key!r} must be > 0")
    return KpModel(data["p1"], data["p2"], data["mu"], data["c"], float(data["ramp"][0]),
                   float(data["v_offset"][0]), float(data["v_scale"][0]))


__all__ = ["KP_MODEL_FORMAT", "KP_MODEL_VERSION", "KpModel", "input_normalisation", "kp_grid",
           "kp_states",
           "fit_kp_model", "kp_simulate", "save_kp_model", "load_kp_model"]
