"""Position controller of the one-axis stage between two EI actuators (liu2014, example 2).

Per sample ``t`` with the measured position ``x`` and acceleration ``a_m``:

1. setpoint ``r, v_r, a_r`` of the jerk-limited move (:mod:`.setpoint`);
2. ``e = r - x``; ``F_d = g_ff m_hat a_r(t + t_lead) + PID(e)`` (acceleration
   feedforward taken ``t_lead`` ahead: the command of this sample acts from
   one sample later, held for one sample, so its middle is 1.5 samples ahead);
3. bias plus differential split ``F_d -> (F1, F2)`` (:mod:`.allocation`);
4. gaps at the predicted position ``x_p = x + r(t + t_lead) - r(t)``:
   ``gap1 = gap1_0 - x_p``, ``gap2 = gap2_0 + x_p`` (floored at
   ``limits.min_gap_m``); nonlinear current compensation
   ``i_d = gap sqrt(F / k_hat)`` per actuator (:mod:`.current_compensation`). Without the
   prediction the gap is 1.5 samples old: at 10 mm/s that is 7.5 um, a
   force error of ``2 F0 * 7.5 um / 50 um = 4.5 N`` on actuator 2;
5. current compensator ``i_c`` per actuator (``none``: 0; ``mnn``: one
   adaptive net per actuator, :mod:`.mnn`, parameters ``mnn.*``). The
   accelerometer only measures the net force ``m_hat a_m``; it is attributed
   to the actuators by the same bias split as the demand, so both nets learn
   from the net force error (``eps1 = -eps2 = (F_d - m_hat a_m)/2`` inside
   the bias range) and the common-mode force is not observed;
6. amplifier commands ``u = (i_d + i_c) / g_hat``, saturated to ``+-limits.voltage_v``.

PID gains and how they were chosen
----------------------------------
The negative stiffness of the actuator pair at the start of the move is
``k_n = 2*15/400e-6 + 2*15/50e-6 = 6.75e5 N/m``; with 10 kg it alone puts an
unstable pole at ``sqrt(k_n/m) / 2 pi = 41 Hz``. Because the current
compensator uses the measured gap, the force stays at the demand as a gap
closes: linearised, the controller adds a spring ``-k_n x_meas`` (delayed
like every command) that cancels ``k_n`` up to the loop delay, and the PID
sees about a delayed mass (see :mod:`.loop_design`).

Design: series PID ``K (1 + w_i/s)(1 + s/w_z)/(1 + s/w_p)`` with the lead
centred on the target crossover ``f_c = 75 Hz``: ``w_z = w_c/8``,
``w_p = 8 w_c`` (derivative filter 600 Hz, below the 637 Hz limit of the
Tustin filter at 0.5 ms), ``w_i = 0.08 w_c`` (6 Hz, well below the
crossover); ``K`` set for ``|L(f_c)| = 1`` at the PID output; converted to
the parallel gains below and rounded to two digits. A crossover above the
suggested 40-60 Hz keeps it clear of the 41 Hz stiffness pole, which is what
raises the margin at the actuator input; the 0.75 ms delay (one sample plus
half a sample of hold: 20 deg at 75 Hz) and the 5 kHz amplifier bound it
from above. Among crossovers 65-75 Hz, lead ratios 7-8 and integral ratios
0.06-0.08 this one had the best force-disturbance rejection with both phase
margins above 35 deg.

Margins of the design model (mass 10 kg, ``k_n`` above, one-sample delay,
ZOH, 5 kHz amplifier, the implemented discrete PID), computed by
:func:`.loop_design.loop_margins` and checked in the tests:

* loop broken at the PID output: crossover 75 Hz, phase margin 44 deg, gain
  margin 3.1 (upper) and 0.17 (lower, from the integrator);
* loop broken at the actuator input: crossover 63 Hz, phase margin 36 deg,
  gain margins 2.9 and 0.62;
* closed loop stable over the stroke (``k_n`` from 2.7e5 to 6.75e5 N/m).

Without the gap compensation the PID alone would need ``kp > k_n`` near the
ends of the stroke; these gains (``kp = 4.5e5 N/m``) would then be unstable there.
"""

from __future__ import annotations

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, group, param, parameter_set
from hyst_common.topics import (ACCELEROMETER, AMP1_VOLTAGE, AMP2_VOLTAGE,
                                    ENCODER_POSITION)

