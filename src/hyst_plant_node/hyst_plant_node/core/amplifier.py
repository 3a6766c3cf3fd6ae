"""Power amplifier: command voltage to coil current (transconductance amplifier).

Model: the command ``u`` is clamped to ``+-voltage_limit_v``; the current
follows a first-order lag towards ``g*u``,

    di/dt = 2*pi*f_c * (g*u - i),

with bandwidth ``f_c`` (Hz) and transconductance ``g`` (A/V), and is clamped to
``+-current_limit_a``. For ``u`` held constant over ``h`` (zero-order hold) the
exact discretisation is

    i(t + h) = g*u + (i(t) - g*u) * exp(-2*pi*f_c*h),

so a step response equals the closed form ``g*u*(1 - exp(-2*pi*f_c*t))`` at
every sample. Clamping the closed form equals clamping after every substep,
because the unclamped trajectory is monotone towards ``g*u``. ``ideal = True``
ignores the lag (``i = clamp(g*u)``), as the paper does ("high bandwidth").

Bench defaults: 5 kHz bandwidth, 0.3 A/V, 3 A limit (10 V gives the full 3 A;
200 N at the 0.4 mm gap needs about 2.05 A, so the force range of example 1 is
reachable with margin). :func:`amplifier_step` works elementwise on numpy
arrays (one entry per amplifier); :func:`substep_currents`, the plant's form,
is a compiled kernel.
"""

from __future__ import annotations

import math

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import param, parameter_set


@parameter_set
class AmplifierParams:
    """Parameters of the power amplifiers (all amplifiers alike).

    Attributes
    ----------
    bandwidth_hz : float
        -3 dB bandwidth ``f_c`` of the current loop, Hz.
    transconductance_a_per_v : float
        Gain ``g`` from command voltage to current, A/V.
    current_limit_a : float
        Output current clamp, A.
    voltage_limit_v : float
        Command input range ``+-voltage_limit_v``, V.
    ideal : bool
        Ignore the lag: ``i = clamp(g*u)`` at once.
    """

    bandwidth_hz: float = param(5000.0, "bandwidth of the amplifier current loop", "Hz", 1.0, 1e6)
    transconductance_a_per_v: float = param(0.3, "gain from command voltage to coil current",
                                            "A/V", 1e-3, 10.0)
    current_limit_a: float = param(3.0, "coil current clamp", "A", 1e-3, 100.0)
    voltage_limit_v: float = param(10.0, "command voltage range +-limit", "V", 0.1, 100.0)
    ideal: bool = param(False, "ignore the amplifier lag (i = clamp(g*u)), as in the paper")


def _clamp(v: np.ndarray, limit: float) -> np.ndarray:
    """``v`` clamped to ``[-limit, limit]`` (faster than ``np.clip`` on small arrays)."""
    return np.minimum(np.maximum(v, -limit), limit)


def _target(u: np.ndarray | float, p: AmplifierParams) -> np.ndarray:
    """Steady-state current ``g * clamp(u)``, A."""
    return p.transconductance_a_per_v * _clamp(np.asarray(u, dtype=float), p.voltage_limit_v)


def amplifier_decay(p: AmplifierParams, h: float) -> float:
    """Decay factor ``exp(-2*pi*f_c*h)`` of the current over ``h`` seconds (0 if ideal).

    Parameters
    ----------
    p : AmplifierParams
        Amplifier parameters.
    h : float
        Hold interval, s.
    """
    return 0.0 if p.ideal else math.exp(-2.0 * math.pi * p.bandwidth_hz * h)


def amplifier_step(i: np.ndarray | float, u: np.ndarray | float, p: AmplifierParams,
                   dt: float) -> np.ndarray:
    """Coil current after ``dt`` with the command ``u`` held (exact ZOH).

    Parameters
    ----------
    i : array_like
        Current at the start, A.
    u : array_like
        Command voltage held over ``dt``, V (clamped to the voltage limit).
    p : AmplifierParams
        Amplifier parameters.
    dt : float
        Hold interval, s.

    Returns
    -------
    numpy.ndarray
        Current at the end, A.
    """
    decay = amplifier_decay(p, dt)
    return _clamp(_target(u, p) + (np.asarray(i, dtype=float) - _target(u, p)) * decay,
                  p.current_limit_a)


@kernel
def substep_currents(i: float, u: float, decays: np.ndarray, gain: float, voltage_limit: float,
                     current_limit: float, out: np.ndarray) -> None:
    """Currents at the ends of ``S`` equal substeps with ``u`` held (exact ZOH).

    Parameters
    ----------
    i : float
        Current at the start, A.
    u : float
        Command voltage held over the block, V (clamped to ``voltage_limit``).
    decays : numpy.ndarray, shape (S,)
        ``amplifier_decay(p, h)**s`` for ``s = 1..S`` (:func:`decay_powers`).
    gain : float
        Transconductance ``g``, A/V.
    voltage_limit, current_limit : float
        Command clamp (V) and current clamp (A).
    out : numpy.ndarray, shape (S,)
        Filled with the current after each substep, A; monotone.
    """
    target = gain * min(max(u, -voltage_limit), voltage_limit)
    diff = i - target
    for s in range(decays.shape[0]):
        out[s] = min(max(target + diff * decays[s], -current_limit), current_limit)


def decay_powers(p: AmplifierParams, h: float, substeps: int) -> np.ndarray:
    """``[decay**1, ..., decay**S]`` for :func:`substep_currents`, shape (S,).

    Computed as ``exp(-2*pi*f_c*h*s)`` (zeros if ideal), so the last entry is
    the exact decay over the whole sample.

    Parameters
    ----------
    p : AmplifierParams
        Amplifier parameters.
    h : float
        Substep, s.
    substeps : int
        Number of substeps ``S``.
    """
    s = np.arange(1, substeps + 1, dtype=float)
    if p.ideal:
        return np.zeros_like(s)
    return np.exp(-2.0 * math.pi * p.bandwidth_hz * h * s)
