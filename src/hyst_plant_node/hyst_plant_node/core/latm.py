"""The limited-angle torque motor (LATM) bench of the ja_nn paper (NOTES section 3).

Signal chain of one sample (the command ``u`` held over ``[t_k, t_{k+1})``)::

    u [V] -> current amplifier -> i_a [A] -> backlash (dispersion) -> i_m [A]
          -> core hysteresis -> theta_eq [rad] -> rotor -> theta [rad] -> encoder

Amplifier
    :mod:`.amplifier`'s first-order current loop (exact for the held
    command), here 10 kHz, 0.05 A/V (10 V gives the maximum current of
    0.5 A), 0.6 A clamp. The current clamp sensor measures ``i_a``, the
    amplifier output: the emulated backlash belongs to the "dispersed
    motor", so a loop plotted against the measured current widens with the
    dispersion as in the paper's figure 2.
Backlash
    :func:`.backlash.play` of width ``backlash.width_a`` (0-50 mA), applied
    to the sample's end current; exact, because ``i_a`` is monotone within
    a sample (a first-order lag towards a held target).
Core hysteresis (``hysteresis.model``)
    ``preisach`` (the default truth, NOTES section 7): the moving Preisach
    model of :mod:`.hysteresis.preisach` with input ``i_m`` (A) and output
    ``theta_eq = saturation_output P + reversible_gain tanh(i_m /
    reversible_field)`` (rad), advanced exactly from ``i_m,k`` to
    ``i_m,k+1`` (one monotone move per sample). No compensator on the bench
    is built from it. Its defaults are calibrated to the JA truth's
    characterisation loops (heights and widths at the stepped amplitudes
    over 0-50 mA of dispersion) by ``hyst_calibrate_truth``, which prints
    the fit and the check (54 of the 55 loops within 10 %); see
    :class:`LatmPreisachParams`.

    ``ja`` (the control case, where the JA-inverse compensator meets its own
    model class): :mod:`.hysteresis.jiles_atherton` with ``H = ki i_m``
    integrated in field steps of at most ``ja.max_field_step`` from ``H_k``
    to ``H_{k+1}`` (one monotone move per sample), giving the magnetic equilibrium angle
    ``theta_eq = mu0 (H + M) + offset``. The defaults (the bench's truth
    before issue 17, the Preisach calibration's target):
    Ms = 1.2e6 A/m, a = 1000 A/m, k = 550 A/m, c = 0.25, alpha = 2e-5,
    ki = 1.5e4 /m, mu0 = 3.4e-7 rad m/A, offset 0: a loop of about +-20 deg
    at the maximum current of 0.5 A, close to saturation there (M about
    0.86 Ms), a coercive current of about 26 mA, and visible minor loops
    at smaller amplitudes.
Rotor
    ``theta_eq`` is where the coil torque balances the restoring torque of
    the permanent-magnet bridge; the rotor (inertia ``J`` on that magnetic
    spring ``K``, viscous and eddy-current damping ``b``) follows it as a
    second-order low-pass::

        J theta'' + b theta' + K (theta - theta_eq) = 0
        theta'' = wn^2 (theta_eq - theta) - 2 zeta wn theta'

    parameterised by ``wn = 2 pi f_n`` and ``zeta`` (the only combinations
    the motion depends on). Why: the shaft cannot jump with the magnetic
    state, and a rotor with inertia is what makes the plant rate dependent
    at all; the paper reports it rate independent below 10 Hz, which needs
    a rotor much faster than 10 Hz. A small, galvanometer-like LATM rotor
    (``J`` about 1e-7 kg m^2 on a bridge stiffness of about 16 N m/rad) has
    ``f_n`` near 2 kHz; ``zeta`` 0.7 (eddy currents, bearings) settles it
    without ringing. Defaults ``f_n = 2000`` Hz, ``zeta = 0.7``: the
    low-frequency lag is ``2 zeta / wn`` = 0.11 ms, so at 7.5 Hz and the full
    0.5 A the loop differs from the 0.5 Hz loop by less than 0.5 deg at equal
    current even where it is steepest (a current shift of about 2.6 mA,
    against a loop width of about 55 mA; a test checks it). The rotor is
    integrated exactly for ``theta_eq`` varying linearly over the sample
    (first-order hold between the sample's two JA outputs), so the mechanics
    do not depend on the
    sample time either.
Encoder
    Incremental, ``counts_per_rev`` = 6000 (0.06 deg = 1.047e-3 rad),
    zero at ``theta = 0``: the reading is ``theta`` rounded to the nearest
    count, no noise.
Current clamp
    ``i_a`` plus white noise (0.2 mA rms) rounded to 0.05 mA; its bandwidth
    is far above the LATM's, as in the paper, so no filter.

Sampling 0.1 ms (the paper's real-time machine), a computation delay of
one sample, as for the reluctance bench.

Channels
--------
Sensors: ``encoder_angle`` [rad], ``current_clamp`` [A]. Command:
``amp_voltage`` [V]. Truth at sample ``k`` (SI units):

``true_angle``, ``true_velocity``
    Shaft angle (rad) and angular velocity (rad/s).
``equilibrium_angle``
    JA output ``theta_eq``, rad.
``amplifier_current``
    Amplifier output ``i_a`` (what the clamp measures), A.
``motor_current``
    Current after the backlash ``i_m``, A.
``field_h``, ``magnetisation_m``
    JA field ``H`` and magnetisation ``M``, A/m (``hysteresis.model: ja``).
``preisach_input``, ``preisach_state``
    Effective Preisach input ``v`` (A; ``i_m`` in the classical model) and
    the hysteretic state ``P`` in ``[-1, 1]`` (``hysteresis.model:
    preisach``, in place of the two JA channels).
``amp_applied_voltage``
    Voltage held over ``[t_{k-1}, t_k)`` (after the delay, the safe state
    and the clamp), V; 0 at k = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from hyst_common.jit import kernel
from hyst_common.params import group, param, parameter_set
from hyst_common.topics import AMP_VOLTAGE, CURRENT_CLAMP, ENCODER_ANGLE

from .amplifier import AmplifierParams, amplifier_decay
from .backlash import BacklashParams, play
from .hysteresis.jiles_atherton import (C_KI, C_MU0, C_OFFSET, JilesAthertonParams,
                                        ja_advance_of, ja_constants)
from .hysteresis.preisach import (LORENTZIAN, S_P, S_V, STATE_SIZE, PreisachParams,
                                  preisach_advance_of, preisach_constants, preisach_output_of,
                                  preisach_preset, quadrature_rule)
from .plant import check_run_timing
from .sensors import sensor_readings
from .simulator import SampledPlant

LATM_SENSOR_CHANNELS = (ENCODER_ANGLE, CURRENT_CLAMP)
LATM_COMMAND_CHANNELS = (AMP_VOLTAGE,)
LATM_TRUTH_CHANNELS = (
    "true_angle", "true_velocity", "equilibrium_angle", "amplifier_current", "motor_current",
    "field_h", "magnetisation_m", "amp_applied_voltage",
)
#: Truth channels under the Preisach core (its input and state in place of H and M).
LATM_PREISACH_TRUTH_CHANNELS = (
    "true_angle", "true_velocity", "equilibrium_angle", "amplifier_current", "motor_current",
    "preisach_input", "preisach_state", "amp_applied_voltage",
)
#: ``hysteresis.model`` choices.
PREISACH, JILES_ATHERTON = "preisach", "ja"
LATM_HYSTERESIS_MODELS = (PREISACH, JILES_ATHERTON)


@parameter_set
class LatmAmplifierParams(AmplifierParams):
    """The LATM's current amplifier: :class:`.amplifier.AmplifierParams` with its defaults."""

    bandwidth_hz: float = param(1e4, "cut-off of the amplifier current loop", "Hz", 1.0, 1e6)
    transconductance_a_per_v: float = param(0.05, "gain from command voltage to current",
                                            "A/V", 1e-4, 10.0)
    current_limit_a: float = param(0.6, "amplifier current clamp", "A", 1e-3, 100.0)


