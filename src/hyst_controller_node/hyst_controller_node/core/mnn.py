"""Adaptive multilayer-NN hysteresis current compensator (liu2014, section 3.3).

One compensator per actuator adds ``i_c`` to the nonlinear compensator's
current ``i_d``::

    i_dd(k) = i_d(k) + i_c(k),   i_c(k) = W^T S(V^T x_bar(k))

with ``l`` sigmoid hidden units ``s(a) = 1/(1 + e^-a)`` plus a bias unit
(``S = [s(V_1^T x_bar), ..., s(V_l^T x_bar), 1]``), ``W`` in R^(l+1) [A] and
``V`` in R^(5 x l), both zero at the start (paper: ``W(0) = V(0) = 0``).

Inputs (causal form, NOTES section 2)
-------------------------------------
The paper's input vector ``[F_d(k+1), F_d(k), F(k+1), F(k)]`` holds a force
that is not measured yet at step ``k``. Here

    x_bar(k) = [F_d(k), F_d(k-1), F(k), F(k-1)] / force_scale_n  (+ the constant 1)

with ``F(k)`` the newest measured force (load cell, or ``m_hat a`` split per
actuator) and ``F_d(k)`` the demand this command is computed for. The scale
keeps forces of hundreds of newtons out of the flat ends of the sigmoids.

Time alignment and update
-------------------------
The measured force at ``t_k`` answers the command computed ``d =
delay_samples`` samples earlier (one sample of computation delay, then the
zero-order hold over the next sample: ``d = 2`` on this bench). The error the
update uses is therefore the aligned one,

    eps(k) = F_d(k - d) - F(k),

and the gradient uses the activations of that same step ``k - d`` (kept in a
ring of ``d`` entries). The force grows with the coil current, so the update
that reduces ``eps^2`` is (NOTES: the paper prints the opposite sign)::

    W <- W + gamma_w * S(k-d) * eps(k)
    V <- V + gamma_v * x_bar(k-d) (W(k)[:l] * s'(k-d))^T * eps(k)

with ``s' = s (1 - s)``; the V term is the chain rule through the hidden
layer (the paper writes a constant unit vector ``z_l`` in place of
``x_bar``). Every weight is then projected into its box (``|W_j| <=
w_bound_a``, ``|V_ij| <= v_bound``). The update runs before this step's
forward pass, so ``i_c(k)`` already uses what ``F(k)`` taught.

Output limit and anti-windup
----------------------------
``i_c`` is limited so that ``0 <= i_d + i_c <= i_max`` with ``i_max = g_hat
u_max`` (the amplifier command stays inside ``+-u_max``; a negative coil
current would reverse the sign of ``dF/di`` and with it the update). A step
whose output was limited does not learn from an error that pushes further
into the limit.

Symmetry
--------
With ``W(0) = V(0) = 0`` every hidden unit sees the same input weights and
the same update, so the hidden units stay identical: the net acts as one
sigmoid unit plus the bias whose output weight is the sum of the ``l``
copies (a test checks it). The paper's initial weights are kept; with them
the net works as an adaptive bias current driven by the aligned force error.

Normalised update
-----------------
With ``mnn.sensitivity_floor_n_a > 0`` the error is scaled by
``floor / max(dF/di, floor)`` with the model's ``dF/di = 2 F_d / i_d`` of
that step, so the gain of the loop the update closes through the plant
(``gamma_w |S|^2 dF/di`` per sample, two samples of delay) stays about
``gamma_w |S|^2 floor`` over the whole force and gap range; 0 gives the
paper's unnormalised update.

Implementation
--------------
``n`` independent nets (one per actuator) are stepped by one compiled kernel,
:func:`mnn_step` (:mod:`hyst_common.jit`): the update law above, then the
forward pass, each net on its own weights, history, output limit and
learning gate. :class:`MnnCompensator` holds the arrays and is the
controller's :class:`~hyst_controller_node.core.current_compensation.CurrentCompensator`.
"""

from __future__ import annotations

import math

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import param, parameter_set

#: Inputs of the net before the constant: F_d(k), F_d(k-1), F(k), F(k-1).
N_INPUTS = 4

