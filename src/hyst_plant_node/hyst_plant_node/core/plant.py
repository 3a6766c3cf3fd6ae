"""The reluctance-actuator bench as a discrete-time system ``x+ = f(t, x, u)``, ``y = h(x, w)``.

:class:`ReluctancePlantParams` is the top-level parameter set (the plant
node's ROS parameters). :func:`discretise` turns it into a
:class:`DiscretePlant` (the constants of the exact discretisation, computed
once); :func:`plant_step` advances a :class:`PlantState` by one sample with the
amplifier voltages held over it; :func:`plant_output` gives the sensor
readings for given standard normal draws ``w``; :func:`plant_truth` the true
physical quantities. The three are compiled kernels over the state arrays
(:mod:`hyst_common.jit`), called by the node and the batch path alike.

One sample of ``sample_time_s`` is integrated in ``substeps`` equal substeps
``h``. In each substep, in this order: the amplifier current (exact for the
held voltage), the hysteresis operator on the new current, the actuator
forces, the mass (exact for the force held over the substep; see
:mod:`.reluctance` for the method and its order), and the sensor low-pass
filters (exact for their input held over the substep). The amplifier and the
hysteresis do not depend on the position, so they are evaluated for all
substeps of a sample at once; the mass loop then runs over the substeps in
order.

The core hysteresis is the Lambert-W operator (``hysteresis.model:
lambert_w``, the default), a Jiles-Atherton model (``hysteresis.model:
ja``, :class:`.hysteresis.jiles_atherton.JaCoreParams`) or a Preisach model
(``hysteresis.model: preisach``, :class:`ReluctancePreisachParams`, a
model no compensator of the bench is built from: the robustness case of
NOTES section 7); all give ``y`` for the force law and see the same
monotone substep currents.

Channels
--------
Sensors and commands use the names of :mod:`hyst_common.topics`. Truth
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

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, group, param, parameter_set
from hyst_common.topics import (ACCELEROMETER, AMP1_VOLTAGE, AMP2_VOLTAGE, COIL1_CURRENT,
                                    COIL2_CURRENT, ENCODER_POSITION, LOAD_CELL_FORCE)

from .amplifier import AmplifierParams, decay_powers, substep_currents
from .hysteresis.jiles_atherton import (JaCoreParams, ja_constants, ja_core_advance,
                                        ja_core_initial_state)
from .hysteresis.lambert_w import (R_LAST, Y_LAST, LambertWParams, lambert_w_advance,
                                   lambert_w_initial_state)
from .hysteresis.preisach import (STATE_SIZE, PreisachParams, preisach_constants,
                                  preisach_preset, preisach_run, quadrature_rule)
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
PREISACH = "preisach"
#: Core model codes the kernel dispatches on.
CORE_LAMBERT_W, CORE_JA, CORE_PREISACH = 0, 1, 2
#: First row of a Preisach core's state in :attr:`PlantState.core` (rows 0-4: the
#: layout of the other models, only ``R_LAST`` and ``Y_LAST`` used).
PREISACH_ROW = 5


@preisach_preset(input_unit="A", output_unit="A", saturation_output=7.92391,
                 coercive_median=0.0893429, coercive_log_sigma=0.497658,
                 interaction_sigma=31.9431, reversible_gain=36.8408, reversible_field=45.9)
class ReluctancePreisachParams(PreisachParams):
    """Preisach core of the actuators in amperes (fitted by ``hyst_calibrate_preisach``).

    Input the coil current, output the magnetising current, both A. The
    values are the fit of the Lambert-W operator's loops (``l1 = 0.02 A``,
    ``l2 = 10``, 0 -> A -> 0 for A = 0.5, 1 and 2 A: heights and widths)
    that ``hyst_calibrate_preisach --plant reluctance`` prints. Attributes as
    :class:`.hysteresis.PreisachParams`.
    """


@parameter_set
class CoreHysteresisParams(LambertWParams):
    """Core hysteresis of the actuators: the Lambert-W operator (default), JA or Preisach.

    Attributes
    ----------
    l1, l2 : float
        Lambert-W parameters (see :class:`.hysteresis.lambert_w.LambertWParams`).
    model : str
        ``"lambert_w"`` (liu2014) or ``"ja"`` (:mod:`.hysteresis.jiles_atherton`, output
        ``y`` = the magnetising-current equivalent).
    ja : JaCoreParams
        JA parameters, used when ``model`` is ``"ja"``.
    preisach : ReluctancePreisachParams
        Preisach parameters, used when ``model`` is ``"preisach"``.
    """

    model: str = param(LAMBERT_W, "core hysteresis model: Lambert-W operator, "
                       "Jiles-Atherton or Preisach", choices=(LAMBERT_W, JILES_ATHERTON, PREISACH))
    ja: JaCoreParams = group(JaCoreParams)
    preisach: ReluctancePreisachParams = group(ReluctancePreisachParams)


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


#: Entries of :attr:`PlantState.values` (then ``n`` coil currents, then ``n`` voltages).
POSITION, VELOCITY, ACC_FILTERED, FORCE_FILTERED, CURRENT = range(5)

#: Entries of :attr:`DiscretePlant.constants`, the floats the kernels read.
(H, X_MIN, X_MAX, ACC_BETA, LOAD_BETA, GAIN, VOLTAGE_LIMIT, CURRENT_LIMIT, L1, L2, K,
 FIXED_GAP, GAP1_0, GAP2_0, MASS, DAMPING, IS_STAGE) = range(17)


class PlantState(NamedTuple):
    """State of the bench at a sample instant (SI units): two float arrays.

    :func:`plant_step` advances them in place.

    Attributes
    ----------
    values : numpy.ndarray, shape (4 + 2 n,)
        :data:`POSITION`, :data:`VELOCITY` (m, m/s; 0 for the fixed target),
        :data:`ACC_FILTERED` (accelerometer low-pass state, m/s^2),
        :data:`FORCE_FILTERED` (load cell low-pass state, N), then the ``n``
        coil currents (A) from :data:`CURRENT`, then the ``n`` voltages held
        over the last interval (V).
    core : numpy.ndarray, shape (5, n) or (5 + STATE_SIZE, n)
        Core hysteresis states, ``core[row, coil]``: the layout of
        :mod:`.hysteresis.lambert_w` and :func:`.hysteresis.jiles_atherton.ja_core_advance`; a
        Preisach core adds its state from row :data:`PREISACH_ROW`
        (:mod:`.hysteresis.preisach`); row ``Y_LAST`` is the output ``y`` in all.
    """

    values: np.ndarray
    core: np.ndarray


@dataclass(frozen=True, eq=False)
class DiscretePlant:
    """Constants of the discretised plant, computed once by :func:`discretise`.

    Besides the discretisation (``decays``, the low-pass factors) it holds
    the parameters the kernels read, as one float array (``constants``,
    indexed by :data:`H` ... :data:`IS_STAGE`), and the kernels' work arrays.
    """

    params: ReluctancePlantParams
    is_stage: bool
    core_model: int
    n_coils: int
    sensor_channels: tuple[str, ...]
    command_channels: tuple[str, ...]
    truth_channels: tuple[str, ...]
    constants: np.ndarray
    decays: np.ndarray
    std: np.ndarray
    resolution: np.ndarray
    ja: np.ndarray
    preisach: np.ndarray
    nodes: np.ndarray
    weights: np.ndarray
    currents: np.ndarray
    outputs: np.ndarray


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
    amp, act = params.amplifier, params.actuator
    n = 2 if is_stage else 1
    constants = np.array([
        h, x_min, x_max, lowpass_factor(s.accelerometer.bandwidth_hz, h),
        lowpass_factor(s.load_cell.bandwidth_hz, h), amp.transconductance_a_per_v,
        amp.voltage_limit_v, amp.current_limit_a, params.hysteresis.l1, params.hysteresis.l2,
        act.k, act.fixed_gap_m, act.gap1_0_m, act.gap2_0_m, params.stage.mass_kg,
        params.stage.damping_n_s_per_m, 1.0 if is_stage else 0.0])
    nodes, weights = quadrature_rule()
    core_model = {LAMBERT_W: CORE_LAMBERT_W, JILES_ATHERTON: CORE_JA,
                  PREISACH: CORE_PREISACH}[params.hysteresis.model]
    return DiscretePlant(
        params=params, is_stage=is_stage, core_model=core_model,
        n_coils=n, sensor_channels=channels[0], command_channels=channels[1],
        truth_channels=channels[2], constants=constants,
        decays=decay_powers(params.amplifier, h, params.substeps),
        std=on * np.array(std), resolution=np.array(res, dtype=float),
        ja=ja_constants(params.hysteresis.ja),
        preisach=preisach_constants(params.hysteresis.preisach, h),  # eddy term per substep
        nodes=nodes, weights=weights,
        currents=np.zeros((params.substeps, n)), outputs=np.zeros((params.substeps, n)))


def initial_state(p: DiscretePlant) -> PlantState:
    """Bench at rest: stage at x = 0, no current, demagnetised cores, filters at 0."""
    n = p.n_coils
    if p.core_model == CORE_PREISACH:  # demagnetised: P = 0, nothing stored
        core = np.zeros((PREISACH_ROW + STATE_SIZE, n))
    elif p.core_model == CORE_JA:
        core = ja_core_initial_state(n)
    else:
        core = lambert_w_initial_state(np.zeros(n))
    return PlantState(np.zeros(CURRENT + 2 * n), np.ascontiguousarray(core, dtype=float))


@kernel
def _amplifiers(values: np.ndarray, u: np.ndarray, decays: np.ndarray, c: np.ndarray,
                currents: np.ndarray) -> None:
    """The amplifiers over one sample: voltages held, substep currents into ``currents``."""
    n = currents.shape[1]
    limit = c[VOLTAGE_LIMIT]
    for j in range(n):
        v = min(max(u[j], -limit), limit)
        values[CURRENT + n + j] = v
        substep_currents(values[CURRENT + j], v, decays, c[GAIN], limit, c[CURRENT_LIMIT],
                         currents[:, j])
        values[CURRENT + j] = currents[currents.shape[0] - 1, j]


@kernel
def _mechanics(values: np.ndarray, y: np.ndarray, c: np.ndarray) -> None:
    """The stage (or the load cell of the fixed target) over the substeps' forces."""
    if c[IS_STAGE] != 0.0:
        pos, vel, acc_f = integrate_stage(
            values[POSITION], values[VELOCITY], values[ACC_FILTERED], y[:, 0], y[:, 1], c[H],
            c[K], c[GAP1_0], c[GAP2_0], c[MASS], c[DAMPING], c[X_MIN], c[X_MAX], c[ACC_BETA])
        values[POSITION], values[VELOCITY], values[ACC_FILTERED] = pos, vel, acc_f
        return
    force_f = values[FORCE_FILTERED]
    beta, k, gap = c[LOAD_BETA], c[K], c[FIXED_GAP]
    gap2 = gap * gap
    for s in range(y.shape[0]):
        ys = y[s, 0]
        force_f += beta * (k * ys * ys / gap2 - force_f)
    values[FORCE_FILTERED] = force_f