@parameter_set
class RotorParams:
    """Rotor on the magnetic spring of the permanent-magnet bridge (second order).

    Attributes
    ----------
    natural_frequency_hz : float
        ``f_n = sqrt(K/J) / (2 pi)``, Hz.
    damping_ratio : float
        ``zeta = b / (2 sqrt(K J))``.
    """

    natural_frequency_hz: float = param(2000.0, "natural frequency of the rotor on the "
                                        "magnetic spring", "Hz", 1.0, 1e5)
    damping_ratio: float = param(0.7, "damping ratio of the rotor", "", 0.01, 10.0)


@parameter_set
class LatmEncoderParams:
    """Incremental shaft encoder."""

    counts_per_rev: int = param(6000, "encoder counts per revolution", "1/rev", 1, 10**9)


@parameter_set
class CurrentClampParams:
    """Current clamp on the motor lead (amplifier output)."""

    noise_std_a: float = param(2e-4, "additive noise, rms", "A", 0.0, 0.1)
    resolution_a: float = param(5e-5, "quantisation step (0: none)", "A", 0.0, 0.1)


@parameter_set
class LatmSensorParams:
    """The LATM bench's sensors."""

    encoder: LatmEncoderParams = group(LatmEncoderParams)
    current_clamp: CurrentClampParams = group(CurrentClampParams)