#: Entries of the ``config`` array of :func:`mnn_step`.
GAMMA_W, GAMMA_V, INV_SCALE, W_BOUND, V_BOUND, SENSITIVITY_FLOOR, I_MAX = range(7)

#: Columns of the ``previous`` array of :func:`mnn_step`: ``F_d(k-1)``, ``F(k-1)``.
FD_PREV, F_PREV = range(2)


@parameter_set
class MnnParams:
    """Adaptive MNN current compensator (group ``mnn``, used with ``compensation: mnn``)."""

    hidden_units: int = param(40, "sigmoid hidden units l (plus one bias unit)", "", 1, 1000)
    gamma_w: float = param(0.0006, "learning rate of the output weights W", "A/N", 0.0, 1.0)
    gamma_v: float = param(0.01, "learning rate of the input weights V", "1/(A N)", 0.0, 1e3)
    force_scale_n: float = param(200.0, "input scaling: forces are divided by it", "N",
                                 1e-3, 1e5)
    delay_samples: int = param(2, "samples from a command to the measured force that "
                               "answers it (aligns the error with its activations)",
                               "samples", 1, 10)
    w_bound_a: float = param(0.1, "projection bound of every output weight |W_j|", "A",
                             1e-9, 10.0)
    v_bound: float = param(10.0, "projection bound of every input weight |V_ij|", "",
                           1e-9, 1e4)
    sensitivity_floor_n_a: float = param(
        40.0, "normalise the update by the model's dF/di = 2 F_d/i_d: the error is scaled by "
        "floor/max(dF/di, floor) (0: the paper's unnormalised update)", "N/A", 0.0, 1e5)


@kernel
def _clip(value: float, bound: float) -> float:
    """``value`` in ``[-bound, bound]`` (NaN stays NaN)."""
    if value > bound:
        return bound
    if value < -bound:
        return -bound
    return value


@kernel
def _sigmoid(a: float) -> float:
    """``1/(1 + e^-a)``, without overflow for either sign of ``a``."""
    if a >= 0.0:
        return 1.0 / (1.0 + math.exp(-a))
    e = math.exp(a)
    return e / (1.0 + e)


@kernel
def mnn_project(w: np.ndarray, v: np.ndarray, w_bound: float, v_bound: float,
                norms: np.ndarray) -> None:
    """Every weight into its box, then each net's ``(||W||_2, ||V||_F)`` into ``norms``.

    Parameters
    ----------
    w : numpy.ndarray, shape (n, l + 1)
        Output weights [A], projected in place.
    v : numpy.ndarray, shape (n, 5, l)
        Input weights, projected in place.
    w_bound, v_bound : float
        The boxes ``|W_j| <= w_bound``, ``|V_ij| <= v_bound``.
    norms : numpy.ndarray, shape (n, 2)
        Filled with the norms.
    """
    for i in range(w.shape[0]):
        ww = 0.0
        for j in range(w.shape[1]):
            w[i, j] = _clip(w[i, j], w_bound)
            ww += w[i, j] * w[i, j]
        vv = 0.0
        for r in range(v.shape[1]):
            for j in range(v.shape[2]):
                v[i, r, j] = _clip(v[i, r, j], v_bound)
                vv += v[i, r, j] * v[i, r, j]
        norms[i, 0] = math.sqrt(ww)
        norms[i, 1] = math.sqrt(vv)


