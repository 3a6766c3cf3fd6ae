"""Pseudo-control with a neural estimator of the residual (hysteretic-operator paper, section 4).

Plant class (paper eqs. 1-3, ``n = 2``): ``x1' = x2``, ``x2' = f(x) + g(x) u``,
``y = x1``, preceded by a hysteresis ``u = H[v]``; only ``y`` is measured
(the ``displacement`` sensor), the velocity is estimated.

Law, per sample with the reference ``y_d, y_d', y_d''``
(:mod:`.references`), ``e1 = y - y_d``, ``e2 = y' - y_d'``::

    r      = lambda e1 + e2                                filtered error (eq. 4)
    nu     = y_d'' - K r - lambda e2 - v_ad + v_r          pseudo-control (eq. 15)
    v      = v_offset + nu / b_hat                         v = f_hat^-1(x, nu), f_hat = b_hat (v - v_offset)

so that ``r' = -K r + (Delta - v_ad) + v_r`` with the residual ``Delta =
f(x) + g u - f_hat(x, v)`` (eq. 6). The paper takes ``f_hat(x, v) = v``;
``b_hat`` (paper: 1) carries the plant's input scale here, since the bench
is in SI units.

Neural estimator of the residual (eq. 14): ``v_ad = W^T [sigma(V^T x_nn); 1]``
with sigmoid hidden units and the inputs ``x_nn = (1, y / y_scale, y' /
y_scale, (v - v_offset) / v_scale, h[(v - v_offset) / v_scale])`` of the
previous sample (the paper's four inputs ``x1, x2, v, h[v]`` plus the bias;
``h`` is the hysteretic operator of :mod:`.hysteretic_operator`, which makes
the residual a function of the inputs). Adaptation (eqs. 25-27), explicit
Euler over one sample::

    W'   = F [(sigma - sigma' V^T x_nn) r - k |r| W]
    V'   = R [x_nn (sigma'^T W r)^T - k |r| V]
    phi' = gamma [|r| (||Z|| + 1) - k |r| phi]              Z = (W, V)
    v_r  = -phi (||Z|| + 1) sat(r / r_eps)                 (eq. 28)

(``sigma'`` the diagonal of the sigmoid's slopes). Eq. 28 switches on the
sign of ``r``; at a 1 ms sample rate that chatters, so the sign is replaced
by a saturation with the boundary layer ``r_eps`` (``robust.boundary``;
``robust.enabled: false`` drops ``v_r``). Paper values (example 2): ``lambda
= 2``, ``K = 200``, ``k = 0.001``, ``gamma = 0.1``, ``F = 8 I``, ``R = 5 I``,
35 hidden units. The paper trains the estimator offline first (conjugate
gradient); here ``estimator.model_file`` holds such offline weights
(``hyst_identify_residual``, torch, on recorded runs of other references);
with no file the output weights start at 0 and the hidden weights at seeded
uniform values, and everything is learnt online.

Model file (:func:`load_residual_model`): ``.npz``, ``format =
"hyst_residual_nn"``, ``format_version = 1``, ``v`` (5, H) (row 0: the
hidden biases), ``w`` (H + 1,) (last: the output bias), ``y_scale`` (1,),
``v_scale`` (1,) (the input scales it was trained with; they override
``estimator.y_scale`` / ``v_scale``).

Velocity: backward difference of ``y`` through a first-order low-pass of
``velocity_filter_hz``.

``law: pid`` is the paper's comparison, ``v = v_offset - (kp e1 + ki int e1
+ kd e2)`` (paper: 22, 1, 13 on its unit-input-gain plant; scaled here by
``1 / b_hat``), run as the incremental PID of :mod:`.incremental_pid`
(``law: pid`` uses the group ``pid``; its error is ``y_d - y``; its error
history starts at the first error, so the first sample has no derivative
kick).
``law: pseudo_control`` with ``estimator.enabled: false`` is the same
pseudo-control without the estimator (the ablation).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import group, param, parameter_set

from .hysteretic_operator import HystereticOperator
from .model_files import ModelFileError, read_model_file
from .incremental_pid import IncrementalPidGains, incremental_pid_state, incremental_pid_step
from .references import ReferenceParams, reference
from .siso import SisoIoParams, clamp_command

#: Paper's example-2 values.
PAPER_LAMBDA, PAPER_K, PAPER_LEAKAGE, PAPER_GAMMA = 2.0, 200.0, 0.001, 0.1
PAPER_F, PAPER_R, PAPER_HIDDEN = 8.0, 5.0, 35
PAPER_PID = (22.0, 1.0, 13.0)


@parameter_set
class PseudoControlLawParams:
    """Filtered-error law (group ``law_gains``).

    Attributes
    ----------
    lambda_ : float
        ``lambda``, 1/s.
    k_gain : float
        ``K``, 1/s.
    b_hat : float
        Nominal input gain of ``f_hat = b_hat (v - v_offset)``, m/(V s^2).
    """

    lambda_: float = param(PAPER_LAMBDA, "filtered-error weight lambda", "1/s", 1e-6, 1e6)
    k_gain: float = param(PAPER_K, "gain K on the filtered error", "1/s", 0.0, 1e6)
    b_hat: float = param(1.0, "nominal input gain of f_hat = b_hat (v - v_offset)",
                         "m/(V s^2)", 1e-12, 1e12)


@parameter_set
class NeuralEstimatorParams:
    """Neural estimator of the residual and its adaptation (group ``estimator``).

    Attributes
    ----------
    enabled : bool
        Use the estimator (else ``v_ad = 0``, no adaptation).
    model_file : str
        Offline-trained weights; empty: start from ``W = 0``.
    hidden : int
        Hidden sigmoid units.
    rate_w, rate_v : float
        ``F`` and ``R`` (scalar times identity).
    leakage : float
        ``k`` (e-modification), 1/m... (per unit of ``|r|``).
    init_scale : float
        Hidden weights start uniform in ``[-init_scale, init_scale]``.
    seed : int
        Seed of the hidden weights.
    y_scale : float
        Scale of ``y`` and ``y'`` in the inputs, m.
    v_scale : float
        Scale of ``v - v_offset`` in the inputs (and of the operator input), V.
    """

    enabled: bool = param(True, "neural estimator of the residual on")
    model_file: str = param("", "offline-trained estimator weights (path or package:// "
                            "URI; empty: online learning from the seeded start)")
    hidden: int = param(PAPER_HIDDEN, "hidden sigmoid units", "", 1, 1000)
    rate_w: float = param(PAPER_F, "adaptation rate F of the output weights", "", 0.0, 1e9)
    rate_v: float = param(PAPER_R, "adaptation rate R of the hidden weights", "", 0.0, 1e9)
    leakage: float = param(PAPER_LEAKAGE, "e-modification leakage k", "s/m", 0.0, 1e6)
    init_scale: float = param(1.0, "hidden weights start uniform in +-init_scale", "", 0.0,
                              100.0)
    seed: int = param(0, "seed of the initial hidden weights", "", 0, 2**32 - 1)
    y_scale: float = param(1.0, "scale of y and y' in the estimator inputs", "m", 1e-12, 1e6)
    v_scale: float = param(1.0, "scale of v - v_offset in the estimator inputs", "V", 1e-12,
                           1e6)


@parameter_set
class RobustTermParams:
    """Robust term ``v_r`` (group ``robust``).

    Attributes
    ----------
    enabled : bool
        Add ``v_r``.
    gamma : float
        Adaptation rate of ``phi``.
    boundary : float
        Boundary layer ``r_eps`` of the smoothed sign, m/s.
    """

    enabled: bool = param(True, "robust term v_r on")
    gamma: float = param(PAPER_GAMMA, "adaptation rate gamma of phi", "", 0.0, 1e6)
    boundary: float = param(1e-3, "boundary layer of the smoothed sign of r", "m/s", 1e-12,
                            1e3)


@parameter_set
class PseudoControlParams:
    """Parameters of ``controller: pseudo_control``.

    Attributes
    ----------
    sample_time_s : float
        Controller sample time, s.
    law : str
        ``pseudo_control`` or ``pid`` (the paper's comparison).
    v_offset : float
        Drive at ``f_hat = 0`` and the PID's zero, V.
    velocity_filter_hz : float
        Low-pass of the differentiated displacement, Hz.
    io, law_gains, estimator, robust, pid, reference
        Parameter groups.
    """

    sample_time_s: float = param(1e-3, "controller sample time", "s", 1e-6, 0.1, read_only=True)
    law: str = param("pseudo_control", "control law", choices=("pseudo_control", "pid"))
    v_offset: float = param(0.0, "drive at f_hat = 0 (and the PID's zero)", "V", -1e4, 1e4)
    velocity_filter_hz: float = param(100.0, "low-pass of the differentiated displacement",
                                      "Hz", 1e-3, 1e6)
    io: SisoIoParams = group(SisoIoParams)
    law_gains: PseudoControlLawParams = group(PseudoControlLawParams)
    estimator: NeuralEstimatorParams = group(NeuralEstimatorParams)
    robust: RobustTermParams = group(RobustTermParams)
    pid: IncrementalPidGains = group(IncrementalPidGains)
    reference: ReferenceParams = group(ReferenceParams)


#: Names of the internals vector of :class:`PseudoController`, in order.
PSEUDO_CONTROL_INTERNAL_CHANNELS: tuple[str, ...] = (
    "ref_displacement", "tracking_error", "velocity_estimate", "filtered_error",
    "pseudo_control", "nn_estimate", "robust_term", "operator_h", "voltage", "w_norm",
    "v_norm", "phi")


@kernel
def estimator_update(x_nn: np.ndarray, v: np.ndarray, w: np.ndarray, r: float, step_w: float,
                     step_v: float, leakage: float) -> tuple[float, float]:
    """One sample of the neural estimator: its output and the e-modified update law.

    ``v_ad = W^T [s(V^T x); 1]`` with the logistic ``s``; the weights move by
    ``step_w (grad_w r - leakage |r| W)`` and ``step_v (x (s' w r)^T - leakage |r| V)``
    (``grad_w = [s - s' V^T x; 1]``, ``s' = s (1 - s)``, ``w`` the hidden part of the
    weights before the update).

    Parameters
    ----------
    x_nn : numpy.ndarray, shape (5,)
        Network inputs.
    v : numpy.ndarray, shape (5, H)
        Input weights, updated in place.
    w : numpy.ndarray, shape (H + 1,)
        Output weights, bias last, updated in place.
    r : float
        Filtered tracking error of this sample.
    step_w, step_v : float
        ``dt`` times the learning rates of ``W`` and ``V``.
    leakage : float
        e-modification gain.

    Returns
    -------
    v_ad : float
        Estimator output (before the update).
    z_norm : float
        ``sqrt(|W|^2 + |V|_F^2)`` before the update.
    """
    n_in, hidden = v.shape
    abs_r = abs(r)
    z2 = 0.0
    for j in range(hidden + 1):
        z2 += w[j] * w[j]
    for i in range(n_in):
        for j in range(hidden):
            z2 += v[i, j] * v[i, j]
    v_ad = 0.0
    back = np.empty(hidden)  # s' w r of each hidden unit
    for j in range(hidden):
        act = 0.0
        for i in range(n_in):
            act += x_nn[i] * v[i, j]
        s = 0.5 * (1.0 + math.tanh(0.5 * act))
        ds = s * (1.0 - s)
        v_ad += w[j] * s
        back[j] = ds * w[j] * r
        w[j] = w[j] + step_w * ((s - ds * act) * r - leakage * abs_r * w[j])
    v_ad += w[hidden]
    w[hidden] = w[hidden] + step_w * (r - leakage * abs_r * w[hidden])
    for i in range(n_in):
        for j in range(hidden):
            v[i, j] = v[i, j] + step_v * (x_nn[i] * back[j] - leakage * abs_r * v[i, j])
    return v_ad, math.sqrt(z2)


@kernel
def norm2(values: np.ndarray) -> float:
    """Euclidean norm of a vector (of a matrix's entries: its Frobenius norm)."""
    total = 0.0
    for i in range(values.shape[0]):
        total += values[i] * values[i]
    return math.sqrt(total)


class PseudoController:
    """Driver of ``controller: pseudo_control`` (ROS node and batch loop).

    Parameters
    ----------
    params : PseudoControlParams
        Parameters.
    """

    internal_channels: tuple[str, ...] = PSEUDO_CONTROL_INTERNAL_CHANNELS

    def __init__(self, params: PseudoControlParams) -> None:
        self.params = params
        self.sensor_channels = (params.io.sensor_channel,)
        self.command_channels = (params.io.command_channel,)
        self.operator = HystereticOperator()
        self.reset()

    def set_params(self, params: PseudoControlParams) -> None:
        """Take a new parameter set; the weights are kept if the network size is unchanged."""
        old = self.params
        self.params = params
        if (params.estimator.hidden, params.estimator.model_file) != (
                old.estimator.hidden, old.estimator.model_file):
            self._init_weights()

    def _init_weights(self) -> None:
        e = self.params.estimator
        self.phi = 0.0
        self._y_scale, self._v_scale = e.y_scale, e.v_scale
        if e.model_file:
            v, w, ys, vs = load_residual_model(e.model_file)
            if v.shape[1] != e.hidden:
                raise ModelFileError(f"model file {e.model_file}: {v.shape[1]} hidden units, "
                                     f"'estimator.hidden' is {e.hidden}")
            self.V, self.W = v.copy(), w.copy()
            self._y_scale, self._v_scale = ys, vs
            return
        rng = np.random.default_rng(e.seed)
        self.V = rng.uniform(-e.init_scale, e.init_scale, size=(5, e.hidden))
        self.W = np.zeros(e.hidden + 1)

    def reset(self) -> None:
        """Weights to their initial values, filters and memories to zero."""
        self._init_weights()
        self.operator.reset()
        self._y_prev = None
        self._vel = 0.0
        self._v_prev = self.params.v_offset
        self._pid = None

    def _inputs(self, y: float, vel: float) -> tuple[np.ndarray, float]:
        xv = (self._v_prev - self.params.v_offset) / self._v_scale
        h = self.operator.step(xv)
        return np.array((1.0, y / self._y_scale, vel / self._y_scale, xv, h)), h

    def step(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One control sample.

        Parameters
        ----------
        t : float
            Sample time, s.
        y : numpy.ndarray
            The sensor channel (m).

        Returns
        -------
        u : numpy.ndarray, shape (1,)
            Drive command, V.
        internals : numpy.ndarray
            :data:`PSEUDO_CONTROL_INTERNAL_CHANNELS` values (m, m, m/s, m/s,
            m/s^2, m/s^2, m/s^2, 1, V, 1, 1, 1).
        """
        p = self.params
        dt = p.sample_time_s
        yk = float(y[0])
        yd, yd_dot, yd_ddot = reference(t, p.reference)
        if self._y_prev is None:
            self._y_prev = yk
        a = 1.0 - math.exp(-2.0 * math.pi * p.velocity_filter_hz * dt)
        self._vel += a * ((yk - self._y_prev) / dt - self._vel)
        self._y_prev = yk
        e1, e2 = yk - yd, self._vel - yd_dot
        g = p.law_gains
        r = g.lambda_ * e1 + e2
        x_nn, h = self._inputs(yk, self._vel)
        nu = v_ad = v_r = 0.0
        if p.law == "pid":
            if self._pid is None:  # bumpless start: no derivative kick on the first error
                self._pid = incremental_pid_state(p.v_offset, yd - yk)
            self._pid, v = incremental_pid_step(self._pid, yd - yk, p.pid, dt,
                                                p.io.command_min, p.io.command_max)
        else:
            est = p.estimator
            z_norm = 0.0
            if est.enabled:
                v_ad, z_norm = estimator_update(
                    x_nn, self.V, self.W, r, dt * est.rate_w, dt * est.rate_v, est.leakage)
            if p.robust.enabled:
                rb = p.robust
                v_r = -self.phi * (z_norm + 1.0) * max(-1.0, min(1.0, r / rb.boundary))
                self.phi += dt * rb.gamma * (abs(r) * (z_norm + 1.0)
                                             - est.leakage * abs(r) * self.phi)
            nu = yd_ddot - g.k_gain * r - g.lambda_ * e2 - v_ad + v_r
            v = clamp_command(p.v_offset + nu / g.b_hat, p.io)
        self._v_prev = v
        w_norm = norm2(self.W.ravel())
        v_norm = norm2(self.V.ravel())
        return np.array((v,)), np.array((yd, yd - yk, self._vel, r, nu, v_ad, v_r, h, v,
                                         w_norm, v_norm, self.phi))


RESIDUAL_MODEL_FORMAT = "hyst_residual_nn"
RESIDUAL_MODEL_VERSION = 1


def save_residual_model(path, v: np.ndarray, w: np.ndarray, y_scale: float, v_scale: float,
                        **extra: np.ndarray):
    """Write estimator weights (``v`` (5, H), ``w`` (H + 1,)) and their input scales."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, format=np.array(RESIDUAL_MODEL_FORMAT),
             format_version=np.int64(RESIDUAL_MODEL_VERSION), v=v, w=w,
             y_scale=np.array([y_scale]), v_scale=np.array([v_scale]), **extra)
    return path


def load_residual_model(path) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Read and validate estimator weights: ``(V, W, y_scale, v_scale)``.

    Raises
    ------
    ModelFileError
        On a format, version or shape mismatch or a non-positive scale.
    """
    data = read_model_file(path, RESIDUAL_MODEL_FORMAT, RESIDUAL_MODEL_VERSION, {
        "v": (5, None), "w": (None,), "y_scale": (1,), "v_scale": (1,)})
    if data["w"].shape[0] != data["v"].shape[1] + 1:
        raise ModelFileError(f"model file {path}: 'w' needs {data['v'].shape[1] + 1} "
                             f"entries (hidden units of 'v' plus the bias)")
    for key in ("y_scale", "v_scale"):
        if data[key][0] <= 0.0:
            raise ModelFileError(f"model file {path}: {key!r} must be > 0")
    return data["v"], data["w"], float(data["y_scale"][0]), float(data["v_scale"][0])


__all__ = ["RESIDUAL_MODEL_FORMAT", "RESIDUAL_MODEL_VERSION", "save_residual_model",
           "load_residual_model", "PAPER_LAMBDA", "PAPER_K", "PAPER_LEAKAGE", "PAPER_GAMMA", "PAPER_F", "PAPER_R",
           "PAPER_HIDDEN", "PAPER_PID", "PseudoControlLawParams", "NeuralEstimatorParams",
           "RobustTermParams", "PseudoControlParams", "PSEUDO_CONTROL_INTERNAL_CHANNELS",
           "PseudoController", "estimator_update", "norm2"]
