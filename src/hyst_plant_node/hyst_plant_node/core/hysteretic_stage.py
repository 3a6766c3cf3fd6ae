"""A hysteretic positioning stage: amplifier, selectable hysteresis, resonance, sensor.

``plant: hysteretic_stage``: a single-input single-output bench for the
hysteresis compensators of NOTES section 4 (piezo nanopositioning stage of
the LS-SVM paper, example plant of the hysteretic-operator paper). Signal
chain of one sample (the command ``u`` held over ``[t_k, t_{k+1})``)::

    u [V] -> amplifier -> x [V] -> hysteresis H -> creep C = sum c_i/(1 + tau_i s) H
          -> y_eq = K (H + C) + y0 [m] -> second-order resonance -> y [m]
          -> displacement sensor

Amplifier
    The command ``drive_voltage`` must lie in ``[command_min_v,
    command_max_v]`` (the piezo stage: -20 .. 120 V); anything outside, or
    not finite, latches the safe state (0 V on the amplifier from then on;
    :class:`.simulator.SampledPlant`; a range that excludes 0 V holds the
    amplifier at its nearer limit then). The output ``x = g u`` (gain ``g``)
    follows with a first-order lag of ``bandwidth_hz`` when ``lag_enabled``
    (exact for the held command; ``x`` is monotone within a sample), else
    at once.
Hysteresis
    :mod:`.hysteresis`: Preisach (the piezo preset's truth, with the density
    of :class:`PiezoPreisachParams`), Prandtl-Ishlinskii, Bouc-Wen or a sum
    of backlash operators (``hysteresis.model``), advanced from ``x_k`` to
    ``x_{k+1}`` once per sample (exact for rate-independent models, ``x``
    being monotone within the sample).
Creep
    ``C = sum_i c_i / (1 + tau_i s) H`` (group ``creep``, NOTES section 7):
    first-order elements driven by the hysteresis output, time constants
    spread over decades (the preset: 0.1, 1, 10 and 100 s, each
    ``c_i = 0.02``), so that after a step of the drive the displacement
    keeps growing by about 2 % of the step per decade of time (0.1 s to
    100 s), the logarithmic creep of piezo stages. Integrated exactly for
    ``H`` varying linearly over the sample (:func:`creep_advance`). All
    gains 0 (``creep.gains``) switch it off: the stage is then the
    hysteresis model alone.
Static gain
    ``y_eq = K (H + C) + y0``. ``stage.scaling: travel`` calibrates ``K``
    and ``y0`` so that the major loop of the full amplifier output range
    ``[g command_min_v, g command_max_v]`` of the hysteresis alone spans
    exactly ``[0, stage.travel_m]`` (the piezo stage's 0-35 um); the creep
    adds to it with time (at most ``sum c_i`` of the loop after a long
    hold); ``gain`` takes ``K = stage.gain_m_per_v`` and ``y0 =
    stage.offset_m`` as given.
Resonance
    ``y'' = wn^2 (y_eq - y) - 2 zeta wn y'`` (``wn = 2 pi natural_frequency_hz``):
    the moving mass on the actuator's and the flexure's stiffness, integrated
    exactly for ``y_eq`` varying linearly over the sample (first-order hold
    between the sample's two hysteresis outputs).
Displacement sensor
    First-order low-pass of ``bandwidth_hz`` (its state integrated exactly
    with the resonance), plus white noise ``noise_std_m`` (when noise is on),
    rounded to ``resolution_m`` (:func:`.sensors.sensor_readings`).

Every number of the presets and its source: ``docs/models/piezo.md`` and
``docs/models/backlash_sum.md``.

Channels
--------
Sensor: ``displacement`` [m]. Command: ``drive_voltage`` [V]. Truth at
sample ``k`` (SI units): ``true_displacement`` (m), ``true_velocity`` (m/s),
``sensor_filtered`` (the sensor's low-pass state before noise and
quantisation, m), ``equilibrium_displacement`` (``y_eq``, m),
``hysteresis_input`` (``x``, V), ``hysteresis_output`` (``H``, V),
``creep_output`` (``C``, V) and ``drive_applied_voltage`` (voltage held over ``[t_{k-1}, t_k)``, after the
delay and the safe state, V; 0 at k = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, group, param, parameter_set
from hyst_common.topics import DISPLACEMENT, DRIVE_VOLTAGE

from .backlash import plain_sum, plays_update, weighted_sum
from .hysteresis import (BACKLASH_SUM, BOUC_WEN, HYSTERESIS_MODELS, PRANDTL_ISHLINSKII, PREISACH,
                         HysteresisParams, PreisachParams, hysteresis_advance,
                         hysteresis_initial_state, hysteresis_output)
from .hysteresis.backlash_sum import backlash_sum_output_of, backlash_sum_weight
from .hysteresis.bouc_wen import bouc_wen_output_of, bouc_wen_z
from .hysteresis.preisach import (preisach_advance_of, preisach_constants, preisach_output_of,
                                  preisach_preset, quadrature_rule)
from .plant import check_run_timing
from .sensors import sensor_readings
from .simulator import SampledPlant

STAGE_SENSOR_CHANNELS = (DISPLACEMENT,)
STAGE_COMMAND_CHANNELS = (DRIVE_VOLTAGE,)
STAGE_TRUTH_CHANNELS = (
    "true_displacement", "true_velocity", "sensor_filtered", "equilibrium_displacement",
    "hysteresis_input", "hysteresis_output", "creep_output", "drive_applied_voltage",
)
#: Largest number of creep elements.
MAX_CREEP_ELEMENTS = 8
#: ``stage.scaling`` choices.
SCALING_TRAVEL, SCALING_GAIN = "travel", "gain"


@parameter_set
class StageAmplifierParams:
    """Drive amplifier: accepted command range, gain, optional lag.

    Attributes
    ----------
    command_min_v, command_max_v : float
        Accepted command range, V; a command outside latches the safe state.
    gain : float
        ``g``, amplifier output per command volt (V/V).
    lag_enabled : bool
        First-order lag of the output (else ``x = g u`` at once).
    bandwidth_hz : float
        Cut-off of the lag, Hz.
    """

    command_min_v: float = param(-20.0, "lowest accepted command", "V", -1e4, 1e4)
    command_max_v: float = param(120.0, "highest accepted command", "V", -1e4, 1e4)
    gain: float = param(1.0, "amplifier output per command volt", "V/V", 1e-6, 1e4)
    lag_enabled: bool = param(False, "first-order lag of the amplifier output")
    bandwidth_hz: float = param(3000.0, "cut-off of the amplifier lag", "Hz", 1e-3, 1e7)

    def validate(self) -> None:
        """``command_min_v < command_max_v``."""
        if not self.command_min_v < self.command_max_v:
            raise ParameterError(
                f"parameter 'amplifier.command_min_v' = {self.command_min_v!r} V must be below "
                f"'amplifier.command_max_v' = {self.command_max_v!r} V")


@preisach_preset(saturation_output=40.0, coercive_median=7.95309, coercive_log_sigma=0.304321,
                 interaction_sigma=23.3455, reversible_gain=85.0717, reversible_field=70.0147)
class PiezoPreisachParams(PreisachParams):
    """The Preisach density of the piezo preset (fitted by ``hyst_calibrate_preisach``).

    The values are the fit of the stage's characterisation loops (heights and
    widths of the 20, 40 and 70 V loops around 50 V) to those of the earlier
    Prandtl-Ishlinskii truth; ``docs/models/piezo.md`` prints the fit.
    Attributes as :class:`.hysteresis.PreisachParams`.
    """


@parameter_set
class StageHysteresisParams(HysteresisParams):
    """Hysteresis of the stage (group ``hysteresis``): the piezo preset's Preisach by default.

    Attributes as :class:`.hysteresis.HysteresisParams`; ``preisach`` holds
    the piezo preset's density (:class:`PiezoPreisachParams`).
    """

    model: str = param(PREISACH, "hysteresis model", choices=HYSTERESIS_MODELS)
    preisach: PiezoPreisachParams = group(PiezoPreisachParams)


@parameter_set
class CreepParams:
    """Creep: first-order elements ``c_i / (1 + tau_i s)`` on the hysteresis output.

    Attributes
    ----------
    gains : tuple of float
        ``c_i``, per unit of the hysteresis output (all 0: no creep).
    time_constants_s : tuple of float
        ``tau_i``, s, one per gain.
    """

    gains: tuple = param((0.02, 0.02, 0.02, 0.02), "gain c_i of each creep element (all 0: "
                         "no creep)", "", 0.0, 1.0)
    time_constants_s: tuple = param((0.1, 1.0, 10.0, 100.0), "time constant tau_i of each "
                                    "creep element", "s", 1e-6, 1e6)

    def validate(self) -> None:
        """One time constant per gain, 1 to :data:`MAX_CREEP_ELEMENTS` elements."""
        n = len(self.gains)
        if n != len(self.time_constants_s) or not 1 <= n <= MAX_CREEP_ELEMENTS:
            raise ParameterError(
                f"parameters 'creep.gains' ({n} values) and 'creep.time_constants_s' "
                f"({len(self.time_constants_s)} values) must have the same length, 1 to "
                f"{MAX_CREEP_ELEMENTS}")


@parameter_set
class StageScaleParams:
    """Static gain from the hysteresis output to the displacement.

    Attributes
    ----------
    scaling : str
        ``travel``: calibrate the gain on the travel; ``gain``: take it as given.
    travel_m : float
        Span of the major loop of the full drive range, m (``travel``).
    gain_m_per_v : float
        ``K``, m per volt of hysteresis output (``gain``).
    offset_m : float
        ``y0``, displacement at zero hysteresis output, m (``gain``).
    """

    scaling: str = param(SCALING_TRAVEL, "travel: gain calibrated on the travel; gain: as "
                         "given", choices=(SCALING_TRAVEL, SCALING_GAIN))
    travel_m: float = param(35e-6, "span of the full-range major loop (scaling: travel)",
                            "m", 1e-12, 10.0)
    gain_m_per_v: float = param(0.25e-6, "static gain K (scaling: gain)", "m/V",
                                -1e3, 1e3)
    offset_m: float = param(0.0, "displacement at zero hysteresis output (scaling: gain)",
                            "m", -10.0, 10.0)


@parameter_set
class StageDynamicsParams:
    """Second-order resonance of the moving stage.

    Attributes
    ----------
    natural_frequency_hz : float
        ``f_n``, Hz.
    damping_ratio : float
        ``zeta``.
    """

    natural_frequency_hz: float = param(2100.0, "resonance frequency of the stage", "Hz",
                                        1e-3, 1e6)
    damping_ratio: float = param(0.05, "damping ratio of the resonance", "", 1e-3, 10.0)


@parameter_set
class DisplacementSensorParams:
    """Displacement sensor (e.g. capacitive) and its electronics.

    Attributes
    ----------
    bandwidth_hz : float
        First-order low-pass cut-off, Hz.
    noise_std_m : float
        Additive white noise, rms, m.
    resolution_m : float
        Quantisation step, m (0: none).
    """

    bandwidth_hz: float = param(3000.0, "first-order low-pass cut-off", "Hz", 1e-3, 1e8)
    noise_std_m: float = param(3e-11, "additive noise, rms", "m", 0.0, 1.0)
    resolution_m: float = param(1e-10, "quantisation step (0: none)", "m", 0.0, 1.0)


@parameter_set
class HystereticStageParams:
    """Parameters of the plant node for ``plant: hysteretic_stage``.

    Attributes
    ----------
    sample_time_s : float
        Sample time, s; a whole number of nanoseconds.
    delay_samples : int
        Computation delay of the command, samples.
    duration_s : float
        Run length, s.
    seed : int
        Seed of the sensor noise generator.
    noise_enabled : bool
        Sensor noise on or off (quantisation stays).
    amplifier, hysteresis, creep, stage, dynamics, sensor
        Parameter groups.
    """

    sample_time_s: float = param(2e-3, "sample time (whole number of ns)", "s", 1e-6, 0.1,
                                 read_only=True)
    delay_samples: int = param(1, "computation delay of the command", "samples", 0, 10)
    duration_s: float = param(10.0, "run length", "s", 1e-3, 3600.0)
    seed: int = param(0, "seed of the sensor noise generator", "", 0, 2**32 - 1)
    noise_enabled: bool = param(True, "sensor noise on (quantisation always applies)")
    amplifier: StageAmplifierParams = group(StageAmplifierParams)
    hysteresis: StageHysteresisParams = group(StageHysteresisParams)
    creep: CreepParams = group(CreepParams)
    stage: StageScaleParams = group(StageScaleParams)
    dynamics: StageDynamicsParams = group(StageDynamicsParams)
    sensor: DisplacementSensorParams = group(DisplacementSensorParams)

    def validate(self) -> None:
        """Cross-parameter rules (after every range check)."""
        check_run_timing(self, "[1e-06, 0.1] s")


#: Entries of the stage state array (SI units): amplifier output ``x`` (the hysteresis
#: input, V), hysteresis output ``H`` (V), displacement ``y`` (m) and velocity (m/s), the
#: sensor's low-pass state (m), the command held over the last interval (V); the creep
#: elements' outputs (V, one per element) follow from :data:`CREEP`, then the hysteresis
#: model's state (:func:`stage_initial_state`).
AMPLIFIER_OUTPUT, HYSTERESIS_OUTPUT, POSITION, VELOCITY, SENSOR_STATE, VOLTAGE, CREEP = range(7)

#: Entries of :attr:`DiscreteStage.step_constants`.
(U_MIN, U_MAX, AMP_GAIN, AMP_DECAY, STATIC_GAIN, STATIC_OFFSET, PHI, GAMMA0, GAMMA1) = (
    0, 1, 2, 3, 4, 5, 6, 15, 18)

#: Codes of the hysteresis models in the kernels (:attr:`DiscreteStage.model`).
MODEL_CODES = {PRANDTL_ISHLINSKII: 0, BOUC_WEN: 1, BACKLASH_SUM: 2, PREISACH: 3}
_PI, _BOUC_WEN, _BACKLASH_SUM, _PREISACH = (MODEL_CODES[m] for m in (
    PRANDTL_ISHLINSKII, BOUC_WEN, BACKLASH_SUM, PREISACH))
#: Entries of :attr:`DiscreteStage.model_constants` under Bouc-Wen.
BW_A, BW_BETA, BW_GAMMA, BW_EXPONENT, BW_Z_MAX, BW_H_MAX, BW_Z_WEIGHT = range(7)


@dataclass(frozen=True, eq=False)
class DiscreteStage:
    """Constants of the discretised stage, computed once by :func:`discretise_stage`.

    ``step_constants`` holds the numbers :func:`stage_step` reads, one float
    array (entries :data:`U_MIN` ... :data:`GAMMA1`): the accepted command
    range, the amplifier's gain and per-sample decay of its lag (0: none),
    the static gain ``K`` and offset ``y0``, then ``phi`` (3 x 3, row major),
    the transition matrix of ``(y, v, s)`` over one sample, and ``gamma0``,
    ``gamma1``, the input vectors of ``y_eq,k`` and of its change over the
    sample (first-order hold; :func:`stage_discretisation`).
    ``creep_gains``, ``creep_decays`` and ``creep_ramps`` are the constants of
    :func:`creep_advance`. ``model`` is the hysteresis model's code
    (:data:`MODEL_CODES`) and ``model_constants``, ``model_table_a``,
    ``model_table_b`` its constants: Prandtl-Ishlinskii: none, the play
    thresholds and the weights; Bouc-Wen: ``(A, beta, gamma, n, z_max,
    h_max, w)`` (entries :data:`BW_A` ...), none, none; backlash sum: the
    operators' weight ``c``, their half widths, none; Preisach:
    :func:`.hysteresis.preisach.preisach_constants` (with the eddy term
    over the sample time), the quadrature nodes and weights. ``sensor_std``
    and ``sensor_resolution`` are the sensor's noise (0 when off) and
    quantisation step.
    """

    params: HystereticStageParams
    step_constants: np.ndarray
    creep_gains: np.ndarray
    creep_decays: np.ndarray
    creep_ramps: np.ndarray
    model: int
    model_constants: np.ndarray
    model_table_a: np.ndarray
    model_table_b: np.ndarray
    sensor_std: np.ndarray
    sensor_resolution: np.ndarray


def stage_discretisation(dyn: StageDynamicsParams, sensor_bandwidth_hz: float,
                         dt: float) -> tuple[tuple, tuple, tuple]:
    """Exact first-order-hold discretisation of resonance plus sensor low-pass.

    Parameters
    ----------
    dyn : StageDynamicsParams
        Resonance.
    sensor_bandwidth_hz : float
        Sensor cut-off, Hz.
    dt : float
        Sample time, s.

    Returns
    -------
    phi : tuple of 9 float
        Transition matrix of ``(y, v, s)``, row major.
    gamma0, gamma1 : tuple of 3 float
        Input vectors of ``y_eq,k`` and of its change over the sample.
    """
    wn = 2.0 * math.pi * dyn.natural_frequency_hz
    ws = 2.0 * math.pi * sensor_bandwidth_hz
    a = np.zeros((5, 5))
    a[0, 1] = 1.0
    a[1, 0], a[1, 1], a[1, 3] = -wn * wn, -2.0 * dyn.damping_ratio * wn, wn * wn
    a[2, 0], a[2, 2] = ws, -ws
    a[3, 4] = 1.0 / dt  # y_eq ramps by its change over one sample
    e = expm(a * dt)
    return (tuple(e[:3, :3].ravel().tolist()), tuple(e[:3, 3].tolist()),
            tuple(e[:3, 4].tolist()))


def creep_constants(p: CreepParams, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gains, decays ``a_i = exp(-dt / tau_i)`` and ramp factors of the creep elements.

    The ramp factor ``r_i = 1 - tau_i (1 - a_i) / dt`` is the response at the
    end of the sample to an input rising linearly by 1 over it.

    Parameters
    ----------
    p : CreepParams
        Creep elements.
    dt : float
        Sample time, s.
    """
    tau = np.asarray(p.time_constants_s, dtype=float)
    decay = np.exp(-dt / tau)
    return (np.asarray(p.gains, dtype=float), decay,
            1.0 - tau * -np.expm1(-dt / tau) / dt)