from .allocation import split_force
from .current_compensation import (COMPENSATION_KINDS, current_for_force, make_compensator,
                      voltage_for_current)
from .mnn import MnnParams
from .pid import max_derivative_filter_hz, pid_law
from .setpoint import SetpointParams, plan_setpoint, setpoint_at


@parameter_set
class PositionPidParams:
    """Gains of the position PID (force per position error)."""

    kp: float = param(4.5e5, "proportional gain", "N/m", 0.0, 1e8)
    ki: float = param(1.0e7, "integral gain", "N/(m s)", 0.0, 1e10)
    kd: float = param(4.7e3, "derivative gain", "N s/m", 0.0, 1e6)
    derivative_filter_hz: float = param(600.0, "derivative filter corner frequency",
                                        "Hz", 1.0, 1e4)


@parameter_set
class FeedforwardParams:
    """Acceleration feedforward ``gain * m_hat * a_ref(t + lead_s)`` and gap look-ahead."""

    gain: float = param(1.0, "scale of the acceleration feedforward (0: off)", "", 0.0, 2.0)
    lead_s: float = param(0.75e-3, "look-ahead of the reference acceleration and of the "
                          "predicted gaps (1.5 samples)", "s", 0.0, 5e-3)


@parameter_set
class AllocationParams:
    """Bias plus differential force split."""

    bias_force_n: float = param(15.0, "bias force F0 of each actuator", "N", 0.0, 100.0)


@parameter_set
class StageModelParams:
    """What the controller knows of the stage bench (its own estimates)."""

    force_constant: float = param(7.73e-6, "EI force constant k_hat in F = k y^2/xg^2",
                                  "N m^2/A^2", 1e-8, 1e-3)
    gap1_0_m: float = param(400e-6, "gap of actuator 1 at x = 0", "m", 1e-6, 2e-3)
    gap2_0_m: float = param(50e-6, "gap of actuator 2 at x = 0", "m", 1e-6, 2e-3)
    mass_kg: float = param(10.0, "moving mass m_hat", "kg", 1e-3, 1e3)
    transconductance_a_v: float = param(0.3, "amplifier gain g_hat (current per volt)",
                                        "A/V", 1e-3, 100.0)


@parameter_set
class StageLimitsParams:
    """Limits applied by the controller."""

    voltage_v: float = param(10.0, "amplifier command limit (symmetric)", "V", 0.1, 10.0)
    min_gap_m: float = param(1e-6, "smallest gap used by the current compensator",
                             "m", 1e-9, 1e-4)


@parameter_set
class StageControllerParams:
    """All parameters of the stage position controller."""

    sample_time_s: float = param(0.5e-3, "controller sample time", "s", 1e-5, 0.1, read_only=True)
    compensation: str = param("none", "current compensator", choices=COMPENSATION_KINDS)
    setpoint: SetpointParams = group(SetpointParams)
    pid: PositionPidParams = group(PositionPidParams)
    feedforward: FeedforwardParams = group(FeedforwardParams)
    allocation: AllocationParams = group(AllocationParams)
    model: StageModelParams = group(StageModelParams)
    limits: StageLimitsParams = group(StageLimitsParams)
    mnn: MnnParams = group(MnnParams)

    def validate(self) -> None:
        """Cross-parameter rules (after every range check)."""
        f_lim = max_derivative_filter_hz(self.sample_time_s)
        if self.pid.derivative_filter_hz > f_lim:
            raise ParameterError(
                f"parameter 'pid.derivative_filter_hz' = {self.pid.derivative_filter_hz!r} "
                f"must be <= 1/(pi*sample_time_s) = {f_lim:.6g} Hz (Tustin filter pole >= 0)")
        lo = -self.model.gap2_0_m + self.limits.min_gap_m
        hi = self.model.gap1_0_m - self.limits.min_gap_m
        x0 = self.setpoint.x_start_m
        if not lo < x0 < hi:
            raise ParameterError(
                f"parameter 'setpoint.x_start_m' = {x0!r} must lie inside the gaps, "
                f"({lo:g}, {hi:g}) m")
        x1 = x0 + self.setpoint.distance_m
        if not lo < x1 < hi:
            raise ParameterError(
                f"parameter 'setpoint.distance_m' = {self.setpoint.distance_m!r} ends the move "
                f"at {x1:g} m, outside the gaps ({lo:g}, {hi:g}) m")