@kernel
def mnn_step(k: int, f_demand: np.ndarray, f_measured: np.ndarray, i_demand: np.ndarray,
             config: np.ndarray, w: np.ndarray, v: np.ndarray, x_ring: np.ndarray,
             s_ring: np.ndarray, ring: np.ndarray, previous: np.ndarray,
             norms: np.ndarray, out: np.ndarray) -> None:
    """One sample of ``n`` nets: learn from the newest forces, then the forward pass.

    Parameters
    ----------
    k : int
        Steps taken so far (the ring slot is ``k mod d``).
    f_demand, f_measured, i_demand : numpy.ndarray, shape (n,)
        ``F_d(k)`` [N], the newest measured ``F(k)`` [N] and ``i_d(k)`` [A] per net.
    config : numpy.ndarray
        :data:`GAMMA_W` ... :data:`I_MAX`.
    w : numpy.ndarray, shape (n, l + 1)
        Output weights [A] (last: the bias unit), updated in place.
    v : numpy.ndarray, shape (n, 5, l)
        Input weights (last row: the constant input), updated in place.
    x_ring : numpy.ndarray, shape (d, n, 5)
        ``x_bar`` of the last ``d`` steps.
    s_ring : numpy.ndarray, shape (d, n, l + 1)
        ``S`` of the last ``d`` steps (the bias unit's entry is 1).
    ring : numpy.ndarray, shape (d, n, 3)
        ``F_d``, the output-limit flag (+1, -1, 0) and the error scale of the
        last ``d`` steps.
    previous : numpy.ndarray, shape (n, 2)
        ``F_d(k-1)``, ``F(k-1)``.
    norms : numpy.ndarray, shape (n, 2)
        Filled with each net's ``(||W||_2, ||V||_F)`` after the update.
    out : numpy.ndarray, shape (n,)
        Filled with ``i_c(k)`` [A], limited to ``[-i_d, i_max - i_d]``.
    """
    d = x_ring.shape[0]
    slot = k % d
    n, m = w.shape
    l = m - 1
    gamma_w, gamma_v = config[GAMMA_W], config[GAMMA_V]
    w_bound, v_bound = config[W_BOUND], config[V_BOUND]
    c = config[INV_SCALE]
    floor, i_max = config[SENSITIVITY_FLOOR], config[I_MAX]
    for i in range(n):
        learned = False
        if k >= d:
            eps = (ring[slot, i, 0] - f_measured[i]) * ring[slot, i, 2]
            if eps * ring[slot, i, 1] <= 0.0:  # no learning further into the output limit
                learned = True
                c_w = gamma_w * eps
                if gamma_v != 0.0:  # V first: its gradient uses W(k), before the W update
                    c_v = gamma_v * eps
                    for j in range(l):
                        s = s_ring[slot, i, j]
                        g = (w[i, j] * (s - s * s)) * c_v
                        for r in range(N_INPUTS + 1):
                            v[i, r, j] += x_ring[slot, i, r] * g
                for j in range(m):
                    w[i, j] += s_ring[slot, i, j] * c_w
        if learned:  # the projection of the update law
            for j in range(m):
                w[i, j] = _clip(w[i, j], w_bound)
            for r in range(N_INPUTS + 1):
                for j in range(l):
                    v[i, r, j] = _clip(v[i, r, j], v_bound)
        # forward pass on x_bar(k)
        x = x_ring[slot, i]
        x[0] = f_demand[i] * c
        x[1] = previous[i, FD_PREV] * c
        x[2] = f_measured[i] * c
        x[3] = previous[i, F_PREV] * c
        x[N_INPUTS] = 1.0
        i_c = 0.0
        ww = 0.0
        vv = 0.0
        for j in range(l):
            a = 0.0
            for r in range(N_INPUTS + 1):
                a += x[r] * v[i, r, j]
                vv += v[i, r, j] * v[i, r, j]
            s = _sigmoid(a)
            s_ring[slot, i, j] = s
            i_c += w[i, j] * s
            ww += w[i, j] * w[i, j]
        s_ring[slot, i, l] = 1.0
        i_c += w[i, l]  # the bias unit
        ww += w[i, l] * w[i, l]
        norms[i, 0] = math.sqrt(ww)
        norms[i, 1] = math.sqrt(vv)
        i_d = i_demand[i]
        if i_c > i_max - i_d:
            i_c = i_max - i_d
            ring[slot, i, 1] = 1.0
        elif i_c < -i_d:
            i_c = -i_d
            ring[slot, i, 1] = -1.0
        else:
            ring[slot, i, 1] = 0.0
        if floor > 0.0 and i_d > 0.0:
            sens = 2.0 * f_demand[i] / i_d
            ring[slot, i, 2] = floor / sens if sens > floor else 1.0
        ring[slot, i, 0] = f_demand[i]
        out[i] = i_c
        previous[i, FD_PREV] = f_demand[i]
        previous[i, F_PREV] = f_measured[i]


