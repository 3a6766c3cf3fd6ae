"""Stop-operator memory and an LS-SVM inverse hysteresis model (lssvm_rst paper, sections 3-4.1).

Memory. The inverse model maps a desired displacement to a drive voltage;
the displacement alone does not determine the voltage (hysteresis), so the
model also reads the state of ``n`` stop operators (default 55) driven by
the normalised displacement ``z = (y - y_offset) / y_scale``::

    s_i(k) = clip(s_i(k-1) + z(k) - z(k-1), -r_i, r_i),   i = 1 .. n

with thresholds ``r_i = i r_max / n`` (:func:`stop_thresholds`; ``r_max =
0.5``: a stop of threshold ``r`` follows every loop narrower than ``2 r``,
so ``r_max = 0.5`` resolves every loop of the normalised unit range). The
states start at 0 with ``z(-1) = z(0)`` (the demagnetised-like state of
a stage at rest). The stop states are the memory: they hold the reversal
points of the input that have not been wiped out, one per threshold
(a Prandtl-Ishlinskii inverse is exactly ``a z + sum_i c_i s_i``, linear in
these features; the LS-SVM generalises it with a nonlinear map).

Memoryless map: an LS-SVM regression with RBF kernel on the features
``x = (z, s_1, ..., s_n)`` (dimension ``n + 1``)::

    K(x, x') = exp(-||x - x'||^2 / sigma2)
    w_n(x)   = sum_j alpha_j K(x, x_j) + b            (normalised voltage)
    u        = u_offset + u_scale w_n(x)              [V]

Training (:func:`lssvm_fit`) solves the LS-SVM linear system of Suykens
et al. (2002) for ``N`` support vectors ``x_j`` (every training point is a
support vector in an LS-SVM, so the count is set by subsampling)::

    [ 0   1^T              ] [b    ]   [0]
    [ 1   K + I / gamma    ] [alpha] = [w]

``gamma`` (regularisation) and ``sigma2`` (kernel width) are the
hyper-parameters the identification finds by PSO
(``hyst_identification.lssvm_fit``).

Cost per sample in the loop: the ``n`` stop updates and one kernel row of
``N`` entries, ``O(N (n + 1))`` multiply-adds (``N = 600``, ``n = 55``: about
34,000, plus ``N`` exponentials); ``hyst_benchmark_lssvm`` prints the time.

Model file (:func:`load_lssvm_model`): ``.npz``, ``format =
"hyst_lssvm_inverse"``, ``format_version = 1``, ``thresholds`` (n,),
``support`` (N, n + 1), ``alpha`` (N,), ``bias`` (1,), ``sigma2`` (1,),
``gamma`` (1,), ``y_offset`` (1,) [m], ``y_scale`` (1,) [m], ``u_offset``
(1,) [V], ``u_scale`` (1,) [V]; thresholds increasing and > 0, scales and
``sigma2`` > 0.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hyst_common.jit import kernel

from .model_files import ModelFileError, read_model_file

LSSVM_MODEL_FORMAT = "hyst_lssvm_inverse"
LSSVM_MODEL_VERSION = 1
#: The paper's stop-operator count.
PAPER_STOP_OPERATORS = 55


def stop_thresholds(n: int = PAPER_STOP_OPERATORS, r_max: float = 0.5) -> np.ndarray:
    """Thresholds ``r_i = i r_max / n``, ``i = 1 .. n`` (normalised input units)."""
    if n < 1 or not r_max > 0.0:
        raise ValueError(f"stop memory needs n >= 1 and r_max > 0, got n={n}, r_max={r_max}")
    return r_max * np.arange(1, n + 1, dtype=float) / n


def stop_sequence(z: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Stop-operator states along a whole input sequence (training).

    Parameters
    ----------
    z : array_like, shape (N,)
        Normalised input.
    thresholds : numpy.ndarray, shape (n,)

    Returns
    -------
    numpy.ndarray, shape (N, n)
        States after each sample, from zero states with ``z(-1) = z(0)``:
        the same numbers as :class:`StopMemory` fed sample by sample.
    """
    z = np.asarray(z, dtype=float)
    thresholds = np.asarray(thresholds, dtype=float)
    out = np.empty((z.size, thresholds.size))
    s = np.zeros(thresholds.size)
    prev = z[0] if z.size else 0.0
    for k, zk in enumerate(z.tolist()):
        stops_advance(s, zk - prev, thresholds)
        out[k] = s
        prev = zk
    return out


