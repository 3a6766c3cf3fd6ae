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
    rounded to ``resolution_m`` (:func:`.sensors.sensor_reading`).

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
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, group, param, parameter_set
from hyst_common.topics import DISPLACEMENT, DRIVE_VOLTAGE

from .hysteresis import (HYSTERESIS_MODELS, PREISACH, HysteresisParams, HysteresisState,
                         PreisachParams, hysteresis_advance, hysteresis_initial_state,
                         hysteresis_output)
from .hysteresis.preisach import preisach_preset
from .plant import check_run_timing
from .sensors import sensor_reading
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


class StageState(NamedTuple):
    """State of the stage at a sample instant.

    Attributes
    ----------
    x : float
        Amplifier output (hysteresis input), V.
    hyst : HysteresisState
        State of the hysteresis model (never modified in place).
    h : float
        Hysteresis output, V.
    creep : numpy.ndarray
        Outputs of the creep elements, V (a new array per sample).
    y, v : float
        Displacement (m) and velocity (m/s).
    s : float
        Sensor low-pass state, m.
    voltage : float
        Command held over the last interval, V.
    """

    x: float
    hyst: HysteresisState
    h: float
    creep: np.ndarray
    y: float
    v: float
    s: float
    voltage: float


@dataclass(frozen=True, eq=False)
class DiscreteStage:
    """Constants of the discretised stage (:func:`discretise_stage`).

    ``phi`` (3 x 3, row major) is the transition matrix of ``(y, v, s)`` over
    one sample, ``gamma0``/``gamma1`` the input vectors of ``y_eq,k`` and of
    its change over the sample (first-order hold); ``creep_gains``,
    ``creep_decays`` and ``creep_ramps`` the constants of :func:`creep_advance`.
    """

    params: HystereticStageParams
    decay: float
    creep_gains: np.ndarray
    creep_decays: np.ndarray
    creep_ramps: np.ndarray
    gain_m_per_v: float
    offset_m: float
    phi: tuple
    gamma0: tuple
    gamma1: tuple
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
    out[0] = z.sum()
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
    on = 1.0 if params.noise_enabled else 0.0
    return DiscreteStage(
        params=params, decay=decay, creep_gains=gains, creep_decays=decays,
        creep_ramps=ramps, gain_m_per_v=k, offset_m=y0, phi=phi, gamma0=g0,
        gamma1=g1, sensor_std=np.array([on * params.sensor.noise_std_m]),
        sensor_resolution=np.array([params.sensor.resolution_m]))


def stage_initial_state(p: DiscreteStage) -> StageState:
    """Stage at rest: 0 V, virgin hysteresis, creep settled, displacement ``K (H + C) + y0``."""
    hyst = p.params.hysteresis
    s = hysteresis_initial_state(hyst, 0.0)
    h = hysteresis_output(s, hyst)
    creep = p.creep_gains * h
    y = p.gain_m_per_v * (h + float(creep.sum())) + p.offset_m
    return StageState(0.0, s, h, creep, y, 0.0, y, 0.0)


def stage_step(t: float, x: StageState, u: np.ndarray, p: DiscreteStage) -> StageState:
    """Advance the stage by one sample with the command ``u`` held (ZOH).

    Parameters
    ----------
    t : float
        Time of the sample, s (time invariant; kept for the ``f(t, x, u)`` form).
    x : StageState
        State at ``t``.
    u : numpy.ndarray, shape (1,)
        Drive command over ``[t, t + sample_time_s)``, V (clamped to the
        accepted range; the simulator rejects anything outside before).
    p : DiscreteStage
        Discretised stage.

    Returns
    -------
    StageState
        State at ``t + sample_time_s``.
    """
    pa = p.params
    amp = pa.amplifier
    v = min(max(float(u[0]), amp.command_min_v), amp.command_max_v)
    target = amp.gain * v
    xa = target + (x.x - target) * p.decay
    hyst = hysteresis_advance(x.hyst, xa, pa.hysteresis, pa.sample_time_s)
    h = hysteresis_output(hyst, pa.hysteresis)
    creep = x.creep.copy()
    c1 = creep_advance(creep, x.h, h, p.creep_gains, p.creep_decays, p.creep_ramps)
    c0 = float(x.creep.sum())
    k, y0 = p.gain_m_per_v, p.offset_m
    eq0 = k * (x.h + c0) + y0
    d_eq = k * (h + c1 - x.h - c0)
    f, g0, g1 = p.phi, p.gamma0, p.gamma1
    y = f[0] * x.y + f[1] * x.v + f[2] * x.s + g0[0] * eq0 + g1[0] * d_eq
    vel = f[3] * x.y + f[4] * x.v + f[5] * x.s + g0[1] * eq0 + g1[1] * d_eq
    s = f[6] * x.y + f[7] * x.v + f[8] * x.s + g0[2] * eq0 + g1[2] * d_eq
    return StageState(xa, hyst, h, creep, y, vel, s, v)


def stage_output(x: StageState, w: np.ndarray, p: DiscreteStage) -> np.ndarray:
    """Displacement reading for the standard normal draw ``w``, m."""
    return sensor_reading(np.array((x.s,)), w, p.sensor_std, p.sensor_resolution)


def stage_truth(x: StageState, p: DiscreteStage) -> np.ndarray:
    """True quantities in :data:`STAGE_TRUTH_CHANNELS` order."""
    c = float(x.creep.sum())
    return np.array((x.y, x.v, x.s, p.gain_m_per_v * (x.h + c) + p.offset_m, x.x, x.h, c,
                     x.voltage))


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
    state : StageState
        State at sample ``k``.
    """

    def __init__(self, params: HystereticStageParams) -> None:
        self.model = discretise_stage(params)
        a = params.amplifier
        super().__init__(params, STAGE_SENSOR_CHANNELS, STAGE_COMMAND_CHANNELS,
                         STAGE_TRUTH_CHANNELS, max(abs(a.command_min_v), abs(a.command_max_v)))
        self.state = stage_initial_state(self.model)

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
        self.state = stage_step(t, self.state, u, self.model)


__all__ = [
    "STAGE_SENSOR_CHANNELS", "STAGE_COMMAND_CHANNELS", "STAGE_TRUTH_CHANNELS",
    "SCALING_TRAVEL", "SCALING_GAIN", "MAX_CREEP_ELEMENTS", "PiezoPreisachParams",
    "StageHysteresisParams", "CreepParams", "creep_constants", "creep_advance",
    "creep_response", "StageAmplifierParams", "StageScaleParams",
    "StageDynamicsParams", "DisplacementSensorParams", "HystereticStageParams", "StageState",
    "DiscreteStage", "stage_discretisation", "amplifier_output_range", "major_loop_extremes",
    "static_gain", "discretise_stage", "stage_initial_state", "stage_step", "stage_output",
    "stage_truth", "HystereticStageSimulator",
]
