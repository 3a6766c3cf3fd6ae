"""Jerk-limited (third-order) point-to-point setpoint generator.

The classic seven-segment profile: jerk +j, 0, -j (acceleration), constant
velocity, jerk -j, 0, +j (deceleration). It starts and ends at rest, and is
point symmetric, so the acceleration half covers ``v_peak * T_acc / 2``.

Planning is closed form, for a move of length ``D = |distance_m|``:

1. Peak acceleration ``a_p = min(a_max, sqrt(v_max * j_max))``; jerk time
   ``T1 = a_p / j_max``; constant-acceleration time ``T2 = v_max / a_p - T1``.
2. If the two ramps fit (``v_max * (2*T1 + T2) <= D``) the constant-velocity
   time is ``T4 = (D - v_max * (2*T1 + T2)) / v_max``.
3. Otherwise ``v_max`` is not reached and ``T4 = 0``. With ``a_max`` reached,
   ``D = v (v/a + a/j)`` gives ``v = (-a^2/j + sqrt(a^4/j^2 + 4 a D)) / 2``;
   if that ``v`` is below ``a^2/j`` neither limit is reached and
   ``D = 2 v^(3/2) / sqrt(j)`` gives ``v = (D sqrt(j) / 2)^(2/3)``.

The segment boundary states are integrated once; evaluation is a cubic from
the start of the segment the time falls in. After the move the position is
exactly ``x_start_m + distance_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, param, parameter_set

#: Shortest move the planner accepts besides none [m]: below it the peak
#: velocity and acceleration of the plan underflow (a 5e-324 m move divided
#: by zero), and no stage resolves it.
MIN_DISTANCE_M = 1e-12


@parameter_set
class SetpointParams:
    """Point-to-point move of the stage."""

    distance_m: float = param(350e-6, "signed length of the move (0, or |d| >= 1e-12 m)", "m",
                              -1e-3, 1e-3)
    v_max_m_s: float = param(10e-3, "velocity limit", "m/s", 1e-6, 1.0)
    a_max_m_s2: float = param(1.0, "acceleration limit", "m/s^2", 1e-3, 100.0)
    j_max_m_s3: float = param(200.0, "jerk limit", "m/s^3", 0.1, 1e5)
    t_start_s: float = param(0.05, "time the move starts", "s", 0.0, 1e4)
    x_start_m: float = param(0.0, "position before the move", "m", -1e-3, 1e-3)

    def validate(self) -> None:
        """No move, or one of at least :data:`MIN_DISTANCE_M`."""
        if 0.0 < abs(self.distance_m) < MIN_DISTANCE_M:
            raise ParameterError(
                f"parameter 'setpoint.distance_m' = {self.distance_m!r} m is shorter than "
                f"{MIN_DISTANCE_M:g} m: use 0 (no move) or at least {MIN_DISTANCE_M:g} m")


@dataclass(frozen=True)
class SetpointPlan:
    """A planned move: segment durations, peaks and boundary times.

    Attributes
    ----------
    jerk_time_s, const_accel_time_s, const_vel_time_s : float
        Durations ``T1`` (each jerk segment), ``T2`` (each constant
        acceleration segment) and ``T4`` (constant velocity) [s].
    v_peak_m_s, a_peak_m_s2 : float
        Largest speed and acceleration magnitude reached [m/s, m/s^2].
    t_accel_start_s, t_accel_end_s : float
        Start and end of the acceleration phase [s].
    t_decel_start_s, t_decel_end_s : float
        Start and end of the deceleration phase [s]; the constant-velocity
        phase is ``[t_accel_end_s, t_decel_start_s]`` (empty when ``v_max``
        is not reached). ``t_decel_end_s`` is the end of the move.
    x_start_m, x_end_m : float
        Positions before and after the move [m].
    times_s : tuple of float
        The eight segment boundaries [s].
    origin_t, origin_x, origin_v, origin_a, jerk : tuple of float
        Per evaluation interval (before the move, the seven segments, after
        the move): start time and state, and the constant jerk.
    """

    jerk_time_s: float
    const_accel_time_s: float
    const_vel_time_s: float
    v_peak_m_s: float
    a_peak_m_s2: float
    t_accel_start_s: float
    t_accel_end_s: float
    t_decel_start_s: float
    t_decel_end_s: float
    x_start_m: float
    x_end_m: float
    times_s: tuple[float, ...]
    origin_t: tuple[float, ...]
    origin_x: tuple[float, ...]
    origin_v: tuple[float, ...]
    origin_a: tuple[float, ...]
    jerk: tuple[float, ...]
    table: np.ndarray = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        """Build :attr:`table`, the plan as the kernels read it (:data:`PLAN_ROWS`)."""
        t = np.full((len(PLAN_ROWS), 9), np.inf)
        t[PLAN_TIMES, :8] = self.times_s
        for row, values in ((PLAN_T, self.origin_t), (PLAN_X, self.origin_x),
                            (PLAN_V, self.origin_v), (PLAN_A, self.origin_a),
                            (PLAN_J, self.jerk)):
            t[row] = values
        t.setflags(write=False)
        object.__setattr__(self, "table", t)


#: Rows of :attr:`SetpointPlan.table`: the eight boundaries (a ninth column of
#: ``inf``), then per evaluation interval its start time and state and its jerk.
PLAN_ROWS: tuple[str, ...] = ("times_s", "origin_t", "origin_x", "origin_v", "origin_a",
                              "jerk")
PLAN_TIMES, PLAN_T, PLAN_X, PLAN_V, PLAN_A, PLAN_J = range(len(PLAN_ROWS))


def _peak_velocity(d: float, v_max: float, a_max: float, j_max: float) -> float:
    """Largest speed of a rest-to-rest move of length ``d`` (see module doc)."""
    a_p = min(a_max, math.sqrt(v_max * j_max))
    t_acc = v_max / a_p + a_p / j_max  # 2*T1 + T2
    if v_max * t_acc <= d:
        return v_max
    a2j = a_max * a_max / j_max
    v = 0.5 * (-a2j + math.sqrt(a2j * a2j + 4.0 * a_max * d))
    if v >= a2j:
        return v
    return (0.5 * d * math.sqrt(j_max)) ** (2.0 / 3.0)


def plan_setpoint(p: SetpointParams) -> SetpointPlan:
    """Plan the seven-segment move described by ``p``.

    Parameters
    ----------
    p : SetpointParams
        Distance, limits, start time and start position.

    Returns
    -------
    SetpointPlan
        Durations, peaks, boundaries and the per-segment polynomials.
    """
    d = abs(p.distance_m)
    sign = 1.0 if p.distance_m >= 0.0 else -1.0
    j = p.j_max_m_s3
    if d > 0.0:
        v_p = _peak_velocity(d, p.v_max_m_s, p.a_max_m_s2, j)
        a_p = min(p.a_max_m_s2, math.sqrt(v_p * j))
        t1 = a_p / j
        t2 = max(v_p / a_p - t1, 0.0)
        t4 = max(d / v_p - (2.0 * t1 + t2), 0.0)
    else:
        v_p = a_p = t1 = t2 = t4 = 0.0
    durations = (t1, t2, t1, t4, t1, t2, t1)
    jerks = tuple(sign * s * j for s in (1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0))
    times = [p.t_start_s]
    xs, vs, accs = [p.x_start_m], [0.0], [0.0]
    for k, (dt, jk) in enumerate(zip(durations, jerks)):
        x, v, a = xs[-1], vs[-1], accs[-1]
        x = x + v * dt + a * dt * dt / 2.0 + jk * dt ** 3 / 6.0
        v = v + a * dt + jk * dt * dt / 2.0
        a = a + jk * dt
        if k == 2:  # start of constant velocity: snap the rounding away
            v, a = sign * v_p, 0.0
        times.append(times[-1] + dt)
        xs.append(x)
        vs.append(v)
        accs.append(a)
    x_end = p.x_start_m + p.distance_m
    t_end = times[-1]
    return SetpointPlan(
        jerk_time_s=t1, const_accel_time_s=t2, const_vel_time_s=t4,
        v_peak_m_s=v_p, a_peak_m_s2=a_p,
        t_accel_start_s=times[0], t_accel_end_s=times[3],
        t_decel_start_s=times[4], t_decel_end_s=t_end,
        x_start_m=p.x_start_m, x_end_m=x_end,
        times_s=tuple(times),
        origin_t=(times[0],) + tuple(times[:7]) + (t_end,),
        origin_x=(p.x_start_m,) + tuple(xs[:7]) + (x_end,),
        origin_v=(0.0,) + tuple(vs[:7]) + (0.0,),
        origin_a=(0.0,) + tuple(accs[:7]) + (0.0,),
        jerk=(0.0,) + jerks + (0.0,),
    )


@kernel
def bisect_right(a: np.ndarray, x: float, n: int) -> int:
    """Python's ``bisect.bisect_right(a[:n], x)``, the same steps (a sorted float array)."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@kernel