@preisach_preset(input_unit="A", output_unit="rad", saturation_output=0.4093,
                 coercive_median=0.02627, coercive_log_sigma=0.7016,
                 interaction_density=LORENTZIAN, interaction_sigma=0.1496,
                 reversible_gain=0.01365, reversible_field=0.02138, mean_field=0.03948,
                 eddy_coefficient=0.0,
                 limits={"saturation_output": (0.0, 10.0), "coercive_median": (1e-6, 10.0),
                         "interaction_sigma": (1e-6, 10.0), "reversible_gain": (0.0, 10.0),
                         "reversible_field": (1e-6, 100.0), "mean_field": (-10.0, 10.0),
                         "eddy_coefficient": (0.0, 1.0)})
class LatmPreisachParams(PreisachParams):
    """The LATM's Preisach core: input the motor current (A), output ``theta_eq`` (rad).

    Defaults: the calibration ``hyst_calibrate_truth`` printed against the
    JA truth's characterisation loops (``docs/models/latm_preisach.md``
    holds its output and the check over the 11 dispersions); rate
    independent (no eddy term: the rotor is the plant's only dynamics, as
    with the JA truth). The moving model (mean field) with a Lorentzian
    interaction density, fitted at the loops the characterisation measures
    (the core amplitudes the backlash leaves, the widths with the backlash),
    each error over what the 10 % leave after one encoder count. The ranges
    are the LATM's own (amperes and radians of this motor).
    """


@parameter_set
class LatmHysteresisParams:
    """The LATM's core hysteresis (group ``hysteresis``).

    Attributes
    ----------
    model : str
        ``preisach`` (default truth) or ``ja`` (the control case).
    preisach, ja
        Parameters of each model (only the selected one is used).
    """

    model: str = param(PREISACH, "core hysteresis: Preisach (default truth) or "
                       "Jiles-Atherton (control case)", choices=LATM_HYSTERESIS_MODELS)
    preisach: LatmPreisachParams = group(LatmPreisachParams)
    ja: JilesAthertonParams = group(JilesAthertonParams)


@parameter_set
class LatmPlantParams:
    """Parameters of the plant node for ``plant: latm``.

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
    amplifier, backlash, hysteresis, rotor, sensors
        Parameter groups.
    """

    sample_time_s: float = param(1e-4, "sample time (whole number of ns)", "s", 1e-6, 1e-2,
                                 read_only=True)
    delay_samples: int = param(1, "computation delay of the command", "samples", 0, 10)
    duration_s: float = param(25.0, "run length", "s", 1e-3, 3600.0)
    seed: int = param(0, "seed of the sensor noise generator", "", 0, 2**32 - 1)
    noise_enabled: bool = param(True, "sensor noise on (quantisation always applies)")
    amplifier: LatmAmplifierParams = group(LatmAmplifierParams)
    backlash: BacklashParams = group(BacklashParams)
    hysteresis: LatmHysteresisParams = group(LatmHysteresisParams)
    rotor: RotorParams = group(RotorParams)
    sensors: LatmSensorParams = group(LatmSensorParams)

    def validate(self) -> None:
        """Cross-parameter rules (after every range check)."""
        check_run_timing(self, "[1e-06, 0.01] s")


#: Entries of the LATM state array (SI units): amplifier output ``i_a`` (A), backlash
#: output ``i_m`` (A), JA field and magnetisation (A/m; the Preisach core's effective
#: input, A, and state ``P``), shaft angle (rad) and velocity (rad/s), the voltage held
#: over the last interval (V); the Preisach core's state follows from :data:`CORE`.
CURRENT, MOTOR_CURRENT, FIELD_H, MAGNETISATION_M, ANGLE, VELOCITY, VOLTAGE, CORE = range(8)

