"""Bouc-Wen hysteresis (rate-independent form), integrated in the input.

Model (input ``x``, internal hysteretic variable ``z``, output ``y``)::

    dz/dt = A dx/dt - beta |dx/dt| |z|^(n-1) z - gamma dx/dt |z|^n
    y     = x - w z

Dividing by ``dx/dt`` removes time: on a monotone move of direction
``s = sign(dx)``::

    dz/dx = A - (beta s sign(z) + gamma) |z|^n

so the model is rate independent and is advanced here in the input, by
classical Runge-Kutta steps from ``x_k`` to ``x_(k+1)`` (exact in the limit
for an input monotone between samples) of at most ``max_input_step`` and at
most ``0.5 / L``, with ``L = n (beta + |gamma|) z_max^(n-1)`` the largest
stiffness ``|d(dz/dx)/dz|`` on the bounded set, so a stiff shape (large
``beta``, ``n > 1``) cannot make a step overshoot; ``z`` is kept in
``[-z_max, z_max]``, the set the exact solution never leaves.
With ``A > 0``, ``beta + gamma > 0`` and ``beta >= |gamma|`` the loops are
bounded and ``|z|`` tends to ``(A / (beta + gamma))^(1/n)`` on a long
monotone move. The ``(x, z)`` loop runs clockwise (``z`` is steepest right
after a reversal, like an elasto-plastic force), so the piezo form of the
model subtracts it (Low and Guo's ``y = d x - h``): ``y = x - w z`` lags the
input (counter-clockwise loops, as the plays of the PI model), with slope
``1 - w A`` right after a reversal and ``1`` once ``z`` has saturated.

Units: ``x``, ``z`` and ``y`` in the input unit (the amplifier output, V);
``beta`` and ``gamma`` in ``V^-n``; ``A`` and ``w`` dimensionless.

Defaults (bench choice for the piezo stage, drive span 140 V): ``A = 1``,
``beta = 0.02 /V``, ``gamma = 0.005 /V``, ``n = 1`` (``z`` saturates at
40 V), ``w = 0.3``: a loop width of about 13 % of the travel over the full
range (printed by ``hyst_compare --plants``).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, param, parameter_set
from hyst_common.rk4 import rk4_monotone_advance


@parameter_set
class BoucWenParams:
    """Bouc-Wen shape parameters.

    Attributes
    ----------
    z_weight : float
        ``w``, weight of the hysteretic variable in the output ``y = x - w z``.
    a_gain : float
        ``A``, slope of ``z`` after a reversal.
    beta, gamma : float
        Shape parameters, V^-n.
    exponent : float
        ``n`` (smoothness of the transition).
    max_input_step : float
        Largest input change of one Runge-Kutta step, V (smaller for stiff
        shapes, see the module docstring).
    """

    z_weight: float = param(0.3, "weight w of z in the output y = x - w z", "", 0.0, 1.0)
    a_gain: float = param(1.0, "A: slope dz/dx right after a reversal", "", 1e-6, 1e3)
    beta: float = param(0.02, "beta (shape)", "V^-n", 0.0, 1e3)
    gamma: float = param(0.005, "gamma (shape)", "V^-n", -1e3, 1e3)
    exponent: float = param(1.0, "n (smoothness of the transition)", "", 1.0, 10.0)
    max_input_step: float = param(0.5, "largest input change of one integration step", "V",
                                  1e-6, 1e3)

    def validate(self) -> None:
        """Bounded loops: ``beta + gamma > 0`` and ``beta >= |gamma|``."""
        if not (self.beta + self.gamma > 0.0 and self.beta >= abs(self.gamma)):
            raise ParameterError(
                f"parameters 'beta' = {self.beta!r} and 'gamma' = {self.gamma!r} must satisfy "
                f"beta + gamma > 0 and beta >= |gamma| (bounded loops)")

    @cached_property
    def step_bounds(self) -> tuple[float, float]:
        """``z_max = (A / (beta + gamma))^(1/n)`` and the largest Runge-Kutta step, V."""
        z_max = (self.a_gain / (self.beta + self.gamma)) ** (1.0 / self.exponent)
        stiffness = self.exponent * (self.beta + abs(self.gamma)) * z_max ** (self.exponent - 1.0)
        return z_max, min(self.max_input_step, 0.5 / stiffness)




def bouc_wen_initial_state(p: BoucWenParams, x0: float = 0.0) -> tuple[float, float]:
    """Rest state at input ``x0`` with ``z = 0``.

    Parameters
    ----------
    p : BoucWenParams
        Model parameters.
    x0 : float, optional
        Initial input, V.
    """
    return (float(x0), 0.0)


@kernel
def _dz_dx(x: float, z: float, s: float, c: tuple[float, float, float, float]) -> float:
    """``dz/dx`` moving in ``s`` (``c = (A, beta, gamma, n)``; it does not depend on ``x``)."""
    a_gain, beta, gamma, exponent = c
    az = abs(z)
    sz = 1.0 if z > 0.0 else (-1.0 if z < 0.0 else 0.0)
    return a_gain - (beta * s * sz + gamma) * az ** exponent


@kernel
def bouc_wen_z(x_old: float, z: float, x: float, a_gain: float, beta: float, gamma: float,
               exponent: float, z_max: float, h_max: float) -> float:
    """``z`` after the input moved (monotonically) from ``x_old`` to ``x``: Runge-Kutta steps.

    The project's RK4 loop, :func:`hyst_common.rk4.rk4_monotone_advance`, with
    ``z`` clipped to ``[-z_max, z_max]`` after each step.

    Parameters
    ----------
    x_old, z : float
        Input and hysteretic variable before, V.
    x : float
        New input, V.
    a_gain, beta, gamma, exponent : float
        ``A``, ``beta``, ``gamma``, ``n`` (see :class:`BoucWenParams`).
    z_max, h_max : float
        Bound of ``|z|`` and the largest step, V (:attr:`BoucWenParams.step_bounds`).
    """
    return rk4_monotone_advance(_dz_dx, x_old, z, x, (a_gain, beta, gamma, exponent), h_max,
                                z_max)


def bouc_wen_advance(state: tuple[float, float], x: float,
                     p: BoucWenParams) -> tuple[float, float]:
    """State after the input moved (monotonically) to ``x``.

    Parameters
    ----------
    state : tuple (x, z)
        State before, V.
    x : float
        New input, V.
    p : BoucWenParams
        Model parameters.
    """
    x = float(x)
    z_max, h_max = p.step_bounds
    return (x, bouc_wen_z(state[0], state[1], x, p.a_gain, p.beta, p.gamma, p.exponent,
                          z_max, h_max))


@kernel
def bouc_wen_output_of(x: float, z: float, z_weight: float) -> float:
    """Output ``x - w z`` of the input ``x`` and the hysteretic variable ``z``, V."""
    return x - z_weight * z


def bouc_wen_output(state: tuple[float, float], p: BoucWenParams) -> float:
    """Output ``x - w z`` of a state, V (:func:`bouc_wen_output_of`)."""
    return bouc_wen_output_of(state[0], state[1], p.z_weight)


def bouc_wen_sequence(x: np.ndarray, p: BoucWenParams, x0: float = 0.0) -> np.ndarray:
    """Output for a whole input sequence, from the rest state at ``x0``.

    Parameters
    ----------
    x : array_like, shape (N,)
        Input samples, V.
    p : BoucWenParams
        Model parameters.
    x0 : float, optional
        Initial input, V.
    """
    s = bouc_wen_initial_state(p, x0)
    out = np.empty(len(x))
    for k, v in enumerate(np.asarray(x, dtype=float).tolist()):
        s = bouc_wen_advance(s, v, p)
        out[k] = bouc_wen_output(s, p)
    return out


__all__ = ["BoucWenParams", "bouc_wen_initial_state", "bouc_wen_advance", "bouc_wen_output",
           "bouc_wen_output_of", "bouc_wen_sequence", "bouc_wen_z"]
