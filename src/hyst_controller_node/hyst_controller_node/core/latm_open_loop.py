"""Open-loop test signal of the LATM characterisation (ja_nn paper, section 2.2).

The real-time machine plays a current command, no feedback: a sine of
frequency ``f`` whose amplitude steps through ``amplitudes_a``, each held
for ``periods_per_amplitude`` whole periods, starting at ``start_s``::

    i_ref(t) = A_j sin(2 pi f (t - start_s)),   j = floor((t - start_s) f / P)

and zero before the start and after the last amplitude. Amplitude changes
fall on zero crossings, so the command is continuous. The command voltage is
``u = i_ref / g_hat`` with the controller's estimate of the amplifier gain,
within the command range. The sensors are read (the answer carries the stamp
of the sample it answers) but do not change the command.

Default: 1 Hz, five periods at each of 0.1, 0.2, 0.3, 0.4 and 0.5 A (the
LATM's maximum current), 25 s.
"""

from __future__ import annotations

import math

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, group, param, parameter_set
from hyst_common.topics import AMP_VOLTAGE, CURRENT_CLAMP, ENCODER_ANGLE

#: Guard against a segment boundary computed a rounding error too early.
_BOUNDARY_EPS = 1e-9


@kernel
def segment_index(x: float) -> int:
    """Index of the segment that a time ``x``, counted in segment lengths, falls in.

    A time on a boundary, or a rounding error before it, counts to the next
    segment (a stepped signal changes level exactly at the boundary).
    """
    return math.floor(x + _BOUNDARY_EPS)


@parameter_set
class AmplifierModelParams:
    """What the LATM's real-time machine knows of the amplifier (shared by its controllers)."""

    transconductance_a_per_v: float = param(0.05, "amplifier gain g_hat (current per volt)",
                                            "A/V", 1e-4, 10.0)
    voltage_limit_v: float = param(10.0, "amplifier command range (symmetric)", "V",
                                   0.1, 10.0)


@parameter_set
class OpenLoopSineParams:
    """Stepped-amplitude sine of a current command.

    Attributes
    ----------
    sample_time_s : float
        Controller sample time, s.
    frequency_hz : float
        Sine frequency ``f``, Hz.
    amplitudes_a : tuple of float
        Current amplitudes ``A_j``, in the order played, A.
    periods_per_amplitude : int
        Whole periods ``P`` at each amplitude.
    start_s : float
        Time of the first period, s (zero command before).
    model
        Amplifier gain estimate and command range.
    """

    sample_time_s: float = param(1e-4, "controller sample time", "s", 1e-6, 0.1, read_only=True)
    frequency_hz: float = param(1.0, "sine frequency", "Hz", 1e-3, 1e3)
    amplitudes_a: tuple = param((0.1, 0.2, 0.3, 0.4, 0.5), "current amplitudes, in the "
                                "order played", "A", 0.0, 10.0)
    periods_per_amplitude: int = param(5, "whole periods at each amplitude", "", 1, 100000)
    start_s: float = param(0.0, "time of the first period (zero command before)", "s",
                           0.0, 3600.0)
    model: AmplifierModelParams = group(AmplifierModelParams)

    def validate(self) -> None:
        """At least one amplitude, each reachable within the command range."""
        object.__setattr__(self, "amplitudes_a", tuple(float(a) for a in self.amplitudes_a))
        if not self.amplitudes_a:
            raise ParameterError("parameter 'amplitudes_a' needs at least one amplitude")
        i_max = self.model.transconductance_a_per_v * self.model.voltage_limit_v
        for j, a in enumerate(self.amplitudes_a):
            if a > i_max * (1.0 + 1e-12):
                raise ParameterError(
                    f"parameter 'amplitudes_a' element {j} = {a!r} A needs more than "
                    f"'model.voltage_limit_v' = {self.model.voltage_limit_v!r} V at "
                    f"'model.transconductance_a_per_v' = "
                    f"{self.model.transconductance_a_per_v!r} A/V ({i_max:g} A)")

    @property
    def signal_duration_s(self) -> float:
        """Time from the start to the end of the last period, s."""
        return len(self.amplitudes_a) * self.periods_per_amplitude / self.frequency_hz


def stepped_sine(t: float, p: OpenLoopSineParams) -> tuple[float, float]:
    """Reference current and its amplitude at time ``t``.

    Parameters
    ----------
    t : float
        Time, s.
    p : OpenLoopSineParams
        Signal parameters.

    Returns
    -------
    i_ref : float
        Reference current, A.
    amplitude : float
        Amplitude of the segment ``t`` falls in, A (0 outside the signal).
    """
    tau = t - p.start_s
    if tau < 0.0:
        return 0.0, 0.0
    segment = segment_index(tau * p.frequency_hz / p.periods_per_amplitude)
    if segment >= len(p.amplitudes_a):
        return 0.0, 0.0
    amplitude = p.amplitudes_a[segment]
    return amplitude * math.sin(2.0 * math.pi * p.frequency_hz * tau), amplitude


#: Names of the internals vector of :class:`OpenLoopSine`, in order.
OPEN_LOOP_INTERNAL_CHANNELS: tuple[str, ...] = ("ref_current", "ref_amplitude", "voltage")


class OpenLoopSine:
    """Driver of the open-loop characterisation signal (ROS node and batch loop).

    Parameters
    ----------
    params : OpenLoopSineParams
        Signal parameters.

    Attributes
    ----------
    sensor_channels, command_channels, internal_channels : tuple of str
        As for the other controller drivers.
    """

    sensor_channels: tuple[str, ...] = (ENCODER_ANGLE, CURRENT_CLAMP)
    command_channels: tuple[str, ...] = (AMP_VOLTAGE,)
    internal_channels: tuple[str, ...] = OPEN_LOOP_INTERNAL_CHANNELS

    def __init__(self, params: OpenLoopSineParams) -> None:
        self.set_params(params)

    def set_params(self, params: OpenLoopSineParams) -> None:
        """Take a new parameter set (the signal is a function of time: no state)."""
        self.params = params
        self._g_hat = params.model.transconductance_a_per_v
        self._u_max = params.model.voltage_limit_v

    def reset(self) -> None:
        """Nothing to reset: the signal depends on time only."""

    def step(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample of the signal.

        Parameters
        ----------
        t : float
            Sample time, s.
        y : numpy.ndarray
            Sensor values in :attr:`sensor_channels` order (not used by the
            open-loop signal).

        Returns
        -------
        u : numpy.ndarray
            Amplifier command voltage, V.
        internals : numpy.ndarray
            :attr:`internal_channels` values: reference current and amplitude
            (A) and the command (V).
        """
        i_ref, amplitude = stepped_sine(t, self.params)
        u = min(max(i_ref / self._g_hat, -self._u_max), self._u_max)
        return np.array((u,)), np.array((i_ref, amplitude, u))


__all__ = ["AmplifierModelParams", "OpenLoopSineParams", "stepped_sine",
           "OPEN_LOOP_INTERNAL_CHANNELS", "OpenLoopSine"]
