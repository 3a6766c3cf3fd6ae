"""RST digital controller by pole placement, checked by its sensitivity functions (lssvm_rst 4.2).

Plant model (discrete, sample time ``T``, polynomials in ``q^-1``)::

    A(q^-1) y(k) = q^-d B(q^-1) u(k),
    A = 1 + a_1 q^-1 + ... + a_na q^-na,   B = b_1 q^-1 + ... + b_nb q^-nb

(``d``: pure delay in whole samples beyond the one of ``B``). Controller::

    S(q^-1) u(k) = T(q^-1) r(k) - R(q^-1) y(k),   S = 1 + s_1 q^-1 + ...

Design (Landau's pole placement, the paper's steps):

1. fixed parts ``H_S = 1 - q^-1`` (integrator: no static error against a
   constant disturbance or a hysteresis offset) and ``H_R = 1`` (or
   ``1 + q^-1``, ``open_at_nyquist``: no feedback gain at the Nyquist
   frequency);
2. desired closed-loop poles ``P = P_D P_F``: ``P_D = 1 + p_1 q^-1 + p_2
   q^-2`` the discretised second-order pair of natural frequency ``omega_0``
   and damping ``zeta`` (``p_1 = -2 e^(-zeta omega_0 T) cos(omega_0 T
   sqrt(1 - zeta^2))``, ``p_2 = e^(-2 zeta omega_0 T)``), ``P_F = (1 - a_f
   q^-1)^m`` auxiliary real poles;
3. the Bezout (Diophantine) equation ``A H_S S' + q^-d B H_R R' = P``,
   solved exactly as a Sylvester linear system (:func:`solve_diophantine`)
   with ``deg S' = n_B' - 1``, ``deg R' = n_A' - 1`` (``A' = A H_S``, ``B' =
   q^-d B H_R``; the solution is unique when ``A'`` and ``B'`` are coprime);
4. ``S = H_S S'``, ``R = H_R R'``; ``T``: ``R(1)`` (``t_form: r_of_one``,
   the paper's choice: unit static gain, the reference sees the closed-loop
   poles) or ``R`` itself (``t_form: error``: the controller acts on the
   tracking error only, so with a perfect feedforward it outputs nothing);
5. the sensitivity functions (:func:`sensitivity_report`) on a frequency
   grid up to Nyquist::

       S_yp = A S / P,   S_up = -A R / P,   T_yr = q^-d B T / P,
       S_yb = -q^-d B R / P      (complementary sensitivity)

   and the margins: modulus margin ``1 / max |S_yp|``, delay margin
   ``min_i phi_i / omega_ci`` over the crossovers of the open loop
   ``q^-d B R / (A S)``, gain and phase margins. The design is accepted
   when the bounds of :class:`RstBounds` hold (:func:`check_design`).

Implementation with output limits (:func:`rst_step`): ``u(k) = sat(T r(k)
- R y(k) - sum_{i>=1} s_i u(k-i))`` where the past ``u`` are the **limited**
values (the scheme Landau and Astrom-Wittenmark give for RST anti-windup:
the controller's own state never leaves what the actuator delivers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, param, parameter_set

from .model_files import ModelFileError, read_model_file


@parameter_set
class RstDesignParams:
    """Closed-loop specification of the RST pole placement (group ``rst``).

    Attributes
    ----------
    natural_frequency_hz : float
        ``omega_0 / (2 pi)`` of the dominant pole pair, Hz.
    damping : float
        ``zeta`` of the dominant pole pair.
    auxiliary_pole : float
        ``a_f`` of the auxiliary poles ``(1 - a_f q^-1)^m`` (0: at the origin).
    auxiliary_count : int
        ``m``; the poles the Bezout degree leaves free are put at the origin.
    open_at_nyquist : bool
        ``H_R = 1 + q^-1`` (no feedback gain at Nyquist) instead of 1.
    t_form : str
        ``r_of_one``: ``T = R(1)`` (the paper); ``error``: ``T = R`` (acts on the
        error ``r - y``).
    """

    natural_frequency_hz: float = param(70.0, "natural frequency of the dominant poles", "Hz",
                                        0.01, 1e4)
    damping: float = param(0.9, "damping of the dominant poles", "", 0.05, 0.999)
    auxiliary_pole: float = param(0.5, "auxiliary real pole a_f", "", 0.0, 0.99)
    auxiliary_count: int = param(2, "number of auxiliary poles m", "", 0, 6)
    open_at_nyquist: bool = param(False, "fixed part H_R = 1 + q^-1 (open loop at Nyquist)")
    t_form: str = param("error", "reference polynomial T", choices=("r_of_one", "error"))


@dataclass(frozen=True)
class LinearPlant:
    """Discrete plant ``A y = q^-d B u`` (coefficients in ascending powers of ``q^-1``).

    Attributes
    ----------
    a : numpy.ndarray
        ``(1, a_1, ..., a_na)``.
    b : numpy.ndarray
        ``(0, b_1, ..., b_nb)`` (leading zero: ``B`` has no direct term), m/V.
    delay : int
        Extra pure delay ``d``, samples.
    sample_time_s : float
        ``T``, s.
    """

    a: np.ndarray
    b: np.ndarray
    delay: int
    sample_time_s: float

    def __post_init__(self) -> None:
        a = np.asarray(self.a, dtype=float)
        b = np.asarray(self.b, dtype=float)
        if a.ndim != 1 or a.size < 1 or a[0] != 1.0:
            raise ValueError(f"plant A must start with 1, got {a}")
        if b.ndim != 1 or b.size < 2 or b[0] != 0.0 or not np.any(b[1:] != 0.0):
            raise ValueError(f"plant B must be (0, b_1, ...) with some b_i != 0, got {b}")
        if self.delay < 0 or not self.sample_time_s > 0.0:
            raise ValueError("plant delay must be >= 0 and the sample time > 0")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)

    @property
    def b_delayed(self) -> np.ndarray:
        """Coefficients of ``q^-d B``."""
        return np.concatenate((np.zeros(self.delay), self.b))


@dataclass(frozen=True)
class RstController:
    """A designed RST controller and the polynomials it came from.

    Attributes
    ----------
    r, s, t : numpy.ndarray
        ``R``, ``S`` (``s[0] = 1``), ``T`` in ascending powers of ``q^-1``.
    p : numpy.ndarray
        Desired closed-loop characteristic polynomial.
    plant : LinearPlant
        The design model.
    """

    r: np.ndarray
    s: np.ndarray
    t: np.ndarray
    p: np.ndarray
    plant: LinearPlant


def _trim(c: np.ndarray, tol: float = 0.0) -> np.ndarray:
    c = np.asarray(c, dtype=float)
    nz = np.flatnonzero(np.abs(c) > tol)
    return c[:nz[-1] + 1] if nz.size else c[:1]


def solve_diophantine(a: np.ndarray, b: np.ndarray,
                      p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimal-degree solution of ``a S + b R = p`` (polynomials in ``q^-1``).

    Parameters
    ----------
    a : numpy.ndarray
        ``A'`` coefficients, ``a[0] != 0``, degree ``n_a``.
    b : numpy.ndarray
        ``B'`` coefficients (``b[0]`` may be 0: delay), degree ``n_b``.
    p : numpy.ndarray
        Right-hand side, degree ``<= n_a + n_b - 1``.

    Returns
    -------
    s : numpy.ndarray, shape (n_b,)
        ``S`` of degree ``n_b - 1``.
    r : numpy.ndarray, shape (n_a,)
        ``R`` of degree ``n_a - 1``.

    Raises
    ------
    ValueError
        If ``p`` has too high a degree or ``a`` and ``b`` have a common
        factor (singular Sylvester matrix).
    """
    a, b = _trim(a), _trim(b)
    na, nb = a.size - 1, b.size - 1
    n = na + nb
    if np.asarray(p).size > n:
        p = _trim(p)
    if p.size > n:
        raise ValueError(f"P has degree {p.size - 1}, at most {n - 1} for this plant")
    m = np.zeros((n, n))
    for j in range(nb):          # columns of S
        m[j:j + na + 1, j] = a
    for j in range(na):          # columns of R
        m[j:j + nb + 1, nb + j] = b
    rhs = np.zeros(n)
    rhs[:p.size] = p
    if np.linalg.cond(m) > 1e12:
        raise ValueError("A' and B' have a common factor: the Bezout equation has no solution")
    x = np.linalg.solve(m, rhs)
    return x[:nb], x[nb:]


