"""LATM angle loop: PI with anti-windup plus an inverse-hysteresis feedforward (ja_nn fig. 3).

Per sample, with the reference ``theta_r`` (:func:`latm_reference`) and the
encoder reading ``theta``::

    e     = theta_r - theta                            [rad]
    i_ff  = H^-1(theta_r)                              [A]   feedforward: none | ja | nn
    i_pi  = kp_factor kp e + I                         [A]
    u     = sat((i_ff + i_pi) / g_hat, +-u_max)        [V]

Integral: backward Euler, ``I += ki dt e``. Anti-windup: **conditional
integration (clamping)**: when the command is saturated and the error has
the sign that drives it further into saturation, this sample's integral
increment is discarded, so the integrator never winds up beyond what the
amplifier can deliver.

Gains and units. The PI acts on the angle error in rad and outputs a current
demand in A (turned into the amplifier voltage by ``g_hat``), so ``kp`` is
in A/rad and ``ki`` in A/(rad s). The paper gives ``Kp = 20``, ``Ki =
3500`` without units; its ratio ``Ki/Kp = 175 /s`` (a PI zero at 28 Hz)
holds in any consistent units. Read as **mV of command voltage per degree
of error** they become, on this bench's 0.05 A/V amplifier,
``kp = 20e-3 V/deg * 0.05 A/V * 180/pi = 0.0573 A/rad`` and ``ki = 10.03
A/(rad s)``: a loop gain ``kp * dtheta/di`` of 0.06-0.15 (the hysteresis
slope is 1-2.5 rad/A) and an integral crossover near 2-5 Hz, which is
stable with the one-sample delay and leaves the tracking at the paper's
higher frequencies to the feedforward, as the paper's results show. The
other readings are not usable here: mA per degree (1.15 A/rad) and V per
rad (1 A/rad) put the loop gain above 1 on the steep part of the loop,
where with the one-sample delay the steps end in a limit cycle near the
sampling rate (``hyst_tune_latm`` marks them unstable; it also gives the
ITAE optimum of this bench, see ``docs/results/latm.md``).

References: a sine whose amplitude steps through ``amplitudes_rad``
(``periods_per_amplitude`` whole periods each), or ``step_levels_rad``
each held ``hold_s`` (the paper's twenty steps of 5 s).
"""

from __future__ import annotations

import math

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, group, param, parameter_set
from hyst_common.topics import AMP_VOLTAGE, CURRENT_CLAMP, ENCODER_ANGLE

from .ja_inverse import JaInverse, ja_inverse_step_of, load_ja_model
from .nn_inverse import NN_STATE_SIZE, NnInverse, load_nn_model, nn_inverse_step
from .latm_open_loop import AmplifierModelParams, segment_index

#: The paper's gains read as mV per degree, in SI (see the module docstring).
PAPER_KP_A_PER_RAD = 20e-3 * 0.05 * 180.0 / math.pi
PAPER_KI_A_PER_RAD_S = 3500e-3 * 0.05 * 180.0 / math.pi
#: Twenty step levels (deg), each different from the one before, within +-16 deg.
DEFAULT_STEP_LEVELS_DEG = (8.0, -4.0, 12.0, 2.0, -10.0, 6.0, 16.0, -14.0, 0.0, 10.0,
                           -6.0, 14.0, -2.0, 4.0, -16.0, 8.0, -12.0, 12.0, -8.0, 0.0)


@parameter_set
class LatmReferenceParams:
    """Reference angle of the LATM loop.

    Attributes
    ----------
    kind : str
        ``sine`` (stepped-amplitude sine) or ``steps``.
    frequency_hz, amplitudes_rad, periods_per_amplitude
        The sine: ``A_j sin(2 pi f (t - start_s))``, ``A_j`` held for
        ``periods_per_amplitude`` whole periods each.
    step_levels_rad, hold_s
        The steps: level ``j`` over ``[start_s + j hold_s, start_s + (j+1) hold_s)``.
    start_s : float
        Start of the signal (zero reference before and after it), s.
    """

    kind: str = param("sine", "reference shape", choices=("sine", "steps"))
    frequency_hz: float = param(1.0, "sine frequency", "Hz", 1e-3, 100.0)
    amplitudes_rad: tuple = param(tuple(math.radians(a) for a in (4.0, 8.0, 12.0, 16.0)),
                                  "sine amplitudes, in the order played", "rad", 0.0, 1.0)
    periods_per_amplitude: int = param(3, "whole sine periods at each amplitude", "", 1, 10000)
    step_levels_rad: tuple = param(tuple(math.radians(a) for a in DEFAULT_STEP_LEVELS_DEG),
                                   "step levels, in the order played", "rad", -1.0, 1.0)
    hold_s: float = param(5.0, "time each step level is held", "s", 1e-3, 3600.0)
    start_s: float = param(0.0, "start of the signal", "s", 0.0, 3600.0)

    def validate(self) -> None:
        """At least one amplitude or level; tuples stored as floats."""
        for name in ("amplitudes_rad", "step_levels_rad"):
            values = tuple(float(v) for v in getattr(self, name))
            if not values:
                raise ParameterError(f"parameter 'reference.{name}' needs at least one value")
            object.__setattr__(self, name, values)

    @property
    def signal_duration_s(self) -> float:
        """Time from the start to the end of the signal, s."""
        if self.kind == "steps":
            return len(self.step_levels_rad) * self.hold_s
        return len(self.amplitudes_rad) * self.periods_per_amplitude / self.frequency_hz


