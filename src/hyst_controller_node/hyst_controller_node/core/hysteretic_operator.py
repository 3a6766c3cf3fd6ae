"""The hysteretic operator h(x) and the neural model of hysteresis on (v, h[v]).

Hysteretic-operator paper (pseudo-control with a neural estimator), section 3,
eq. (9). The operator follows the input ``x`` along one of two monotone
branches through the **dominant extremum adjacent to the current input**
``(x_p, h(x_p))``, here the input at the last reversal of its direction (the
turning point the current monotone stretch started from)::

    rising  (x increasing): h(x) = (1 - exp(-(x - x_p))) (x - x_p) + h(x_p)
    falling (x decreasing): h(x) = (1 - exp(+(x - x_p))) (x - x_p) + h(x_p)

Both branches are the curves ``h_i0(x) = (1 - e^-x) x`` (x >= 0) and
``h_d0(x) = (1 - e^x) x = -h_i0(-x)`` (x <= 0) with their origin moved to
``(x_p, h(x_p))``; each is strictly increasing in ``x``, the rising one lies
above ``h(x_p)``, the falling one below, so two instants with the same
non-extremal input and different histories have different ``h`` (lemma 1):
the pair ``(v, h[v])`` determines the output of a rate-independent
hysteresis ``H[v]`` and a static map (a feed-forward network) can model it
(theorem 1).

Sampled form (:class:`HystereticOperator`): the direction is the sign of the
last non-zero input change; the first change sets it without a reset (the
first branch starts at ``(x_0, 0)``); when it flips, the previous sample
becomes the new extremum ``x_p`` and ``h`` continues from its value there.

*Dominant* extrema: an extremum stays the origin only as long as the input
has not passed the extremum before it; when it does, the minor loop between
them is closed and wiped out (the rule of the classical Preisach memory)
and the branch continues from the older dominant extremum, on which ``h``
is continuous. Without this rule (every reversal an origin for good) ``h``
drifts under asymmetric minor loops, since a rise and a fall over the same
span cancel only when they are single moves (``g(d) = (1 - e^-d) d`` is not
additive); on the bench's closed loops (feedback ripple on the command)
``h`` then left the range of the training data. With it, ``h`` is a function of the
memory of dominant extrema and stays bounded for a bounded input.

The operator is applied to a **normalised** input ``x = (v - v_offset) /
v_scale`` (the paper normalises its data to [-1, 1]); the normalisation is
part of the model file.

Neural model (:class:`OperatorNnModel`): 2 inputs ``(x, h[x])``, ``H``
sigmoid hidden units (the paper's 12), one linear output::

    z_n = (z - z_mean) / z_scale                  z = (x, h)
    y   = y_mean + y_scale (w2 . sigmoid(W1 z_n + b1) + b2)

trained with torch in :mod:`hyst_identification.operator_nn`; the
numpy inference here matches the torch network to 1e-6 (tested).

Model file (:func:`load_operator_nn_model`): ``.npz`` with ``format =
"hyst_operator_nn"``, ``format_version = 1``, ``w1`` (H, 2), ``b1`` (H,),
``w2`` (H,), ``b2`` (1,), ``z_mean`` (2,), ``z_scale`` (2,), ``y_mean``
(1,), ``y_scale`` (1,), ``v_offset`` (1,), ``v_scale`` (1,); scales > 0.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .model_files import ModelFileError, read_model_file

OPERATOR_NN_FORMAT = "hyst_operator_nn"
OPERATOR_NN_VERSION = 1


def h_rising(x: float | np.ndarray, x_p: float, h_p: float) -> float | np.ndarray:
    """Rising branch through ``(x_p, h_p)``: ``(1 - e^-(x - x_p)) (x - x_p) + h_p``."""
    d = x - x_p
    return -np.expm1(-d) * d + h_p


def h_falling(x: float | np.ndarray, x_p: float, h_p: float) -> float | np.ndarray:
    """Falling branch through ``(x_p, h_p)``: ``(1 - e^(x - x_p)) (x - x_p) + h_p``."""
    d = x - x_p
    return -np.expm1(d) * d + h_p


class HystereticOperator:
    """Sampled hysteretic operator h(x): one input per sample in, ``h`` out.

    Memory: a stack of the dominant extrema ``(x_i, h_i)``, alternating
    maxima and minima, the newest the origin of the current branch. A
    reversal pushes the previous sample. When the input passes the extremum
    before the origin (rising above the last maximum, falling below the last
    minimum) the minor loop is closed and wiped out: that extremum and the
    origin are dropped and the branch continues from the older extremum
    below them, on which ``h`` is continuous (the branch through the dropped
    pair returns exactly to the dropped extremum's ``h``). The first sample
    is the start of the memory, never dropped; passing an extremum that sits
    directly on it drops that extremum only.

    Attributes
    ----------
    extrema : list of tuple of float
        ``(x_i, h_i)``: the start, then the dominant extrema, oldest first.
    direction : int
        +1 rising, -1 falling, 0 before the first input change.
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """No history: the next input becomes the start of the memory, with ``h = 0``."""
        self.extrema: list[tuple[float, float]] = []
        self.direction = 0
        self._x = None
        self._h = 0.0

    @property
    def x_p(self) -> float | None:
        """Input at the origin of the current branch (the adjacent dominant extremum)."""
        return self.extrema[-1][0] if self.extrema else None

    @property
    def h_p(self) -> float:
        """Operator output at the origin of the current branch."""
        return self.extrema[-1][1] if self.extrema else 0.0

    def step(self, x: float) -> float:
        """Output for the input ``x`` (normalised, dimensionless)."""
        x = float(x)
        if self._x is None:
            self.extrema = [(x, 0.0)]
            self._x, self._h = x, 0.0
            return 0.0
        ext = self.extrema
        if x != self._x:
            direction = 1 if x > self._x else -1
            if self.direction != 0 and direction != self.direction:
                ext.append((self._x, self._h))
            self.direction = direction
            # wipe out the minor loops the input has closed
            while len(ext) >= 3 and (x - ext[-2][0]) * direction >= 0.0:
                if len(ext) >= 4:
                    del ext[-2:]
                else:
                    del ext[-2]
        x_p, h_p = ext[-1]
        d = x - x_p
        if self.direction >= 0:
            h = -math.expm1(-d) * d + h_p
        else:
            h = -math.expm1(d) * d + h_p
        self._x, self._h = x, h
        return h


def hysteretic_operator_sequence(x: np.ndarray) -> np.ndarray:
    """``h[x]`` of a whole input sequence (the operator started fresh), shape (N,)."""
    op = HystereticOperator()
    return np.array([op.step(v) for v in np.asarray(x, dtype=float)])


def sigmoid(z: np.ndarray) -> np.ndarray:
    """Logistic function ``1 / (1 + e^-z)``."""
    return 0.5 * (1.0 + np.tanh(0.5 * z))


class OperatorNnModel(NamedTuple):
    """Weights and normalisation of the (v, h[v]) network (float64).

    Attributes
    ----------
    w1 : numpy.ndarray, shape (H, 2)
    b1 : numpy.ndarray, shape (H,)
    w2 : numpy.ndarray, shape (H,)
    b2 : float
    z_mean, z_scale : numpy.ndarray, shape (2,)
        Normalisation of the network inputs ``(x, h)``.
    y_mean, y_scale : float
        Output normalisation, in the unit of the modelled output (m).
    v_offset, v_scale : float
        Input normalisation ``x = (v - v_offset) / v_scale`` ahead of the
        operator, V.
    """

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: float
    z_mean: np.ndarray
    z_scale: np.ndarray
    y_mean: float
    y_scale: float
    v_offset: float
    v_scale: float


def operator_nn_features(model: OperatorNnModel, v: np.ndarray) -> np.ndarray:
    """Network inputs ``(x, h[x])`` of an input sequence ``v`` (V), shape (N, 2)."""
    x = (np.asarray(v, dtype=float) - model.v_offset) / model.v_scale
    return np.column_stack((x, hysteretic_operator_sequence(x)))


def operator_nn_predict(model: OperatorNnModel, z: np.ndarray) -> np.ndarray:
    """Outputs for rows of network inputs ``z = (x, h)``, shape (N,)."""
    zn = (np.asarray(z, dtype=float) - model.z_mean) / model.z_scale
    return model.y_mean + model.y_scale * (sigmoid(zn @ model.w1.T + model.b1) @ model.w2
                                           + model.b2)


def operator_nn_simulate(model: OperatorNnModel, v: np.ndarray) -> np.ndarray:
    """Modelled hysteresis output for the input sequence ``v`` (V), shape (N,)."""
    return operator_nn_predict(model, operator_nn_features(model, v))


class OperatorNn:
    """Stateful model: drive input per sample in, modelled output out (numpy)."""

    def __init__(self, model: OperatorNnModel) -> None:
        self.model = model
        self.operator = HystereticOperator()

    def reset(self) -> None:
        """Forget the input history."""
        self.operator.reset()

    def step(self, v: float) -> float:
        """Modelled output for the input ``v`` (V)."""
        x = (float(v) - self.model.v_offset) / self.model.v_scale
        z = np.array([[x, self.operator.step(x)]])
        return float(operator_nn_predict(self.model, z)[0])


def save_operator_nn_model(path: Path, model: OperatorNnModel, **extra: np.ndarray) -> Path:
    """Write a model file (``extra``: provenance arrays, e.g. the validation errors)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, format=np.array(OPERATOR_NN_FORMAT),
             format_version=np.int64(OPERATOR_NN_VERSION), w1=model.w1, b1=model.b1,
             w2=model.w2, b2=np.array([model.b2]), z_mean=model.z_mean, z_scale=model.z_scale,
             y_mean=np.array([model.y_mean]), y_scale=np.array([model.y_scale]),
             v_offset=np.array([model.v_offset]), v_scale=np.array([model.v_scale]), **extra)
    return path


def load_operator_nn_model(path: str | Path) -> OperatorNnModel:
    """Read and validate a (v, h[v]) network model file.

    Raises
    ------
    ModelFileError
        If the file is missing, of another format or version, lacks an
        array, has inconsistent shapes or a non-positive scale.
    """
    data = read_model_file(path, OPERATOR_NN_FORMAT, OPERATOR_NN_VERSION, {
        "w1": (None, 2), "b1": (None,), "w2": (None,), "b2": (1,), "z_mean": (2,),
        "z_scale": (2,), "y_mean": (1,), "y_scale": (1,), "v_offset": (1,), "v_scale": (1,)})
    hidden = data["w1"].shape[0]
    for key in ("b1", "w2"):
        if data[key].shape != (hidden,):
            raise ModelFileError(f"model file {path}: array {key!r} has shape "
                                 f"{data[key].shape}, expected ({hidden},) like 'w1'")
    for key in ("z_scale", "y_scale", "v_scale"):
        if np.any(data[key] <= 0.0):
            raise ModelFileError(f"model file {path}: normalisation {key!r} must be > 0")
    return OperatorNnModel(data["w1"], data["b1"], data["w2"], float(data["b2"][0]),
                           data["z_mean"], data["z_scale"], float(data["y_mean"][0]),
                           float(data["y_scale"][0]), float(data["v_offset"][0]),
                           float(data["v_scale"][0]))


__all__ = ["OPERATOR_NN_FORMAT", "OPERATOR_NN_VERSION", "h_rising", "h_falling",
           "HystereticOperator", "hysteretic_operator_sequence", "sigmoid", "OperatorNnModel",
           "operator_nn_features", "operator_nn_predict", "operator_nn_simulate", "OperatorNn",
           "save_operator_nn_model", "load_operator_nn_model"]