@kernel
def stops_advance(state: np.ndarray, dz: float, thresholds: np.ndarray) -> None:
    """Stop operators after an input change ``dz``: ``clip(s + dz, -r, r)``, in place.

    Parameters
    ----------
    state : numpy.ndarray, shape (n,)
        Stop states, updated.
    dz : float
        Change of the (normalised) input since the last sample.
    thresholds : numpy.ndarray, shape (n,)
        ``r_i`` > 0.
    """
    for i in range(state.shape[0]):
        v = state[i] + dz
        r = thresholds[i]
        if v < -r:
            v = -r
        elif v > r:
            v = r
        state[i] = v


@kernel
def rbf_row_predict(a: np.ndarray, d: np.ndarray, inv_sigma2: float, alpha: np.ndarray,
                    bias: float, x: np.ndarray) -> float:
    """``sum_j alpha_j exp(a_j . x + d_j - ||x||^2 / sigma2) + bias``: one RBF kernel row.

    Parameters
    ----------
    a : numpy.ndarray, shape (N, d)
        ``2 / sigma2`` times the support vectors.
    d : numpy.ndarray, shape (N,)
        ``-||x_j||^2 / sigma2`` of each support vector.
    inv_sigma2 : float
        ``1 / sigma2``.
    alpha : numpy.ndarray, shape (N,)
        Weights of the support vectors.
    bias : float
        Offset.
    x : numpy.ndarray, shape (d,)
        Features of this sample.
    """
    xx = 0.0
    for i in range(x.shape[0]):
        xx += x[i] * x[i]
    e = a @ x  # BLAS matrix-vector product
    total = 0.0
    for j in range(a.shape[0]):
        total += math.exp(e[j] + d[j] - inv_sigma2 * xx) * alpha[j]
    return total + bias


@kernel
def move_features(x: np.ndarray, stops: np.ndarray, z_d: float, dz: float,
                  thresholds: np.ndarray) -> None:
    """Features of a move by ``dz`` to ``z_d``: ``(z_d, clip(s + dz, -r, r))``, into ``x``."""
    x[0] = z_d
    tail = x[1:]
    tail[:] = stops
    stops_advance(tail, dz, thresholds)


class StopMemory:
    """The stop operators fed sample by sample (controller side).

    Parameters
    ----------
    thresholds : numpy.ndarray, shape (n,)
        ``r_i`` > 0, normalised input units.

    Attributes
    ----------
    state : numpy.ndarray, shape (n,)
        The stop states.
    last : numpy.ndarray, shape (2,)
        ``(1, z(k-1))`` once an input was fed, zeros before
        (:func:`stop_memory_step`).
    """

    def __init__(self, thresholds: np.ndarray) -> None:
        self.thresholds = np.asarray(thresholds, dtype=float)
        self.state = np.zeros(self.thresholds.size)
        self.last = np.zeros(2)

    def reset(self) -> None:
        """Zero states (in place); the next input becomes ``z(-1)``."""
        self.state[:] = 0.0
        self.last[:] = 0.0

    def step(self, z: float) -> np.ndarray:
        """States after input ``z``; the returned array is the memory's own (do not modify)."""
        stop_memory_step(self.state, self.last, float(z), self.thresholds)
        return self.state


@kernel
def stop_memory_step(state: np.ndarray, last: np.ndarray, z: float,
                     thresholds: np.ndarray) -> None:
    """Feed ``z`` to the stops ``state`` (:class:`StopMemory`), in place.

    ``last`` is ``(fed, z(k-1))``: the first input moves no stop.
    """
    prev = last[1] if last[0] != 0.0 else z
    stops_advance(state, z - prev, thresholds)
    last[0], last[1] = 1.0, z


#: Entries of the scalars of :attr:`LssvmInverse.kernel_constants`.
INV_SIGMA2, INV_BIAS, INV_Y_OFFSET, INV_Y_SCALE = range(4)