def setpoint_at(t: float, table: np.ndarray) -> tuple[float, float, float, float]:
    """:func:`setpoint` of a plan's :attr:`~SetpointPlan.table` (the kernel the controller calls)."""
    k = bisect_right(table[PLAN_TIMES], t, 8)
    if k == 0 or k == 8:  # before or after the move: at rest
        return table[PLAN_X, k], 0.0, 0.0, 0.0
    dt = t - table[PLAN_T, k]
    v0 = table[PLAN_V, k]
    a0 = table[PLAN_A, k]
    jk = table[PLAN_J, k]
    x = table[PLAN_X, k] + dt * (v0 + dt * (a0 / 2.0 + dt * jk / 6.0))
    v = v0 + dt * (a0 + dt * jk / 2.0)
    a = a0 + dt * jk
    return x, v, a, jk


def setpoint(t: float, plan: SetpointPlan) -> tuple[float, float, float, float]:
    """Setpoint at one time (scalar; the kernel :func:`setpoint_at`).

    Parameters
    ----------
    t : float
        Time [s].
    plan : SetpointPlan
        The planned move.

    Returns
    -------
    x, v, a, j : float
        Position [m], velocity [m/s], acceleration [m/s^2] and jerk [m/s^3].
        At a boundary the jerk of the segment that starts there is returned.
    """
    return setpoint_at(float(t), plan.table)


def setpoint_array(t: np.ndarray, plan: SetpointPlan
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Setpoint at an array of times (vectorised :func:`setpoint`).

    Parameters
    ----------
    t : numpy.ndarray
        Times [s], any shape.
    plan : SetpointPlan
        The planned move.

    Returns
    -------
    x, v, a, j : numpy.ndarray
        Position, velocity, acceleration and jerk [SI], shaped like ``t``.
    """
    t = np.asarray(t, dtype=float)
    k = np.searchsorted(np.asarray(plan.times_s), t, side="right")
    dt = t - np.asarray(plan.origin_t)[k]
    x0 = np.asarray(plan.origin_x)[k]
    v0 = np.asarray(plan.origin_v)[k]
    a0 = np.asarray(plan.origin_a)[k]
    jk = np.asarray(plan.jerk)[k]
    x = x0 + dt * (v0 + dt * (a0 / 2.0 + dt * jk / 6.0))
    v = v0 + dt * (a0 + dt * jk / 2.0)
    a = a0 + dt * jk
    return x, v, a, jk
