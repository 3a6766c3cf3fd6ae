"""Nonlinear current compensation, amplifier command, and the compensator seam.

The EI actuator force is ``F = k y^2 / xg^2`` with ``y`` the (hysteretic)
effective current. Ignoring hysteresis (``y = i``) its inverse is the
nonlinear current compensator ``i_d = sqrt(F_d xg^2 / k_hat) = xg sqrt(F_d /
k_hat)``, evaluated with the measured gap. The force only attracts, so a
negative demand is clipped to zero current.

A current compensator adds ``i_c`` to ``i_d`` to cancel what the inverse
misses (the hysteresis). The controller steps one independent compensator
per actuator, every sample, through one :class:`CurrentCompensator` of ``n``
actuators (:func:`make_compensator`); the amplifier command is then ``u =
(i_d + i_c) / g_hat``, saturated to the amplifier input range. The
compensators are ``none`` (``i_c = 0``) and ``mnn``, the adaptive multilayer
NN of :mod:`.mnn`; their parameters are the ``mnn.*`` group of both
controllers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

from hyst_common.jit import kernel

from .mnn import MnnCompensator, MnnParams

#: Names of the available current compensators (``compensation`` parameter).
COMPENSATION_KINDS: tuple[str, ...] = ("none", "mnn")


@kernel
def current_for_force(f: float, gap: float, k_hat: float) -> float:
    """Coil current that makes force ``f`` at gap ``gap`` (hysteresis ignored).

    Parameters
    ----------
    f : float
        Force demand [N]; negative values are clipped to 0.
    gap : float
        Air gap [m], > 0.
    k_hat : float
        Force constant of the model [N m^2/A^2], > 0.

    Returns
    -------
    float
        Current demand ``i_d`` [A], >= 0.
    """
    if f <= 0.0:
        return 0.0
    return gap * math.sqrt(f / k_hat)


@kernel
def voltage_for_current(i: float, g_hat: float, u_max: float) -> float:
    """Amplifier command voltage for a current, saturated to ``+-u_max``.

    Parameters
    ----------
    i : float
        Current demand [A].
    g_hat : float
        Transconductance of the amplifier model [A/V], > 0.
    u_max : float
        Amplifier input limit [V], > 0.

    Returns
    -------
    float
        Command voltage [V] in ``[-u_max, u_max]``.
    """
    u = i / g_hat
    if u > u_max:
        return u_max
    if u < -u_max:
        return -u_max
    return u


class CurrentCompensator(Protocol):
    """Per-actuator current compensators of ``n`` actuators (stateful, e.g. adaptive nets).

    The controller calls :meth:`step` once per sample with what the
    real-time machine knows at that sample, one entry per actuator; actuator
    ``j``'s compensator sees only entry ``j`` and keeps whatever history
    (previous demands and forces) it needs itself.
    """

    def step(self, t: float, f_demand: Sequence[float], f_measured: Sequence[float],
             i_demand: Sequence[float]) -> list[float]:
        """Compensation currents of this sample, one per actuator.

        Parameters
        ----------
        t : float
            Sample time [s].
        f_demand : sequence of float, length n
            Each actuator's force demand ``F_d`` of this sample [N].
        f_measured : sequence of float, length n
            Newest measured (or estimated) force of each actuator [N]; it
            answers a command of an earlier sample.
        i_demand : sequence of float, length n
            Currents from the nonlinear compensator ``i_d`` [A].

        Returns
        -------
        list of float
            ``i_c`` [A] of each actuator, added to ``i_d``.
        """
        ...

    def reset(self) -> None:
        """Back to the initial state (e.g. zero weights)."""
        ...

    def set_params(self, params: MnnParams, current_limit_a: float) -> None:
        """Take changed compensator parameters at runtime (learned state kept where it fits)."""
        ...

    def norms(self) -> list[tuple[float, float]]:
        """``(||W||_2 [A], ||V||_F)`` per actuator; zeros when there is no learned state."""
        ...


class NoCompensation:
    """The ``none`` compensator of ``n`` actuators: ``i_c = 0`` always.

    Parameters
    ----------
    n : int
        Number of actuators.
    """

    def __init__(self, n: int = 1) -> None:
        self.n = n
        self._zeros = [0.0] * n
        self._norms = [(0.0, 0.0)] * n

    def step(self, t: float, f_demand: Sequence[float], f_measured: Sequence[float],
             i_demand: Sequence[float]) -> list[float]:
        """Return 0 A for every actuator (see :meth:`CurrentCompensator.step`)."""
        return list(self._zeros)

    def reset(self) -> None:
        """Nothing to reset."""

    def set_params(self, params: MnnParams, current_limit_a: float) -> None:
        """Nothing to configure."""

    def norms(self) -> list[tuple[float, float]]:
        """No learned state: ``(0, 0)`` per actuator."""
        return list(self._norms)


def make_compensator(kind: str, n: int = 1, params: MnnParams | None = None,
                     current_limit_a: float = math.inf) -> CurrentCompensator:
    """Make the compensators of ``n`` actuators of the named kind.

    Parameters
    ----------
    kind : str
        One of :data:`COMPENSATION_KINDS`.
    n : int, optional
        Number of actuators, >= 1 (default 1).
    params : MnnParams, optional
        Parameters of the ``mnn`` compensators (default: their defaults).
    current_limit_a : float, optional
        Largest total coil current the amplifier command allows, ``g_hat
        u_max`` [A]; each compensator keeps ``i_d + i_c`` inside ``[0, limit]``.

    Raises
    ------
    ValueError
        For an unknown kind.
    """
    if kind == "none":
        return NoCompensation(n)
    if kind == "mnn":
        return MnnCompensator(params if params is not None else MnnParams(), current_limit_a, n)
    raise ValueError(f"unknown current compensator {kind!r}; "
                     f"known: {', '.join(COMPENSATION_KINDS)}")