def desired_poles(d: RstDesignParams, sample_time_s: float) -> np.ndarray:
    """``P_D P_F`` of a design, ascending powers of ``q^-1``."""
    w = 2.0 * math.pi * d.natural_frequency_hz
    zt = d.damping
    e = math.exp(-zt * w * sample_time_s)
    pd = np.array((1.0, -2.0 * e * math.cos(w * sample_time_s * math.sqrt(1.0 - zt * zt)),
                   e * e))
    for _ in range(d.auxiliary_count):
        pd = np.convolve(pd, (1.0, -d.auxiliary_pole))
    return pd


def design_rst(plant: LinearPlant, d: RstDesignParams) -> RstController:
    """Pole placement: solve the Bezout equation for ``plant`` and the specification ``d``.

    Raises
    ------
    ParameterError
        If the closed-loop polynomial has more poles than the plant and
        controller orders allow (lower ``rst.auxiliary_count``).
    """
    hs = np.array((1.0, -1.0))
    hr = np.array((1.0, 1.0)) if d.open_at_nyquist else np.array((1.0,))
    a1 = np.convolve(plant.a, hs)
    b1 = np.convolve(plant.b_delayed, hr)
    p = desired_poles(d, plant.sample_time_s)
    n_max = (a1.size - 1) + (_trim(b1).size - 1)
    if p.size > n_max:
        raise ParameterError(
            f"RST design: {p.size - 1} closed-loop poles asked (2 dominant + "
            f"'rst.auxiliary_count' = {d.auxiliary_count}), at most {n_max - 1} for this "
            f"plant model")
    s1, r1 = solve_diophantine(a1, b1, p)
    s = np.convolve(s1, hs)
    r = np.convolve(r1, hr)
    r, s = r / s[0], s / s[0]      # s_0 = p_0 = 1 up to rounding: make it exact
    t = np.array((r.sum(),)) if d.t_form == "r_of_one" else r.copy()
    return RstController(r=r, s=s, t=t, p=p, plant=plant)


