"""Open-loop test signal of a SISO plant on configurable channels (characterisation).

The real-time machine plays a drive voltage, no feedback: any kind of
:mod:`.references` (sine, stepped-amplitude sine, steps, reversal-rich
profile, decaying sine, ...) shaped in volts, written to the command
channel ``io.command_channel`` and limited to ``[io.command_min,
io.command_max]``. The sensor channel ``io.sensor_channel`` is read (the
answer carries the stamp of the sample it answers) but does not change the
command. Defaults: the hysteretic stage (``drive_voltage``,
``displacement``, -20 .. 120 V), a 1 Hz sine of 70 V around 50 V (the piezo
stage's whole drive range).

Unlike :mod:`.latm_open_loop` (the LATM's current signal on fixed channels),
this driver names its channels by parameter, so it serves every SISO
plant.
"""

from __future__ import annotations

import numpy as np

from hyst_common.params import group, param, parameter_set

from .references import REFERENCE_KINDS, SINE, ReferenceParams, reference, reference_duration_s
from .siso import SisoIoParams, clamp_command


@parameter_set
class OpenLoopSignalParams:
    """Drive signal, in volts, and the loop's channels.

    Attributes
    ----------
    sample_time_s : float
        Controller sample time, s.
    kind : str
        Signal kind (:data:`.references.REFERENCE_KINDS`).
    offset_v, amplitude_v, frequency_hz, amplitudes_v, periods_per_amplitude,
    levels_v, hold_s, decay_time_s, start_s
        The :class:`.references.ReferenceParams` of the signal, in volts.
    io
        Sensor and command channels and the command range.
    """

    sample_time_s: float = param(2e-3, "controller sample time", "s", 1e-6, 0.1, read_only=True)
    kind: str = param(SINE, "signal kind (see references)", choices=REFERENCE_KINDS)
    offset_v: float = param(50.0, "offset added to every kind", "V", -1e3, 1e3)
    amplitude_v: float = param(70.0, "amplitude (sine, reversals, decaying_sine, "
                               "sin_minus_cos)", "V", 0.0, 1e3)
    frequency_hz: float = param(1.0, "frequency of the periodic kinds", "Hz", 1e-6, 1e4)
    amplitudes_v: tuple = param((20.0, 40.0, 70.0), "amplitudes of stepped_sine, in the "
                                "order played", "V", 0.0, 1e3)
    periods_per_amplitude: int = param(2, "whole periods per amplitude (stepped_sine)", "",
                                       1, 100000)
    levels_v: tuple = param((-50.0, 50.0, -25.0, 25.0, 0.0), "levels of steps above the "
                            "offset", "V", -1e3, 1e3)
    hold_s: float = param(0.5, "time each step level is held", "s", 1e-6, 3600.0)
    decay_time_s: float = param(2.0, "time constant of decaying_sine", "s", 1e-6, 3600.0)
    start_s: float = param(0.0, "time the signal starts", "s", 0.0, 3600.0)
    io: SisoIoParams = group(SisoIoParams)

    def validate(self) -> None:
        """The signal must make a valid :class:`.references.ReferenceParams`."""
        self.signal()

    def signal(self) -> ReferenceParams:
        """The signal as a :class:`.references.ReferenceParams` (values in V)."""
        return ReferenceParams(
            kind=self.kind, offset=self.offset_v, amplitude=self.amplitude_v,
            frequency_hz=self.frequency_hz, amplitudes=tuple(self.amplitudes_v),
            periods_per_amplitude=self.periods_per_amplitude, levels=tuple(self.levels_v),
            hold_s=self.hold_s, decay_time_s=self.decay_time_s, start_s=self.start_s)

    @property
    def signal_duration_s(self) -> float | None:
        """End of a finite signal, s (``None``: periodic, runs as long as the plant)."""
        return reference_duration_s(self.signal())


#: Names of the internals vector of :class:`OpenLoopSignal`, in order.
OPEN_LOOP_SIGNAL_INTERNAL_CHANNELS: tuple[str, ...] = ("ref_voltage", "voltage")


class OpenLoopSignal:
    """Driver of the open-loop signal (ROS node and batch loop).

    Parameters
    ----------
    params : OpenLoopSignalParams
        Signal and channels.

    Attributes
    ----------
    sensor_channels, command_channels, internal_channels : tuple of str
        As for the other controller drivers (the first two from ``io``).
    """

    internal_channels: tuple[str, ...] = OPEN_LOOP_SIGNAL_INTERNAL_CHANNELS

    def __init__(self, params: OpenLoopSignalParams) -> None:
        self.set_params(params)

    def set_params(self, params: OpenLoopSignalParams) -> None:
        """Take a new parameter set (the signal is a function of time: no state)."""
        self.params = params
        self._signal = params.signal()
        self.sensor_channels = (params.io.sensor_channel,)
        self.command_channels = (params.io.command_channel,)

    def reset(self) -> None:
        """Nothing to reset: the signal depends on time only."""

    def step(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample of the signal.

        Parameters
        ----------
        t : float
            Sample time, s.
        y : numpy.ndarray
            Sensor value (not used by the open-loop signal).

        Returns
        -------
        u : numpy.ndarray
            Command, V.
        internals : numpy.ndarray
            Signal before the range limit and the command, V.
        """
        v_ref = reference(t, self._signal)[0]
        u = clamp_command(v_ref, self.params.io)
        return np.array((u,)), np.array((v_ref, u))


__all__ = ["OpenLoopSignalParams", "OPEN_LOOP_SIGNAL_INTERNAL_CHANNELS", "OpenLoopSignal"]
