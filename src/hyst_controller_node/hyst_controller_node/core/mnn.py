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

import math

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


class MnnBank:
    """``n`` independent adaptive MNN compensators stepped together (one per actuator).

    Each net follows the module docstring on its own (its own weights,
    history, output limit and learning gate); the bank only shares the work:
    the forward pass, the update, the projection and the norms are one numpy
    call per operation for all nets (the products ``x_bar^T V`` and ``W^T S``
    are stacked matrix products, which numpy evaluates net by net with the
    same BLAS kernels as a lone net's ``numpy.dot``), so every net computes
    what a lone net computes, bit for bit (a test checks it).

    Parameters
    ----------
    params : MnnParams
        Net size, learning rates, scaling, delay and bounds (shared).
    current_limit_a : float
        Largest total current ``i_d + i_c`` the amplifier command allows
        (``g_hat u_max``) [A], > 0.
    n : int
        Number of nets, >= 1.

    Attributes
    ----------
    W : numpy.ndarray, shape (n, l + 1)
        Output weights [A] (last column: bias unit).
    V : numpy.ndarray, shape (n, 5, l)
        Input weights (last row of each net: the constant input).
    """

    def __init__(self, params: MnnParams, current_limit_a: float, n: int = 1) -> None:
        if n < 1:
            raise ValueError(f"a bank needs at least one net, got n = {n}")
        self.n = n
        self._shape: tuple[int, int] | None = None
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
            self._allocate(*shape)
            self.reset()
            self._set_bounds()
        else:
            self._grad.fill(0.0)  # a learning rate may have changed to 0
            self._project()

    def _allocate(self, l: int, d: int) -> None:
        """Weights, the ring of the last ``d`` steps, work buffers and their views.

        Each net's ``W`` and ``V`` are the two parts of one row of the
        parameter buffer ``theta`` (and their update the same parts of the
        gradient buffer), so the update is one addition and the projection
        two calls (against per-entry bounds) for all weights of all nets.
        """
        n, m = self.n, l + 1
        size = m + (N_INPUTS + 1) * l
        self._theta = np.zeros((n, size))
        self._grad = np.zeros((n, size))
        self.W = self._theta[:, :m]
        self.V = self._theta[:, m:].reshape(n, N_INPUTS + 1, l)
        self._dw = self._grad[:, :m]
        self._dv = self._grad[:, m:].reshape(n, N_INPUTS + 1, l)
        assert np.shares_memory(self.V, self._theta) and np.shares_memory(self._dv, self._grad)
        self._hi = np.empty(size)
        self._lo = np.empty(size)
        self._x = np.zeros((d, n, N_INPUTS + 1))       # x_bar of the last d steps
        self._x[:, :, N_INPUTS] = 1.0                  # the constant input (set once)
        self._s = np.zeros((d, n, m))                  # S of the last d steps
        self._s[:, :, l] = 1.0                         # the bias unit (set once)
        self._ds = np.zeros((d, n, l))                 # s' of the last d steps
        self._fd = [[0.0] * n for _ in range(d)]       # F_d of the last d steps
        self._clip = [[0.0] * n for _ in range(d)]     # output limit hit: +1, -1 or 0
        self._nrm = [[1.0] * n for _ in range(d)]      # error scale of the normalisation
        self._a = np.zeros((n, l))                     # work buffers
        self._g = np.zeros((n, l))
        self._scale_v = np.zeros((n, 1))
        self._scale_w = np.zeros((n, 1))
        # views made once: a step only fills them (no slicing per step)
        self._w_hidden = self.W[:, :l]
        self._w_row3 = self.W[:, np.newaxis, :]        # (n, 1, l + 1) for the stacked products
        self._v_flat3 = self._theta[:, np.newaxis, m:]
        self._v_flat3_t = self._theta[:, m:, np.newaxis]
        self._w_col3 = self.W[:, :, np.newaxis]
        self._a3 = self._a[:, np.newaxis, :]
        self._x_row3 = [self._x[j][:, np.newaxis, :] for j in range(d)]
        self._s_col3 = [self._s[j][:, :, np.newaxis] for j in range(d)]
        self._out = np.zeros((n, 1, 1))
        self._g_row = self._g[:, np.newaxis, :]
        self._hidden = [self._s[j][:, :l] for j in range(d)]
        self._x_col = [self._x[j][:, :, np.newaxis] for j in range(d)]
        self._w_rows = [(self.W[i], self.V[i], self._theta[i, m:], self._theta[i], self._grad[i],
                         self._w_hidden[i], self._g[i], self._dw[i], self._dv[i])
                        for i in range(n)]
        self._rows = [[(self._x[j][i], self._s[j][i], self._ds[j][i], self._x_col[j][i])
                       for i in range(n)] for j in range(d)]

    def _set_bounds(self) -> None:
        """Per-entry bounds of ``theta``: ``w_bound_a`` on the W part, ``v_bound`` on V."""
        m = self._shape[0] + 1
        self._hi[:m], self._hi[m:] = self._wb, self._vb
        np.negative(self._hi, out=self._lo)

    def reset(self) -> None:
        """Back to ``W = 0``, ``V = 0`` and an empty history."""
        self._theta.fill(0.0)
        self._grad.fill(0.0)
        self._k = 0
        self._fd_prev = [0.0] * self.n
        self._f_prev = [0.0] * self.n

    def norms(self) -> list[tuple[float, float]]:
        """``(||W||_2 [A], ||V||_F)`` of each net's current weights.

        ``sqrt(w . w)`` on the flat weights: what :func:`numpy.linalg.norm`
        computes for these arrays, without its dispatch.
        """
        if self.n == 1:  # one net: numpy.dot itself, cheaper than a stack of one
            w, _, v = self._w_rows[0][:3]
            return [(math.sqrt(np.dot(w, w)), math.sqrt(np.dot(v, v)))]
        w2 = np.matmul(self._w_row3, self._w_col3).ravel().tolist()
        v2 = np.matmul(self._v_flat3, self._v_flat3_t).ravel().tolist()
        return [(math.sqrt(w), math.sqrt(v)) for w, v in zip(w2, v2)]

    def _project(self) -> None:
        """Every weight into its box (the projection of the update law)."""
        self._set_bounds()
        self._clip_theta()

    def _clip_theta(self) -> None:
        theta = self._theta
        np.minimum(theta, self._hi, out=theta)
        np.maximum(theta, self._lo, out=theta)

    def _learn_all(self, slot: int, eps: list[float]) -> None:
        """Gradient step of every net on its ``eps`` with the activations of ``slot``."""
        self._scale_w[:, 0] = [self._gw * e for e in eps]
        np.multiply(self._s[slot], self._scale_w, out=self._dw)
        if self._gv != 0.0:
            g = self._g
            np.multiply(self._w_hidden, self._ds[slot], out=g)   # W(k), before its update
            self._scale_v[:, 0] = [self._gv * e for e in eps]
            g *= self._scale_v
            np.multiply(self._x_col[slot], self._g_row, out=self._dv)  # x_bar g^T per net
            self._theta += self._grad
        else:
            self.W += self._dw

    def _learn_one(self, slot: int, i: int, eps: float) -> None:
        """Gradient step of net ``i`` alone (the others do not learn this step)."""
        w, _, _, theta, grad, w_hidden, g, dw, dv = self._w_rows[i]
        _, s, ds, x_col = self._rows[slot][i]
        np.multiply(s, self._gw * eps, out=dw)
        if self._gv != 0.0:
            np.multiply(w_hidden, ds, out=g)
            g *= self._gv * eps
            np.multiply(x_col, g, out=dv)
            theta += grad
        else:
            w += dw

    def step(self, t: float, f_demand: list[float], f_measured: list[float],
             i_demand: list[float]) -> list[float]:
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
        d = self._shape[1]
        slot = self._k % d
        rows = self._rows[slot]
        if self._k >= d:
            fd, nrm, clip = self._fd[slot], self._nrm[slot], self._clip[slot]
            eps = [(fd[i] - f_measured[i]) * nrm[i] for i in range(self.n)]
            learn = [e * c <= 0.0 for e, c in zip(eps, clip)]
            if self.n == 1:
                if learn[0]:
                    self._learn_one(slot, 0, eps[0])
                    self._clip_theta()
            elif all(learn):
                self._learn_all(slot, eps)
                self._clip_theta()
            elif any(learn):
                for i, on in enumerate(learn):
                    if on:
                        self._learn_one(slot, i, eps[i])
                self._clip_theta()
        c = self._inv_scale
        for i, (x, _, _, _) in enumerate(rows):
            x[0] = f_demand[i] * c
            x[1] = self._fd_prev[i] * c
            x[2] = f_measured[i] * c
            x[3] = self._f_prev[i] * c                    # x[4] = 1 (set once)
        if self.n == 1:
            np.dot(rows[0][0], self._w_rows[0][1], out=self._a[0])
        else:
            np.matmul(self._x_row3[slot], self.V, out=self._a3)  # a = x_bar^T V, per net
        hidden = self._hidden[slot]                       # S[l] = 1 (set once)
        expit(self._a, out=hidden)
        ds = self._ds[slot]
        np.multiply(hidden, hidden, out=ds)
        np.subtract(hidden, ds, out=ds)                   # s' = s (1 - s)
        i_max, floor = self._i_max, self._s_floor
        out = []
        clips, nrms = self._clip[slot], self._nrm[slot]
        if self.n == 1:
            products = [float(np.dot(self._w_rows[0][0], rows[0][1]))]
        else:
            np.matmul(self._w_row3, self._s_col3[slot], out=self._out)  # W^T S, per net
            products = self._out.ravel().tolist()
        for i, i_c in enumerate(products):
            i_d = i_demand[i]
            lo, hi = -i_d, i_max - i_d
            clip = 0.0
            if i_c > hi:
                i_c, clip = hi, 1.0
            elif i_c < lo:
                i_c, clip = lo, -1.0
            clips[i] = clip
            if floor > 0.0 and i_d > 0.0:
                sens = 2.0 * f_demand[i] / i_d
                nrms[i] = floor / sens if sens > floor else 1.0
            out.append(i_c)
        self._fd[slot] = list(f_demand)
        self._fd_prev = list(f_demand)
        self._f_prev = list(f_measured)
        self._k += 1
        return out


class MnnCompensator:
    """One actuator's adaptive MNN compensator (see the module docstring).

    Implements :class:`~hyst_controller_node.core.current.CurrentCompensator`:
    a :class:`MnnBank` of one net.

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
        self._bank = MnnBank(params, current_limit_a, 1)

    @property
    def params(self) -> MnnParams:
        """The parameters in use."""
        return self._bank.params

    @property
    def W(self) -> np.ndarray:  # noqa: N802 (the paper's name)
        """Output weights [A], shape (l + 1,)."""
        return self._bank.W[0]

    @property
    def V(self) -> np.ndarray:  # noqa: N802 (the paper's name)
        """Input weights, shape (5, l)."""
        return self._bank.V[0]

    def set_params(self, params: MnnParams, current_limit_a: float) -> None:
        """See :meth:`MnnBank.set_params`."""
        self._bank.set_params(params, current_limit_a)

    def reset(self) -> None:
        """Back to ``W = 0``, ``V = 0`` and an empty history."""
        self._bank.reset()

    def norms(self) -> tuple[float, float]:
        """``(||W||_2 [A], ||V||_F)`` of the current weights."""
        return self._bank.norms()[0]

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
        return self._bank.step(t, (f_demand,), (f_measured,), (i_demand,))[0]
