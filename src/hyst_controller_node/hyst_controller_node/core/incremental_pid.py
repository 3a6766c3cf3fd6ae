"""Incremental (velocity-form) PID with output limits (pure function, state passed in and out).

Law, sample time ``T``, error ``e(k) = r(k) - y(k)``::

    du(k) = kp (e(k) - e(k-1)) + ki T e(k) + kd / T (e(k) - 2 e(k-1) + e(k-2))
    u(k)  = sat(u(k-1) + du(k), u_min, u_max)

(backward-difference derivative, rectangular integral including the present
error; the positional PID ``kp e + ki T sum(e) + kd/T (e(k) - e(k-1))``
differenced once). The gains carry the units of the loop: with ``e`` in m
and ``u`` in V, ``kp`` is V/m, ``ki`` V/(m s), ``kd`` V s/m.

Limits and windup. The state keeps the **limited** output ``u(k)``, not the
unlimited sum, and each sample's increment is added to it. There is no
separate integrator that could run away: while the output sits on a limit,
increments that push further are cut off by ``sat`` and lost, and the first
increment of the opposite sign moves the output off the limit at once
(the velocity form's inherent anti-windup, equivalent to clamping the
integrator at the output limits). The error history ``e(k-1), e(k-2)``
is kept as measured, so the P and D increments stay correct when the output
leaves the limit.

Use with a feedforward. When the loop adds ``u_ff`` (e.g. an inverse
hysteresis model) so that the plant sees ``u_ff + u_fb``, pass the limits of
the feedback part, ``u_min - u_ff`` and ``u_max - u_ff``: the sum then stays
in the command range and the PID never integrates against a saturated
actuator.

Example::

    x = INCREMENTAL_PID_ZERO_STATE
    for k in range(n):
        e = r[k] - y[k]
        x, u_fb = incremental_pid_step(x, e, gains, T, io.command_min - u_ff[k],
                                       io.command_max - u_ff[k])

The state ``(u(k-1), e(k-1), e(k-2))`` starts at zeros (output 0, errors 0);
:func:`incremental_pid_state` starts it elsewhere (bumpless transfer).
"""

from __future__ import annotations

from typing import Protocol

from hyst_common.jit import kernel
from hyst_common.params import param, parameter_set

IncrementalPidState = tuple[float, float, float]
"""``(u(k-1), e(k-1), e(k-2))``: last (limited) output [V], last two errors [m]."""

INCREMENTAL_PID_ZERO_STATE: IncrementalPidState = (0.0, 0.0, 0.0)


class IncrementalPidGainsLike(Protocol):
    """Anything with ``kp``, ``ki``, ``kd`` attributes (e.g. :class:`IncrementalPidGains`)."""

    kp: float
    ki: float
    kd: float


@parameter_set
class IncrementalPidGains:
    """Gains of the incremental PID (parameter group, conventionally ``pid``).

    Attributes
    ----------
    kp : float
        Proportional gain, V/m (command per position error).
    ki : float
        Integral gain, V/(m s).
    kd : float
        Derivative gain, V s/m.

    The defaults are starting values for the piezo preset of the hysteretic
    stage (small-signal gain about 0.17-0.3 um/V, 2 ms sampling): an
    integral-dominated loop, the plant looking nearly static at this sample
    rate (its 2100 Hz resonance is far above the 250 Hz Nyquist frequency),
    integral crossover near ``ki g / (2 pi)`` ~ 4-7 Hz. The piezo scenario
    files carry the gains tuned on the bench by ``hyst_results_lssvm``.
    """

    kp: float = param(2.0e5, "proportional gain", "V/m", 0.0, 1e12)
    ki: float = param(1.5e8, "integral gain", "V/(m s)", 0.0, 1e15)
    kd: float = param(0.0, "derivative gain", "V s/m", 0.0, 1e9)


def incremental_pid_state(u: float, e: float = 0.0) -> IncrementalPidState:
    """A state whose last output is ``u`` [V] and last two errors ``e`` [m] (bumpless start)."""
    return (float(u), float(e), float(e))


def incremental_pid_step(x: IncrementalPidState, e: float, p: IncrementalPidGainsLike,
                         dt: float, u_min: float = -float("inf"),
                         u_max: float = float("inf")) -> tuple[IncrementalPidState, float]:
    """One sample of the incremental PID.

    Parameters
    ----------
    x : tuple of float
        State ``(u(k-1), e(k-1), e(k-2))`` [V, m, m].
    e : float
        Error of this sample ``r(k) - y(k)``, m.
    p : IncrementalPidGainsLike
        ``kp`` [V/m], ``ki`` [V/(m s)], ``kd`` [V s/m].
    dt : float
        Sample time ``T``, s (> 0).
    u_min, u_max : float, optional
        Output limits, V (``u_min <= u_max``); unlimited by default.

    Returns
    -------
    x_new : tuple of float
        ``(u(k), e(k), e(k-1))``.
    u : float
        Limited output ``u(k)``, V.
    """
    u_prev, e1, e2 = x
    u = incremental_pid_update(float(u_prev), float(e1), float(e2), float(e), float(p.kp),
                               float(p.ki), float(p.kd), float(dt), float(u_min), float(u_max))
    return (u, e, e1), u


@kernel
def incremental_pid_update(u_prev: float, e1: float, e2: float, e: float, kp: float,
                           ki: float, kd: float, dt: float, u_min: float,
                           u_max: float) -> float:
    """The limited output ``u(k)`` of :func:`incremental_pid_step` over floats (the kernel)."""
    du = kp * (e - e1) + ki * dt * e + kd / dt * (e - 2.0 * e1 + e2)
    u = u_prev + du
    if u > u_max:
        u = u_max
    elif u < u_min:
        u = u_min
    return u


__all__ = ["IncrementalPidState", "INCREMENTAL_PID_ZERO_STATE", "IncrementalPidGainsLike",
           "IncrementalPidGains", "incremental_pid_state", "incremental_pid_step",
           "incremental_pid_update"]