#: Entries of :attr:`DiscreteLatm.step_constants`.
(U_MAX, GAIN, DECAY, I_MAX, HALF_WIDTH, PHI00, PHI01, PHI10, PHI11, GAMMA0_0, GAMMA0_1,
 GAMMA1_0, GAMMA1_1) = range(13)


@dataclass(frozen=True, eq=False)
class DiscreteLatm:
    """Constants of the discretised LATM bench, computed once by :func:`discretise_latm`.

    ``step_constants`` holds the numbers :func:`latm_step` reads, one float
    array (entries :data:`U_MAX` ... :data:`GAMMA1_1`):
    ``(u_max, g, decay, i_max, w/2, phi00, phi01, phi10,
    phi11, gamma0_0, gamma0_1, gamma1_0, gamma1_1)``: the amplifier's
    voltage limit, gain, per-sample decay and current clamp, the backlash
    half-width, and the rotor's transition matrix
    ``phi`` and input vectors ``gamma0``, ``gamma1`` of the first-order hold
    ``x+ = phi x + gamma0 theta_eq,k + gamma1 (theta_eq,k+1 - theta_eq,k)``
    (:func:`rotor_discretisation`). ``sensor_std`` and
    ``sensor_resolution`` are the sensors' noise (0 when off) and
    quantisation steps in channel order. ``preisach`` tells the core;
    ``core_constants`` are its constants (:func:`.hysteresis.jiles_atherton.ja_constants`
    or :func:`.hysteresis.preisach.preisach_constants`), ``nodes`` and
    ``weights`` the Preisach quadrature rule.
    """

    params: LatmPlantParams
    preisach: bool
    sensor_std: np.ndarray
    sensor_resolution: np.ndarray
    step_constants: np.ndarray
    core_constants: np.ndarray
    nodes: np.ndarray
    weights: np.ndarray


def rotor_discretisation(p: RotorParams, dt: float) -> tuple[tuple, tuple, tuple]:
    """Exact first-order-hold discretisation of the rotor over ``dt``.

    Parameters
    ----------
    p : RotorParams
        Rotor parameters.
    dt : float
        Sample time, s.

    Returns
    -------
    phi : tuple of 4 float
        Transition matrix, row major.
    gamma0, gamma1 : tuple of 2 float
        Input vectors of ``theta_eq,k`` and of its change over the sample.
    """
    wn = 2.0 * math.pi * p.natural_frequency_hz
    a = np.zeros((4, 4))
    a[0, 1] = 1.0
    a[1, 0], a[1, 1], a[1, 2] = -wn * wn, -2.0 * p.damping_ratio * wn, wn * wn
    a[2, 3] = 1.0 / dt  # the input ramps by its change over one sample
    e = expm(a * dt)
    return (tuple(e[:2, :2].ravel().tolist()), tuple(e[:2, 2].tolist()),
            tuple(e[:2, 3].tolist()))


def discretise_latm(params: LatmPlantParams) -> DiscreteLatm:
    """Precompute the discretisation constants of ``params``.

    Parameters
    ----------
    params : LatmPlantParams
        Plant parameters.
    """
    dt = params.sample_time_s
    s = params.sensors
    on = 1.0 if params.noise_enabled else 0.0
    phi, gamma0, gamma1 = rotor_discretisation(params.rotor, dt)
    std = (0.0, on * s.current_clamp.noise_std_a)
    resolution = (2.0 * math.pi / s.encoder.counts_per_rev, s.current_clamp.resolution_a)
    amp, hyst = params.amplifier, params.hysteresis
    constants = (amp.voltage_limit_v, amp.transconductance_a_per_v, amplifier_decay(amp, dt),
                 amp.current_limit_a, 0.5 * params.backlash.width_a, *phi, *gamma0, *gamma1)
    preisach = hyst.model == PREISACH
    core = preisach_constants(hyst.preisach, dt) if preisach else ja_constants(hyst.ja)
    nodes, weights = quadrature_rule()
    return DiscreteLatm(params=params, preisach=preisach, sensor_std=np.array(std, dtype=float),
                        sensor_resolution=np.array(resolution, dtype=float),
                        step_constants=np.array(constants, dtype=float),
                        core_constants=core, nodes=nodes, weights=weights)


