"""Reference signals of the SISO hysteresis-compensation loops (controller side, no rclpy).

A controller generates its own reference from its parameters (the real-time
machine plays it; nothing travels on a topic). :class:`ReferenceParams` is the
parameter group that selects and shapes it; a controller's parameter set
holds it as a group (conventionally ``reference``) and calls
:func:`reference` each sample::

    @parameter_set
    class MyLoopParams:
        reference: ReferenceParams = group(ReferenceParams)

    r, r_dot, r_ddot = reference(t, p.reference)

Every kind returns the value and its first two time derivatives (analytic;
zero for steps), in the unit of the sensor channel the loop tracks (m for
``displacement``). ``offset`` is added to every kind; ``start_s`` delays the
signal (the value before the start is the value at the start, with zero
derivatives, so a loop can settle on it). With ``tau = t - start_s`` and
``w = 2 pi frequency_hz``:

``constant``
    ``offset``.
``sine``
    ``offset + amplitude sin(w tau)``.
``stepped_sine``
    a sine whose amplitude steps through ``amplitudes``, each held for
    ``periods_per_amplitude`` whole periods (changes at zero crossings),
    then ``offset``: major and minor loops of several sizes.
``steps``
    ``offset + levels[j]`` for ``j = floor(tau / hold_s)``, the last level
    held after the end.
``reversals``
    a reversal-rich profile: ``offset + amplitude (0.5 sin(w tau) + 0.3
    sin(2.3 w tau) + 0.2 sin(5.1 w tau))`` (:data:`REVERSAL_COMPONENTS`;
    incommensurate components, ``|r - offset| <= amplitude``, several
    reversals per period of the slowest component: nested minor loops of
    many sizes; :func:`count_reversals` counts them).
``decaying_sine``
    ``offset + amplitude exp(-tau / decay_time_s) sin(w tau)``: the
    exponentially decaying sine of the hysteretic-operator paper's
    identification (5 Hz there), a nest of ever smaller loops.
``sin_minus_cos``
    ``offset + amplitude (sin(2 w tau) - cos(w tau))``: the reference of
    example 2 of the hysteretic-operator paper, ``y_d = 0.1 pi (sin 2t -
    cos t)``, with ``amplitude = 0.1 pi`` and ``w = 1 rad/s``
    (``frequency_hz = 1 / (2 pi)``).

:func:`reference_duration_s` gives the length of the finite kinds and
:func:`count_reversals` the reversals of a sampled signal.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, param, parameter_set

from .latm_open_loop import segment_index

CONSTANT, SINE, STEPPED_SINE, STEPS = "constant", "sine", "stepped_sine", "steps"
REVERSALS, DECAYING_SINE, SIN_MINUS_COS = "reversals", "decaying_sine", "sin_minus_cos"
#: Every reference kind.
REFERENCE_KINDS: tuple[str, ...] = (CONSTANT, SINE, STEPPED_SINE, STEPS, REVERSALS,
                                    DECAYING_SINE, SIN_MINUS_COS)
#: Components (weight, frequency factor, phase) of the ``reversals`` profile.
REVERSAL_COMPONENTS: tuple[tuple[float, float, float], ...] = (
    (0.5, 1.0, 0.0), (0.3, 2.3, 0.0), (0.2, 5.1, 0.0))


@parameter_set
class ReferenceParams:
    """Which reference, and its shape (group ``reference``).

    Attributes
    ----------
    kind : str
        One of :data:`REFERENCE_KINDS`.
    offset : float
        Added to every kind (sensor unit, m).
    amplitude : float
        Amplitude of ``sine``, ``reversals``, ``decaying_sine``,
        ``sin_minus_cos`` (sensor unit, m).
    frequency_hz : float
        Frequency ``f`` of the periodic kinds, Hz.
    amplitudes : tuple of float
        Amplitudes of ``stepped_sine``, in the order played (sensor unit, m).
    periods_per_amplitude : int
        Whole periods at each amplitude of ``stepped_sine``.
    levels : tuple of float
        Levels of ``steps`` above ``offset`` (sensor unit, m).
    hold_s : float
        Time each level of ``steps`` is held, s.
    decay_time_s : float
        Time constant of ``decaying_sine``, s.
    start_s : float
        Time the signal starts, s.
    """

    kind: str = param(SINE, "reference kind", choices=REFERENCE_KINDS)
    offset: float = param(17.5e-6, "offset added to every kind (sensor unit)", "m",
                          -1e3, 1e3)
    amplitude: float = param(10e-6, "amplitude (sine, reversals, decaying_sine, "
                             "sin_minus_cos)", "m", 0.0, 1e3)
    frequency_hz: float = param(1.0, "frequency of the periodic kinds", "Hz", 1e-6, 1e4)
    amplitudes: tuple = param((5e-6, 10e-6, 15e-6), "amplitudes of stepped_sine, in the "
                              "order played", "m", 0.0, 1e3)
    periods_per_amplitude: int = param(2, "whole periods per amplitude (stepped_sine)", "",
                                       1, 100000)
    levels: tuple = param((-10e-6, 10e-6, -5e-6, 5e-6, 0.0), "levels of steps above the "
                          "offset", "m", -1e3, 1e3)
    hold_s: float = param(0.5, "time each step level is held", "s", 1e-6, 3600.0)
    decay_time_s: float = param(2.0, "time constant of decaying_sine", "s", 1e-6, 3600.0)
    start_s: float = param(0.0, "time the signal starts", "s", 0.0, 3600.0)

    def validate(self) -> None:
        """``stepped_sine`` needs an amplitude, ``steps`` a level."""
        object.__setattr__(self, "amplitudes", tuple(float(a) for a in self.amplitudes))
        object.__setattr__(self, "levels", tuple(float(v) for v in self.levels))
        if self.kind == STEPPED_SINE and not self.amplitudes:
            raise ParameterError("parameter 'reference.amplitudes' needs at least one "
                                 "amplitude for kind stepped_sine")
        if self.kind == STEPS and not self.levels:
            raise ParameterError("parameter 'reference.levels' needs at least one level for "
                                 "kind steps")


def reference(t: float, p: ReferenceParams) -> tuple[float, float, float]:
    """Reference value and its first two derivatives at time ``t``.

    Parameters
    ----------
    t : float
        Time, s.
    p : ReferenceParams
        The reference.

    Returns
    -------
    r, r_dot, r_ddot : float
        Value (sensor unit), first (per s) and second (per s^2) derivative.
    """
    return reference_at(float(t), *reference_arguments(p))


@functools.lru_cache(maxsize=64)
def reference_arguments(p: ReferenceParams) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """The arguments of :func:`reference_at` after ``t`` (built once per parameter set).

    ``(kind, scalars, amplitudes, levels)``: the kind's index in
    :data:`REFERENCE_KINDS`, the scalars (entries :data:`REF_OFFSET` ...
    :data:`REF_START`) and the ``amplitudes`` and ``levels`` as float arrays
    (shared: read only).
    """
    scalars = np.array((p.offset, p.amplitude, p.frequency_hz, p.periods_per_amplitude,
                        p.hold_s, p.decay_time_s, p.start_s), dtype=float)
    return (REFERENCE_KINDS.index(p.kind), scalars, np.array(p.amplitudes, dtype=float),
            np.array(p.levels, dtype=float))


#: Entries of the scalars of :func:`reference_arguments`.
REF_OFFSET, REF_AMPLITUDE, REF_FREQUENCY, REF_PERIODS, REF_HOLD, REF_DECAY, REF_START = range(7)
_CONSTANT, _SINE, _STEPPED_SINE, _STEPS, _REVERSALS, _DECAYING_SINE = range(6)
_REVERSAL_COMPONENTS = np.array(REVERSAL_COMPONENTS)


@kernel
def reference_at(t: float, kind: int, scalars: np.ndarray, amplitudes: np.ndarray,
                 levels: np.ndarray) -> tuple[float, float, float]:
    """:func:`reference` over floats and float arrays (the kernel the controllers call)."""
    offset, a, start = scalars[REF_OFFSET], scalars[REF_AMPLITUDE], scalars[REF_START]
    frequency = scalars[REF_FREQUENCY]
    tau = t - start
    if 0.0 > tau:  # max(t - start, 0.0), nan kept
        tau = 0.0
    moving = 1.0 if t >= start else 0.0
    w = 2.0 * math.pi * frequency
    if kind == _CONSTANT:
        return offset, 0.0, 0.0
    if kind == _SINE:
        s, c = math.sin(w * tau), math.cos(w * tau)
        return offset + a * s, moving * a * w * c, moving * -a * w * w * s
    if kind == _STEPPED_SINE:
        j = segment_index(tau * frequency / scalars[REF_PERIODS])
        if j >= amplitudes.shape[0]:
            return offset, 0.0, 0.0
        aj = amplitudes[j]
        s, c = math.sin(w * tau), math.cos(w * tau)
        return offset + aj * s, moving * aj * w * c, moving * -aj * w * w * s
    if kind == _STEPS:
        j = min(segment_index(tau / scalars[REF_HOLD]), levels.shape[0] - 1)
        return offset + levels[j], 0.0, 0.0
    if kind == _REVERSALS:
        r = rd = rdd = 0.0
        for i in range(_REVERSAL_COMPONENTS.shape[0]):
            c_j, m_j, phi_j = (_REVERSAL_COMPONENTS[i, 0], _REVERSAL_COMPONENTS[i, 1],
                               _REVERSAL_COMPONENTS[i, 2])
            wj = m_j * w
            s, c = math.sin(wj * tau + phi_j), math.cos(wj * tau + phi_j)
            r += c_j * s
            rd += c_j * wj * c
            rdd -= c_j * wj * wj * s
        return offset + a * r, moving * a * rd, moving * a * rdd
    if kind == _DECAYING_SINE:
        decay = scalars[REF_DECAY]
        e = math.exp(-tau / decay)
        s, c = math.sin(w * tau), math.cos(w * tau)
        k = 1.0 / decay
        r = e * s
        rd = e * (w * c - k * s)
        rdd = e * ((k * k - w * w) * s - 2.0 * k * w * c)
        return offset + a * r, moving * a * rd, moving * a * rdd
    # SIN_MINUS_COS
    s2, c2 = math.sin(2.0 * w * tau), math.cos(2.0 * w * tau)
    s1, c1 = math.sin(w * tau), math.cos(w * tau)
    return (offset + a * (s2 - c1), moving * a * (2.0 * w * c2 + w * s1),
            moving * a * (-4.0 * w * w * s2 + w * w * c1))


def reference_duration_s(p: ReferenceParams) -> float | None:
    """End of a finite reference (``stepped_sine``, ``steps``), s; ``None`` for the others."""
    if p.kind == STEPPED_SINE:
        return p.start_s + len(p.amplitudes) * p.periods_per_amplitude / p.frequency_hz
    if p.kind == STEPS:
        return p.start_s + len(p.levels) * p.hold_s
    return None


def reference_sequence(t: np.ndarray, p: ReferenceParams) -> np.ndarray:
    """Reference values at the times ``t`` (s), shape ``(N,)``."""
    return np.array([reference(float(tk), p)[0] for tk in np.asarray(t, dtype=float)])


def count_reversals(r: np.ndarray, tolerance: float = 0.0) -> int:
    """Number of direction reversals of a sampled signal.

    A reversal is counted when the signal has moved by more than
    ``tolerance`` in one direction and then turns.

    Parameters
    ----------
    r : array_like, shape (N,)
        Samples.
    tolerance : float, optional
        Smallest move that counts, in the signal's unit.
    """
    values = np.asarray(r, dtype=float).tolist()
    if not values:
        return 0
    count, direction, extreme = 0, 0, values[0]
    for v in values[1:]:
        if direction >= 0 and v > extreme:
            extreme, direction = v, 1
        elif direction <= 0 and v < extreme:
            extreme, direction = v, -1
        elif direction == 1 and extreme - v > tolerance:
            count, direction, extreme = count + 1, -1, v
        elif direction == -1 and v - extreme > tolerance:
            count, direction, extreme = count + 1, 1, v
    return count


__all__ = ["CONSTANT", "SINE", "STEPPED_SINE", "STEPS", "REVERSALS", "DECAYING_SINE",
           "SIN_MINUS_COS", "REFERENCE_KINDS", "REVERSAL_COMPONENTS", "ReferenceParams",
           "reference", "reference_arguments", "reference_at", "REF_OFFSET", "REF_AMPLITUDE",
           "REF_FREQUENCY", "REF_PERIODS", "REF_HOLD", "REF_DECAY", "REF_START",
           "reference_duration_s", "reference_sequence", "count_reversals"]