@kernel
def lssvm_inverse_prime(stops: np.ndarray, last: np.ndarray, y0: float, c: np.ndarray,
                        thresholds: np.ndarray) -> None:
    """:meth:`LssvmInverse.prime` on the memory arrays (stops zeroed, ``z(-1) = z(y0)``)."""
    stops[:] = 0.0
    last[:] = 0.0
    stop_memory_step(stops, last, (y0 - c[INV_Y_OFFSET]) / c[INV_Y_SCALE], thresholds)


@kernel
def lssvm_inverse_step(stops: np.ndarray, last: np.ndarray, x: np.ndarray, measured: bool,
                       y: float, y_d: float, c: np.ndarray, a: np.ndarray, d: np.ndarray,
                       alpha: np.ndarray, thresholds: np.ndarray) -> float:
    """:meth:`LssvmInverse.step_measured` (``measured``) or :meth:`LssvmInverse.step`.

    ``stops``, ``last`` and ``x`` (the features) are advanced in place;
    ``c``, ``a``, ``d``, ``alpha`` are the model's constants
    (:attr:`LssvmInverse.kernel_constants`); ``y`` is unused unless ``measured``.
    """
    z_d = (y_d - c[INV_Y_OFFSET]) / c[INV_Y_SCALE]
    if measured:
        z = (y - c[INV_Y_OFFSET]) / c[INV_Y_SCALE]
        stop_memory_step(stops, last, z, thresholds)
        move_features(x, stops, z_d, z_d - z, thresholds)
    else:
        stop_memory_step(stops, last, z_d, thresholds)
        x[0] = z_d
        x[1:] = stops
    return rbf_row_predict(a, d, c[INV_SIGMA2], alpha, c[INV_BIAS], x)