def closed_loop_poles(c: RstController) -> np.ndarray:
    """Roots (in ``z``) of ``A S + q^-d B R``: the achieved closed-loop poles."""
    a_s = np.convolve(c.plant.a, c.s)
    b_r = np.convolve(c.plant.b_delayed, c.r)
    n = max(a_s.size, b_r.size)
    char = np.zeros(n)
    char[:a_s.size] += a_s
    char[:b_r.size] += b_r
    char = _trim(char, 1e-300)
    return np.roots(char) if char.size > 1 else np.array([])


def _eval(c: np.ndarray, zinv: np.ndarray) -> np.ndarray:
    """``sum_k c_k z^-k`` at the points ``zinv = z^-1``."""
    return np.polyval(np.asarray(c, dtype=complex)[::-1], zinv)


@dataclass(frozen=True)
class SensitivityReport:
    """Sensitivity functions of a design and its margins.

    Attributes
    ----------
    frequency_hz : numpy.ndarray
        Grid, (0, Nyquist], Hz.
    s_yp, s_up, t_yr, s_yb : numpy.ndarray
        Magnitudes ``|S_yp|``, ``|S_up|`` (V/m), ``|T_yr|``, ``|S_yb|``.
    modulus_margin : float
        ``1 / max |S_yp|``.
    delay_margin_s : float
        Smallest ``phase margin / crossover frequency``, s (inf if no crossover).
    phase_margin_deg : float
        Smallest phase margin at a gain crossover, deg.
    gain_margin : float
        Upper gain margin: smallest ``1 / |L|`` at a phase crossover (-180 deg)
        where ``|L| < 1``, inf if none (crossovers with ``|L| > 1``, which
        bound a gain decrease, are not counted).
    """

    frequency_hz: np.ndarray
    s_yp: np.ndarray
    s_up: np.ndarray
    t_yr: np.ndarray
    s_yb: np.ndarray
    modulus_margin: float
    delay_margin_s: float
    phase_margin_deg: float
    gain_margin: float

    @property
    def max_s_yp(self) -> float:
        """``max |S_yp|``."""
        return float(self.s_yp.max())

    @property
    def max_s_yb(self) -> float:
        """``max |S_yb|`` (complementary sensitivity)."""
        return float(self.s_yb.max())