@kernel
def creep_advance(z: np.ndarray, h0: float, h1: float, gains: np.ndarray, decays: np.ndarray,
                  ramps: np.ndarray) -> float:
    """Advance the creep elements over one sample, in place; their sum after it.

    Exact for the hysteresis output moving linearly from ``h0`` to ``h1``
    over the sample: ``z_i <- a_i z_i + c_i ((1 - a_i) h0 + r_i (h1 - h0))``.

    Parameters
    ----------
    z : numpy.ndarray
        Outputs of the elements, V; advanced in place.
    h0, h1 : float
        Hysteresis output at the start and at the end of the sample, V.
    gains, decays, ramps : numpy.ndarray
        :func:`creep_constants`.
    """
    total = 0.0
    for i in range(z.shape[0]):
        z[i] = decays[i] * z[i] + gains[i] * ((1.0 - decays[i]) * h0 + ramps[i] * (h1 - h0))
        total += z[i]
    return total


@kernel
def creep_response(h: np.ndarray, z0: np.ndarray, gains: np.ndarray, decays: np.ndarray,
                   ramps: np.ndarray) -> np.ndarray:
    """Sum of the creep elements for a sequence of hysteresis outputs, from the state ``z0``.

    Entry ``k`` is the sum after the sample ending at ``h[k]`` (``h[0]``
    is the start: entry 0 is ``sum z0``); ``z0`` is not changed.
    """
    z = z0.copy()
    out = np.empty(h.shape[0])
    out[0] = plain_sum(z)
    for k in range(1, h.shape[0]):
        out[k] = creep_advance(z, h[k - 1], h[k], gains, decays, ramps)
    return out


