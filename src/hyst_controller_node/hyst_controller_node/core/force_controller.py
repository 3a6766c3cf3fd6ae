"""Force controller of the fixed-target bench (liu2014, example 1).

The I-target is held at a fixed gap ``xg`` and a load cell measures the
force. The controller tracks a piecewise-linear reference force open loop
with the nonlinear current compensator, ``i_d = xg sqrt(F_d / k_hat)``,
plus the current compensator ``i_c`` (``none``: 0, ``mnn``: the adaptive net
of :mod:`.mnn`, fed with the load-cell force); the command is
``u = (i_d + i_c) / g_hat``, saturated. The measured force only feeds the
compensator and the internals (force error), so without compensation the
force error is the hysteresis of the actuator.

The demand is the reference taken ``reference.lead_s`` ahead, ``F_d(t_k) =
F_ref(t_k + lead)``: the command of ``t_k`` drives the coil over
``[t_(k+1), t_(k+2))`` and the load cell at ``t_(k+2)`` reads its force, so
with ``lead = 2`` samples the force measured at ``t_k`` answers the demand
``F_ref(t_k)`` and ``force_error = F_ref(t_k) - F(t_k)`` is the aligned error
(0 keeps the old behaviour: a 2-sample lag, 0.05 N on a 50 N/s ramp).

The default reference (0-200 N over 16 s) first rises along the major loop
to 200 N, then reverses at 100, 150, 50, 120, 80, 100, 30 and 60 N before
returning to 0: first-order reversal curves from the major loop and
higher-order reversal curves inside them, as in liu2014 fig. 6/7.
"""

from __future__ import annotations

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, group, param, parameter_set
from hyst_common.topics import AMP1_VOLTAGE, LOAD_CELL_FORCE

from .current_compensation import (COMPENSATION_KINDS, current_for_force, make_compensator,
                      voltage_for_current)
from .mnn import MnnParams
from .setpoint import bisect_right

_DEFAULT_TIMES_S = (0.0, 4.0, 6.0, 7.0, 9.0, 10.4, 11.2, 11.6, 13.4, 14.0, 16.0)
_DEFAULT_FORCES_N = (0.0, 200.0, 100.0, 150.0, 50.0, 120.0, 80.0, 100.0, 30.0, 60.0, 0.0)


@parameter_set
class ReferenceProfileParams:
    """Piecewise-linear reference force through breakpoints (held outside them)."""

    times_s: tuple = param(_DEFAULT_TIMES_S, "breakpoint times, strictly increasing",
                           "s", 0.0, 1e4)
    forces_n: tuple = param(_DEFAULT_FORCES_N, "reference force at each breakpoint",
                            "N", 0.0, 250.0)
    lead_s: float = param(0.0, "look-ahead of the demand: F_d(t) = F_ref(t + lead_s) "
                          "(2 samples align it with the delayed load cell)", "s", 0.0, 0.1)

    def validate(self) -> None:
        """Store the breakpoints as tuples of float (after the element checks)."""
        object.__setattr__(self, "times_s", tuple(float(v) for v in self.times_s))
        object.__setattr__(self, "forces_n", tuple(float(v) for v in self.forces_n))


@parameter_set
class ForceModelParams:
    """What the controller knows of the fixed-target bench."""

    force_constant: float = param(7.73e-6, "EI force constant k_hat in F = k y^2/xg^2",
                                  "N m^2/A^2", 1e-8, 1e-3)
    gap_m: float = param(400e-6, "fixed air gap", "m", 1e-6, 2e-3)
    transconductance_a_v: float = param(0.3, "amplifier gain g_hat (current per volt)",
                                        "A/V", 1e-3, 100.0)


@parameter_set
class ForceLimitsParams:
    """Limits applied by the controller."""

    voltage_v: float = param(10.0, "amplifier command limit (symmetric)", "V", 0.1, 10.0)


@parameter_set
class ForceControllerParams:
    """All parameters of the fixed-target force controller."""

    sample_time_s: float = param(0.5e-3, "controller sample time", "s", 1e-5, 0.1, read_only=True)
    compensation: str = param("none", "current compensator", choices=COMPENSATION_KINDS)
    reference: ReferenceProfileParams = group(ReferenceProfileParams)
    model: ForceModelParams = group(ForceModelParams)
    limits: ForceLimitsParams = group(ForceLimitsParams)
    mnn: MnnParams = group(MnnParams)

    def validate(self) -> None:
        """Cross-parameter rules (after every range check)."""
        check_reference(self.reference, "reference")


def check_reference(ref: ReferenceProfileParams, prefix: str = "") -> None:
    """Cross-field checks of a reference profile.

    Parameters
    ----------
    ref : ReferenceProfileParams
        The profile.
    prefix : str, optional
        Dotted prefix of the group, for the error message.

    Raises
    ------
    ParameterError
        If the arrays differ in length, have fewer than 2 points, or the
        times do not strictly increase.
    """
    pre = f"{prefix}." if prefix else ""
    n_t, n_f = len(ref.times_s), len(ref.forces_n)
    if n_t < 2:
        raise ParameterError(f"parameter '{pre}times_s' needs at least 2 breakpoints, got {n_t}")
    if n_f != n_t:
        raise ParameterError(
            f"parameter '{pre}forces_n' has {n_f} values but '{pre}times_s' has {n_t}")
    for k in range(1, n_t):
        if not ref.times_s[k] > ref.times_s[k - 1]:
            raise ParameterError(
                f"parameter '{pre}times_s' must strictly increase; element {k} "
                f"({ref.times_s[k]!r}) <= element {k - 1} ({ref.times_s[k - 1]!r})")