def latm_initial_state(p: DiscreteLatm) -> np.ndarray:
    """Bench at rest: no current, demagnetised core, shaft at ``theta_eq(0)``.

    Shape ``(7,)`` with the JA core, ``(7 + STATE_SIZE,)`` with the Preisach
    core (its state from :data:`CORE` on).
    """
    if p.preisach:
        return np.zeros(CORE + STATE_SIZE)
    x = np.zeros(CORE)
    x[ANGLE] = p.params.hysteresis.ja.offset
    return x


@kernel
def _equilibrium_angle(x: np.ndarray, ja: np.ndarray) -> float:
    """JA output ``theta_eq = mu0 (H + M) + offset`` of a state, rad."""
    return ja[C_MU0] * (x[FIELD_H] + x[MAGNETISATION_M]) + ja[C_OFFSET]


@kernel
def _equilibrium_angle_of(x: np.ndarray, preisach: bool, core: np.ndarray) -> float:
    """``theta_eq`` of a state under either core, rad."""
    if preisach:
        return preisach_output_of(x[CORE:], core)
    return _equilibrium_angle(x, core)


@kernel
def _motor_current(x: np.ndarray, v: float, c: np.ndarray) -> float:
    """Amplifier and backlash over one sample: stores ``i_a`` and the voltage; returns ``i_m``."""
    v = min(max(v, -c[U_MAX]), c[U_MAX])
    target = c[GAIN] * v  # exact first-order lag (see .amplifier)
    current = min(max(target + (x[CURRENT] - target) * c[DECAY], -c[I_MAX]), c[I_MAX])
    motor = play(x[MOTOR_CURRENT], current, c[HALF_WIDTH])
    x[CURRENT], x[VOLTAGE] = current, v
    return motor


@kernel
def _latm_sample(x: np.ndarray, v: float, c: np.ndarray, preisach: bool, core: np.ndarray,
                 nodes: np.ndarray, weights: np.ndarray) -> None:
    motor = _motor_current(x, v, c)
    eq0 = _equilibrium_angle_of(x, preisach, core)
    if preisach:
        preisach_advance_of(x[CORE:], motor, core, nodes, weights)
        x[FIELD_H], x[MAGNETISATION_M] = x[CORE + S_V], x[CORE + S_P]
    else:
        h = core[C_KI] * motor
        x[MAGNETISATION_M] = ja_advance_of(x[FIELD_H], x[MAGNETISATION_M], h, core)
        x[FIELD_H] = h
    x[MOTOR_CURRENT] = motor
    d_eq = _equilibrium_angle_of(x, preisach, core) - eq0
    angle0, velocity0 = x[ANGLE], x[VELOCITY]
    x[ANGLE] = c[PHI00] * angle0 + c[PHI01] * velocity0 + c[GAMMA0_0] * eq0 + c[GAMMA1_0] * d_eq
    x[VELOCITY] = (c[PHI10] * angle0 + c[PHI11] * velocity0 + c[GAMMA0_1] * eq0
                   + c[GAMMA1_1] * d_eq)


def latm_step(x: np.ndarray, u: np.ndarray, p: DiscreteLatm) -> None:
    """Advance the LATM bench by one sample with the command ``u`` held (ZOH), in place.

    Parameters
    ----------
    x : numpy.ndarray, shape (7,)
        State at ``t`` (entries :data:`CURRENT` ... :data:`VOLTAGE`), advanced
        to ``t + sample_time_s``.
    u : numpy.ndarray, shape (1,)
        Amplifier command over ``[t, t + sample_time_s)``, V (clamped to the
        voltage limit).
    p : DiscreteLatm
        Discretised bench.
    """
    _latm_sample(x, u[0], p.step_constants, p.preisach, p.core_constants, p.nodes, p.weights)


@kernel
def _latm_output(x: np.ndarray, w: np.ndarray, std: np.ndarray,
                 resolution: np.ndarray) -> np.ndarray:
    out = np.empty(2)
    out[0], out[1] = x[ANGLE], x[CURRENT]
    sensor_readings(out, w, std, resolution, out)
    return out


def latm_output(x: np.ndarray, w: np.ndarray, p: DiscreteLatm) -> np.ndarray:
    """Sensor readings (encoder angle, clamp current) for standard normal draws ``w``."""
    return _latm_output(x, w, p.sensor_std, p.sensor_resolution)


@kernel
def _latm_truth(x: np.ndarray, preisach: bool, core: np.ndarray) -> np.ndarray:
    out = np.empty(8)
    out[0], out[1], out[2] = x[ANGLE], x[VELOCITY], _equilibrium_angle_of(x, preisach, core)
    out[3], out[4], out[5] = x[CURRENT], x[MOTOR_CURRENT], x[FIELD_H]
    out[6], out[7] = x[MAGNETISATION_M], x[VOLTAGE]
    return out


