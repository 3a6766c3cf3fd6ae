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
"""

from __future__ import annotations

import numpy as np
from scipy.special import expit

from hyst_interfaces.params import param, parameter_set

#: Inputs of the net before the constant: F_d(k), F_d(k-1), F(k), F(k-1).
N_INPUTS = 4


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


class MnnCompensator:
    """One actuator's adaptive MNN compensator (see the module docstring).

    Implements :class:`~hyst_controller_node.core.current.CurrentCompensator`.

    Parameters
    ----------
    params : MnnParams
        Net size, learning rates, scaling, delay and bounds.
    current_limit_a : float
        Largest total current ``i_d + i_c`` the amplifier command allows
        (``g_hat u_max``) [A], > 0.

    Attributes
    ----------
    W : numpy.ndarray, shape (l + 1,)
        Output weights [A] (last: bias unit).
    V : numpy.ndarray, shape (5, l)
        Input weights (last row: the constant input).
    """

    def __init__(self, params: MnnParams, current_limit_a: float) -> None:
        self._shape = None
        self.set_params(params, current_limit_a)

    def set_params(self, params: MnnParams, current_limit_a: float) -> None:
        """Take new parameters; the weights are kept while the net's shape is unchanged.

        A change of ``hidden_units`` or ``delay_samples`` starts from the
        initial weights; new bounds project the kept weights into them.
        """
        self.params = params
        self._gw, self._gv = params.gamma_w, params.gamma_v
        self._inv_scale = 1.0 / params.force_scale_n
        self._wb, self._vb = params.w_bound_a, params.v_bound
        self._s_floor = params.sensitivity_floor_n_a
        self._i_max = float(current_limit_a)
        shape = (params.hidden_units, params.delay_samples)
        if shape != self._shape:
            self._shape = shape
            l, d = shape
            self.W = np.zeros(l + 1)
            self.V = np.zeros((N_INPUTS + 1, l))
            self._x = np.zeros((d, N_INPUTS + 1))      # x_bar of the last d steps
            self._s = np.zeros((d, l + 1))             # S of the last d steps
            self._ds = np.zeros((d, l))                # s' of the last d steps
            self._fd = np.zeros(d)                     # F_d of the last d steps
            self._clip = np.zeros(d)                   # output limit hit: +1, -1 or 0
            self._nrm = np.ones(d)                     # error scale of the normalisation
            self._a = np.zeros(l)                      # work buffers
            self._g = np.zeros(l)
            self._dw = np.zeros(l + 1)
            self._dv = np.zeros((N_INPUTS + 1, l))
            self.reset()
        else:
            self._project()

    def reset(self) -> None:
        """Back to ``W = 0``, ``V = 0`` and an empty history."""
        self.W.fill(0.0)
        self.V.fill(0.0)
        self._k = 0
        self._fd_prev = 0.0
        self._f_prev = 0.0

    def norms(self) -> tuple[float, float]:
        """``(||W||_2 [A], ||V||_F)`` of the current weights."""
        return float(np.linalg.norm(self.W)), float(np.linalg.norm(self.V))

    def _project(self) -> None:
        """Every weight into its box (the projection of the update law)."""
        np.minimum(self.W, self._wb, out=self.W)
        np.maximum(self.W, -self._wb, out=self.W)
        np.minimum(self.V, self._vb, out=self.V)
        np.maximum(self.V, -self._vb, out=self.V)

    def _learn(self, slot: int, eps: float) -> None:
        """Gradient step on ``eps`` with the activations stored in ``slot``, then project."""
        l = self._shape[0]
        g = self._g
        if self._gv != 0.0:
            np.multiply(self.W[:l], self._ds[slot], out=g)   # W(k), before its update
            g *= self._gv * eps
            np.multiply.outer(self._x[slot], g, out=self._dv)
            self.V += self._dv
        np.multiply(self._s[slot], self._gw * eps, out=self._dw)
        self.W += self._dw
        self._project()

    def step(self, t: float, f_demand: float, f_measured: float,
             i_demand: float) -> float:
        """Learn from the newest measured force, then give this sample's ``i_c``.

        Parameters
        ----------
        t : float
            Sample time [s] (unused: the net is time invariant).
        f_demand : float
            Force demand ``F_d(k)`` this command is computed for [N].
        f_measured : float
            Newest measured force ``F(k)`` [N]; it answers the command of
            ``delay_samples`` samples ago.
        i_demand : float
            Nonlinear compensator current ``i_d(k)`` [A].

        Returns
        -------
        float
            ``i_c(k)`` [A], limited to ``[-i_d, i_max - i_d]``.
        """
        d = self._shape[1]
        slot = self._k % d
        if self._k >= d:
            eps = (self._fd[slot] - f_measured) * self._nrm[slot]
            if eps * self._clip[slot] <= 0.0:
                self._learn(slot, eps)
        x = self._x[slot]
        c = self._inv_scale
        x[0] = f_demand * c
        x[1] = self._fd_prev * c
        x[2] = f_measured * c
        x[3] = self._f_prev * c
        x[4] = 1.0
        a = self._a
        np.dot(x, self.V, out=a)
        s = self._s[slot]
        hidden = s[:-1]
        expit(a, out=hidden)
        s[-1] = 1.0
        ds = self._ds[slot]
        np.multiply(hidden, hidden, out=ds)
        np.subtract(hidden, ds, out=ds)                  # s' = s (1 - s)
        i_c = float(np.dot(self.W, s))
        lo, hi = -i_demand, self._i_max - i_demand
        clip = 0.0
        if i_c > hi:
            i_c, clip = hi, 1.0
        elif i_c < lo:
            i_c, clip = lo, -1.0
        self._clip[slot] = clip
        floor = self._s_floor
        if floor > 0.0 and i_demand > 0.0:
            sens = 2.0 * f_demand / i_demand
            self._nrm[slot] = floor / sens if sens > floor else 1.0
        self._fd[slot] = f_demand
        self._fd_prev = f_demand
        self._f_prev = f_measured
        self._k += 1
        return i_c
