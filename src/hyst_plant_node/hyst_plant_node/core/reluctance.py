"""EI reluctance actuators and the two bench configurations (liu2014, examples 1 and 2).

Force law (NOTES section 2): ``F = k * y**2 / xg**2`` with ``y`` the
hysteresis output (magnetising current, A) and ``xg`` the air gap, m. The
force only attracts the I-target towards the E-core, whatever the sign of y.

Configurations
--------------
``fixed_target`` (example 1)
    One actuator pulls on an I-target held at the fixed gap
    ``fixed_gap_m`` (0.4 mm); a load cell measures the force. No motion.
``stage`` (example 2)
    Two opposed actuators on a stage of mass ``mass_kg`` (10 kg). Stage
    position ``x`` (m), ``x = 0`` at the start; actuator 1 pulls in +x,
    actuator 2 in -x::

        m * a = F1 - F2 - c * v
        gap1 = gap1_0 - x,   gap2 = gap2_0 + x

    Defaults ``gap1_0 = 400 um`` (the paper's initial gap) and
    ``gap2_0 = 50 um``, so the 350 um move in +x keeps both gaps in
    [50, 400] um. Mechanical end stops: a gap cannot close below
    ``min_gap_m`` (5 um). A stage reaching a stop is held there (position
    clamped, velocity zeroed: a fully inelastic contact); while the net force
    pushes into the stop the acceleration is zero, and the stage leaves the
    stop as soon as the net force pulls it away.

Integration of the stage (one substep ``h``): the force is evaluated with the
position at the start of the substep and the hysteresis output at its end
(after the amplifier substep), held constant over the substep, and the mass
is integrated exactly for that constant force::

    x += v*h + a*h**2/2,   v += a*h

The damping force ``c*v`` is held constant over the substep as well. The
scheme is exact for a piecewise-constant force and first order in ``h`` for
the coupling of force and position (local error O(h**2) in v, O(h**3) in x).
With the defaults (h = 50 us, negative stiffness about 6.8e5 N/m on 10 kg, a
pole near 260 rad/s) ``h`` times the fastest mechanical rate is about 0.013.
"""

from __future__ import annotations

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, param, parameter_set


@parameter_set
class ActuatorParams:
    """EI actuator constants and the gap geometry of both configurations.

    Attributes
    ----------
    k : float
        Electromagnetic constant ``mu0 N^2 A / 4``, N m^2/A^2.
    fixed_gap_m : float
        Gap of the fixed-target configuration, m.
    gap1_0_m, gap2_0_m : float
        Gaps of actuators 1 and 2 at stage position ``x = 0``, m.
    min_gap_m : float
        Smallest gap: the mechanical end stop of the stage, m.
    """

    k: float = param(7.73e-6, "electromagnetic constant of the EI actuator", "N m^2/A^2",
                     1e-9, 1e-2)
    fixed_gap_m: float = param(0.4e-3, "air gap of the fixed-target configuration", "m",
                               1e-6, 5e-3)
    gap1_0_m: float = param(400e-6, "gap of actuator 1 (pulls in +x) at x = 0", "m", 1e-6, 5e-3)
    gap2_0_m: float = param(50e-6, "gap of actuator 2 (pulls in -x) at x = 0", "m", 1e-6, 5e-3)
    min_gap_m: float = param(5e-6, "mechanical end stop: smallest gap of the stage", "m",
                             1e-7, 1e-4)

    def validate(self) -> None:
        """Cross-parameter rules (after every range check)."""
        for name in ("gap1_0_m", "gap2_0_m"):
            if getattr(self, name) <= self.min_gap_m:
                raise ParameterError(
                    f"parameter 'actuator.{name}' = {getattr(self, name)!r} must exceed "
                    f"'actuator.min_gap_m' = {self.min_gap_m!r} m")


