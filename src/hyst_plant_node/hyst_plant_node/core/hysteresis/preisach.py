"""Classical Preisach hysteresis with a continuous density, evaluated exactly (NOTES section 7).

Model
-----
A continuum of relays ``gamma_ab`` (``a >= b``) switching to +1 when the
input rises through ``a`` and to -1 when it falls through ``b``, weighted by
a density ``mu(a, b)`` of total mass 1; the hysteretic state is
``P = integral mu gamma`` in ``[-1, 1]`` and the output is::

    y = saturation_output * P + reversible_gain * tanh(u / reversible_field)

In the coercive and interaction fields ``h_c = (a - b)/2 >= 0`` and
``h_u = (a + b)/2`` the density is a product (mass ``f_c(h_c) f_u(h_u) dh_c
dh_u``)::

    f_c: lognormal, median coercive_median, log-standard deviation coercive_log_sigma
    f_u: centred at 0, scale interaction_sigma: Gaussian (standard deviation) or
         Lorentzian (half width at half maximum; ``interaction_density``)

so ``mu(a, b) = mu(-b, -a)``: the model is odd (``y[-u] = -y[u]`` from the
demagnetised state).

Everett function
    ``E(a, b)``, the mass of the triangle ``{b <= beta <= alpha <= a}``, is
    the one-dimensional integral ``E = int_0^((a-b)/2) f_c(h) [F_u(a - h) -
    F_u(b + h)] dh`` (``F_u`` the distribution function of ``f_u``), computed
    in ``s = ln h`` (where ``f_c`` is a Gaussian) by composite Gauss-Legendre
    quadrature on ``mu_s +- 8 sigma_s`` (:data:`QUADRATURE_PANELS` panels of
    :data:`QUADRATURE_ORDER` nodes; the mass outside is below 1e-15):
    the integrand is smooth, so the quadrature error is far below the
    float64 resolution of ``P``. This function defines the truth.
Memory sequence
    The state is the sequence of dominant alternating reversal points
    (Mayergoyz), each stored with its state ``P``; on a move of direction
    ``d`` from the last reversal point ``(x_r, P_r)``::

        rising:  P = P_r + 2 E(u, x_r)        falling: P = P_r - 2 E(x_r, u)

    An input beyond the reversal point before the last one wipes both out
    (wiping-out). From the demagnetised state (the interface on the line
    ``a + b = 0``, reached by AC demagnetisation) the first magnetisation
    curve is ``P = sign(u) V(|u|)``, ``V(u) = 2 int_0^u f_c(h) [F_u(u - h) -
    1/2] dh``; the largest ``|u|`` so far, the virgin radius ``R``, bounds the
    stored points, and a move beyond ``+-R`` wipes them all. The output is
    exact for an input monotone between the samples it is evaluated at,
    whatever the sample spacing (the tests split moves and compare).
Memory bound
    At most :data:`MEMORY_CAPACITY` reversal points are stored (a state of
    :data:`STATE_SIZE` floats). A reversal that would exceed the bound first
    forgets the innermost stored pair (the two latest points, the smallest
    minor loop in memory), then stores the new point: the output stays
    continuous and the approximation only changes the return point of that
    one loop (an error at most the Everett mass of that innermost loop,
    and only once the input comes back to it). Each such forgetting is
    counted in the state (entry :data:`S_FORGOTTEN`).
Moving (mean-field) form, option
    ``P = Preisach[v]`` of an effective input ``v = u + mean_field * P``:
    the minor loops are no longer congruent. Well posed (``v`` moves with
    ``u``) when ``mean_field * 2 max f_u < 1`` (``max f_u = 1 / (sigma_u
    sqrt(2 pi))`` for the Gaussian, ``1 / (pi sigma_u)`` for the
    Lorentzian), checked by :meth:`PreisachParams.validate`. ``v`` is solved
    per sample (Newton's method on the Everett function and its derivative,
    kept inside a bracket of the root, to the float64 resolution).
Eddy-current term, option
    ``v = u + mean_field P - eddy_coefficient dP/dt`` with ``dP/dt``
    taken as the implicit difference over the sample (a ``dt`` must be
    given, :func:`preisach_constants`): rate dependent, a field lag of
    ``eddy_coefficient * 2 pi f`` at a frequency ``f`` where ``P`` swings
    +-1 (small below 10 Hz for the presets). With ``eddy_coefficient = 0``
    (default) or no ``dt`` the model is rate independent.

State
-----
One float array of :data:`STATE_SIZE` entries: the input ``u``, the
effective input ``v``, ``P``, the direction of the last move of ``v`` (+1,
-1, 0 before the first), the virgin radius ``R``, the number of stored
points, the count of forgotten pairs, then the stored points as
``(x_k, P_k)`` pairs, oldest (outermost) first.

Units: ``u``, the fields, ``v`` and ``mean_field`` in the input unit;
``eddy_coefficient`` in the input unit times s; ``saturation_output`` and
``reversible_gain`` in the output unit.
"""

