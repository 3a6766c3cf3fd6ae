"""Input/output of a single-input single-output loop: which channels, which command range.

A SISO controller reads one sensor channel (the measured output ``y``) out of
``/bench/sensors`` and writes one command channel (the input ``u``) to
``/bench/command``. :class:`SisoIoParams` is the parameter group that names
both and bounds the command; a controller's parameter set holds it as a
group (conventionally ``io``), e.g.::

    @parameter_set
    class MyLoopParams:
        sample_time_s: float = param(2e-3, "controller sample time", "s", 1e-6, 0.1, read_only=True)
        io: SisoIoParams = group(SisoIoParams)

    class MyLoop:
        def __init__(self, p: MyLoopParams) -> None:
            self.sensor_channels = (p.io.sensor_channel,)
            self.command_channels = (p.io.command_channel,)

        def step(self, t, y):
            u = clamp_command(u_unlimited, p.io)      # within [command_min, command_max]

The defaults are those of the hysteretic stage bench (``plant:
hysteretic_stage``): sensor ``displacement`` [m], command ``drive_voltage``
[V], and the piezo amplifier's input range -20 .. 120 V of the LS-SVM paper
(Baziyad et al. 2022, table of the P-752 stage).
"""

from __future__ import annotations

from hyst_common.params import ParameterError, param, parameter_set
from hyst_common.topics import DISPLACEMENT, DRIVE_VOLTAGE

#: Piezo amplifier input range of the LS-SVM paper's stage, V.
PIEZO_COMMAND_MIN_V = -20.0
PIEZO_COMMAND_MAX_V = 120.0


@parameter_set
class SisoIoParams:
    """Channels and command range of a SISO loop (parameter group ``io``).

    Attributes
    ----------
    sensor_channel : str
        Name of the ``/bench/sensors`` channel the loop feeds back (its
        value is in SI units, m for ``displacement``).
    command_channel : str
        Name of the ``/bench/command`` channel the loop writes, V.
    command_min, command_max : float
        Command range, V: every command the loop sends lies in
        ``[command_min, command_max]`` (``command_min < command_max``).
    """

    sensor_channel: str = param(DISPLACEMENT, "sensor channel fed back (measured output)")
    command_channel: str = param(DRIVE_VOLTAGE, "command channel written (plant input)")
    command_min: float = param(PIEZO_COMMAND_MIN_V, "lowest command sent", "V", -1e4, 1e4)
    command_max: float = param(PIEZO_COMMAND_MAX_V, "highest command sent", "V", -1e4, 1e4)

    def validate(self) -> None:
        """Non-empty, distinct channel names; ``command_min < command_max``."""
        if not self.sensor_channel or not self.command_channel:
            raise ParameterError("parameters 'io.sensor_channel' and 'io.command_channel' "
                                 "must not be empty")
        if not self.command_min < self.command_max:
            raise ParameterError(
                f"parameter 'io.command_min' = {self.command_min!r} V must be below "
                f"'io.command_max' = {self.command_max!r} V")


def clamp_command(u: float, io: SisoIoParams) -> float:
    """``u`` limited to ``[io.command_min, io.command_max]``, V."""
    if u > io.command_max:
        return io.command_max
    if u < io.command_min:
        return io.command_min
    return u


__all__ = ["PIEZO_COMMAND_MIN_V", "PIEZO_COMMAND_MAX_V", "SisoIoParams", "clamp_command"]