def latm_reference(t: float, p: LatmReferenceParams) -> float:
    """Reference angle at time ``t``, rad (0 before the start and after the end)."""
    return latm_reference_at(float(t), *reference_arguments(p))


def reference_arguments(p: LatmReferenceParams) -> tuple:
    """The arguments of :func:`latm_reference_at` after ``t`` (built once per parameter set)."""
    return (p.kind == "steps", p.start_s, p.hold_s, p.frequency_hz, p.periods_per_amplitude,
            np.array(p.step_levels_rad, dtype=float), np.array(p.amplitudes_rad, dtype=float))


@kernel
def latm_reference_at(t: float, steps: bool, start_s: float, hold_s: float,
                      frequency_hz: float, periods_per_amplitude: int, step_levels: np.ndarray,
                      amplitudes: np.ndarray) -> float:
    """:func:`latm_reference` over floats and float arrays (the kernel the controller calls)."""
    tau = t - start_s
    if tau < 0.0:
        return 0.0
    if steps:
        j = segment_index(tau / hold_s)
        return step_levels[j] if j < step_levels.shape[0] else 0.0
    j = segment_index(tau * frequency_hz / periods_per_amplitude)
    if j >= amplitudes.shape[0]:
        return 0.0
    return amplitudes[j] * math.sin(2.0 * math.pi * frequency_hz * tau)


@kernel
def latm_pi_law(ref: float, theta: float, i_ff: float, integral: float, kp: float,
                ki_dt: float, inv_g: float, u_max: float
                ) -> tuple[float, float, float, float, float, float]:
    """The PI with clamping anti-windup of one sample (module docstring).

    Parameters
    ----------
    ref, theta : float
        Reference and measured angle, rad.
    i_ff : float
        Feedforward current, A.
    integral : float
        Integrator before this sample, A.
    kp, ki_dt : float
        ``kp_factor kp`` [A/rad] and ``ki dt`` [A/rad].
    inv_g, u_max : float
        ``1 / g_hat`` [V/A] and the command limit [V].

    Returns
    -------
    u, e, i_pi, integral, demand, saturated : float
        Command [V], error [rad], PI current [A], the integrator after this
        sample [A], the current demand [A] and 1.0 if the command saturated.
    """
    e = ref - theta
    new_integral = integral + ki_dt * e
    i_pi = kp * e + new_integral
    demand = i_ff + i_pi
    u = demand * inv_g
    saturated = 0.0
    if u > u_max or u < -u_max:
        saturated = 1.0
        u = u_max if u > 0.0 else -u_max
        if e * u > 0.0:  # clamping: no integration further into saturation
            new_integral = integral
            i_pi = kp * e + new_integral
    return u, e, i_pi, new_integral, demand, saturated


@parameter_set
class LatmPiGains:
    """PI gains (current demand per angle error) and the dynamics-dispersion factor."""

    kp: float = param(PAPER_KP_A_PER_RAD, "proportional gain (paper Kp = 20 read as mV/deg)",
                      "A/rad", 0.0, 100.0)
    ki: float = param(PAPER_KI_A_PER_RAD_S, "integral gain (paper Ki = 3500 read as "
                      "mV/(deg s))", "A/(rad s)", 0.0, 1e5)
    kp_factor: float = param(1.0, "factor on kp (the paper's 0.5, 1, 1.5 Kp)", "", 0.0, 10.0)