from __future__ import annotations

import functools
from functools import cached_property
import math
from typing import Any, Callable, Mapping

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, param, parameter_set, preset

#: Largest number of stored reversal points (the memory bound).
MEMORY_CAPACITY = 64
#: Entries of the state array.
S_U, S_V, S_P, S_DIRECTION, S_RADIUS, S_COUNT, S_FORGOTTEN = range(7)
#: First stored point (pairs ``x_k, P_k`` follow).
S_POINTS = 7
#: Size of the state array.
STATE_SIZE = S_POINTS + 2 * MEMORY_CAPACITY
#: Entries of :func:`preisach_constants`.
(K_SATURATION, K_MU_S, K_SIGMA_S, K_SIGMA_U, K_REV_GAIN, K_REV_FIELD, K_MEAN_FIELD,
 K_EDDY_PER_DT, K_KAPPA, K_LORENTZIAN) = range(10)
#: ``interaction_density`` choices.
GAUSSIAN, LORENTZIAN = "gaussian", "lorentzian"
#: Gauss-Legendre quadrature of the Everett function: panels and nodes per panel.
QUADRATURE_PANELS, QUADRATURE_ORDER = 4, 16
#: Half width of the integration range in ``ln h_c``, in ``coercive_log_sigma``.
LOG_SPAN = 8.0
_SQRT2 = math.sqrt(2.0)
_SQRT2PI = math.sqrt(2.0 * math.pi)


@parameter_set
class PreisachParams:
    """Density, reversible part and options of the Preisach model.

    Defaults: a generic stage in volts (coercive fields around 15 V, the
    drive span of the piezo presets about 140 V); a plant preset sets its
    own (the LATM's: :mod:`..latm`).

    Attributes
    ----------
    saturation_output : float
        Output at positive saturation of the hysteretic part, output unit.
    coercive_median : float
        Median of the lognormal coercive-field density ``f_c``, input unit.
    coercive_log_sigma : float
        Standard deviation of ``ln h_c``.
    interaction_density : str
        Shape of the interaction-field density ``f_u``: ``gaussian`` or
        ``lorentzian`` (Cauchy: heavy tails, a slow approach to saturation).
    interaction_sigma : float
        Scale of ``f_u``: the Gaussian's standard deviation or the
        Lorentzian's half width at half maximum, input unit.
    reversible_gain : float
        Gain of the reversible part ``reversible_gain tanh(u / reversible_field)``,
        output unit.
    reversible_field : float
        Field scale of the reversible part, input unit.
    mean_field : float
        Moving-model coefficient (0: classical), input unit.
    eddy_coefficient : float
        Eddy-current coefficient (0: rate independent), input unit times s.
    """

    saturation_output: float = param(40.0, "output of the hysteretic part at saturation",
                                     "", 0.0, 1e6)
    coercive_median: float = param(15.0, "median coercive field of the lognormal density",
                                   "", 1e-9, 1e6)
    coercive_log_sigma: float = param(0.6, "standard deviation of ln(coercive field)", "",
                                      0.01, 3.0)
    interaction_density: str = param(GAUSSIAN, "shape of the interaction-field density",
                                     choices=(GAUSSIAN, LORENTZIAN))
    interaction_sigma: float = param(20.0, "scale of the interaction-field density (Gaussian "
                                     "standard deviation, Lorentzian half width)", "", 1e-9,
                                     1e6)
    reversible_gain: float = param(60.0, "gain of the reversible part c tanh(u / u_s)", "",
                                   0.0, 1e6)
    reversible_field: float = param(150.0, "field scale u_s of the reversible part", "",
                                    1e-9, 1e9)
    mean_field: float = param(0.0, "moving-model coefficient a: v = u + a P", "", -1e6, 1e6)
    eddy_coefficient: float = param(0.0, "eddy-current coefficient b: v = u + a P - b dP/dt",
                                    "s", 0.0, 1e3)

    @cached_property
    def kernel_constants(self) -> np.ndarray:
        """:func:`preisach_constants` without the eddy term, read-only (what the kernels take)."""
        c = preisach_constants(self)
        c.flags.writeable = False
        return c

    def validate(self) -> None:
        """Well-posed moving model: ``mean_field * 2 max f_u < 1``."""
        kappa = self.mean_field * 2.0 * interaction_peak(self)
        if kappa >= 1.0:
            raise ParameterError(
                f"parameters 'mean_field' = {self.mean_field!r} and 'interaction_sigma' = "
                f"{self.interaction_sigma!r}: mean_field * 2 max f_u = {kappa:g} must be < 1 "
                f"(otherwise the effective input can jump)")


