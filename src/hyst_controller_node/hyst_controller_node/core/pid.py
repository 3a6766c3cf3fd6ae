"""Discrete PID law with a filtered derivative (pure function, no state object).

Continuous prototype: ``u = kp e + ki int(e) dt + kd s/(tau s + 1) e`` with
``tau = 1 / (2 pi f_d)`` (``f_d``: derivative filter corner frequency).

Discretisation, sample time ``dt``:

* integral: backward Euler (rectangular rule that includes the present error),
  ``I[k] = I[k-1] + ki dt e[k]``;
* derivative filter: bilinear (Tustin) transform of ``kd s/(tau s + 1)``,
  ``D[k] = ((2 tau - dt) D[k-1] + 2 kd (e[k] - e[k-1])) / (2 tau + dt)``.
  Tustin adds no phase lag of its own (backward Euler would add about half a
  sample); its pole ``(2 tau - dt)/(2 tau + dt)`` stays positive, i.e. the
  filter does not ring, while ``f_d <= 1/(pi dt)``.

Output ``u[k] = kp e[k] + I[k] + D[k]``. The state is the tuple
``(I, D, e_prev)``; it starts at zeros. No anti-windup and no output limit:
the position loop limits downstream (amplifier voltage).
"""

from __future__ import annotations

import math
from typing import Protocol

from hyst_common.jit import kernel

PidState = tuple[float, float, float]
"""``(integral, derivative, previous error)`` of the PID law."""

PID_ZERO_STATE: PidState = (0.0, 0.0, 0.0)


class PidGains(Protocol):
    """Anything with the four PID gains as attributes (e.g. a parameter set)."""

    kp: float
    ki: float
    kd: float
    derivative_filter_hz: float


def max_derivative_filter_hz(dt: float) -> float:
    """Largest derivative filter corner [Hz] whose Tustin pole is >= 0.

    Parameters
    ----------
    dt : float
        Sample time [s].
    """
    return 1.0 / (math.pi * dt)


def pid_step(x: PidState, e: float, p: PidGains, dt: float) -> tuple[PidState, float]:
    """One sample of the PID law.

    Parameters
    ----------
    x : tuple of float
        State ``(I, D, e_prev)`` [output units, output units, error units].
    e : float
        Error of this sample (reference minus measurement).
    p : PidGains
        ``kp`` [out/err], ``ki`` [out/(err s)], ``kd`` [out s/err],
        ``derivative_filter_hz`` [Hz].
    dt : float
        Sample time [s].

    Returns
    -------
    x_new : tuple of float
        The next state.
    u : float
        Output of this sample.
    """
    integral, deriv, e_prev = x
    integral, deriv, u = pid_law(integral, deriv, e_prev, e, p.kp, p.ki, p.kd,
                                 p.derivative_filter_hz, dt)
    return (integral, deriv, e), u


@kernel
def pid_law(integral: float, deriv: float, e_prev: float, e: float, kp: float, ki: float,
            kd: float, derivative_filter_hz: float, dt: float) -> tuple[float, float, float]:
    """The law of :func:`pid_step` over floats: the next ``(I, D)`` and the output ``u``."""
    two_tau = 1.0 / (math.pi * derivative_filter_hz)
    integral = integral + ki * dt * e
    deriv = ((two_tau - dt) * deriv + 2.0 * kd * (e - e_prev)) / (two_tau + dt)
    return integral, deriv, kp * e + integral + deriv