def sq_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances between the rows of ``a`` (M, d) and ``b`` (N, d): (M, N)."""
    d = (np.einsum("ij,ij->i", a, a)[:, None] + np.einsum("ij,ij->i", b, b)[None, :]
         - 2.0 * a @ b.T)
    return np.maximum(d, 0.0)


def rbf_kernel(a: np.ndarray, b: np.ndarray, sigma2: float) -> np.ndarray:
    """RBF kernel matrix ``exp(-||a_i - b_j||^2 / sigma2)``, shape (M, N)."""
    return np.exp(-sq_distances(a, b) / sigma2)


def lssvm_solve(kernel: np.ndarray, w: np.ndarray, gamma: float) -> tuple[np.ndarray, float]:
    """Solve the LS-SVM system for a given kernel matrix.

    Parameters
    ----------
    kernel : numpy.ndarray, shape (N, N)
        ``K(x_i, x_j)`` of the training points.
    w : numpy.ndarray, shape (N,)
        Targets.
    gamma : float
        Regularisation (> 0; large: close interpolation).

    Returns
    -------
    alpha : numpy.ndarray, shape (N,)
        Support values.
    b : float
        Bias.
    """
    n = w.size
    a = np.empty((n + 1, n + 1))
    a[0, 0] = 0.0
    a[0, 1:] = 1.0
    a[1:, 0] = 1.0
    a[1:, 1:] = kernel
    a[1:, 1:][np.diag_indices(n)] += 1.0 / gamma
    sol = np.linalg.solve(a, np.concatenate(([0.0], w)))
    return sol[1:], float(sol[0])


def lssvm_fit(x: np.ndarray, w: np.ndarray, gamma: float,
              sigma2: float) -> tuple[np.ndarray, float]:
    """LS-SVM regression with the RBF kernel on the points ``x`` (N, d), targets ``w`` (N,).

    Returns ``(alpha, b)``; predict with :func:`lssvm_predict`.
    """
    x = np.asarray(x, dtype=float)
    return lssvm_solve(rbf_kernel(x, x, sigma2), np.asarray(w, dtype=float), gamma)


def lssvm_predict(x: np.ndarray, support: np.ndarray, alpha: np.ndarray, b: float,
                  sigma2: float) -> np.ndarray:
    """``sum_j alpha_j K(x, x_j) + b`` for every row of ``x`` (M, d): shape (M,)."""
    return rbf_kernel(np.atleast_2d(np.asarray(x, dtype=float)), support, sigma2) @ alpha + b


class LssvmInverseModel(NamedTuple):
    """An LS-SVM inverse with its stop memory and normalisation (float64 arrays).

    Attributes
    ----------
    thresholds : numpy.ndarray, shape (n,)
        Stop thresholds, normalised units.
    support : numpy.ndarray, shape (N, n + 1)
        Support vectors ``(z, s_1 .. s_n)``.
    alpha : numpy.ndarray, shape (N,)
        Support values.
    bias : float
        ``b``, normalised voltage.
    sigma2 : float
        RBF kernel width (squared), normalised feature units.
    gamma : float
        Regularisation the model was trained with (provenance).
    y_offset, y_scale : float
        Displacement normalisation ``z = (y - y_offset) / y_scale``, m.
    u_offset, u_scale : float
        Voltage normalisation ``u = u_offset + u_scale w_n``, V.
    """

    thresholds: np.ndarray
    support: np.ndarray
    alpha: np.ndarray
    bias: float
    sigma2: float
    gamma: float
    y_offset: float
    y_scale: float
    u_offset: float
    u_scale: float


def lssvm_features(model: LssvmInverseModel, y: np.ndarray) -> np.ndarray:
    """Features ``(z, s_1 .. s_n)`` of a whole displacement sequence ``y`` (m): (N, n + 1)."""
    z = (np.asarray(y, dtype=float) - model.y_offset) / model.y_scale
    return np.column_stack((z, stop_sequence(z, model.thresholds)))


def lssvm_inverse_sequence(model: LssvmInverseModel, y: np.ndarray) -> np.ndarray:
    """Voltages (V) the inverse gives along a displacement sequence ``y`` (m), from rest."""
    w = lssvm_predict(lssvm_features(model, y), model.support, model.alpha, model.bias,
                      model.sigma2)
    return model.u_offset + model.u_scale * w


class LssvmInverse:
    """Stateful LS-SVM feedforward: desired displacement in (m), drive voltage out (V).

    The kernel row is computed as ``exp(c . x + d_j)`` with ``c = 2/sigma2 x_j``
    folded into one matrix (``||x||^2`` enters as a common factor), so one
    step costs one (N, n + 1) matrix-vector product and ``N`` exponentials.
    """

    def __init__(self, model: LssvmInverseModel) -> None:
        self.model = model
        inv = 1.0 / model.sigma2
        a = 2.0 * inv * model.support                       # (N, d)
        d = -inv * np.einsum("ij,ij->i", model.support, model.support)
        alpha = model.alpha * model.u_scale
        bias = model.u_offset + model.u_scale * model.bias
        self.x = np.empty(model.support.shape[1])
        self.memory = StopMemory(model.thresholds)
        scalars = np.array((inv, bias, model.y_offset, model.y_scale), dtype=float)
        #: ``(scalars, a, d, alpha, thresholds)`` of :func:`lssvm_inverse_step`.
        self.kernel_constants = (scalars, np.ascontiguousarray(a), d, alpha,
                                 self.memory.thresholds)

    def reset(self) -> None:
        """Forget the input history (stops back to zero)."""
        self.memory.reset()

    def prime(self, y0: float) -> None:
        """Start the memory at rest at ``y0`` (m): stops at zero, ``z(-1) = z(y0)``.

        The identification starts the stops at zero at the stage's rest
        position (the first sample of the open-loop record); a loop whose
        reference starts elsewhere primes the memory with the first
        measurement so that the move from rest to the reference is seen by
        the stops as it was in training.
        """
        c = self.kernel_constants
        lssvm_inverse_prime(self.memory.state, self.memory.last, float(y0), c[0], c[4])

    def step_measured(self, y: float, y_d: float) -> float:
        """Drive voltage to reach ``y_d`` (m) from the measured displacement ``y`` (m), V.

        The memory is fed with the measurement ``y`` (committed: the stops
        hold the stage's actual reversals), and the features are those of a
        move from ``y`` to ``y_d`` (``clip(s + z_d - z, -r, r)``, not
        committed): the memory follows what the stage did, whatever the
        feedback added to the command.
        """
        return lssvm_inverse_step(self.memory.state, self.memory.last, self.x, True,
                                  float(y), float(y_d), *self.kernel_constants)

    def step(self, y_d: float) -> float:
        """Drive voltage for the desired displacement ``y_d`` (m), V (memory fed with ``y_d``)."""
        return lssvm_inverse_step(self.memory.state, self.memory.last, self.x, False, 0.0,
                                  float(y_d), *self.kernel_constants)


def save_lssvm_model(path: Path, model: LssvmInverseModel, **extra: np.ndarray) -> Path:
    """Write a model file (``extra``: provenance arrays, e.g. the PSO history)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, format=np.array(LSSVM_MODEL_FORMAT),
             format_version=np.int64(LSSVM_MODEL_VERSION), thresholds=model.thresholds,
             support=model.support, alpha=model.alpha, bias=np.array([model.bias]),
             sigma2=np.array([model.sigma2]), gamma=np.array([model.gamma]),
             y_offset=np.array([model.y_offset]), y_scale=np.array([model.y_scale]),
             u_offset=np.array([model.u_offset]), u_scale=np.array([model.u_scale]), **extra)
    return path