def amplifier_output_range(p: HystereticStageParams) -> tuple[float, float]:
    """Amplifier output for the lowest and the highest accepted command, V."""
    a = p.amplifier
    return a.gain * a.command_min_v, a.gain * a.command_max_v


def major_loop_extremes(hyst: HysteresisParams, x_lo: float, x_hi: float,
                        step: float | None = None) -> tuple[float, float]:
    """Hysteresis output at the two ends of the major loop of ``[x_lo, x_hi]``.

    From the virgin state at 0 the input goes to ``x_lo``, then twice up to
    ``x_hi`` and down to ``x_lo`` and finally up to ``x_hi`` again (in moves
    of at most ``step``), so the loop has settled for every model.

    Parameters
    ----------
    hyst : HysteresisParams
        The model.
    x_lo, x_hi : float
        Input range, V.
    step : float, optional
        Largest input move per evaluation (default: 1/200 of the range).

    Returns
    -------
    h_lo, h_hi : float
        Output at ``x_lo`` (end of the last descent) and at ``x_hi`` (end), V.
    """
    step = (x_hi - x_lo) / 200.0 if step is None else step
    s = hysteresis_initial_state(hyst, 0.0)
    x = 0.0
    h_lo = 0.0
    for target in (x_lo, x_hi, x_lo, x_hi, x_lo, x_hi):
        n = max(1, math.ceil(abs(target - x) / step))
        for v in np.linspace(x, target, n + 1)[1:].tolist():
            s = hysteresis_advance(s, v, hyst)
        x = target
        if target == x_lo:
            h_lo = hysteresis_output(s, hyst)
    return h_lo, hysteresis_output(s, hyst)