#: Names of the internals vector of :class:`StageController`, in order.
STAGE_INTERNAL_CHANNELS: tuple[str, ...] = (
    "ref_position", "ref_velocity", "ref_acceleration", "position_error",
    "feedback_force", "force_demand", "force1_demand", "force2_demand",
    "gap1", "gap2", "measured_force", "force1_measured", "force2_measured",
    "current1_demand", "current2_demand",
    "current1_compensation", "current2_compensation", "voltage1", "voltage2",
    "mnn1_w_norm", "mnn1_v_norm", "mnn2_w_norm", "mnn2_v_norm",
)


#: Entries of the constants array of :func:`stage_law` (built once per parameter set).
STAGE_CONSTANTS: tuple[str, ...] = (
    "sample_time_s", "kp", "ki", "kd", "derivative_filter_hz", "feedforward", "lead_s",
    "bias_force_n", "force_constant", "mass_kg", "gap1_0_m", "gap2_0_m", "min_gap_m")
(C_DT, C_KP, C_KI, C_KD, C_FD, C_FF, C_LEAD, C_F0, C_K_HAT, C_M_HAT, C_GAP1, C_GAP2,
 C_MIN_GAP) = range(len(STAGE_CONSTANTS))
#: Where :func:`stage_law` writes the compensator's inputs in the internals vector.
F_DEMAND, F_MEASURED, I_DEMAND = slice(6, 8), slice(11, 13), slice(13, 15)


def stage_constants(params: StageControllerParams) -> np.ndarray:
    """The constants array of :func:`stage_law` (:data:`STAGE_CONSTANTS`), read-only."""
    m, pid = params.model, params.pid
    c = np.array([params.sample_time_s, pid.kp, pid.ki, pid.kd, pid.derivative_filter_hz,
                  params.feedforward.gain * m.mass_kg, params.feedforward.lead_s,
                  params.allocation.bias_force_n, m.force_constant, m.mass_kg, m.gap1_0_m,
                  m.gap2_0_m, params.limits.min_gap_m], dtype=float)
    c.setflags(write=False)
    return c


@kernel
def _larger(a: float, b: float) -> float:
    """Python's ``max(a, b)``: ``b`` only if it is larger."""
    return b if b > a else a


@kernel
def stage_law(t: float, x: float, acc: float, plan: np.ndarray, c: np.ndarray,
              pid: np.ndarray, w: np.ndarray) -> None:
    """Steps 1-4 of the loop (module docstring): setpoint, PID, split, gaps, currents.

    Parameters
    ----------
    t : float
        Sample time [s].
    x, acc : float
        Measured position [m] and acceleration [m/s^2].
    plan : numpy.ndarray
        The move's :attr:`~.setpoint.SetpointPlan.table`.
    c : numpy.ndarray
        :func:`stage_constants`.
    pid : numpy.ndarray, shape (3,)
        PID state ``(I, D, e_prev)``, advanced in place.
    w : numpy.ndarray, shape (23,)
        Internals (:data:`STAGE_INTERNAL_CHANNELS`): entries 0-14 written.
    """
    r, v_r, a_r, _ = setpoint_at(t, plan)
    lead = c[C_LEAD]
    if lead > 0.0:
        r_lead, _, a_ff, _ = setpoint_at(t + lead, plan)
    else:
        r_lead, a_ff = r, a_r
    e = r - x
    integral, deriv, f_fb = pid_law(pid[0], pid[1], pid[2], e, c[C_KP], c[C_KI], c[C_KD],
                                    c[C_FD], c[C_DT])
    pid[0], pid[1], pid[2] = integral, deriv, e
    f_d = c[C_FF] * a_ff + f_fb
    f1, f2 = split_force(f_d, c[C_F0])
    x_pred = x + (r_lead - r)
    gap1 = _larger(c[C_GAP1] - x_pred, c[C_MIN_GAP])
    gap2 = _larger(c[C_GAP2] + x_pred, c[C_MIN_GAP])
    f_meas = c[C_M_HAT] * acc
    f1_meas, f2_meas = split_force(f_meas, c[C_F0])
    w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7] = r, v_r, a_r, e, f_fb, f_d, f1, f2
    w[8], w[9], w[10], w[11], w[12] = gap1, gap2, f_meas, f1_meas, f2_meas
    w[13] = current_for_force(f1, gap1, c[C_K_HAT])
    w[14] = current_for_force(f2, gap2, c[C_K_HAT])