def load_lssvm_model(path: str | Path) -> LssvmInverseModel:
    """Read and validate an LS-SVM inverse model file.

    Raises
    ------
    ModelFileError
        If the file is missing, of another format or version, lacks an array,
        has support vectors whose width is not ``n + 1`` for ``n`` thresholds,
        an ``alpha`` whose length differs from the support-vector count,
        thresholds not increasing and positive, or a non-positive scale or
        kernel width.
    """
    data = read_model_file(path, LSSVM_MODEL_FORMAT, LSSVM_MODEL_VERSION, {
        "thresholds": (None,), "support": (None, None), "alpha": (None,), "bias": (1,),
        "sigma2": (1,), "gamma": (1,), "y_offset": (1,), "y_scale": (1,), "u_offset": (1,),
        "u_scale": (1,)})
    n = data["thresholds"].size
    if n < 1 or np.any(data["thresholds"] <= 0.0) or np.any(np.diff(data["thresholds"]) <= 0.0):
        raise ModelFileError(f"model file {path}: 'thresholds' must be positive and increasing")
    if data["support"].shape[1] != n + 1:
        raise ModelFileError(f"model file {path}: array 'support' has shape "
                             f"{data['support'].shape}, expected (*, {n + 1}) for {n} "
                             f"stop operators")
    if data["alpha"].shape != (data["support"].shape[0],):
        raise ModelFileError(f"model file {path}: array 'alpha' has shape "
                             f"{data['alpha'].shape}, expected ({data['support'].shape[0]},) "
                             f"like 'support'")
    for key in ("sigma2", "gamma", "y_scale", "u_scale"):
        if data[key][0] <= 0.0:
            raise ModelFileError(f"model file {path}: {key!r} must be > 0")
    return LssvmInverseModel(data["thresholds"], data["support"], data["alpha"],
                             float(data["bias"][0]), float(data["sigma2"][0]),
                             float(data["gamma"][0]), float(data["y_offset"][0]),
                             float(data["y_scale"][0]), float(data["u_offset"][0]),
                             float(data["u_scale"][0]))


__all__ = ["stops_advance", "rbf_row_predict", "move_features", "LSSVM_MODEL_FORMAT",
           "LSSVM_MODEL_VERSION", "PAPER_STOP_OPERATORS",
           "stop_thresholds", "stop_sequence", "StopMemory", "sq_distances",
           "rbf_kernel", "lssvm_solve", "lssvm_fit", "lssvm_predict", "LssvmInverseModel",
           "stop_memory_step", "INV_SIGMA2", "INV_BIAS", "INV_Y_OFFSET", "INV_Y_SCALE",
           "lssvm_inverse_prime", "lssvm_inverse_step", "lssvm_features",
           "lssvm_inverse_sequence", "LssvmInverse", "save_lssvm_model",
           "load_lssvm_model"]