def static_gain(p: HystereticStageParams) -> tuple[float, float]:
    """``K`` (m/V) and ``y0`` (m) of ``y_eq = K H + y0`` (see module docstring)."""
    st = p.stage
    if st.scaling == SCALING_GAIN:
        return st.gain_m_per_v, st.offset_m
    h_lo, h_hi = major_loop_extremes(p.hysteresis, *amplifier_output_range(p))
    if not h_hi > h_lo:
        raise ParameterError(
            f"'stage.scaling' = travel: the hysteresis model's major loop over the drive "
            f"range is flat (H = {h_lo!r} .. {h_hi!r} V); use 'stage.scaling' = gain")
    k = st.travel_m / (h_hi - h_lo)
    return k, -k * h_lo


def hysteresis_kernel_constants(p: HysteresisParams,
                                dt: float) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """The selected hysteresis model as the stage's kernels take it.

    Parameters
    ----------
    p : HysteresisParams
        Selection and parameters.
    dt : float
        Sample time, s (the Preisach model's eddy-current term).

    Returns
    -------
    model : int
        :data:`MODEL_CODES` of ``p.model``.
    constants, table_a, table_b : numpy.ndarray
        See :class:`DiscreteStage` (``model_constants``, ``model_table_a``,
        ``model_table_b``); fresh, writable float arrays.
    """
    none = np.zeros(0)
    if p.model == PRANDTL_ISHLINSKII:
        r, w = p.prandtl_ishlinskii.arrays
        return MODEL_CODES[p.model], none, np.array(r), np.array(w)
    if p.model == BOUC_WEN:
        bw = p.bouc_wen
        z_max, h_max = bw.step_bounds
        constants = (bw.a_gain, bw.beta, bw.gamma, bw.exponent, z_max, h_max, bw.z_weight)
        return MODEL_CODES[p.model], np.array(constants, dtype=float), none, none
    if p.model == PREISACH:
        nodes, weights = quadrature_rule()
        return (MODEL_CODES[p.model], preisach_constants(p.preisach, dt), np.array(nodes),
                np.array(weights))
    return (MODEL_CODES[p.model], np.array([backlash_sum_weight(p.backlash_sum)]),
            np.array(p.backlash_sum.half_widths), none)