@kernel
def preisach_core_advance(x: np.ndarray, r: np.ndarray, c: np.ndarray, nodes: np.ndarray,
                          weights: np.ndarray, y: np.ndarray) -> None:
    """Advance independent Preisach cores over a block of substep currents (in place).

    Each core is :func:`.hysteresis.preisach.preisach_run` on its column of
    the state block.

    Parameters
    ----------
    x : numpy.ndarray, shape (5 + STATE_SIZE, n)
        Core states (:attr:`PlantState.core`).
    r : numpy.ndarray, shape (S, n)
        ``S`` successive currents of each core, A.
    c : numpy.ndarray
        Model constants (:func:`.hysteresis.preisach.preisach_constants`).
    nodes, weights : numpy.ndarray
        Quadrature rule (:func:`.hysteresis.preisach.quadrature_rule`).
    y : numpy.ndarray, shape (S, n)
        Filled with the outputs, A.
    """
    last = r.shape[0] - 1
    for j in range(x.shape[1]):
        preisach_run(x[PREISACH_ROW:PREISACH_ROW + STATE_SIZE, j], r[:, j], c, nodes, weights,
                     y[:, j])
        x[R_LAST, j], x[Y_LAST, j] = r[last, j], y[last, j]


@kernel
def _sample(values: np.ndarray, core: np.ndarray, u: np.ndarray, decays: np.ndarray,
            c: np.ndarray, ja: np.ndarray, preisach: np.ndarray, nodes: np.ndarray,
            weights: np.ndarray, core_model: int, currents: np.ndarray, y: np.ndarray) -> None:
    """One sample of the bench: amplifiers, core hysteresis (Lambert-W, JA or Preisach), mechanics."""
    _amplifiers(values, u, decays, c, currents)
    if core_model == CORE_JA:
        ja_core_advance(core, currents, ja, y)
    elif core_model == CORE_PREISACH:
        preisach_core_advance(core, currents, preisach, nodes, weights, y)
    else:
        lambert_w_advance(core, currents, c[L1], c[L2], y)
    _mechanics(values, y, c)