#: The unit of each field of :class:`PreisachParams` that has a plant's unit: the input's,
#: the output's or the input's times s (the others are dimensionless or choices).
_FIELD_UNITS = {"saturation_output": "output", "coercive_median": "input",
                "interaction_sigma": "input", "reversible_gain": "output",
                "reversible_field": "input", "mean_field": "input",
                "eddy_coefficient": "input s"}


def preisach_preset(*, input_unit: str = "", output_unit: str = "",
                    limits: Mapping[str, tuple[float, float]] | None = None,
                    **defaults: Any) -> Callable[[type], type]:
    """Class decorator: a plant's Preisach parameter set, :class:`PreisachParams` with its values.

    The decorated class (a subclass of :class:`PreisachParams`, its body a
    docstring) gets every field of :class:`PreisachParams` with the same
    description, range and choices, and the plant's defaults, units and,
    where given, ranges; it is then a :func:`~hyst_common.params.parameter_set`
    (:func:`~hyst_common.params.preset`).

    Parameters
    ----------
    input_unit, output_unit : str, optional
        Units of the model's input and output (the fields' units follow:
        ``eddy_coefficient`` in the input unit times s).
    limits : mapping of str to (float, float), optional
        Field name -> ``(low, high)``: a range of the plant's own (default:
        :class:`PreisachParams`' range).
    **defaults
        Field name -> the plant's default (default: :class:`PreisachParams`').
    """
    kinds = {"input": input_unit, "output": output_unit,
             "input s": f"{input_unit} s" if input_unit else "s"}
    return preset(PreisachParams, limits=limits, **defaults,
                  units={name: kinds[kind] for name, kind in _FIELD_UNITS.items()})


def interaction_peak(p: PreisachParams) -> float:
    """``max f_u``, the peak of the interaction-field density, 1 / input unit."""
    if p.interaction_density == LORENTZIAN:
        return 1.0 / (math.pi * p.interaction_sigma)
    return 1.0 / (p.interaction_sigma * _SQRT2PI)