def latm_truth(x: np.ndarray, p: DiscreteLatm) -> np.ndarray:
    """True quantities in the simulator's truth-channel order.

    :data:`LATM_TRUTH_CHANNELS` (JA core) or :data:`LATM_PREISACH_TRUTH_CHANNELS`.
    """
    return _latm_truth(x, p.preisach, p.core_constants)


@kernel
def latm_measure(x: np.ndarray, w: np.ndarray, constants: tuple) -> np.ndarray:
    """Sensor readings of the state ``x`` for the standard normal draws ``w``.

    ``constants`` is :attr:`LatmSimulator.kernel_constants`. With
    :func:`latm_truth_of` and :func:`latm_advance`, the plant kernels of the
    batch path's compiled loop (:mod:`hyst_experiments.compiled_loop`): each
    calls the kernel the simulator calls per message with the same arrays.
    """
    return _latm_output(x, w, constants[0], constants[1])


@kernel
def latm_truth_of(x: np.ndarray, constants: tuple) -> np.ndarray:
    """True quantities of the state ``x`` (``constants``: :attr:`LatmSimulator.kernel_constants`)."""
    return _latm_truth(x, constants[3], constants[4])


@kernel
def latm_advance(x: np.ndarray, u: np.ndarray, constants: tuple) -> None:
    """Advance ``x`` by one sample with the command ``u`` held (``constants`` as above)."""
    _latm_sample(x, u[0], constants[2], constants[3], constants[4], constants[5], constants[6])


class LatmSimulator(SampledPlant):
    """The emulated LATM bench (driver of ``plant: latm``).

    Parameters
    ----------
    params : LatmPlantParams
        Plant parameters.

    Attributes
    ----------
    model : DiscreteLatm
        The discretised bench.
    state : numpy.ndarray, shape (7,)
        State at sample ``k`` (entries :data:`CURRENT` ... :data:`VOLTAGE`).
    kernel_constants : tuple
        ``(sensor_std, sensor_resolution, step_constants, preisach,
        core_constants, nodes, weights)`` of :attr:`model`, the constants of
        :func:`latm_measure`, :func:`latm_truth_of` and :func:`latm_advance`.
    """

    def __init__(self, params: LatmPlantParams) -> None:
        self.model = m = discretise_latm(params)
        truth = LATM_PREISACH_TRUTH_CHANNELS if m.preisach else LATM_TRUTH_CHANNELS
        super().__init__(params, LATM_SENSOR_CHANNELS, LATM_COMMAND_CHANNELS, truth,
                         params.amplifier.voltage_limit_v)
        self.state = latm_initial_state(m)
        self.kernel_constants = (m.sensor_std, m.sensor_resolution, m.step_constants,
                                 m.preisach, m.core_constants, m.nodes, m.weights)

    # Per message, the kernels under latm_measure, latm_truth_of and latm_advance are
    # called with their arguments one by one (unboxing the constants' tuple per call
    # costs more than the call).
    def _output(self, w: np.ndarray) -> np.ndarray:
        return latm_output(self.state, w, self.model)

    def _truth(self) -> np.ndarray:
        return latm_truth(self.state, self.model)

    def _integrate(self, t: float, u: np.ndarray) -> None:
        latm_step(self.state, u, self.model)


__all__ = [
    "LATM_SENSOR_CHANNELS", "LATM_COMMAND_CHANNELS", "LATM_TRUTH_CHANNELS",
    "LATM_PREISACH_TRUTH_CHANNELS", "PREISACH", "JILES_ATHERTON", "LATM_HYSTERESIS_MODELS",
    "LatmPreisachParams", "LatmHysteresisParams", "LatmAmplifierParams", "RotorParams",
    "LatmEncoderParams", "CurrentClampParams",
    "LatmSensorParams", "LatmPlantParams", "DiscreteLatm", "rotor_discretisation",
    "CURRENT", "MOTOR_CURRENT", "FIELD_H", "MAGNETISATION_M", "ANGLE", "VELOCITY", "VOLTAGE",
    "CORE",
    "discretise_latm", "latm_initial_state", "latm_step",
    "latm_output", "latm_truth", "latm_measure", "latm_truth_of", "latm_advance",
    "LatmSimulator",
]