def plant_step(x: PlantState, u: np.ndarray, p: DiscretePlant) -> None:
    """Advance the bench by one sample with the voltages ``u`` held (ZOH), in place.

    Parameters
    ----------
    x : PlantState
        State at ``t``; advanced to ``t + sample_time_s``.
    u : numpy.ndarray, shape (n,)
        Amplifier voltages over ``[t, t + sample_time_s)``, V (clamped to the
        voltage limit by the amplifier).
    p : DiscretePlant
        Discretised plant.
    """
    _sample(x.values, x.core, u, p.decays, p.constants, p.ja, p.preisach, p.nodes, p.weights,
            p.core_model, p.currents, p.outputs)


@kernel
def _sensed(values: np.ndarray, c: np.ndarray, out: np.ndarray) -> None:
    """Noise-free, unquantised sensed quantities in sensor channel order."""
    if c[IS_STAGE] != 0.0:
        out[0], out[1] = values[POSITION], values[ACC_FILTERED]
        out[2], out[3] = values[CURRENT], values[CURRENT + 1]
    else:
        out[0], out[1] = values[FORCE_FILTERED], values[CURRENT]


@kernel
def _output(values: np.ndarray, w: np.ndarray, c: np.ndarray, std: np.ndarray,
            resolution: np.ndarray) -> np.ndarray:
    out = np.empty(std.shape[0])
    _sensed(values, c, out)
    sensor_readings(out, w, std, resolution, out)
    return out


