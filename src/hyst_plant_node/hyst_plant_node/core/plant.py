"""The reluctance-actuator bench as a discrete-time system ``x+ = f(t, x, u)``, ``y = h(x, w)``.

:class:`ReluctancePlantParams` is the top-level parameter set (the plant
node's ROS parameters). :func:`discretise` turns it into a
:class:`DiscretePlant` (the constants of the exact discretisation, computed
once); :func:`plant_step` advances a :class:`PlantState` by one sample with the
amplifier voltages held over it; :func:`plant_output` gives the sensor
readings for given standard normal draws ``w``; :func:`plant_truth` the true
physical quantities.

One sample of ``sample_time_s`` is integrated in ``substeps`` equal substeps
``h``. In each substep, in this order: the amplifier current (exact for the
held voltage), the hysteresis operator on the new current, the actuator
forces, the mass (exact for the force held over the substep; see
:mod:`.reluctance` for the method and its order), and the sensor low-pass
filters (exact for their input held over the substep). The amplifier and the
hysteresis do not depend on the position, so they are evaluated for all
substeps of a sample at once (the substep currents are monotone, so the
hysteresis sees one monotone run per sample); the mass loop then runs over the
substeps in order.

The core hysteresis is the Lambert-W operator (``hysteresis.model:
lambert_w``, the default) or a Jiles-Atherton model (``hysteresis.model:
ja``, :class:`.jiles_atherton.JaCoreParams`); both give ``y`` for the force
law and see the same monotone substep currents.

Channels
--------
Sensors and commands use the names of :mod:`hyst_interfaces.topics`. Truth
channels at sample ``k`` (SI units):

``true_position``, ``true_velocity``, ``true_acceleration``
    Stage position (m), velocity (m/s) and acceleration (m/s^2) at ``t_k``;
    the acceleration is ``(F1 - F2 - c v)/m`` from the state at ``t_k``
    (zero while pressed into an end stop).
``true_coil<j>_current``
    Coil current, A.
``coil<j>_magnetising_current``
    Hysteresis output ``y``, A.
``actuator<j>_force``
    Actuator force ``k y^2 / gap^2``, N.
``gap<j>``
    Air gap, m.
``amp<j>_applied_voltage``
    Voltage held over the interval ``[t_{k-1}, t_k)`` that led to this state
    (after the delay, the safe state and the voltage clamp), V; 0 at k = 0.
``end_stop``
    +1 at the upper stop (gap 1 closed to the minimum), -1 at the lower stop,
    0 otherwise (stage only).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from hyst_interfaces.params import ParameterError, group, param, parameter_set
from hyst_interfaces.topics import (ACCELEROMETER, AMP1_VOLTAGE, AMP2_VOLTAGE, COIL1_CURRENT,
                                    COIL2_CURRENT, ENCODER_POSITION, LOAD_CELL_FORCE)

from .amplifier import AmplifierParams, decay_powers, substep_currents
from .jiles_atherton import JaCoreParams, ja_core_initial_state, ja_core_monotone_block
from .lambert_w import Y_LAST, LambertWParams, lambert_w_initial_state, lambert_w_monotone_lists
from .reluctance import (ActuatorParams, StageParams, integrate_stage, reluctance_force,
                         stage_acceleration, stage_travel)
from .sensors import SensorParams, lowpass_factor, sensor_readings

STAGE = "stage"
FIXED_TARGET = "fixed_target"

STAGE_SENSOR_CHANNELS = (ENCODER_POSITION, ACCELEROMETER, COIL1_CURRENT, COIL2_CURRENT)
STAGE_COMMAND_CHANNELS = (AMP1_VOLTAGE, AMP2_VOLTAGE)
STAGE_TRUTH_CHANNELS = (
    "true_position", "true_velocity", "true_acceleration",
    "true_coil1_current", "true_coil2_current",
    "coil1_magnetising_current", "coil2_magnetising_current",
    "actuator1_force", "actuator2_force", "gap1", "gap2",
    "amp1_applied_voltage", "amp2_applied_voltage", "end_stop",
)
FIXED_TARGET_SENSOR_CHANNELS = (LOAD_CELL_FORCE, COIL1_CURRENT)
FIXED_TARGET_COMMAND_CHANNELS = (AMP1_VOLTAGE,)
FIXED_TARGET_TRUTH_CHANNELS = (
    "true_coil1_current", "coil1_magnetising_current", "actuator1_force", "gap1",
    "amp1_applied_voltage",
)


LAMBERT_W = "lambert_w"
JILES_ATHERTON = "ja"


@parameter_set
class CoreHysteresisParams(LambertWParams):
    """Core hysteresis of the actuators: the Lambert-W operator (default) or a JA model.

    Attributes
    ----------
    l1, l2 : float
        Lambert-W parameters (see :class:`.lambert_w.LambertWParams`).
    model : str
        ``"lambert_w"`` (liu2014) or ``"ja"`` (:mod:`.jiles_atherton`, output
        ``y`` = the magnetising-current equivalent).
    ja : JaCoreParams
        JA parameters, used when ``model`` is ``"ja"``.
    """

    model: str = param(LAMBERT_W, "core hysteresis model: Lambert-W operator or "
                       "Jiles-Atherton", choices=(LAMBERT_W, JILES_ATHERTON))
    ja: JaCoreParams = group(JaCoreParams)


@parameter_set
class ReluctancePlantParams:
    """Parameters of the plant node (the emulated bench).

    Attributes
    ----------
    configuration : str
        ``"stage"`` (example 2) or ``"fixed_target"`` (example 1).
    sample_time_s : float
        Sample time, s; a whole number of nanoseconds.
    substeps : int
        Integration substeps per sample.
    delay_samples : int
        Computation delay ``d``: the voltage over ``[t_k, t_{k+1})`` is the
        command that answered sample ``k - d``.
    duration_s : float
        Run length, s.
    seed : int
        Seed of the sensor noise generator.
    noise_enabled : bool
        Sensor noise on or off (quantisation stays).
    amplifier, hysteresis, actuator, stage, sensors
        Parameter groups.
    """

    configuration: str = param(STAGE, "bench configuration: moving stage (example 2) or "
                               "fixed target with load cell (example 1)",
                               choices=(STAGE, FIXED_TARGET))
    sample_time_s: float = param(0.5e-3, "sample time (whole number of ns)", "s", 1e-5, 1e-2,
                                 read_only=True)
    substeps: int = param(10, "integration substeps per sample", "", 1, 1000)
    delay_samples: int = param(1, "computation delay of the command", "samples", 0, 10)
    duration_s: float = param(0.4, "run length", "s", 1e-3, 3600.0)
    seed: int = param(0, "seed of the sensor noise generator", "", 0, 2**32 - 1)
    noise_enabled: bool = param(True, "sensor noise on (quantisation always applies)")
    amplifier: AmplifierParams = group(AmplifierParams)
    hysteresis: CoreHysteresisParams = group(CoreHysteresisParams)
    actuator: ActuatorParams = group(ActuatorParams)
    stage: StageParams = group(StageParams)
    sensors: SensorParams = group(SensorParams)

    def validate(self) -> None:
        """Cross-parameter rules (after every range check)."""
        check_run_timing(self, "[1e-05, 0.01] s")


def check_run_timing(params: Any, sample_time_range: str) -> None:
    """Rules of ``sample_time_s`` and ``duration_s`` that every plant model shares.

    Parameters
    ----------
    params : parameter set
        Has ``sample_time_s`` and ``duration_s``, s.
    sample_time_range : str
        The range of ``sample_time_s`` as the error message shows it.

    Raises
    ------
    ParameterError
        If the sample time is not a whole number of nanoseconds or the run is
        shorter than one sample.
    """
    dt_ns = params.sample_time_s * 1e9
    if abs(dt_ns - round(dt_ns)) > 1e-6:
        raise ParameterError(
            f"parameter 'sample_time_s' = {params.sample_time_s!r} is not a whole number of "
            f"nanoseconds; range {sample_time_range}")
    if params.duration_s < params.sample_time_s:
        raise ParameterError(
            f"parameter 'duration_s' = {params.duration_s!r} is shorter than "
            f"'sample_time_s' = {params.sample_time_s!r} s")


class PlantState(NamedTuple):
    """State of the bench at a sample instant (SI units).

    Plain floats and tuples of floats (one entry per coil): the state is
    advanced with scalar arithmetic, so a sample allocates no numpy arrays
    for it.

    Attributes
    ----------
    position, velocity : float
        Stage position (m) and velocity (m/s); 0 for the fixed target.
    current : tuple of float, length n
        Coil currents, A.
    hysteresis : tuple of 5 tuples of float, each of length n
        Core hysteresis states, ``hysteresis[row][coil]``: the layout of the
        ``(5, n)`` state arrays of :mod:`.lambert_w` and
        :func:`.jiles_atherton.ja_core_monotone_block`; row ``Y_LAST`` is
        the output ``y`` in both.
    voltage : tuple of float, length n
        Voltages held over the last interval, V.
    acc_filtered : float
        Accelerometer low-pass state, m/s^2.
    force_filtered : float
        Load cell low-pass state, N.
    """

    position: float
    velocity: float
    current: np.ndarray
    hysteresis: np.ndarray
    voltage: np.ndarray
    acc_filtered: float
    force_filtered: float


@dataclass(frozen=True, eq=False)
class DiscretePlant:
    """Constants of the discretised plant, computed once by :func:`discretise`.

    Besides the discretisation (``decays``, the low-pass factors) it
    holds the parameters the per-sample functions read as plain floats, so a
    sample does no nested parameter look-ups.
    """

    params: ReluctancePlantParams
    is_stage: bool
    ja_core: bool
    n_coils: int
    h: float
    x_min: float
    x_max: float
    acc_beta: float
    load_beta: float
    sensor_channels: tuple[str, ...]
    command_channels: tuple[str, ...]
    truth_channels: tuple[str, ...]
    decays: tuple[float, ...]
    gain: float
    voltage_limit: float
    current_limit: float
    l1: float
    l2: float
    k: float
    fixed_gap: float
    gap1_0: float
    gap2_0: float
    mass: float
    damping: float
    std: tuple[float, ...]
    resolution: tuple[float, ...]


def discretise(params: ReluctancePlantParams) -> DiscretePlant:
    """Precompute the discretisation constants of ``params``.

    Parameters
    ----------
    params : ReluctancePlantParams
        Plant parameters.
    """
    is_stage = params.configuration == STAGE
    h = params.sample_time_s / params.substeps
    s = params.sensors
    on = 1.0 if params.noise_enabled else 0.0
    if is_stage:
        std = [s.encoder.noise_std_m, s.accelerometer.noise_std_m_s2,
               s.current_sense.noise_std_a, s.current_sense.noise_std_a]
        res = [s.encoder.resolution_m, s.accelerometer.resolution_m_s2,
               s.current_sense.resolution_a, s.current_sense.resolution_a]
        channels = (STAGE_SENSOR_CHANNELS, STAGE_COMMAND_CHANNELS, STAGE_TRUTH_CHANNELS)
    else:
        std = [s.load_cell.noise_std_n, s.current_sense.noise_std_a]
        res = [s.load_cell.resolution_n, s.current_sense.resolution_a]
        channels = (FIXED_TARGET_SENSOR_CHANNELS, FIXED_TARGET_COMMAND_CHANNELS,
                    FIXED_TARGET_TRUTH_CHANNELS)
    x_min, x_max = stage_travel(params.actuator)
    powers = decay_powers(params.amplifier, h, params.substeps)
    sensor_std = on * np.array(std)
    amp, act = params.amplifier, params.actuator
    return DiscretePlant(
        params=params, is_stage=is_stage, ja_core=params.hysteresis.model == JILES_ATHERTON,
        n_coils=2 if is_stage else 1, h=h,
        x_min=x_min, x_max=x_max,
        acc_beta=lowpass_factor(s.accelerometer.bandwidth_hz, h),
        load_beta=lowpass_factor(s.load_cell.bandwidth_hz, h),
        sensor_channels=channels[0], command_channels=channels[1], truth_channels=channels[2],
        decays=tuple(powers[:, 0].tolist()), gain=amp.transconductance_a_per_v,
        voltage_limit=amp.voltage_limit_v, current_limit=amp.current_limit_a,
        l1=params.hysteresis.l1, l2=params.hysteresis.l2, k=act.k, fixed_gap=act.fixed_gap_m,
        gap1_0=act.gap1_0_m, gap2_0=act.gap2_0_m, mass=params.stage.mass_kg,
        damping=params.stage.damping_n_s_per_m, std=tuple(sensor_std.tolist()),
        resolution=tuple(float(v) for v in res))


def initial_state(p: DiscretePlant) -> PlantState:
    """Bench at rest: stage at x = 0, no current, demagnetised cores, filters at 0."""
    n = p.n_coils
    core = ja_core_initial_state(n) if p.ja_core else lambert_w_initial_state(np.zeros(n))
    zeros = (0.0,) * n
    return PlantState(0.0, 0.0, zeros, tuple(tuple(row) for row in core.tolist()), zeros,
                      0.0, 0.0)


def plant_step(t: float, x: PlantState, u: np.ndarray, p: DiscretePlant) -> PlantState:
    """Advance the bench by one sample with the voltages ``u`` held (ZOH).

    Parameters
    ----------
    t : float
        Time of the sample, s (the plant is time invariant; kept for the
        ``f(t, x, u, params)`` form).
    x : PlantState
        State at ``t``.
    u : array_like, shape (n,)
        Amplifier voltages over ``[t, t + sample_time_s)``, V (clamped to the
        voltage limit by the amplifier).
    p : DiscretePlant
        Discretised plant.

    Returns
    -------
    PlantState
        State at ``t + sample_time_s``.
    """
    limit = p.voltage_limit
    lo = -limit
    decays, gain, i_limit = p.decays, p.gain, p.current_limit
    volts, currents, last = [], [], []
    for i, v in zip(x.current, u.tolist() if isinstance(u, np.ndarray) else
                    [float(v) for v in u]):
        v = min(max(v, lo), limit)
        volts.append(v)
        c = substep_currents(i, v, decays, gain, limit, i_limit)
        currents.append(c)
        last.append(c[-1])
    u = tuple(volts)
    last = tuple(last)
    if p.ja_core:
        block, y_arr = ja_core_monotone_block(np.array(x.hysteresis), np.array(currents).T,
                                              p.params.hysteresis.ja)
        hyst = tuple(tuple(row) for row in block.tolist())
        y = y_arr.T.tolist()
    else:
        hyst, y = lambert_w_monotone_lists(x.hysteresis, currents, p.l1, p.l2)
    if p.is_stage:
        pos, vel, acc_f = integrate_stage(
            x.position, x.velocity, x.acc_filtered, y[0], y[1], p.h, p.k, p.gap1_0, p.gap2_0,
            p.mass, p.damping, p.x_min, p.x_max, p.acc_beta)
        return PlantState(pos, vel, last, hyst, u, acc_f, x.force_filtered)
    force_f = x.force_filtered
    beta = p.load_beta
    k = p.k
    gap2 = p.fixed_gap * p.fixed_gap
    for ys in y[0]:
        force_f += beta * (k * ys * ys / gap2 - force_f)
    return PlantState(0.0, 0.0, last, hyst, u, x.acc_filtered, force_f)


def sensed_values(x: PlantState, p: DiscretePlant) -> tuple[float, ...]:
    """Noise-free, unquantised sensed quantities in sensor channel order."""
    if p.is_stage:
        return x.position, x.acc_filtered, x.current[0], x.current[1]
    return x.force_filtered, x.current[0]


def plant_output_values(x: PlantState, w: list[float], p: DiscretePlant) -> list[float]:
    """Sensor readings ``h(x, w)`` in sensor channel order, as plain floats.

    Parameters
    ----------
    x : PlantState
        State at the sample.
    w : list of float, length len(sensor_channels)
        Standard normal draws, one per channel (ignored where noise is off).
    p : DiscretePlant
        Discretised plant.
    """
    return sensor_readings(sensed_values(x, p), w, p.std, p.resolution)


def plant_output(x: PlantState, w: np.ndarray, p: DiscretePlant) -> np.ndarray:
    """:func:`plant_output_values` as an array (``w``: array or sequence of draws)."""
    w_list = w.tolist() if isinstance(w, np.ndarray) else list(w)
    return np.array(plant_output_values(x, w_list, p))


def plant_truth_values(x: PlantState, p: DiscretePlant) -> tuple[float, ...]:
    """True physical quantities in truth channel order (see module docstring), plain floats."""
    y = x.hysteresis[Y_LAST]
    k = p.k
    if not p.is_stage:
        gap = p.fixed_gap
        return (x.current[0], y[0], reluctance_force(y[0], gap, k), gap, x.voltage[0])
    pos, vel = x.position, x.velocity
    gap1, gap2 = p.gap1_0 - pos, p.gap2_0 + pos
    y1, y2 = y[0], y[1]
    f1 = reluctance_force(y1, gap1, k)
    f2 = reluctance_force(y2, gap2, k)
    acc = stage_acceleration(pos, vel, f1, f2, p.mass, p.damping, p.x_min, p.x_max)
    end_stop = 1.0 if pos >= p.x_max else (-1.0 if pos <= p.x_min else 0.0)
    current, voltage = x.current, x.voltage
    return (pos, vel, acc, current[0], current[1], y1, y2, f1, f2,
            gap1, gap2, voltage[0], voltage[1], end_stop)


def plant_truth(x: PlantState, p: DiscretePlant) -> np.ndarray:
    """:func:`plant_truth_values` as an array."""
    return np.array(plant_truth_values(x, p))


def samples_in_run(params: ReluctancePlantParams) -> int:
    """Number of samples of a run: ``round(duration_s / sample_time_s)``, at least 1."""
    return max(1, int(round(params.duration_s / params.sample_time_s)))


__all__ = [
    "STAGE", "FIXED_TARGET", "LAMBERT_W", "JILES_ATHERTON", "CoreHysteresisParams",
    "ReluctancePlantParams", "PlantState", "DiscretePlant",
    "discretise", "initial_state", "plant_step", "plant_output", "plant_truth",
    "plant_output_values", "plant_truth_values",
    "sensed_values", "samples_in_run", "check_run_timing",
]