def discretise_stage(params: HystereticStageParams) -> DiscreteStage:
    """Precompute the discretisation constants of ``params``.

    Parameters
    ----------
    params : HystereticStageParams
        Plant parameters.
    """
    dt = params.sample_time_s
    a = params.amplifier
    decay = math.exp(-2.0 * math.pi * a.bandwidth_hz * dt) if a.lag_enabled else 0.0
    k, y0 = static_gain(params)
    phi, g0, g1 = stage_discretisation(params.dynamics, params.sensor.bandwidth_hz, dt)
    gains, decays, ramps = creep_constants(params.creep, dt)
    model, constants, table_a, table_b = hysteresis_kernel_constants(params.hysteresis, dt)
    on = 1.0 if params.noise_enabled else 0.0
    step = (a.command_min_v, a.command_max_v, a.gain, decay, k, y0, *phi, *g0, *g1)
    return DiscreteStage(
        params=params, step_constants=np.array(step, dtype=float), creep_gains=gains,
        creep_decays=decays, creep_ramps=ramps, model=model, model_constants=constants,
        model_table_a=table_a, model_table_b=table_b,
        sensor_std=np.array([on * params.sensor.noise_std_m]),
        sensor_resolution=np.array([params.sensor.resolution_m]))


def stage_initial_state(p: DiscreteStage) -> np.ndarray:
    """Stage at rest: 0 V, virgin hysteresis, creep settled, displacement ``K (H + C) + y0``.

    Returns
    -------
    numpy.ndarray
        Entries :data:`AMPLIFIER_OUTPUT` ... :data:`VOLTAGE`, the creep
        elements from :data:`CREEP` on, then the hysteresis model's state
        (its float array; Bouc-Wen's ``(x, z)``).
    """
    hyst = p.params.hysteresis
    s = hysteresis_initial_state(hyst, 0.0)
    h = hysteresis_output(s, hyst)
    creep = p.creep_gains * h
    y = p.step_constants[STATIC_GAIN] * (h + plain_sum(creep)) + p.step_constants[STATIC_OFFSET]
    head = np.array([0.0, h, y, 0.0, y, 0.0])
    return np.concatenate((head, creep, np.asarray(s, dtype=float)))