def plant_output(x: PlantState, w: np.ndarray, p: DiscretePlant) -> np.ndarray:
    """Sensor readings ``h(x, w)`` in sensor channel order.

    Parameters
    ----------
    x : PlantState
        State at the sample.
    w : numpy.ndarray, shape (len(sensor_channels),)
        Standard normal draws, one per channel (ignored where noise is off).
    p : DiscretePlant
        Discretised plant.
    """
    return _output(x.values, w, p.constants, p.std, p.resolution)


@kernel
def _truth(values: np.ndarray, core: np.ndarray, c: np.ndarray) -> np.ndarray:
    k = c[K]
    if c[IS_STAGE] == 0.0:
        gap, y = c[FIXED_GAP], core[Y_LAST, 0]
        out = np.empty(5)
        out[0], out[1], out[2] = values[CURRENT], y, reluctance_force(y, gap, k)
        out[3], out[4] = gap, values[CURRENT + 1]
        return out
    pos, vel = values[POSITION], values[VELOCITY]
    gap1, gap2 = c[GAP1_0] - pos, c[GAP2_0] + pos
    y1, y2 = core[Y_LAST, 0], core[Y_LAST, 1]
    f1 = reluctance_force(y1, gap1, k)
    f2 = reluctance_force(y2, gap2, k)
    x_min, x_max = c[X_MIN], c[X_MAX]
    acc = stage_acceleration(pos, vel, f1, f2, c[MASS], c[DAMPING], x_min, x_max)
    end_stop = 1.0 if pos >= x_max else (-1.0 if pos <= x_min else 0.0)
    out = np.empty(14)
    out[0], out[1], out[2] = pos, vel, acc
    out[3], out[4], out[5], out[6] = values[CURRENT], values[CURRENT + 1], y1, y2
    out[7], out[8], out[9], out[10] = f1, f2, gap1, gap2
    out[11], out[12], out[13] = values[CURRENT + 2], values[CURRENT + 3], end_stop
    return out


def plant_truth(x: PlantState, p: DiscretePlant) -> np.ndarray:
    """True physical quantities in truth channel order (see module docstring)."""
    return _truth(x.values, x.core, p.constants)


def samples_in_run(params: ReluctancePlantParams) -> int:
    """Number of samples of a run: ``round(duration_s / sample_time_s)``, at least 1."""
    return max(1, int(round(params.duration_s / params.sample_time_s)))


__all__ = [
    "STAGE", "FIXED_TARGET", "LAMBERT_W", "JILES_ATHERTON", "PREISACH", "CORE_LAMBERT_W",
    "CORE_JA", "CORE_PREISACH", "PREISACH_ROW", "ReluctancePreisachParams",
    "preisach_core_advance", "CoreHysteresisParams",
    "ReluctancePlantParams", "PlantState", "DiscretePlant",
    "POSITION", "VELOCITY", "ACC_FILTERED", "FORCE_FILTERED", "CURRENT",
    "discretise", "initial_state", "plant_step", "plant_output", "plant_truth",
    "samples_in_run", "check_run_timing",
]