class MnnCompensator:
    """``n`` independent adaptive MNN compensators, one per actuator (module docstring).

    Implements :class:`~hyst_controller_node.core.current_compensation.CurrentCompensator`;
    :meth:`step` calls the kernel :func:`mnn_step`.

    Parameters
    ----------
    params : MnnParams
        Net size, learning rates, scaling, delay and bounds (shared).
    current_limit_a : float
        Largest total current ``i_d + i_c`` the amplifier command allows
        (``g_hat u_max``) [A], > 0.
    n : int
        Number of nets (actuators), >= 1.

    Attributes
    ----------
    W : numpy.ndarray, shape (n, l + 1)
        Output weights [A] (last column: bias unit).
    V : numpy.ndarray, shape (n, 5, l)
        Input weights (last row of each net: the constant input).
    """

    def __init__(self, params: MnnParams, current_limit_a: float, n: int = 1) -> None:
        if n < 1:
            raise ValueError(f"a compensator needs at least one net, got n = {n}")
        self.n = n
        self._shape: tuple[int, int] | None = None
        self._out = np.zeros(n)
        self._norms = np.zeros((n, 2))
        self.set_params(params, current_limit_a)

    def set_params(self, params: MnnParams, current_limit_a: float) -> None:
        """Take new parameters; the weights are kept while the net's shape is unchanged.

        A change of ``hidden_units`` or ``delay_samples`` starts from the
        initial weights; new bounds project the kept weights into them.
        """
        self.params = params
        self._config = np.array([params.gamma_w, params.gamma_v, 1.0 / params.force_scale_n,
                                 params.w_bound_a, params.v_bound,
                                 params.sensitivity_floor_n_a, float(current_limit_a)])
        shape = (params.hidden_units, params.delay_samples)
        if shape != self._shape:
            self._shape = shape
            l, d = shape
            self.W = np.zeros((self.n, l + 1))
            self.V = np.zeros((self.n, N_INPUTS + 1, l))
            self._x = np.zeros((d, self.n, N_INPUTS + 1))
            self._s = np.zeros((d, self.n, l + 1))
            self._ring = np.zeros((d, self.n, 3))
            self._previous = np.zeros((self.n, 2))
            self.reset()
        else:
            mnn_project(self.W, self.V, params.w_bound_a, params.v_bound, self._norms)

    def reset(self) -> None:
        """Back to ``W = 0``, ``V = 0`` and an empty history."""
        for a in (self.W, self.V, self._x, self._s, self._ring, self._previous, self._norms):
            a.fill(0.0)
        self._ring[:, :, 2] = 1.0  # error scale of the normalisation
        self._k = 0

    def norms(self) -> list[tuple[float, float]]:
        """``(||W||_2 [A], ||V||_F)`` of each net's current weights."""
        return [(w, v) for w, v in self._norms.tolist()]

    def step(self, t: float, f_demand, f_measured, i_demand) -> list[float]:
        """Learn from the newest measured forces, then give this sample's ``i_c`` of each net.

        Parameters
        ----------
        t : float
            Sample time [s] (unused: the nets are time invariant).
        f_demand : sequence of float, length n
            Force demands ``F_d(k)`` these commands are computed for [N].
        f_measured : sequence of float, length n
            Newest measured forces ``F(k)`` [N]; they answer the commands of
            ``delay_samples`` samples ago.
        i_demand : sequence of float, length n
            Nonlinear compensator currents ``i_d(k)`` [A].

        Returns
        -------
        list of float
            ``i_c(k)`` of each net [A], limited to ``[-i_d, i_max - i_d]``.
        """
        mnn_step(self._k, np.asarray(f_demand, dtype=float), np.asarray(f_measured, dtype=float),
                 np.asarray(i_demand, dtype=float), self._config, self.W, self.V, self._x,
                 self._s, self._ring, self._previous, self._norms, self._out)
        self._k += 1
        return self._out.tolist()