@parameter_set
class StageParams:
    """Moving mass of the stage configuration.

    Attributes
    ----------
    mass_kg : float
        Stage mass, kg.
    damping_n_s_per_m : float
        Viscous damping coefficient ``c``, N s/m.
    """

    mass_kg: float = param(10.0, "stage mass", "kg", 1e-3, 1e3)
    damping_n_s_per_m: float = param(0.0, "viscous damping of the stage guide", "N s/m", 0.0, 1e5)


@kernel
def reluctance_force(y: np.ndarray | float, gap: np.ndarray | float,
                     k: float) -> np.ndarray | float:
    """Attractive force ``k * y**2 / gap**2`` of an EI actuator, N (>= 0).

    Parameters
    ----------
    y : array_like
        Hysteresis output (magnetising current), A.
    gap : array_like
        Air gap, m (> 0).
    k : float
        Electromagnetic constant, N m^2/A^2.
    """
    return k * y * y / (gap * gap)


def stage_gaps(x: float, p: ActuatorParams) -> tuple[float, float]:
    """Gaps ``(gap1, gap2)`` of the two actuators at stage position ``x``, m."""
    return p.gap1_0_m - x, p.gap2_0_m + x


def stage_travel(p: ActuatorParams) -> tuple[float, float]:
    """End stops ``(x_min, x_max)`` of the stage, m (gap2, gap1 at ``min_gap_m``)."""
    return p.min_gap_m - p.gap2_0_m, p.gap1_0_m - p.min_gap_m


@kernel
def stage_acceleration(x: float, v: float, f1: float, f2: float, mass: float, damping: float,
                       x_min: float, x_max: float) -> float:
    """Stage acceleration, m/s^2, zero while the net force presses it into an end stop.

    Parameters
    ----------
    x, v : float
        Position (m) and velocity (m/s).
    f1, f2 : float
        Forces of actuator 1 (+x) and 2 (-x), N.
    mass, damping : float
        Mass (kg) and viscous damping (N s/m).
    x_min, x_max : float
        End stops, m.
    """
    a = (f1 - f2 - damping * v) / mass
    if (x >= x_max and a > 0.0) or (x <= x_min and a < 0.0):
        return 0.0
    return a


@kernel
def integrate_stage(x: float, v: float, acc_filtered: float, y1: np.ndarray, y2: np.ndarray,
                    h: float, k: float, gap1_0: float, gap2_0: float, mass: float,
                    damping: float, x_min: float, x_max: float,
                    acc_beta: float) -> tuple[float, float, float]:
    """Integrate the stage over the substeps of one sample.

    Parameters
    ----------
    x, v : float
        Position (m) and velocity (m/s) at the start.
    acc_filtered : float
        Accelerometer low-pass state, m/s^2, at the start.
    y1, y2 : numpy.ndarray, shape (S,)
        Hysteresis outputs of coils 1 and 2 at the end of each substep, A.
    h : float
        Substep, s.
    k, gap1_0, gap2_0 : float
        Actuator constant (N m^2/A^2) and gaps at x = 0 (m).
    mass, damping : float
        Mass (kg) and viscous damping (N s/m).
    x_min, x_max : float
        End stops, m.
    acc_beta : float
        Accelerometer low-pass factor per substep, ``1 - exp(-2*pi*f*h)``.

    Returns
    -------
    tuple of float
        ``(x, v, acc_filtered)`` at the end of the sample.
    """
    half_h2 = 0.5 * h * h
    for s in range(y1.shape[0]):
        a = stage_acceleration(x, v, reluctance_force(y1[s], gap1_0 - x, k),
                               reluctance_force(y2[s], gap2_0 + x, k), mass, damping,
                               x_min, x_max)
        x += v * h + a * half_h2
        v += a * h
        if x > x_max:
            x, v = x_max, 0.0
        elif x < x_min:
            x, v = x_min, 0.0
        acc_filtered += acc_beta * (a - acc_filtered)
    return x, v, acc_filtered