def sensitivity_report(c: RstController, points: int = 4000) -> SensitivityReport:
    """Sensitivity functions and margins of a design on a log grid up to Nyquist."""
    ts = c.plant.sample_time_s
    f_nyq = 0.5 / ts
    f = np.geomspace(f_nyq * 1e-5, f_nyq, points)
    zinv = np.exp(-1j * 2.0 * math.pi * f * ts)
    a, bd = _eval(c.plant.a, zinv), _eval(c.plant.b_delayed, zinv)
    r, s, t, p = (_eval(x, zinv) for x in (c.r, c.s, c.t, c.p))
    p_true = a * s + bd * r
    s_yp = a * s / p_true
    s_up = -a * r / p_true
    t_yr = bd * t / p_true
    s_yb = -bd * r / p_true
    loop = bd * r / (a * s)
    mag = np.abs(loop)
    phase = np.unwrap(np.angle(loop))
    w = 2.0 * math.pi * f
    pm, dm = math.inf, math.inf
    cross = np.flatnonzero(np.diff(np.sign(mag - 1.0)) != 0)
    for i in cross:
        # interpolate the crossover in log frequency
        lo, hi = math.log(mag[i]), math.log(mag[i + 1])
        fr = lo / (lo - hi) if hi != lo else 0.0
        wc = w[i] * (w[i + 1] / w[i]) ** fr
        ph = phase[i] + fr * (phase[i + 1] - phase[i])
        margin = (ph + math.pi) % (2.0 * math.pi)      # phase above -180 deg, rad
        pm = min(pm, math.degrees(margin))
        dm = min(dm, margin / wc)
    gm = math.inf
    im = loop.imag
    for i in np.flatnonzero(np.diff(np.sign(im)) != 0):   # phase crossings of +-180 deg
        m = max(mag[i], mag[i + 1])
        if loop.real[i] < 0.0 and loop.real[i + 1] < 0.0 and m < 1.0:
            gm = min(gm, 1.0 / m)
    return SensitivityReport(f, np.abs(s_yp), np.abs(s_up), np.abs(t_yr), np.abs(s_yb),
                             float(1.0 / np.abs(s_yp).max()), float(dm), float(pm), float(gm))


@dataclass(frozen=True)
class RstBounds:
    """Robustness bounds a design must meet (Landau's usual values).

    Attributes
    ----------
    min_modulus_margin : float
        ``1 / max |S_yp| >=`` this (0.5: ``max |S_yp| <= 6 dB``, gain margin
        >= 2, phase margin >= 29 deg).
    min_delay_margin_samples : float
        Delay margin at least this many sample times.
    max_s_yb : float
        ``max |S_yb|`` (complementary sensitivity peak) at most this.
    """

    min_modulus_margin: float = 0.5
    min_delay_margin_samples: float = 1.0
    max_s_yb: float = 1.5


def check_design(c: RstController, bounds: RstBounds = RstBounds()) -> list[str]:
    """The bounds a design violates (empty list: accepted)."""
    rep = sensitivity_report(c)
    bad = []
    if rep.modulus_margin < bounds.min_modulus_margin:
        bad.append(f"modulus margin {rep.modulus_margin:.3f} < {bounds.min_modulus_margin}")
    dm = rep.delay_margin_s / c.plant.sample_time_s
    if dm < bounds.min_delay_margin_samples:
        bad.append(f"delay margin {dm:.2f} samples < {bounds.min_delay_margin_samples}")
    if rep.max_s_yb > bounds.max_s_yb:
        bad.append(f"max |S_yb| {rep.max_s_yb:.3f} > {bounds.max_s_yb}")
    if np.any(np.abs(closed_loop_poles(c)) >= 1.0):
        bad.append("a closed-loop pole is outside the unit circle")
    return bad


RstState = tuple[np.ndarray, np.ndarray, np.ndarray]
"""``(u_past, y_past, r_past)``: most recent first, lengths ``len(s) - 1``,
``len(r)``, ``len(t)`` (the present sample's ``y`` and ``r`` are shifted in
by :func:`rst_step`)."""


def rst_zero_state(c: RstController) -> RstState:
    """Zero history (controller at rest)."""
    return (np.zeros(c.s.size - 1), np.zeros(c.r.size), np.zeros(c.t.size))