@kernel
def _hysteresis_advance_of(state: np.ndarray, x: float, model: int, c: np.ndarray,
                           table_a: np.ndarray, table_b: np.ndarray) -> None:
    """Advance the selected model's state to the input ``x`` (monotone from the last), in place."""
    if model == _PREISACH:
        preisach_advance_of(state, x, c, table_a, table_b)
    elif model == _BOUC_WEN:
        state[1] = bouc_wen_z(state[0], state[1], x, c[BW_A], c[BW_BETA], c[BW_GAMMA],
                              c[BW_EXPONENT], c[BW_Z_MAX], c[BW_H_MAX])
        state[0] = x
    else:  # the plays of Prandtl-Ishlinskii or of the backlash sum
        plays_update(state, x, table_a)


@kernel
def _hysteresis_output_of(state: np.ndarray, model: int, c: np.ndarray, table_a: np.ndarray,
                          table_b: np.ndarray) -> float:
    """Output of the selected model's state, V."""
    if model == _PREISACH:
        return preisach_output_of(state, c)
    if model == _BOUC_WEN:
        return bouc_wen_output_of(state[0], state[1], c[BW_Z_WEIGHT])
    if model == _PI:
        return weighted_sum(table_b, state)
    return backlash_sum_output_of(state, c[0])


