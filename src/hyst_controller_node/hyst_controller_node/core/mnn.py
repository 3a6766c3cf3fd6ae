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

#: Bound of ``s' = s - s*s`` as rounded in floating point (exact maximum 1/4; the
#: rounding of ``s*s`` and of the difference adds less than 2**-51).
_DS_BOUND = 0.25 + 2.0 ** -40

_MULTIPLY, _ADD, _SUBTRACT = np.multiply, np.add, np.subtract

#: In a run of updates that each need the projection, the weight bounds are
#: refreshed from the weights at every this many.
_REFRESH_EVERY = 16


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
    the elementwise parts of the forward pass and of the update, and the
    projection, are one numpy call per operation for all nets; the products
    ``x_bar^T V``, ``W^T S`` and the norms are each net's own ``dot`` (for a
    few nets cheaper than one stacked ``matmul``, which numpy would evaluate
    net by net with the same BLAS kernels anyway), so every net computes
    what a lone net computes, bit for bit (a test checks it). A bank of one
    net (:class:`MnnCompensator`) steps through :meth:`step_one`, the same
    arithmetic on plain floats and 1-d arrays.

    The projection is skipped while it is the identity: each net carries
    upper bounds of its largest ``|W_j|`` and ``|V_ij|``, advanced with every
    update (:meth:`_bound_update`) and refreshed from the weights when a
    projection runs; while both are inside the box no weight can be outside
    it, so the skipped ``min``/``max`` would have returned every weight
    unchanged (a test holds the bank to one that projects after every
    update, bit for bit). ``W`` and ``V`` are read-only views, so no write
    escapes the bounds.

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

        All weights live in one buffer ``theta``: the ``W`` of every net,
        then the ``V`` of every net (their updates the same parts of the
        gradient buffer), so the update is one addition and the projection
        two calls (against per-entry bounds) for all weights of all nets, and
        every stacked operation works on contiguous ``(n, ...)`` blocks (a
        strided block costs numpy about twice as much per call). The bias
        unit's activation is held at ``+inf`` (``expit(inf) = 1`` exactly),
        so the stacked sigmoid fills whole rows of ``S``; its ``s'`` is 0.
        ``W`` and ``V`` are handed out read-only: the weight bounds the
        projection relies on (:meth:`_bound_update`) track every write.
        """
        n, m = self.n, l + 1
        nv = (N_INPUTS + 1) * l
        nw = n * m
        self._d = d
        self._nw = nw
        self._theta = np.zeros(n * (m + nv))
        self._grad = np.zeros(n * (m + nv))
        self._abs = np.zeros(n * (m + nv))             # work buffer of the bound refresh
        self._w_all = self._theta[:nw].reshape(n, m)   # writeable views of the weights
        self._v_all = self._theta[nw:].reshape(n, N_INPUTS + 1, l)
        self._v_flat = self._theta[nw:].reshape(n, nv)
        self.W = self._w_all.view()
        self.V = self._v_all.view()
        self.W.flags.writeable = False
        self.V.flags.writeable = False
        self._dw = self._grad[:nw].reshape(n, m)
        self._dv = self._grad[nw:].reshape(n, N_INPUTS + 1, l)
        assert np.shares_memory(self.V, self._theta) and np.shares_memory(self._dv, self._grad)
        self._hi = np.empty(n * (m + nv))
        self._lo = np.empty(n * (m + nv))
        self._x = np.zeros((d, n, N_INPUTS + 1))       # x_bar of the last d steps
        self._x[:, :, N_INPUTS] = 1.0                  # the constant input (set once)
        self._s = np.zeros((d, n, m))                  # S of the last d steps
        self._s[:, :, l] = 1.0                         # the bias unit
        self._ds = np.zeros((d, n, m))                 # s' of the last d steps (bias: 0)
        self._fd = [[0.0] * n for _ in range(d)]       # F_d of the last d steps
        self._clip = [[0.0] * n for _ in range(d)]     # output limit hit: +1, -1 or 0
        self._nrm = [[1.0] * n for _ in range(d)]      # error scale of the normalisation
        self._xmax = [[1.0] * n for _ in range(d)]     # max |x_bar| of the last d steps
        self._a = np.zeros((n, m))                     # work buffers
        self._a[:, l] = np.inf                         # activation of the bias unit (set once)
        self._g = np.zeros((n, m))
        self._scale = np.zeros((n, 2))                 # gamma_w eps, gamma_v eps per net
        self._scale_flat = self._scale.reshape(2 * n)
        self._scale_w = self._scale[:, 0:1]
        self._scale_v = self._scale[:, 1:2]
        # views made once: a step only fills them (no slicing per step)
        self._w_hidden = self._w_all[:, :l]
        self._g_row = self._g[:, np.newaxis, :l]
        self._x_col = [self._x[j][:, :, np.newaxis] for j in range(d)]
        self._w_rows = [(self._w_all[i], self.V[i], self._v_flat[i], self._w_hidden[i],
                         self._g[i, :l], self._dw[i], self._dv[i], self._v_all[i])
                        for i in range(n)]
        self._rows = [[(self._x[j][i], self._s[j][i], self._ds[j][i, :l], self._x_col[j][i],
                        self._s[j][i, :l], self._a[i, :l])
                       for i in range(n)] for j in range(d)]
        self._abs_w = self._abs[:nw].reshape(n, m)
        self._abs_v = self._abs[nw:].reshape(n, nv)

    def _set_bounds(self) -> None:
        """Per-entry bounds of ``theta``: ``w_bound_a`` on the W part, ``v_bound`` on V."""
        nw = self._nw
        self._hi[:nw], self._hi[nw:] = self._wb, self._vb
        np.negative(self._hi, out=self._lo)

    def reset(self) -> None:
        """Back to ``W = 0``, ``V = 0`` and an empty history."""
        self._theta.fill(0.0)
        self._grad.fill(0.0)
        self._k = 0
        self._fd_prev = [0.0] * self.n
        self._f_prev = [0.0] * self.n
        self._prev1 = [0.0, 0.0]    # F_d(k-1), F(k-1) of a lone net (step_one)
        self._bw = [0.0] * self.n   # upper bounds of max |W_j| and max |V_ij| of each net
        self._bv = [0.0] * self.n
        self._streak = 0            # consecutive updates that needed the projection

    def norms(self) -> list[tuple[float, float]]:
        """``(||W||_2 [A], ||V||_F)`` of each net's current weights.

        ``sqrt(w . w)`` on the flat weights: what :func:`numpy.linalg.norm`
        computes for these arrays, without its dispatch.
        """
        out = []
        for w, _, v, *_ in self._w_rows:  # per net: cheaper than a stacked product for a few
            out.append((math.sqrt(w.dot(w)), math.sqrt(v.dot(v))))
        return out

    def _project(self) -> None:
        """Every weight into its box (the projection of the update law)."""
        self._set_bounds()
        self._clip_theta()

    def _clip_theta(self, refresh: bool = True) -> None:
        """The projection itself, then the weight bounds.

        ``refresh``: the bounds become the largest projected weights (three
        calls); otherwise they are only capped at the box (valid after the
        projection, but they then stay at the box until the next refresh).
        """
        theta = self._theta
        np.minimum(theta, self._hi, out=theta)
        np.maximum(theta, self._lo, out=theta)
        if refresh:
            np.absolute(theta, out=self._abs)
            self._bw = self._abs_w.max(axis=1).tolist()
            self._bv = self._abs_v.max(axis=1).tolist()
        else:
            wb, vb = self._wb, self._vb
            self._bw = [min(b, wb) for b in self._bw]
            self._bv = [min(b, vb) for b in self._bv]

    def _project_step(self, outside: bool) -> None:
        """Project after an update if a bound left the box (see :meth:`_bound_update`).

        The first projection of a run of steps that need one refreshes the
        bounds from the weights (so the skipping resumes at once when the
        weights are well inside the box); in a longer run (weights at the
        box) every :data:`_REFRESH_EVERY`-th does.
        """
        if not outside:
            self._streak = 0
            return
        self._clip_theta(self._streak % _REFRESH_EVERY == 0)
        self._streak += 1

    def _bound_update(self, i: int, slot: int, c_w: float, c_v: float) -> bool:
        """Advance net ``i``'s weight bounds by its update; True if they leave the box.

        The projection is the identity while every weight is inside its box,
        so it is skipped while the bounds ``bw >= max |W_j|``, ``bv >= max
        |V_ij|`` are. They are advanced with the update's own floating-point
        operations applied to bounds of its factors (rounding is monotone, so
        the results bound the rounded update): ``|dW_j| = |S_j c_w| <= |c_w|``
        (``0 <= S_j <= 1``) and ``|dV_ij| = |x_i ((W_j s'_j) c_v)| <= X ((bw
        s'_max) |c_v|)`` with ``X = max(1, |x_i|)`` of the step and ``s'_max``
        just above 1/4 (the rounding of ``s - s*s``). A NaN weight fails every
        test and keeps the projection on (which leaves a NaN as it is).
        """
        bw = self._bw[i]
        self._bw[i] = bw + abs(c_w)
        if c_v != 0.0:
            self._bv[i] += self._xmax[slot][i] * ((bw * _DS_BOUND) * abs(c_v))
        return not (self._bw[i] <= self._wb and self._bv[i] <= self._vb)

    def _learn_all(self, slot: int, eps: list[float]) -> bool:
        """Gradient step of every net on its ``eps`` with the activations of ``slot``.

        Returns True if a weight may have left its box (see :meth:`_bound_update`).
        """
        gw, gv = self._gw, self._gv
        scale = self._scale_flat
        bounds_w, bounds_v, xmax, wb, vb = self._bw, self._bv, self._xmax[slot], self._wb, self._vb
        out = False
        for i, e in enumerate(eps):
            c_w = gw * e
            c_v = gv * e
            scale[2 * i] = c_w
            scale[2 * i + 1] = c_v
            bw = bounds_w[i]  # _bound_update, inlined
            bounds_w[i] = bw_new = bw + abs(c_w)
            bv_new = bounds_v[i]
            if c_v != 0.0:
                bounds_v[i] = bv_new = bv_new + xmax[i] * ((bw * _DS_BOUND) * abs(c_v))
            if not (bw_new <= wb and bv_new <= vb):
                out = True
        mul = _MULTIPLY
        mul(self._s[slot], self._scale_w, self._dw)
        if gv != 0.0:
            g = self._g
            mul(self._w_all, self._ds[slot], g)            # W(k), before its update (bias: 0)
            mul(g, self._scale_v, g)
            mul(self._x_col[slot], self._g_row, self._dv)  # x_bar g^T per net
            _ADD(self._theta, self._grad, self._theta)
        else:
            _ADD(self._w_all, self._dw, self._w_all)
        return out

    def _learn_one(self, slot: int, i: int, eps: float) -> bool:
        """Gradient step of net ``i`` alone (the others do not learn this step).

        Returns True if a weight may have left its box (see :meth:`_bound_update`).
        """
        w, _, _, w_hidden, g, dw, dv, v = self._w_rows[i]
        _, s, ds, x_col, _, _ = self._rows[slot][i]
        c_w = self._gw * eps
        np.multiply(s, c_w, out=dw)
        c_v = self._gv * eps
        if self._gv != 0.0:
            np.multiply(w_hidden, ds, out=g)              # W(k), before its update
            g *= c_v
            np.multiply(x_col, g, out=dv)
            v += dv
        w += dw
        return self._bound_update(i, slot, c_w, c_v)

    def step_one(self, t: float, f_demand: float, f_measured: float,
                 i_demand: float) -> float:
        """:meth:`step` of a bank of one net on plain floats (the same arithmetic).

        Parameters
        ----------
        t : float
            Sample time [s] (unused).
        f_demand, f_measured : float
            ``F_d(k)`` and the newest measured ``F(k)`` [N].
        i_demand : float
            ``i_d(k)`` [A].

        Returns
        -------
        float
            ``i_c(k)`` [A], limited to ``[-i_d, i_max - i_d]``.
        """
        d = self._d
        k = self._k
        slot = k % d
        x, s, ds, x_col, hidden, a = self._rows[slot][0]
        w, v, _, w_hidden, g, dw, dv, _ = self._w_rows[0]
        fd, nrm, clips, xmax = self._fd[slot], self._nrm[slot], self._clip[slot], self._xmax[slot]
        mul = _MULTIPLY  # ufuncs with a positional out: the cheapest calls
        if k >= d:
            eps = (fd[0] - f_measured) * nrm[0]
            if eps * clips[0] <= 0.0:  # _learn_one and _bound_update, inlined
                c_w = self._gw * eps
                mul(s, c_w, dw)
                bounds_w, bounds_v = self._bw, self._bv
                bw = bounds_w[0]
                bounds_w[0] = bw_new = bw + abs(c_w)
                bv_new = bounds_v[0]
                gv = self._gv
                if gv != 0.0:
                    c_v = gv * eps
                    mul(w_hidden, ds, g)
                    mul(g, c_v, g)
                    mul(x_col, g, dv)
                    _ADD(self._theta, self._grad, self._theta)  # one net: theta = [W | V]
                    if c_v != 0.0:
                        bounds_v[0] = bv_new = bv_new + xmax[0] * ((bw * _DS_BOUND) * abs(c_v))
                else:
                    _ADD(w, dw, w)
                if bw_new <= self._wb and bv_new <= self._vb:
                    self._streak = 0  # inside the box: the projection is the identity
                else:
                    self._project_step(True)
        c = self._inv_scale
        prev = self._prev1   # [F_d(k-1), F(k-1)]
        x0 = f_demand * c
        x1 = prev[0] * c
        x2 = f_measured * c
        x3 = prev[1] * c
        x[0] = x0
        x[1] = x1
        x[2] = x2
        x[3] = x3                                         # x[4] = 1 (set once)
        xmax[0] = max(1.0, abs(x0), abs(x1), abs(x2), abs(x3))
        x.dot(v, a)
        expit(a, hidden)                                  # S[l] = 1 (set once)
        mul(hidden, hidden, ds)
        _SUBTRACT(hidden, ds, ds)                         # s' = s (1 - s)
        i_c = float(w.dot(s))
        hi = self._i_max - i_demand
        if i_c > hi:
            i_c = hi
            clips[0] = 1.0
        elif i_c < -i_demand:
            i_c = -i_demand
            clips[0] = -1.0
        else:
            clips[0] = 0.0
        floor = self._s_floor
        if floor > 0.0 and i_demand > 0.0:
            sens = 2.0 * f_demand / i_demand
            nrm[0] = floor / sens if sens > floor else 1.0
        fd[0] = f_demand
        prev[0] = f_demand
        prev[1] = f_measured
        self._k = k + 1
        return i_c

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
        n = self.n
        if n == 1:
            return [self.step_one(t, f_demand[0], f_measured[0], i_demand[0])]
        d = self._d
        k = self._k
        slot = k % d
        if k >= d:
            fd, nrm, clip = self._fd[slot], self._nrm[slot], self._clip[slot]
            eps = [0.0] * n
            every = True
            for i in range(n):
                e = (fd[i] - f_measured[i]) * nrm[i]
                eps[i] = e
                if not e * clip[i] <= 0.0:
                    every = False
            if every:
                outside = self._learn_all(slot, eps)
            else:
                outside = False
                for i in range(n):
                    if eps[i] * clip[i] <= 0.0:
                        outside |= self._learn_one(slot, i, eps[i])
            self._project_step(outside)
        c = self._inv_scale
        fd_prev, f_prev, xmax = self._fd_prev, self._f_prev, self._xmax[slot]
        rows = self._rows[slot]
        for i in range(n):
            x = rows[i][0]
            x0 = f_demand[i] * c
            x1 = fd_prev[i] * c
            x2 = f_measured[i] * c
            x3 = f_prev[i] * c
            x[0] = x0
            x[1] = x1
            x[2] = x2
            x[3] = x3                                     # x[4] = 1 (set once)
            xmax[i] = max(1.0, abs(x0), abs(x1), abs(x2), abs(x3))
        w_rows = self._w_rows
        for i in range(n):  # a = x_bar^T V, per net (the BLAS call of a lone net)
            row = rows[i]
            row[0].dot(w_rows[i][1], row[5])
        hidden = self._s[slot]
        expit(self._a, hidden)                            # the bias unit: expit(inf) = 1
        ds = self._ds[slot]
        _MULTIPLY(hidden, hidden, ds)
        _SUBTRACT(hidden, ds, ds)                         # s' = s (1 - s); bias: 0
        i_max, floor = self._i_max, self._s_floor
        clips, nrms = self._clip[slot], self._nrm[slot]
        out = [0.0] * n
        for i in range(n):
            out[i] = i_c = float(w_rows[i][0].dot(rows[i][1]))  # W^T S, per net
            i_d = i_demand[i]
            if i_c > i_max - i_d:
                out[i] = i_max - i_d
                clips[i] = 1.0
            elif i_c < -i_d:
                out[i] = -i_d
                clips[i] = -1.0
            else:
                clips[i] = 0.0
            if floor > 0.0 and i_d > 0.0:
                sens = 2.0 * f_demand[i] / i_d
                nrms[i] = floor / sens if sens > floor else 1.0
        self._fd[slot] = self._fd_prev = list(f_demand)
        self._f_prev = list(f_measured)
        self._k = k + 1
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
        self._w = self._bank._w_rows[0][:3]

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
        self._w = self._bank._w_rows[0][:3]  # new views if the shape changed

    def reset(self) -> None:
        """Back to ``W = 0``, ``V = 0`` and an empty history."""
        self._bank.reset()

    def norms(self) -> tuple[float, float]:
        """``(||W||_2 [A], ||V||_F)`` of the current weights."""
        w, _, v = self._w
        return math.sqrt(w.dot(w)), math.sqrt(v.dot(v))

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
        return self._bank.step_one(t, f_demand, f_measured, i_demand)