def rst_step(x: RstState, r: float, y: float, c: RstController, u_min: float = -math.inf,
             u_max: float = math.inf) -> tuple[RstState, float]:
    """One sample of ``S u = T r - R y`` with output limits.

    Parameters
    ----------
    x : RstState
        History from :func:`rst_zero_state` or the previous step.
    r : float
        Reference of this sample, m.
    y : float
        Measurement of this sample, m.
    c : RstController
        The design.
    u_min, u_max : float, optional
        Output limits, V; the limited output is what enters the history.

    Returns
    -------
    x_new : RstState
        The history ``x``, updated in place (:func:`rst_update`).
    u : float
        Limited output, V.
    """
    u_past, y_past, r_past = x
    u = rst_update(c.t, c.r, c.s, u_past, y_past, r_past, float(r), float(y), float(u_min),
                   float(u_max))
    return x, u


@kernel
def _shift_in(history: np.ndarray, value: float) -> None:
    """``history <- (value, history[:-1])`` (most recent first), in place."""
    for i in range(history.shape[0] - 1, 0, -1):
        history[i] = history[i - 1]
    if history.shape[0]:
        history[0] = value


@kernel
def rst_update(t: np.ndarray, r: np.ndarray, s: np.ndarray, u_past: np.ndarray,
               y_past: np.ndarray, r_past: np.ndarray, ref: float, y: float, u_min: float,
               u_max: float) -> float:
    """``u = sat(T r_hist - R y_hist - S[1:] u_past)``; the histories are shifted in place.

    Parameters
    ----------
    t, r, s : numpy.ndarray
        Coefficients of ``T``, ``R`` and ``S`` (``s[0] = 1``).
    u_past, y_past, r_past : numpy.ndarray
        Histories, most recent first (:data:`RstState`); ``y`` and ``ref`` are
        shifted into ``y_past`` and ``r_past``, then the limited ``u`` into ``u_past``.
    ref, y : float
        Reference and measurement of this sample.
    u_min, u_max : float
        Output limits.
    """
    _shift_in(y_past, y)
    _shift_in(r_past, ref)
    tr = 0.0
    for i in range(t.shape[0]):
        tr += t[i] * r_past[i]
    ry = 0.0
    for i in range(r.shape[0]):
        ry += r[i] * y_past[i]
    su = 0.0
    for i in range(u_past.shape[0]):
        su += s[i + 1] * u_past[i]
    u = tr - ry - su
    if u > u_max:
        u = u_max
    elif u < u_min:
        u = u_min
    _shift_in(u_past, u)
    return u


__all__ = ["RstDesignParams", "LinearPlant", "RstController", "solve_diophantine",
           "desired_poles", "design_rst", "closed_loop_poles", "SensitivityReport",
           "sensitivity_report", "RstBounds", "check_design", "RstState", "rst_zero_state",
           "rst_step", "rst_update"]


# ---------------------------------------------------------------- model file of the design plant

LINEAR_PLANT_FORMAT = "hyst_linear_plant"
LINEAR_PLANT_VERSION = 1


def save_linear_plant(path, plant: LinearPlant, **extra: np.ndarray):
    """Write ``plant`` as a model file (``a``, ``b``, ``delay``, ``sample_time_s``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, format=np.array(LINEAR_PLANT_FORMAT),
             format_version=np.int64(LINEAR_PLANT_VERSION), a=plant.a, b=plant.b,
             delay=np.array([plant.delay], dtype=np.int64),
             sample_time_s=np.array([plant.sample_time_s]), **extra)
    return path


def load_linear_plant(path) -> LinearPlant:
    """Read and validate a linear design-plant model file.

    Raises
    ------
    ModelFileError
        If the file is missing, of another format or version, lacks an array,
        or its polynomials are not of the form ``A = (1, ...)``, ``B = (0, b_1,
        ...)``, or its delay is negative or its sample time not positive.
    """
    data = read_model_file(path, LINEAR_PLANT_FORMAT, LINEAR_PLANT_VERSION, {
        "a": (None,), "b": (None,), "delay": (1,), "sample_time_s": (1,)})
    try:
        return LinearPlant(data["a"], data["b"], int(data["delay"][0]),
                           float(data["sample_time_s"][0]))
    except ValueError as e:
        raise ModelFileError(f"model file {path}: {e}") from None


__all__ += ["LINEAR_PLANT_FORMAT", "LINEAR_PLANT_VERSION", "save_linear_plant",
            "load_linear_plant"]