@kernel
def stage_voltages(w: np.ndarray, ic1: float, ic2: float, g_hat: float,
                   u_max: float) -> tuple[float, float]:
    """Steps 5-6: the compensation currents and the commands into ``w`` (entries 15-18)."""
    u1 = voltage_for_current(w[13] + ic1, g_hat, u_max)
    u2 = voltage_for_current(w[14] + ic2, g_hat, u_max)
    w[15], w[16], w[17], w[18] = ic1, ic2, u1, u2
    return u1, u2


class StageController:
    """Stateful driver of the stage position loop (ROS node and batch loop).

    Parameters
    ----------
    params : StageControllerParams
        All parameters; fixed for the life of the object.

    Attributes
    ----------
    sensor_channels : tuple of str
        Sensor channels :meth:`step` reads, in the order of ``y``.
    command_channels : tuple of str
        Channels of the returned command vector.
    internal_channels : tuple of str
        Channels of the returned internals vector; ``gap1``, ``gap2`` are
        the predicted gaps the current compensator used, ``measured_force``
        is ``m_hat`` times the accelerometer, ``force1_measured`` and
        ``force2_measured`` its bias split, ``mnn<j>_w_norm`` and
        ``mnn<j>_v_norm`` the weight norms of actuator j's compensator.
    plan : SetpointPlan
        The planned move (segment boundaries for settling-time analysis).
    """

    sensor_channels: tuple[str, ...] = (ENCODER_POSITION, ACCELEROMETER)
    command_channels: tuple[str, ...] = (AMP1_VOLTAGE, AMP2_VOLTAGE)
    internal_channels: tuple[str, ...] = STAGE_INTERNAL_CHANNELS

    def __init__(self, params: StageControllerParams) -> None:
        self.params = params
        self._comp = None
        self._pid = np.zeros(3)  # (I, D, e_prev)
        self._w = np.zeros(len(STAGE_INTERNAL_CHANNELS))
        self._f_demand, self._f_measured, self._i_demand = (
            self._w[F_DEMAND], self._w[F_MEASURED], self._w[I_DEMAND])
        self.set_params(params)

    def set_params(self, params: StageControllerParams) -> None:
        """Take a new parameter set (a runtime change); the loop state is kept.

        A change of ``compensation`` starts the new compensators from their
        initial state; changed ``mnn.*`` values go to the running ones.
        """
        i_max = params.model.transconductance_a_v * params.limits.voltage_v
        if self._comp is None or params.compensation != self.params.compensation:
            # one compensator per actuator, stepped together
            self._comp = make_compensator(params.compensation, 2, params.mnn, i_max)
        else:
            self._comp.set_params(params.mnn, i_max)
        self.params = params
        self.plan = plan_setpoint(params.setpoint)
        self._plan_table = self.plan.table
        self._constants = stage_constants(params)
        self._g_hat = params.model.transconductance_a_v
        self._u_max = params.limits.voltage_v

    def reset(self) -> None:
        """Back to the initial state (PID state and compensators)."""
        self._pid.fill(0.0)
        self._comp.reset()

    def step(self, t: float, y) -> tuple[tuple[float, float], tuple[float, ...]]:
        """One controller sample.

        Parameters
        ----------
        t : float
            Sample time [s].
        y : sequence of float
            Position [m], acceleration [m/s^2].

        Returns
        -------
        u : tuple of float
            Amplifier command voltages [V], :attr:`command_channels` order.
        internals : tuple of float
            :attr:`internal_channels` values [SI].
        """
        w = self._w
        stage_law(t, float(y[0]), float(y[1]), self._plan_table, self._constants, self._pid, w)
        ic1, ic2 = self._comp.step(t, self._f_demand, self._f_measured, self._i_demand)
        u = stage_voltages(w, ic1, ic2, self._g_hat, self._u_max)
        (w[19], w[20]), (w[21], w[22]) = self._comp.norms()
        return u, tuple(w.tolist())
