"""Neural-network inverse of the LATM hysteresis (ja_nn paper section 3.3): numpy inference.

Inputs (the paper's five): ``theta_t``, ``theta_t-1``, ``theta_t-2`` (the
angle now and one and two samples ago), ``theta_inv`` (the angle where the
direction last changed: it selects the first-order reversal curve) and
``theta_dir`` (+1 rising, -1 falling). One hidden layer of ``tanh`` units,
one linear output: the current that gives ``theta_t``.

What the network sees (model format 2). Fixed steps come before the
learned weights, the same in training and in the loop:

0. **Encoder resolution.** The network is trained on encoder readings
   (quantised to one count). Online the controller rounds the reference to
   the same step (``input_resolution``, from the training data) before it
   builds the inputs, so its inputs are angles of the kind it was trained
   on (whole counts, lags that differ by whole counts).

1. **Lag limits.** ``theta_t-1`` and ``theta_t-2`` are limited to
   ``theta_t +- lag_limit[0]`` and ``theta_t +- lag_limit[1]``: the largest
   one- and two-sample moves in the training data (stored in the model
   file). A reference step moves the lag inputs hundreds of encoder counts
   away from ``theta_t`` for two samples, far outside anything the
   characterisation showed; a tanh network extrapolates there without
   bound, and the current spike it commands drives the hysteretic core onto
   another branch (the 62 % step overshoot of model format 1). Limited, the
   step is read as the fastest move the network knows. On the training data
   the limits change nothing.
2. **Normalisation per input**, by the training split's mean and standard
   deviation, the lags like ``theta_t`` (so a one-count difference between
   them is 0.4 % of their scale). Normalising the differences ``theta_t -
   theta_t-1`` by their own spread instead was tried and dropped: the
   network then keys on whether the encoder count just changed (which in
   the training data tells where the true angle lies within the count), and
   along a reference its output jumps by up to 59 mA at every count change
   (measured on the 0 mA, 1 Hz sine), which drives minor loops in the core.

Then::

    z   = (theta_t, theta_t-1, theta_t-2, theta_inv, theta_dir), lags limited
    z_n = (z - x_mean) / x_scale
    i   = y_mean + y_scale * (w2 . tanh(W1 z_n + b1) + b2)

The network is trained with torch in ``hyst_identification.nn_train``;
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
"hyst_nn_inverse"``, ``format_version = 2``, ``w1`` (H, 5), ``b1`` (H,),
``w2`` (H,), ``b2`` (1,), ``x_mean`` (5,), ``x_scale`` (5,) (of ``z``),
``y_mean`` (1,), ``y_scale`` (1,), ``lag_limit`` (2,) rad,
``input_resolution`` (1,) rad; scales, limits and the resolution > 0.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hyst_common.jit import kernel

from .model_files import ModelFileError, read_model_file

NN_MODEL_FORMAT = "hyst_nn_inverse"
NN_MODEL_VERSION = 2
#: Number of inputs and their order.
NN_INPUTS = ("theta_t", "theta_t-1", "theta_t-2", "theta_inv", "theta_dir")
#: The network's features (what ``x_mean`` / ``x_scale`` normalise): the inputs, lags limited.
NN_FEATURES = ("theta_t", "theta_t-1 (limited)", "theta_t-2 (limited)", "theta_inv",
               "theta_dir")


class NnInverseModel(NamedTuple):
    """Weights, normalisation and input limits of the network (float64 arrays).

    Attributes
    ----------
    w1 : numpy.ndarray, shape (H, 5)
    b1 : numpy.ndarray, shape (H,)
    w2 : numpy.ndarray, shape (H,)
    b2 : float
    x_mean, x_scale : numpy.ndarray, shape (5,)
        Normalisation of the features :data:`NN_FEATURES` (rad, rad, rad, rad, 1).
    y_mean, y_scale : float
        Output normalisation, A.
    lag_limit : numpy.ndarray, shape (2,)
        Largest ``|theta_t - theta_t-1|`` and ``|theta_t - theta_t-2|``, rad.
    input_resolution : float
        Quantisation step of the training angles (the encoder's count), rad;
        the online path rounds its input angle to it.
    """

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: float
    x_mean: np.ndarray
    x_scale: np.ndarray
    y_mean: float
    y_scale: float
    lag_limit: np.ndarray
    input_resolution: float


def nn_network_features(x: np.ndarray, lag_limit: np.ndarray) -> np.ndarray:
    """The network's features ``z`` (:data:`NN_FEATURES`) of input rows, lags limited.

    Parameters
    ----------
    x : numpy.ndarray, shape (N, 5)
        Inputs in :data:`NN_INPUTS` order.
    lag_limit : numpy.ndarray, shape (2,)
        Limits of ``|theta_t - theta_t-1|`` and ``|theta_t - theta_t-2|``, rad.

    Returns
    -------
    numpy.ndarray, shape (N, 5)
    """
    x = np.asarray(x, dtype=float)
    t0 = x[:, 0]
    t1 = np.minimum(np.maximum(x[:, 1], t0 - lag_limit[0]), t0 + lag_limit[0])
    t2 = np.minimum(np.maximum(x[:, 2], t0 - lag_limit[1]), t0 + lag_limit[1])
    return np.column_stack((t0, t1, t2, x[:, 3], x[:, 4]))


def lag_limits(x: np.ndarray) -> np.ndarray:
    """The largest one- and two-sample moves ``|theta_t - theta_t-1|``, ``|theta_t - theta_t-2|``.

    Parameters
    ----------
    x : numpy.ndarray, shape (N, 5)
        Inputs in :data:`NN_INPUTS` order (the training data).
    """
    x = np.asarray(x, dtype=float)
    return np.array([np.max(np.abs(x[:, 0] - x[:, 1])), np.max(np.abs(x[:, 0] - x[:, 2]))])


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
    xn = (nn_network_features(x, model.lag_limit) - model.x_mean) / model.x_scale
    hidden = np.tanh(xn @ model.w1.T + model.b1)
    return model.y_mean + model.y_scale * (hidden @ model.w2 + model.b2)


#: Entries of the online feature state (:class:`NnFeatures`): a sample seen yet (0/1),
#: the last two angles, the direction and the angle of the last reversal.
F_STARTED, F_PREV, F_PREV2, F_DIR, F_INV = range(5)
#: Length of the feature state.
FEATURE_STATE_SIZE = 5
#: Entries of :class:`NnInverse`'s state after the features: an output held (0/1), the
#: five features of the last evaluation and its output.
N_HELD = FEATURE_STATE_SIZE
N_KEY = N_HELD + 1
N_OUT = N_KEY + len(NN_INPUTS)
#: Length of :class:`NnInverse`'s state.
NN_STATE_SIZE = N_OUT + 1
#: Entries of the scalars of :func:`nn_inverse_step`: the folded output bias, the two lag
#: limits and the input resolution.
NN_BIAS, NN_LAG1, NN_LAG2, NN_RESOLUTION = range(4)


def feature_state() -> np.ndarray:
    """A feature state with no history (see :data:`F_STARTED` ... :data:`F_INV`)."""
    state = np.zeros(FEATURE_STATE_SIZE)
    state[F_DIR] = 1.0
    return state


@kernel
def nn_features_step(state: np.ndarray, theta: float) -> tuple[float, float, float, float,
                                                                float]:
    """The five inputs of the sample with angle ``theta`` (rad); advances ``state``.

    The first sample fills the lags and the reversal angle with itself; the
    direction starts at +1 and follows the sign of the last non-zero change.

    Parameters
    ----------
    state : numpy.ndarray, shape (5,)
        :data:`F_STARTED` ... :data:`F_INV` (:func:`feature_state`), in place.
    theta : float
        Angle of this sample, rad.
    """
    if state[F_STARTED] == 0.0:
        prev = prev2 = state[F_INV] = theta
        state[F_STARTED] = 1.0
    else:
        prev, prev2 = state[F_PREV], state[F_PREV2]
    if theta != prev:
        direction = 1.0 if theta > prev else -1.0
        if direction != state[F_DIR]:
            state[F_DIR] = direction
            state[F_INV] = prev
    state[F_PREV2], state[F_PREV] = prev, theta
    return theta, prev, prev2, state[F_INV], state[F_DIR]


class NnFeatures:
    """Online feature builder: one angle per sample in, the five inputs out.

    Parameters
    ----------
    state : numpy.ndarray, shape (5,), optional
        The state array to advance in place (default: a new one).
    """

    def __init__(self, state: np.ndarray | None = None) -> None:
        self.state = feature_state() if state is None else state
        self.reset()

    def reset(self) -> None:
        """No history yet: the first sample fills the lags with itself."""
        self.state[:] = feature_state()

    def step(self, theta: float) -> tuple[float, float, float, float, float]:
        """Inputs of the sample with angle ``theta`` (rad)."""
        return nn_features_step(self.state, float(theta))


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


@kernel
def nn_forward(z: np.ndarray, w1: np.ndarray, b1: np.ndarray, w2: np.ndarray,
               b: float) -> float:
    """``w2 . tanh(w1 z + b1) + b``: the network on one feature vector (normalisation folded in).

    Parameters
    ----------
    z : numpy.ndarray, shape (5,)
        Features (:data:`NN_FEATURES`).
    w1 : numpy.ndarray, shape (H, 5)
        First layer, the input normalisation folded in.
    b1 : numpy.ndarray, shape (H,)
        Its bias.
    w2 : numpy.ndarray, shape (H,)
        Output layer, the output scale folded in.
    b : float
        Output bias, the output normalisation folded in.
    """
    out = 0.0
    for j in range(w1.shape[0]):
        a = 0.0
        for r in range(w1.shape[1]):
            a += w1[j, r] * z[r]
        out += math.tanh(a + b1[j]) * w2[j]
    return out + b


@kernel
def nn_inverse_step(theta: float, state: np.ndarray, w1: np.ndarray, b1: np.ndarray,
                    w2: np.ndarray, scalars: np.ndarray) -> float:
    """The feedforward current for the angle ``theta`` (rad), A; advances ``state``.

    ``theta`` is rounded to the input resolution (halves up), the features
    are built (:func:`nn_features_step`) and their lags limited, and the
    network is evaluated (:func:`nn_forward`) unless the features equal the
    last evaluated ones (a held reference), whose output is returned again:
    the output is a function of the features alone.

    Parameters
    ----------
    theta : float
        Desired angle, rad.
    state : numpy.ndarray, shape (NN_STATE_SIZE,)
        The feature state, then :data:`N_HELD`, :data:`N_KEY` ... and
        :data:`N_OUT`; advanced in place.
    w1, b1, w2 : numpy.ndarray
        The network with its normalisation folded in (:class:`NnInverse`).
    scalars : numpy.ndarray, shape (4,)
        :data:`NN_BIAS`, :data:`NN_LAG1`, :data:`NN_LAG2`, :data:`NN_RESOLUTION`.
    """
    res = scalars[NN_RESOLUTION]
    theta = res * math.floor(theta / res + 0.5)
    t0, t1, t2, inv, direction = nn_features_step(state[:FEATURE_STATE_SIZE], theta)
    l1, l2 = scalars[NN_LAG1], scalars[NN_LAG2]
    t1 = min(max(t1, t0 - l1), t0 + l1)
    t2 = min(max(t2, t0 - l2), t0 + l2)
    key = state[N_KEY:N_OUT]
    if (state[N_HELD] != 0.0 and key[0] == t0 and key[1] == t1 and key[2] == t2
            and key[3] == inv and key[4] == direction):
        return state[N_OUT]
    key[0], key[1], key[2], key[3], key[4] = t0, t1, t2, inv, direction
    out = nn_forward(key, w1, b1, w2, scalars[NN_BIAS])
    state[N_HELD], state[N_OUT] = 1.0, out
    return out


class NnInverse:
    """Stateful NN feedforward: desired angle in, current out (one sample).

    The normalisation is folded into the first layer (``W1 diag(1/s)``,
    ``b1 - W1 (m/s)``) and each sample is one call of the compiled
    :func:`nn_inverse_step` on the state array :attr:`state`: a 128 x 5
    matrix-vector product and a tanh, with no allocation, or none at all
    when the features equal the last evaluated ones (almost every sample of
    a step).

    Attributes
    ----------
    state : numpy.ndarray, shape (NN_STATE_SIZE,)
        The features' state and the last evaluation (see :func:`nn_inverse_step`).
    features : NnFeatures
        The feature builder on the first entries of :attr:`state`.
    kernel_constants : tuple
        ``(w1, b1, w2, scalars)``, the constants of :func:`nn_inverse_step`.
    """

    def __init__(self, model: NnInverseModel) -> None:
        self.model = model
        w1 = model.w1 / model.x_scale
        scalars = np.array([model.y_mean + model.y_scale * model.b2,
                            *(float(v) for v in model.lag_limit), model.input_resolution],
                           dtype=float)
        self.kernel_constants = (np.ascontiguousarray(w1), np.ascontiguousarray(
            model.b1 - w1 @ model.x_mean, dtype=float), np.ascontiguousarray(
            model.w2 * model.y_scale, dtype=float), scalars)
        self.state = np.zeros(NN_STATE_SIZE)
        self.features = NnFeatures(self.state[:FEATURE_STATE_SIZE])

    def reset(self) -> None:
        """Forget the angle history."""
        self.features.reset()

    def step(self, theta: float) -> float:
        """Current for the angle ``theta`` (rad), A.

        ``theta`` is first rounded to ``input_resolution`` (as the encoder
        rounds: halves up), so the network sees the angle sequence the
        encoder would read along the reference, the kind of sequence it was
        trained on.
        """
        return nn_inverse_step(float(theta), self.state, *self.kernel_constants)


def save_nn_model(path: Path, model: NnInverseModel, **extra: np.ndarray) -> Path:
    """Write a model file (``extra``: provenance arrays, e.g. the loss curves)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, format=np.array(NN_MODEL_FORMAT), format_version=np.int64(NN_MODEL_VERSION),
             w1=model.w1, b1=model.b1, w2=model.w2, b2=np.array([model.b2]),
             x_mean=model.x_mean, x_scale=model.x_scale, y_mean=np.array([model.y_mean]),
             y_scale=np.array([model.y_scale]), lag_limit=np.asarray(model.lag_limit, float),
             input_resolution=np.array([model.input_resolution]),
             **extra)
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
        "x_scale": (n,), "y_mean": (1,), "y_scale": (1,), "lag_limit": (2,),
        "input_resolution": (1,)})
    hidden = data["w1"].shape[0]
    for key in ("b1", "w2"):
        if data[key].shape != (hidden,):
            raise ModelFileError(f"model file {path}: array {key!r} has shape "
                                 f"{data[key].shape}, expected ({hidden},) like 'w1'")
    for key in ("x_scale", "y_scale", "lag_limit", "input_resolution"):
        if np.any(data[key] <= 0.0):
            raise ModelFileError(f"model file {path}: {key!r} must be > 0")
    return NnInverseModel(data["w1"], data["b1"], data["w2"], float(data["b2"][0]),
                          data["x_mean"], data["x_scale"], float(data["y_mean"][0]),
                          float(data["y_scale"][0]), data["lag_limit"],
                          float(data["input_resolution"][0]))


__all__ = ["NN_MODEL_FORMAT", "NN_MODEL_VERSION", "NN_INPUTS", "NN_FEATURES", "NnInverseModel",
           "nn_network_features", "lag_limits", "nn_predict",
           "NnFeatures", "feature_state", "nn_features_step", "nn_inverse_step",
           "FEATURE_STATE_SIZE", "NN_STATE_SIZE", "nn_feature_sequence", "nn_forward", "NnInverse", "save_nn_model", "load_nn_model"]
