"""Linear design model of the stage position loop: frequency response and margins.

Used to choose and check the PID gains of :mod:`.stage_controller` (design
time only, not on the real-time path). The model is the controller's own
knowledge of the bench, linearised at rest with both actuators at the bias
force ``F0``:

* stage: ``m x'' = k_n x + f`` with the negative stiffness of the two
  reluctance actuators ``k_n = 2 F1/gap1 + 2 F2/gap2`` (``dF/dxg = -2F/xg``
  per actuator; at the start ``2*15/400e-6 + 2*15/50e-6 = 6.75e5 N/m``);
* actuator force ``f`` follows the command with the amplifier's first-order
  lag (bandwidth ``amplifier_bandwidth_hz``, small-signal force ~ current);
* the command of sample ``k`` is held (ZOH) over ``[t_{k+1}, t_{k+2})``:
  one sample of computation delay;
* the nonlinear current compensator uses the *measured* gap, so the current
  falls as a gap closes. Linearised, that adds ``-k_n x_meas[k]`` to the
  force command, delayed like it: a spring that cancels the negative
  stiffness up to the loop delay (``gap_compensation=True``, as built). With
  ``gap_compensation=False`` the PID alone has to overcome ``k_n``. (The
  controller evaluates the gaps at a position predicted from the reference;
  the prediction depends on the reference only, so it leaves this loop
  unchanged.)

Two loop-breaking points are reported: at the PID output (the loop the PID
sees: mass, delay, residual stiffness) and at the actuator input (PID plus
the gap-compensation spring, the point where extra amplifier or actuator lag
would enter). Stability itself is checked on the closed-loop matrix built
with :func:`.pid.pid_step`, so the check uses the implemented law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .pid import pid_step

#: Amplifier bandwidth assumed by the design model [Hz].
DESIGN_AMPLIFIER_BANDWIDTH_HZ = 5e3


@dataclass(frozen=True)
class LoopMargins:
    """Classic margins of a loop transfer function.

    Attributes
    ----------
    crossover_hz : float
        Highest frequency where ``|L| = 1`` [Hz].
    phase_margin_deg : float
        ``180 + angle(L)`` at the crossover [deg].
    gain_margin_upper : float
        Factor by which the gain may grow before instability (inf if none).
    gain_margin_lower : float
        Factor to which the gain may shrink before instability (0 if none).
    """

    crossover_hz: float
    phase_margin_deg: float
    gain_margin_upper: float
    gain_margin_lower: float


def negative_stiffness(f1: float, f2: float, gap1: float, gap2: float) -> float:
    """Negative stiffness ``dF/dx`` of the opposing actuator pair [N/m].

    Parameters
    ----------
    f1, f2 : float
        Forces of actuator 1 (+x) and 2 (-x) [N].
    gap1, gap2 : float
        Their gaps [m]; ``gap1 = gap1_0 - x``, ``gap2 = gap2_0 + x``.
    """
    return 2.0 * f1 / gap1 + 2.0 * f2 / gap2


def start_stiffness(params) -> float:
    """Negative stiffness at the start of the move, both actuators at ``F0``.

    Parameters
    ----------
    params : StageControllerParams
        Uses ``allocation.bias_force_n``, ``model.gap*_0_m``, ``setpoint.x_start_m``.
    """
    f0 = params.allocation.bias_force_n
    x0 = params.setpoint.x_start_m
    return negative_stiffness(f0, f0, params.model.gap1_0_m - x0,
                              params.model.gap2_0_m + x0)


def _plant(mass: float, stiffness: float, bandwidth_hz: float, dt: float):
    """ZOH discretisation of force command -> position (states x, v, f)."""
    tau = 1.0 / (2.0 * math.pi * bandwidth_hz)
    a = np.array([[0.0, 1.0, 0.0],
                  [stiffness / mass, 0.0, 1.0 / mass],
                  [0.0, 0.0, -1.0 / tau]])
    b = np.array([0.0, 0.0, 1.0 / tau])
    aug = np.zeros((4, 4))
    aug[:3, :3] = a * dt
    aug[:3, 3] = b * dt
    e = scipy.linalg.expm(aug)
    return e[:3, :3], e[:3, 3]


def _pid_tf(z: np.ndarray, p, dt: float) -> np.ndarray:
    """Transfer function of :func:`.pid.pid_step` at ``z``."""
    two_tau = 1.0 / (math.pi * p.derivative_filter_hz)
    zi = 1.0 / z
    return (p.kp + p.ki * dt / (1.0 - zi)
            + 2.0 * p.kd * (1.0 - zi) / ((two_tau + dt) - (two_tau - dt) * zi))


def loop_response(params, freqs_hz: np.ndarray, break_at: str = "pid",
                  stiffness: float | None = None,
                  amplifier_bandwidth_hz: float = DESIGN_AMPLIFIER_BANDWIDTH_HZ,
                  gap_compensation: bool = True) -> np.ndarray:
    """Discrete loop transfer function of the position loop.

    Parameters
    ----------
    params : StageControllerParams
        Gains (``pid``), ``model.mass_kg`` and ``sample_time_s``.
    freqs_hz : numpy.ndarray
        Frequencies below the Nyquist frequency [Hz].
    break_at : {"pid", "actuator"}
        Loop-breaking point (see module doc).
    stiffness : float, optional
        Negative stiffness [N/m]; default :func:`start_stiffness`.
    amplifier_bandwidth_hz : float, optional
        First-order amplifier bandwidth [Hz].
    gap_compensation : bool, optional
        Include the measured-gap current compensation.

    Returns
    -------
    numpy.ndarray of complex
        ``L(exp(j 2 pi f dt))``.
    """
    dt = params.sample_time_s
    k_n = start_stiffness(params) if stiffness is None else stiffness
    k_c = k_n if gap_compensation else 0.0
    ad, bd = _plant(params.model.mass_kg, k_n, amplifier_bandwidth_hz, dt)
    z = np.exp(2j * np.pi * np.asarray(freqs_hz, dtype=float) * dt)
    eye = np.eye(3)
    rhs = np.broadcast_to(bd, (z.size, 3))[..., None]
    res = np.linalg.solve(z[:, None, None] * eye - ad, rhs)
    p_delayed = res[:, 0, 0] / z
    c = _pid_tf(z, params.pid, dt)
    if break_at == "pid":
        return c * p_delayed / (1.0 + k_c * p_delayed)
    if break_at == "actuator":
        return (c + k_c) * p_delayed
    raise ValueError(f"break_at must be 'pid' or 'actuator', got {break_at!r}")


def _bisect(fun, lo: float, hi: float, n: int = 60) -> float:
    """Root of ``fun`` between ``lo`` and ``hi`` (sign change), geometric bisection."""
    f_lo = fun(lo)
    for _ in range(n):
        mid = math.sqrt(lo * hi)
        f_mid = fun(mid)
        if (f_mid > 0.0) == (f_lo > 0.0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def loop_margins(params, break_at: str = "pid", **model) -> LoopMargins:
    """Crossover, phase margin and gain margins of :func:`loop_response`.

    Parameters
    ----------
    params : StageControllerParams
        The controller parameters.
    break_at : {"pid", "actuator"}
        Loop-breaking point.
    **model
        ``stiffness``, ``amplifier_bandwidth_hz``, ``gap_compensation`` as in
        :func:`loop_response`.
    """
    nyquist = 0.5 / params.sample_time_s

    def resp(f: float) -> complex:
        return complex(loop_response(params, np.array([f]), break_at, **model)[0])

    f = np.geomspace(0.1, 0.999 * nyquist, 4000)
    lf = loop_response(params, f, break_at, **model)
    above = np.abs(lf) > 1.0
    idx = np.nonzero(above[:-1] != above[1:])[0]
    if idx.size == 0:
        raise ValueError("the loop gain never crosses 1 below the Nyquist frequency")
    k = idx[-1]
    fc = _bisect(lambda x: abs(resp(x)) - 1.0, f[k], f[k + 1])
    pm = math.degrees(math.atan2(resp(fc).imag, resp(fc).real)) + 180.0
    pm = (pm + 180.0) % 360.0 - 180.0
    upper, lower = math.inf, 0.0
    flips = np.nonzero((np.sign(lf.imag[:-1]) != np.sign(lf.imag[1:]))
                       & (lf.real[:-1] < 0.0))[0]
    for k in flips:
        fp = _bisect(lambda x: resp(x).imag, f[k], f[k + 1])
        gm = 1.0 / abs(resp(fp))
        if gm > 1.0:
            upper = min(upper, gm)
        else:
            lower = max(lower, gm)
    return LoopMargins(fc, pm, upper, lower)


def closed_loop_spectral_radius(params, stiffness: float | None = None,
                                amplifier_bandwidth_hz: float = DESIGN_AMPLIFIER_BANDWIDTH_HZ,
                                gap_compensation: bool = True) -> float:
    """Largest closed-loop pole magnitude of the linear design model.

    The closed loop (plant states, delayed command, PID state) is linear with
    the reference at 0; its matrix is built column by column by running
    :func:`.pid.pid_step` on unit states. Stable iff the result is < 1.

    Parameters
    ----------
    params : StageControllerParams
        The controller parameters.
    stiffness, amplifier_bandwidth_hz, gap_compensation
        As in :func:`loop_response`.
    """
    dt = params.sample_time_s
    k_n = start_stiffness(params) if stiffness is None else stiffness
    k_c = k_n if gap_compensation else 0.0
    ad, bd = _plant(params.model.mass_kg, k_n, amplifier_bandwidth_hz, dt)
    n = 7  # x, v, f, w (delayed command), I, D, e_prev
    a_cl = np.zeros((n, n))
    for col in range(n):
        s = np.zeros(n)
        s[col] = 1.0
        x_meas = s[0]
        pid_state, u = pid_step((s[4], s[5], s[6]), -x_meas, params.pid, dt)
        command = u - k_c * x_meas
        a_cl[:3, col] = ad @ s[:3] + bd * s[3]
        a_cl[3, col] = command
        a_cl[4:, col] = pid_state
    return float(np.max(np.abs(np.linalg.eigvals(a_cl))))