@kernel
def reference_force_at(t: float, times: np.ndarray, forces: np.ndarray) -> float:
    """:func:`reference_force` over float arrays (the kernel the controller calls)."""
    n = times.shape[0]
    k = bisect_right(times, t, n)
    if k == 0:
        return forces[0]
    if k == n:
        return forces[n - 1]
    t0, t1 = times[k - 1], times[k]
    f0, f1 = forces[k - 1], forces[k]
    return f0 + (f1 - f0) * (t - t0) / (t1 - t0)


def reference_force(t: float, times: tuple[float, ...], forces: tuple[float, ...]) -> float:
    """Piecewise-linear interpolation, held constant outside the breakpoints.

    Parameters
    ----------
    t : float
        Time [s].
    times, forces : tuple of float
        Breakpoints [s] (strictly increasing) and forces [N].

    Returns
    -------
    float
        Reference force [N].
    """
    return reference_force_at(float(t), np.asarray(times, dtype=float),
                              np.asarray(forces, dtype=float))


#: Names of the internals vector of :class:`ForceController`, in order:
#: ``ref_force`` is ``F_ref(t_k)``, ``force_demand`` the demand ``F_d`` of the
#: command (the reference ``lead_s`` ahead), ``force_error`` is ``F_ref(t_k) -
#: F(t_k)``, ``mnn_w_norm`` and ``mnn_v_norm`` the compensator's weight norms
#: (0 without one).
FORCE_INTERNAL_CHANNELS: tuple[str, ...] = (
    "ref_force", "measured_force", "force_error", "current_demand",
    "current_compensation", "voltage", "force_demand", "mnn_w_norm", "mnn_v_norm",
)


#: Where :func:`force_law` writes in the internals vector (:data:`FORCE_INTERNAL_CHANNELS`).
(W_REF, W_MEASURED, W_ERROR, W_CURRENT, W_COMPENSATION, W_VOLTAGE, W_DEMAND, W_W_NORM,
 W_V_NORM) = range(len(FORCE_INTERNAL_CHANNELS))


@kernel
def force_law(t: float, f_meas: float, times: np.ndarray, forces: np.ndarray, lead: float,
              gap: float, k_hat: float, w: np.ndarray) -> None:
    """Reference, demand and nonlinear current compensation of one sample, into ``w``.

    Writes ``ref_force``, ``measured_force``, ``force_error``,
    ``current_demand`` and ``force_demand`` of the internals ``w``.
    """
    f_ref = reference_force_at(t, times, forces)
    f_d = reference_force_at(t + lead, times, forces) if lead > 0.0 else f_ref
    w[W_REF], w[W_MEASURED], w[W_ERROR] = f_ref, f_meas, f_ref - f_meas
    w[W_CURRENT] = current_for_force(f_d, gap, k_hat)
    w[W_DEMAND] = f_d


class ForceController:
    """Stateful driver of the fixed-target force loop (ROS node and batch loop).

    Parameters
    ----------
    params : ForceControllerParams
        All parameters; fixed for the life of the object.

    Attributes
    ----------
    sensor_channels, command_channels, internal_channels : tuple of str
        As for :class:`.stage_controller.StageController`.
    """

    sensor_channels: tuple[str, ...] = (LOAD_CELL_FORCE,)
    command_channels: tuple[str, ...] = (AMP1_VOLTAGE,)
    internal_channels: tuple[str, ...] = FORCE_INTERNAL_CHANNELS

    def __init__(self, params: ForceControllerParams) -> None:
        self.params = params
        self._comp = None
        self._w = np.zeros(len(FORCE_INTERNAL_CHANNELS))
        # the compensator's inputs: views of the internals force_law writes
        self._f_demand = self._w[W_DEMAND:W_DEMAND + 1]
        self._f_measured = self._w[W_MEASURED:W_MEASURED + 1]
        self._i_demand = self._w[W_CURRENT:W_CURRENT + 1]
        self.set_params(params)

    def set_params(self, params: ForceControllerParams) -> None:
        """Take a new parameter set (a runtime change); the compensator state is kept.

        A change of ``compensation`` starts the new compensator from its
        initial state; changed ``mnn.*`` values go to the running one.
        """
        i_max = params.model.transconductance_a_v * params.limits.voltage_v
        if self._comp is None or params.compensation != self.params.compensation:
            self._comp = make_compensator(params.compensation, 1, params.mnn, i_max)
        else:
            self._comp.set_params(params.mnn, i_max)
        self.params = params
        self._lead = params.reference.lead_s
        self._times = np.array(params.reference.times_s, dtype=float)
        self._forces = np.array(params.reference.forces_n, dtype=float)
        self._gap = params.model.gap_m
        self._k_hat = params.model.force_constant
        self._g_hat = params.model.transconductance_a_v
        self._u_max = params.limits.voltage_v

    def reset(self) -> None:
        """Back to the initial state (the compensator)."""
        self._comp.reset()

    def step(self, t: float, y) -> tuple[tuple[float], tuple[float, ...]]:
        """One controller sample.

        Parameters
        ----------
        t : float
            Sample time [s].
        y : sequence of float
            Load-cell force [N].

        Returns
        -------
        u : tuple of float
            Amplifier 1 command voltage [V].
        internals : tuple of float
            :attr:`internal_channels` values [SI].
        """
        w = self._w
        force_law(t, float(y[0]), self._times, self._forces, self._lead, self._gap,
                  self._k_hat, w)
        i_c, = self._comp.step(t, self._f_demand, self._f_measured, self._i_demand)
        u = voltage_for_current(w[W_CURRENT] + i_c, self._g_hat, self._u_max)
        w[W_COMPENSATION], w[W_VOLTAGE] = i_c, u
        (w[W_W_NORM], w[W_V_NORM]), = self._comp.norms()
        return (u,), tuple(w.tolist())