@kernel
def _stage_sample(x: np.ndarray, u: float, c: np.ndarray, gains: np.ndarray,
                  decays: np.ndarray, ramps: np.ndarray, model: int, mc: np.ndarray,
                  table_a: np.ndarray, table_b: np.ndarray) -> None:
    n_creep = gains.shape[0]
    creep = x[CREEP:CREEP + n_creep]
    hyst = x[CREEP + n_creep:]
    v = min(max(u, c[U_MIN]), c[U_MAX])
    target = c[AMP_GAIN] * v
    xa = target + (x[AMPLIFIER_OUTPUT] - target) * c[AMP_DECAY]
    _hysteresis_advance_of(hyst, xa, model, mc, table_a, table_b)
    h = _hysteresis_output_of(hyst, model, mc, table_a, table_b)
    h0 = x[HYSTERESIS_OUTPUT]
    c0 = plain_sum(creep)
    c1 = creep_advance(creep, h0, h, gains, decays, ramps)
    k, y0 = c[STATIC_GAIN], c[STATIC_OFFSET]
    eq0 = k * (h0 + c0) + y0
    d_eq = k * (h + c1 - h0 - c0)
    y, vel, s = x[POSITION], x[VELOCITY], x[SENSOR_STATE]
    f, g0, g1 = PHI, GAMMA0, GAMMA1
    x[POSITION] = c[f] * y + c[f + 1] * vel + c[f + 2] * s + c[g0] * eq0 + c[g1] * d_eq
    x[VELOCITY] = (c[f + 3] * y + c[f + 4] * vel + c[f + 5] * s + c[g0 + 1] * eq0
                   + c[g1 + 1] * d_eq)
    x[SENSOR_STATE] = (c[f + 6] * y + c[f + 7] * vel + c[f + 8] * s + c[g0 + 2] * eq0
                       + c[g1 + 2] * d_eq)
    x[AMPLIFIER_OUTPUT], x[HYSTERESIS_OUTPUT], x[VOLTAGE] = xa, h, v


def stage_step(x: np.ndarray, u: np.ndarray, p: DiscreteStage) -> None:
    """Advance the stage by one sample with the command ``u`` held (ZOH), in place.

    Parameters
    ----------
    x : numpy.ndarray
        State at ``t`` (:func:`stage_initial_state`), advanced to ``t + sample_time_s``.
    u : numpy.ndarray, shape (1,)
        Drive command over ``[t, t + sample_time_s)``, V (clamped to the
        accepted range; the simulator rejects anything outside before).
    p : DiscreteStage
        Discretised stage.
    """
    _stage_sample(x, u[0], p.step_constants, p.creep_gains, p.creep_decays, p.creep_ramps,
                  p.model, p.model_constants, p.model_table_a, p.model_table_b)


@kernel
def _stage_output(x: np.ndarray, w: np.ndarray, std: np.ndarray,
                  resolution: np.ndarray) -> np.ndarray:
    out = np.empty(1)
    out[0] = x[SENSOR_STATE]
    sensor_readings(out, w, std, resolution, out)
    return out


def stage_output(x: np.ndarray, w: np.ndarray, p: DiscreteStage) -> np.ndarray:
    """Displacement reading for the standard normal draw ``w``, m."""
    return _stage_output(x, w, p.sensor_std, p.sensor_resolution)


@kernel
def _stage_truth(x: np.ndarray, c: np.ndarray, n_creep: int) -> np.ndarray:
    creep = plain_sum(x[CREEP:CREEP + n_creep])
    out = np.empty(8)
    out[0], out[1], out[2] = x[POSITION], x[VELOCITY], x[SENSOR_STATE]
    out[3] = c[STATIC_GAIN] * (x[HYSTERESIS_OUTPUT] + creep) + c[STATIC_OFFSET]
    out[4], out[5], out[6], out[7] = x[AMPLIFIER_OUTPUT], x[HYSTERESIS_OUTPUT], creep, x[VOLTAGE]
    return out


def stage_truth(x: np.ndarray, p: DiscreteStage) -> np.ndarray:
    """True quantities in :data:`STAGE_TRUTH_CHANNELS` order."""
    return _stage_truth(x, p.step_constants, p.creep_gains.shape[0])