@functools.lru_cache(maxsize=1)
def quadrature_rule() -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss-Legendre nodes and weights on ``[-1, 1]`` (the Everett quadrature)."""
    x, w = np.polynomial.legendre.leggauss(QUADRATURE_ORDER)
    edges = np.linspace(-1.0, 1.0, QUADRATURE_PANELS + 1)
    half = 0.5 * (edges[1:] - edges[:-1])
    mid = 0.5 * (edges[1:] + edges[:-1])
    nodes = (mid[:, None] + half[:, None] * x[None, :]).ravel()
    weights = (half[:, None] * w[None, :]).ravel()
    return np.ascontiguousarray(nodes), np.ascontiguousarray(weights)


def preisach_constants(p: PreisachParams, dt: float = 0.0) -> np.ndarray:
    """The parameters as the kernels read them (entries :data:`K_SATURATION` ... :data:`K_KAPPA`).

    Parameters
    ----------
    p : PreisachParams
        Model parameters.
    dt : float, optional
        Sample time, s, for the eddy-current term (0: the term is off).
    """
    eddy = p.eddy_coefficient / dt if dt > 0.0 else 0.0
    kappa = max(0.0, p.mean_field * 2.0 * interaction_peak(p))
    return np.array([p.saturation_output, math.log(p.coercive_median), p.coercive_log_sigma,
                     p.interaction_sigma, p.reversible_gain, p.reversible_field,
                     p.mean_field, eddy, kappa,
                     1.0 if p.interaction_density == LORENTZIAN else 0.0])


@kernel
def _interaction_cdf(x: float, sigma: float, lorentzian: bool) -> float:
    """Distribution function ``F_u`` of the interaction fields at ``x``."""
    if lorentzian:
        return 0.5 + math.atan(x / sigma) / math.pi
    return 0.5 * (1.0 + math.erf(x / (sigma * _SQRT2)))


@kernel
def _interaction_pdf(x: float, sigma: float, lorentzian: bool) -> float:
    """Density ``f_u`` of the interaction fields at ``x``."""
    z = x / sigma
    if lorentzian:
        return 1.0 / (math.pi * sigma * (1.0 + z * z))
    return math.exp(-0.5 * z * z) / (sigma * _SQRT2PI)


@kernel
def preisach_mass_slopes(a: float, b: float, triangle: bool, c: np.ndarray,
                         nodes: np.ndarray, weights: np.ndarray,
                         slopes: bool) -> tuple[float, float, float]:
    """Mass of the density over a region of the Preisach plane, and its derivatives.

    Parameters
    ----------
    a, b : float
        Bounds, input unit.
    triangle : bool
        True: the Everett triangle ``{b <= beta <= alpha <= a}`` (``E(a, b)``);
        False: the virgin region ``{h_u >= b, h_u + h_c <= a}`` (with
        ``b = 0``, half of the first magnetisation curve ``V(a)``).
    c : numpy.ndarray
        Model constants (:func:`preisach_constants`).
    nodes, weights : numpy.ndarray
        Quadrature rule on ``[-1, 1]`` (:func:`quadrature_rule`).
    slopes : bool
        Also integrate the derivatives (else they are returned as 0).

    Returns
    -------
    mass : float
        The mass, in ``[0, 1]``; 0 when ``a <= b``.
    d_a, d_b : float
        Its derivatives in ``a`` and (triangle only) in ``b`` (the integrand
        vanishes at the moving end of the range, so only the integrand's
        dependence counts).
    """
    k = 1.0 if triangle else 0.0
    h_max = (a - b) / (1.0 + k)
    if h_max <= 0.0:
        return 0.0, 0.0, 0.0
    mu, sigma_s, sigma_u = c[K_MU_S], c[K_SIGMA_S], c[K_SIGMA_U]
    lorentzian = c[K_LORENTZIAN] != 0.0
    lo = mu - LOG_SPAN * sigma_s
    hi = min(math.log(h_max), mu + LOG_SPAN * sigma_s)
    if hi <= lo:
        return 0.0, 0.0, 0.0
    half = 0.5 * (hi - lo)
    mid = 0.5 * (hi + lo)
    total = d_a = d_b = 0.0
    for j in range(nodes.shape[0]):
        s = mid + half * nodes[j]
        h = math.exp(s)
        z = (s - mu) / sigma_s
        density = math.exp(-0.5 * z * z) / (sigma_s * _SQRT2PI)
        upper = _interaction_cdf(a - h, sigma_u, lorentzian)
        lower = _interaction_cdf(b + k * h, sigma_u, lorentzian)
        wd = weights[j] * density
        total += wd * (upper - lower)
        if slopes:
            d_a += wd * _interaction_pdf(a - h, sigma_u, lorentzian)
            if triangle:
                d_b -= wd * _interaction_pdf(b + h, sigma_u, lorentzian)
    return total * half, d_a * half, d_b * half


@kernel
def preisach_mass(a: float, b: float, triangle: bool, c: np.ndarray, nodes: np.ndarray,
                  weights: np.ndarray) -> float:
    """The mass of :func:`preisach_mass_slopes` alone (``E(a, b)`` for a triangle)."""
    return preisach_mass_slopes(a, b, triangle, c, nodes, weights, False)[0]


@kernel
def _surviving_count(x: np.ndarray, v: float, d: float) -> int:
    """Stored points left after a move of direction ``d`` to ``v`` (wiping-out)."""
    n = int(x[S_COUNT])
    while n > 0:
        if n >= 2 and d * (v - x[S_POINTS + 2 * (n - 2)]) >= 0.0:
            n -= 2
        elif n == 1 and d * v >= x[S_RADIUS]:
            n = 0
        else:
            break
    return n


@kernel
def _branch_state(x: np.ndarray, v: float, d: float, n: int, c: np.ndarray,
                  nodes: np.ndarray, weights: np.ndarray,
                  slopes: bool) -> tuple[float, float]:
    """``P`` and ``dP/dv`` at ``v`` on the branch of direction ``d`` left by ``n`` points."""
    if n == 0:  # the first magnetisation curve
        m, m_a, _ = preisach_mass_slopes(abs(v), 0.0, False, c, nodes, weights, slopes)
        return (2.0 * m if v >= 0.0 else -2.0 * m), 2.0 * m_a
    x_r = x[S_POINTS + 2 * (n - 1)]
    p_r = x[S_POINTS + 2 * (n - 1) + 1]
    if d > 0.0:
        m, m_a, _ = preisach_mass_slopes(v, x_r, True, c, nodes, weights, slopes)
        return p_r + 2.0 * m, 2.0 * m_a
    m, _, m_b = preisach_mass_slopes(x_r, v, True, c, nodes, weights, slopes)
    return p_r - 2.0 * m, -2.0 * m_b


@kernel
def preisach_advance_of(x: np.ndarray, u: float, c: np.ndarray, nodes: np.ndarray,
                        weights: np.ndarray) -> None:
    """Advance one Preisach model to the input ``u`` (monotone from the last), in place.

    Parameters
    ----------
    x : numpy.ndarray, shape (STATE_SIZE,)
        State (see the module docstring).
    u : float
        New input, input unit.
    c : numpy.ndarray
        Model constants (:func:`preisach_constants`).
    nodes, weights : numpy.ndarray
        Quadrature rule (:func:`quadrature_rule`).
    """
    v0, p0 = x[S_V], x[S_P]
    h0 = v0 - c[K_MEAN_FIELD] * p0 - u  # the residual at v0, whatever the direction
    x[S_U] = u
    if h0 == 0.0:
        return
    d = 1.0 if h0 < 0.0 else -1.0
    if d != x[S_DIRECTION]:
        if x[S_DIRECTION] != 0.0:  # a reversal: store (v0, P0)
            n = int(x[S_COUNT])
            if n >= MEMORY_CAPACITY:  # the bound: forget the innermost pair
                n -= 2
                x[S_FORGOTTEN] += 1.0
            x[S_POINTS + 2 * n] = v0
            x[S_POINTS + 2 * n + 1] = p0
            x[S_COUNT] = n + 1
        x[S_DIRECTION] = d
    if c[K_MEAN_FIELD] == 0.0 and c[K_EDDY_PER_DT] == 0.0:
        v = u
    else:  # safeguarded Newton iteration on the monotone residual
        g = c[K_MEAN_FIELD] - c[K_EDDY_PER_DT]  # residual: v - g P(v) - u - (b/dt) P0
        lo = v0  # the root lies between lo (residual of the sign of h0) and hi
        hi = v0 + d * abs(h0) / (1.0 - c[K_KAPPA])
        slope = _branch_state(x, v0, d, _surviving_count(x, v0, d), c, nodes, weights,
                              True)[1]
        v, f_v = v0, h0
        for _ in range(100):
            v_new = v - f_v / (1.0 - g * slope)
            if (v_new - lo) * (v_new - hi) > 0.0:  # outside the bracket: bisect
                v_new = 0.5 * (lo + hi)
            # a Newton step this small leaves the next one below the float64 resolution
            converged = abs(v_new - v) <= 1e-12 * max(abs(v_new), c[K_SIGMA_U])
            v = v_new
            if converged:
                break
            p, slope = _branch_state(x, v, d, _surviving_count(x, v, d), c, nodes, weights,
                                     True)
            f_v = v - c[K_MEAN_FIELD] * p + c[K_EDDY_PER_DT] * (p - p0) - u
            if f_v == 0.0:
                break
            if (f_v > 0.0) == (h0 > 0.0):
                lo = v
            else:
                hi = v
    n = _surviving_count(x, v, d)
    p = _branch_state(x, v, d, n, c, nodes, weights, False)[0]
    x[S_COUNT] = n
    if n == 0:
        x[S_RADIUS] = max(x[S_RADIUS], abs(v))
    x[S_V], x[S_P] = v, p


@kernel
def preisach_output_of(x: np.ndarray, c: np.ndarray) -> float:
    """Output ``saturation_output P + reversible_gain tanh(u / reversible_field)``."""
    return c[K_SATURATION] * x[S_P] + c[K_REV_GAIN] * math.tanh(x[S_U] / c[K_REV_FIELD])


@kernel
def preisach_run(x: np.ndarray, u: np.ndarray, c: np.ndarray, nodes: np.ndarray,
                 weights: np.ndarray, y: np.ndarray) -> None:
    """Advance one Preisach model over successive inputs, in place, and give each output.

    Parameters
    ----------
    x : numpy.ndarray, shape (STATE_SIZE,)
        State (see the module docstring); advanced to the last input.
    u : numpy.ndarray, shape (N,)
        Inputs, each reached monotonically from the one before, input unit.
    c : numpy.ndarray
        Model constants (:func:`preisach_constants`).
    nodes, weights : numpy.ndarray
        Quadrature rule (:func:`quadrature_rule`).
    y : numpy.ndarray, shape (N,)
        Filled with the output after each input, output unit.
    """
    for k in range(u.shape[0]):
        preisach_advance_of(x, u[k], c, nodes, weights)
        y[k] = preisach_output_of(x, c)


def preisach_demagnetised_state() -> np.ndarray:
    """The demagnetised state at zero input (``P = 0``, nothing stored)."""
    return np.zeros(STATE_SIZE)


def preisach_initial_state(p: PreisachParams, x0: float = 0.0) -> np.ndarray:
    """Demagnetised state, then the first magnetisation curve to ``x0``.

    Parameters
    ----------
    p : PreisachParams
        Model parameters.
    x0 : float, optional
        Initial input, input unit.
    """
    x = preisach_demagnetised_state()
    if x0 != 0.0:
        preisach_advance_of(x, float(x0), p.kernel_constants, *quadrature_rule())
    return x


def preisach_advance(state: np.ndarray, x: float, p: PreisachParams,
                     dt: float = 0.0) -> np.ndarray:
    """State after the input moved (monotonically) to ``x``: a new array.

    Parameters
    ----------
    state : numpy.ndarray, shape (STATE_SIZE,)
        State before; not changed.
    x : float
        New input, input unit.
    p : PreisachParams
        Model parameters.
    dt : float, optional
        Time since the last input, s (the eddy-current term; 0: off).
    """
    new = np.array(state, dtype=float)
    c = preisach_constants(p, dt) if dt > 0.0 and p.eddy_coefficient else p.kernel_constants
    preisach_advance_of(new, float(x), c, *quadrature_rule())
    return new


def preisach_output(state: np.ndarray, p: PreisachParams) -> float:
    """Output of a state, output unit."""
    return float(preisach_output_of(np.asarray(state, dtype=float), p.kernel_constants))


def preisach_sequence(x: np.ndarray, p: PreisachParams, x0: float = 0.0,
                      dt: float = 0.0) -> np.ndarray:
    """Output for a whole input sequence, from the state of :func:`preisach_initial_state`.

    Parameters
    ----------
    x : array_like, shape (N,)
        Input samples, input unit.
    p : PreisachParams
        Model parameters.
    x0 : float, optional
        Initial input.
    dt : float, optional
        Sample time, s (the eddy-current term; 0: off).
    """
    state = preisach_initial_state(p, x0)
    u = np.ascontiguousarray(np.asarray(x, dtype=float).ravel())
    out = np.empty(len(u))
    preisach_run(state, u, preisach_constants(p, dt), *quadrature_rule(), out)
    return out


def everett(a: float, b: float, p: PreisachParams) -> float:
    """Everett function ``E(a, b)``: the density's mass on ``{b <= beta <= alpha <= a}``."""
    return float(preisach_mass(float(a), float(b), True, preisach_constants(p),
                               *quadrature_rule()))


__all__ = ["MEMORY_CAPACITY", "STATE_SIZE", "S_U", "S_V", "S_P", "S_DIRECTION", "S_RADIUS",
           "S_COUNT", "S_FORGOTTEN", "S_POINTS", "GAUSSIAN", "LORENTZIAN", "PreisachParams",
           "preisach_preset",
           "interaction_peak", "quadrature_rule",
           "preisach_constants", "preisach_mass_slopes", "preisach_mass",
           "preisach_advance_of", "preisach_output_of", "preisach_run",
           "preisach_demagnetised_state", "preisach_initial_state", "preisach_advance",
           "preisach_output", "preisach_sequence", "everett"]