@parameter_set
class LatmPiParams:
    """Parameters of ``controller: latm_pi``.

    Attributes
    ----------
    sample_time_s : float
        Controller sample time, s.
    feedforward : str
        ``none``, ``ja`` (inverse Jiles-Atherton) or ``nn`` (neural network).
    ja_model_file, nn_model_file : str
        Model files (path or ``package://`` URI), read when the feedforward
        needs them.
    ja_max_angle_step : float
        Largest ``B`` increment of one JA-inverse integration step, rad.
    pi, reference, model
        Parameter groups.
    """

    sample_time_s: float = param(1e-4, "controller sample time", "s", 1e-6, 0.1, read_only=True)
    feedforward: str = param("nn", "inverse-hysteresis feedforward", choices=("none", "ja", "nn"))
    ja_model_file: str = param("package://hyst_bringup/models/latm_ja_inverse.npz",
                               "JA-inverse model file (path or package:// URI)")
    nn_model_file: str = param("package://hyst_bringup/models/latm_nn_inverse.npz",
                               "NN-inverse model file (path or package:// URI)")
    ja_max_angle_step: float = param(1e-3, "largest angle increment of one JA-inverse "
                                     "integration step", "rad", 1e-7, 0.1)
    pi: LatmPiGains = group(LatmPiGains)
    reference: LatmReferenceParams = group(LatmReferenceParams)
    model: AmplifierModelParams = group(AmplifierModelParams)


def make_feedforward(p: LatmPiParams):
    """The feedforward object of ``p`` (``step(theta) -> current``, ``reset()``), or None.

    Raises
    ------
    ModelFileError
        If the model file it needs does not match its format.
    """
    if p.feedforward == "ja":
        return JaInverse(load_ja_model(p.ja_model_file), p.ja_max_angle_step)
    if p.feedforward == "nn":
        return NnInverse(load_nn_model(p.nn_model_file))
    return None


#: Names of the internals vector of :class:`LatmPiController`, in order.
LATM_PI_INTERNAL_CHANNELS: tuple[str, ...] = (
    "ref_angle", "angle_error", "ff_current", "pi_current", "pi_integral", "current_demand",
    "voltage", "saturated")

#: Feedforward codes of :func:`latm_pi_sample` (``feedforward``: none, ja, nn).
FEEDFORWARD_CODES = {"none": 0, "ja": 1, "nn": 2}
#: Entries of the law's constants in :attr:`LatmPiController.kernel_constants`.
LAW_KP, LAW_KI_DT, LAW_INV_G, LAW_U_MAX = range(4)


@kernel
def latm_pi_sample(t: float, theta: float, state: tuple, constants: tuple, u: np.ndarray,
                   internals: np.ndarray) -> None:
    """One control sample of ``controller: latm_pi`` (module docstring), in place.

    Parameters
    ----------
    t : float
        Sample time, s.
    theta : float
        Encoder angle, rad.
    state : tuple of numpy.ndarray
        ``(integral, ja_state, nn_state)``: the integrator ``(1,)`` [A] and
        the feedforward's state (:class:`.ja_inverse.JaInverse`'s ``[B, M]``
        or :class:`.nn_inverse.NnInverse`'s), advanced in place.
    constants : tuple
        ``(reference, law, feedforward, ja_constants, ja_max_step, w1, b1,
        w2, nn_scalars)``: :func:`reference_arguments`, the law's
        :data:`LAW_KP` ... :data:`LAW_U_MAX`, the :data:`FEEDFORWARD_CODES`
        code and the constants of the feedforward kernels
        (:func:`.ja_inverse.ja_inverse_step_of`,
        :func:`.nn_inverse.nn_inverse_step`; placeholders for the others).
    u : numpy.ndarray, shape (1,)
        Out: the amplifier command, V.
    internals : numpy.ndarray, shape (8,)
        Out: :data:`LATM_PI_INTERNAL_CHANNELS`.
    """
    integral, ja_state, nn_state = state
    reference, law, feedforward = constants[0], constants[1], constants[2]
    ref = latm_reference_at(t, reference[0], reference[1], reference[2], reference[3],
                            reference[4], reference[5], reference[6])
    if feedforward == 1:
        i_ff = ja_inverse_step_of(ref, constants[3], constants[4], ja_state)
    elif feedforward == 2:
        i_ff = nn_inverse_step(ref, nn_state, constants[5], constants[6], constants[7],
                               constants[8])
    else:
        i_ff = 0.0
    command, e, i_pi, new_integral, demand, saturated = latm_pi_law(
        ref, theta, i_ff, integral[0], law[LAW_KP], law[LAW_KI_DT], law[LAW_INV_G],
        law[LAW_U_MAX])
    integral[0] = new_integral
    u[0] = command
    internals[0], internals[1], internals[2], internals[3] = ref, e, i_ff, i_pi
    internals[4], internals[5], internals[6], internals[7] = (new_integral, demand, command,
                                                              saturated)


@kernel
def latm_pi_step(t: float, y: np.ndarray, state: tuple, constants: tuple, u: np.ndarray,
                 internals: np.ndarray) -> None:
    """:func:`latm_pi_sample` on the sensor vector ``y`` (the batch loop's controller kernel)."""
    latm_pi_sample(t, y[0], state, constants, u, internals)


