"""Neural-network inverse of the LATM hysteresis (ja_nn paper section 3.3): numpy inference.

Inputs (the paper's five): ``theta_t``, ``theta_t-1``, ``theta_t-2`` (the
angle now and one and two samples ago), ``theta_inv`` (the angle where the
direction last changed: it selects the first-order reversal curve) and
``theta_dir`` (+1 rising, -1 falling). One hidden layer of ``tanh`` units,
one linear output: the current that gives ``theta_t``::

    x_n = (x - x_mean) / x_scale
    i   = y_mean + y_scale * (w2 . tanh(W1 x_n + b1) + b2)

The network is trained with torch in ``hyst_bringup.identification.nn_train``;
the control loop runs this dependency-light path (float64), which matches
the torch network to 1e-6 relative (a test checks it on the test set).

Features: :class:`NnFeatures` builds them sample by sample from the
reference (the controller), :func:`nn_feature_sequence` from a whole
recorded sequence (training); both follow the same rule: the direction is
the sign of the last non-zero change of the direction source (the angle
itself online, the played command in the characterisation data set), it
starts at +1, and ``theta_inv`` is the angle of the sample before a
direction change (``theta_0`` until the first change).

Model file (:func:`load_nn_model`): ``.npz`` with ``format =
"hyst_nn_inverse"``, ``format_version = 1``, ``w1`` (H, 5), ``b1`` (H,),
``w2`` (H,), ``b2`` (1,), ``x_mean`` (5,), ``x_scale`` (5,), ``y_mean`` (1,),
``y_scale`` (1,); scales > 0.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from .model_files import ModelFileError, read_model_file

NN_MODEL_FORMAT = "hyst_nn_inverse"
NN_MODEL_VERSION = 1
#: Number of inputs and their order.
NN_INPUTS = ("theta_t", "theta_t-1", "theta_t-2", "theta_inv", "theta_dir")


class NnInverseModel(NamedTuple):
    """Weights and normalisation of the network (float64 arrays).

    Attributes
    ----------
    w1 : numpy.ndarray, shape (H, 5)
    b1 : numpy.ndarray, shape (H,)
    w2 : numpy.ndarray, shape (H,)
    b2 : float
    x_mean, x_scale : numpy.ndarray, shape (5,)
        Input normalisation (rad, rad, rad, rad, 1).
    y_mean, y_scale : float
        Output normalisation, A.
    """

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: float
    x_mean: np.ndarray
    x_scale: np.ndarray
    y_mean: float
    y_scale: float


def nn_predict(model: NnInverseModel, x: np.ndarray) -> np.ndarray:
    """Currents for a batch of input rows.

    Parameters
    ----------
    model : NnInverseModel
        The network.
    x : numpy.ndarray, shape (N, 5)
        Inputs in :data:`NN_INPUTS` order.

    Returns
    -------
    numpy.ndarray, shape (N,)
        Currents, A.
    """
    xn = (np.asarray(x, dtype=float) - model.x_mean) / model.x_scale
    hidden = np.tanh(xn @ model.w1.T + model.b1)
    return model.y_mean + model.y_scale * (hidden @ model.w2 + model.b2)


class NnFeatures:
    """Online feature builder: one angle per sample in, the five inputs out."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """No history yet: the first sample fills the lags with itself."""
        self._prev = None
        self._prev2 = None
        self._dir = 1.0
        self._inv = None

    def step(self, theta: float) -> tuple[float, float, float, float, float]:
        """Inputs of the sample with angle ``theta`` (rad)."""
        prev = theta if self._prev is None else self._prev
        prev2 = prev if self._prev2 is None else self._prev2
        if self._inv is None:
            self._inv = theta
        if theta != prev:
            direction = 1.0 if theta > prev else -1.0
            if direction != self._dir:
                self._dir = direction
                self._inv = prev
        self._prev2, self._prev = prev, theta
        return theta, prev, prev2, self._inv, self._dir


def nn_feature_sequence(theta: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The five inputs of every sample of one recorded run.

    Parameters
    ----------
    theta : array_like, shape (N,)
        Angles, rad.
    direction : array_like, shape (N,)
        +1 / -1 per sample (the direction the run moved into the sample).

    Returns
    -------
    numpy.ndarray, shape (N, 5)
    """
    theta = np.asarray(theta, dtype=float)
    d = np.asarray(direction, dtype=float)
    prev = np.concatenate((theta[:1], theta[:-1]))
    prev2 = np.concatenate((prev[:1], prev[:-1]))
    changed = np.flatnonzero(np.diff(d, prepend=1.0) != 0.0)
    source = np.full(theta.size, -1)
    source[changed] = changed - 1
    source = np.maximum.accumulate(source)
    inv = np.where(source >= 0, theta[np.maximum(source, 0)], theta[0])
    return np.column_stack((theta, prev, prev2, inv, d))