@kernel
def stage_measure(x: np.ndarray, w: np.ndarray, constants: tuple) -> np.ndarray:
    """Displacement reading of the state ``x`` for the standard normal draw ``w``, m.

    ``constants`` is :attr:`HystereticStageSimulator.kernel_constants`. With
    :func:`stage_truth_of` and :func:`stage_advance`, the plant kernels of the
    batch path's compiled loop (:mod:`hyst_experiments.compiled_loop`): each
    calls the kernel the simulator calls per message with the same arrays.
    """
    return _stage_output(x, w, constants[8], constants[9])


@kernel
def stage_truth_of(x: np.ndarray, constants: tuple) -> np.ndarray:
    """True quantities of the state ``x`` (``constants`` as above)."""
    return _stage_truth(x, constants[0], constants[1].shape[0])


@kernel
def stage_advance(x: np.ndarray, u: np.ndarray, constants: tuple) -> None:
    """Advance ``x`` by one sample with the command ``u`` held (``constants`` as above)."""
    _stage_sample(x, u[0], constants[0], constants[1], constants[2], constants[3],
                  constants[4], constants[5], constants[6], constants[7])


class HystereticStageSimulator(SampledPlant):
    """The emulated hysteretic stage (driver of ``plant: hysteretic_stage``).

    Parameters
    ----------
    params : HystereticStageParams
        Plant parameters.

    Attributes
    ----------
    model : DiscreteStage
        The discretised stage.
    state : numpy.ndarray
        State at sample ``k`` (:func:`stage_initial_state`).
    kernel_constants : tuple
        ``(step_constants, creep_gains, creep_decays, creep_ramps, model,
        model_constants, model_table_a, model_table_b, sensor_std,
        sensor_resolution)`` of :attr:`model`, the constants of
        :func:`stage_measure`, :func:`stage_truth_of` and :func:`stage_advance`.
    """

    def __init__(self, params: HystereticStageParams) -> None:
        self.model = m = discretise_stage(params)
        a = params.amplifier
        super().__init__(params, STAGE_SENSOR_CHANNELS, STAGE_COMMAND_CHANNELS,
                         STAGE_TRUTH_CHANNELS, max(abs(a.command_min_v), abs(a.command_max_v)))
        self.state = stage_initial_state(m)
        self.kernel_constants = (m.step_constants, m.creep_gains, m.creep_decays,
                                 m.creep_ramps, m.model, m.model_constants, m.model_table_a,
                                 m.model_table_b, m.sensor_std, m.sensor_resolution)

    @property
    def command_range(self) -> tuple[float, float]:
        """The accepted ``[command_min_v, command_max_v]``, V."""
        a = self.params.amplifier
        return float(a.command_min_v), float(a.command_max_v)

    def _checked(self, u: object) -> tuple[np.ndarray | None, str]:
        """The base checks, then the asymmetric range ``[command_min_v, command_max_v]``."""
        command, reason = super()._checked(u)
        if command is None:
            return command, reason
        a = self.params.amplifier
        value = float(command[0])
        if not a.command_min_v <= value <= a.command_max_v:
            return None, (f"command {self.command_channels[0]} = {value!r} V is outside the "
                          f"accepted range [{a.command_min_v:g}, {a.command_max_v:g}] V")
        return command, ""

    def _output(self, w: np.ndarray) -> np.ndarray:
        return stage_output(self.state, w, self.model)

    def _truth(self) -> np.ndarray:
        return stage_truth(self.state, self.model)

    def _integrate(self, t: float, u: np.ndarray) -> None:
        stage_step(self.state, u, self.model)


__all__ = [
    "STAGE_SENSOR_CHANNELS", "STAGE_COMMAND_CHANNELS", "STAGE_TRUTH_CHANNELS",
    "SCALING_TRAVEL", "SCALING_GAIN", "MAX_CREEP_ELEMENTS", "PiezoPreisachParams",
    "StageHysteresisParams", "CreepParams", "creep_constants", "creep_advance",
    "creep_response", "StageAmplifierParams", "StageScaleParams",
    "StageDynamicsParams", "DisplacementSensorParams", "HystereticStageParams",
    "AMPLIFIER_OUTPUT", "HYSTERESIS_OUTPUT", "POSITION", "VELOCITY", "SENSOR_STATE", "VOLTAGE",
    "CREEP", "MODEL_CODES", "DiscreteStage", "stage_discretisation", "amplifier_output_range",
    "major_loop_extremes", "static_gain", "hysteresis_kernel_constants", "discretise_stage",
    "stage_initial_state", "stage_step", "stage_output", "stage_truth", "stage_measure",
    "stage_truth_of", "stage_advance", "HystereticStageSimulator",
]