class LatmPiController:
    """Driver of ``controller: latm_pi`` (ROS node and batch loop).

    Each sample is one call of the compiled :func:`latm_pi_sample` on
    :attr:`kernel_state` and :attr:`kernel_constants`; the batch loop calls
    the same kernel on the same arrays (:mod:`hyst_experiments.compiled_loop`).

    Parameters
    ----------
    params : LatmPiParams
        Parameters; the model file of the selected feedforward is loaded here.

    Attributes
    ----------
    feedforward : JaInverse or NnInverse or None
        The feedforward object (its state arrays are part of :attr:`kernel_state`).
    kernel_state, kernel_constants : tuple
        The ``state`` and ``constants`` of :func:`latm_pi_sample`.

    Raises
    ------
    ModelFileError
        If that model file does not match.
    """

    sensor_channels: tuple[str, ...] = (ENCODER_ANGLE, CURRENT_CLAMP)
    command_channels: tuple[str, ...] = (AMP_VOLTAGE,)
    internal_channels: tuple[str, ...] = LATM_PI_INTERNAL_CHANNELS

    def __init__(self, params: LatmPiParams) -> None:
        self.params = params
        self.feedforward = make_feedforward(params)
        self._integral = np.zeros(1)
        self._u = np.zeros(1)
        self._internals = np.zeros(len(LATM_PI_INTERNAL_CHANNELS))
        self._take(params)
        self.reset()

    def _take(self, p: LatmPiParams) -> None:
        law = np.array([p.pi.kp * p.pi.kp_factor, p.pi.ki * p.sample_time_s,
                        1.0 / p.model.transconductance_a_per_v, p.model.voltage_limit_v],
                       dtype=float)
        ff = self.feedforward
        ja_constants, ja_state, ja_step = np.zeros(8), np.zeros(2), 1.0
        nn_constants = (np.zeros((0, 5)), np.zeros(0), np.zeros(0), np.zeros(4))
        nn_state = np.zeros(NN_STATE_SIZE)
        if isinstance(ff, JaInverse):
            ja_constants, ja_state, ja_step = ff.constants, ff.state, float(ff.max_step)
        elif isinstance(ff, NnInverse):
            nn_constants, nn_state = ff.kernel_constants, ff.state
        self.kernel_state = (self._integral, ja_state, nn_state)
        self.kernel_constants = (reference_arguments(p.reference), law,
                                 FEEDFORWARD_CODES[p.feedforward], ja_constants, ja_step,
                                 *nn_constants)

    @property
    def integral(self) -> float:
        """The integrator, A."""
        return float(self._integral[0])

    @integral.setter
    def integral(self, value: float) -> None:
        self._integral[0] = value

    def set_params(self, params: LatmPiParams) -> None:
        """Take a new parameter set; the state is kept, a changed model file is reloaded."""
        if (params.feedforward, params.ja_model_file, params.nn_model_file,
                params.ja_max_angle_step) != (
                self.params.feedforward, self.params.ja_model_file,
                self.params.nn_model_file, self.params.ja_max_angle_step):
            self.feedforward = make_feedforward(params)
        self.params = params
        self._take(params)

    def reset(self) -> None:
        """Integrator to zero, feedforward back to its initial state."""
        self.integral = 0.0
        if self.feedforward is not None:
            self.feedforward.reset()

    def step(self, t: float, y) -> tuple[tuple[float], tuple[float, ...]]:
        """One control sample.

        Parameters
        ----------
        t : float
            Sample time, s.
        y : sequence of float
            ``encoder_angle`` (rad), ``current_clamp`` (A).

        Returns
        -------
        u : tuple of float, length 1
            Amplifier command, V.
        internals : tuple of float
            :data:`LATM_PI_INTERNAL_CHANNELS` values (rad, rad, A, A, A, A, V, 0/1).
        """
        latm_pi_sample(float(t), float(y[0]), self.kernel_state, self.kernel_constants,
                       self._u, self._internals)
        return (float(self._u[0]),), tuple(self._internals.tolist())


__all__ = ["PAPER_KP_A_PER_RAD", "PAPER_KI_A_PER_RAD_S", "DEFAULT_STEP_LEVELS_DEG",
           "LatmReferenceParams", "latm_reference", "reference_arguments", "latm_reference_at",
           "latm_pi_law", "LatmPiGains", "AmplifierModelParams",
           "LatmPiParams", "make_feedforward", "LATM_PI_INTERNAL_CHANNELS", "FEEDFORWARD_CODES",
           "latm_pi_sample", "latm_pi_step", "LatmPiController"]