class NnInverse:
    """Stateful NN feedforward: desired angle in, current out (numpy, one sample)."""

    def __init__(self, model: NnInverseModel) -> None:
        self.model = model
        # normalisation folded into the first layer: W1 diag(1/s) and b1 - W1 (m/s)
        self._w1 = model.w1 / model.x_scale
        self._b1 = model.b1 - self._w1 @ model.x_mean
        self._w2 = model.w2 * model.y_scale
        self._b = model.y_mean + model.y_scale * model.b2
        self.features = NnFeatures()

    def reset(self) -> None:
        """Forget the angle history."""
        self.features.reset()

    def step(self, theta: float) -> float:
        """Current for the angle ``theta`` (rad), A."""
        x = np.array(self.features.step(theta))
        return float(np.tanh(self._w1 @ x + self._b1) @ self._w2 + self._b)


def save_nn_model(path: Path, model: NnInverseModel, **extra: np.ndarray) -> Path:
    """Write a model file (``extra``: provenance arrays, e.g. the loss curves)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, format=np.array(NN_MODEL_FORMAT), format_version=np.int64(NN_MODEL_VERSION),
             w1=model.w1, b1=model.b1, w2=model.w2, b2=np.array([model.b2]),
             x_mean=model.x_mean, x_scale=model.x_scale, y_mean=np.array([model.y_mean]),
             y_scale=np.array([model.y_scale]), **extra)
    return path


def load_nn_model(path: str | Path) -> NnInverseModel:
    """Read and validate an NN-inverse model file.

    Raises
    ------
    ModelFileError
        If the file is missing, of another format or version, lacks the
        weights or the input normalisation, has inconsistent shapes, or a
        non-positive scale.
    """
    n = len(NN_INPUTS)
    data = read_model_file(path, NN_MODEL_FORMAT, NN_MODEL_VERSION, {
        "w1": (None, n), "b1": (None,), "w2": (None,), "b2": (1,), "x_mean": (n,),
        "x_scale": (n,), "y_mean": (1,), "y_scale": (1,)})
    hidden = data["w1"].shape[0]
    for key in ("b1", "w2"):
        if data[key].shape != (hidden,):
            raise ModelFileError(f"model file {path}: array {key!r} has shape "
                                 f"{data[key].shape}, expected ({hidden},) like 'w1'")
    for key in ("x_scale", "y_scale"):
        if np.any(data[key] <= 0.0):
            raise ModelFileError(f"model file {path}: normalisation {key!r} must be > 0")
    return NnInverseModel(data["w1"], data["b1"], data["w2"], float(data["b2"][0]),
                          data["x_mean"], data["x_scale"], float(data["y_mean"][0]),
                          float(data["y_scale"][0]))


__all__ = ["NN_MODEL_FORMAT", "NN_MODEL_VERSION", "NN_INPUTS", "NnInverseModel", "nn_predict",
           "NnFeatures", "nn_feature_sequence", "NnInverse", "save_nn_model", "load_nn_model"]
