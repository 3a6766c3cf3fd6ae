"""Jiles-Atherton (JA) direct hysteresis model (ja_nn paper eq. 2, NOTES section 3).

Input: a current ``i`` (A). Output: ``theta = mu0 * (H + M) + offset`` (the
paper's eq. 2a-2b with ``mu0`` as an output gain). With

* ``H = ki * i`` (A/m), the effective field ``He = H + alpha * M``,
* the anhysteretic ``Man = Ms * L(He / a)``, ``L(x) = coth(x) - 1/x``,
* ``delta = sign(dH)`` (+1 rising, -1 falling),
* ``eta = Man - M + k c delta dMan/dHe``,

the magnetisation obeys ``dM/dH = eta / (k delta - alpha eta)``. This is the
classical JA law ``dM/dHe = (Man - M)/(k delta) + c dMan/dHe`` with the
reversible fraction ``c`` written into ``eta`` and the chain rule through
``He`` solved for ``dM/dH``.

Numerics
--------
Langevin series
    ``L`` and ``L'`` cancel catastrophically near ``x = 0``; for ``|x| <``
    :data:`SERIES_LIMIT` they use their Taylor series, elsewhere the closed
    forms (``L' = 1/x^2 - 1/sinh^2 x``): :mod:`hyst_common.special`.
Irreversible clamp
    Just after a reversal ``(Man - M) * delta < 0``: the irreversible term
    would then drive M away from Man and give a negative susceptibility. As
    in the standard model the irreversible term is dropped there and only
    the reversible one acts, ``dM/dH = c L'' / (1 - alpha c L'')`` with
    ``L'' = dMan/dHe``.
Input increments
    A move from ``H0`` to ``H1`` is integrated in ``n = ceil(|H1 - H0| /
    max_field_step)`` equal steps of the classical fourth-order Runge-Kutta
    method in ``H`` (``delta`` fixed over the move), so the loop does not
    depend on how the input is sampled in time: a move split into pieces
    gives the same ``M`` to the integration error (the tests compare two
    sample times). The model is rate independent: only the path of ``H``
    matters, never its speed. The slope is one kernel (:func:`ja_slope_of`),
    called by the RK4 kernel (:func:`ja_advance_of`, the project's one RK4
    loop :func:`hyst_common.rk4.rk4_monotone_advance` with this slope), which
    the LATM plant's and the reluctance plant's compiled steps call.

Well-posedness (:meth:`JilesAthertonParams.validate`): ``alpha Ms / (3a) < 1``
(a single-valued anhysteretic: ``dMan/dHe <= Ms/(3a)``) and ``k > alpha
(2 Ms + k c Ms / (3a))``, which keeps ``k delta - alpha eta`` of the sign of
``delta`` for every ``|M| <= Ms`` (no negative or infinite susceptibility).

The default parameters are the LATM bench's truth (see :mod:`..latm`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, param, parameter_set, preset
from hyst_common.rk4 import rk4_monotone_advance
from hyst_common.special import LANGEVIN_SERIES_LIMIT as SERIES_LIMIT
from hyst_common.special import langevin, langevin_derivative


def _io_texts(current: str, output: str, output_unit: str, gain_unit: str,
              offset_symbol: str = "") -> dict[str, tuple[str, str]]:
    """Description and unit of the fields that name the model's input and output."""
    return {"ki": (f"current gain H = ki * {current}", "1/m"),
            "mu0": (f"output gain {output} = mu0 (H + M) + offset", gain_unit),
            "offset": (f"output offset {offset_symbol}".rstrip(), output_unit)}


#: The LATM's: current ``i``, angle ``theta`` (rad), the paper's offset ``Delta``.
_LATM_IO = _io_texts("i", "theta", "rad", "rad m/A", "Delta")


@parameter_set
class JilesAthertonParams:
    """The eight parameters of the JA direct model plus its integration step.

    Defaults: the LATM bench's truth (a loop of about +-20 deg at 0.5 A with
    a coercive current near 26 mA; see :mod:`..latm`).

    Attributes
    ----------
    ms : float
        Saturation magnetisation ``Ms``, A/m.
    a : float
        Anhysteretic shape factor, A/m.
    k : float
        Pinning (energy-loss) constant, A/m.
    c : float
        Reversibility factor (0: all irreversible).
    alpha : float
        Mean-field (inter-domain coupling) constant.
    ki : float
        Current gain ``H = ki i``, A/m per A (1/m).
    mu0 : float
        Output gain ``theta = mu0 (H + M) + offset`` (the paper's ``mu0``
        used as a gain), rad per A/m.
    offset : float
        Output offset (the paper's ``Delta``), rad.
    max_field_step : float
        Largest ``H`` increment of one integration step, A/m.
    """

    ms: float = param(1.2e6, "saturation magnetisation Ms", "A/m", 1.0, 1e8)
    a: float = param(1000.0, "anhysteretic shape factor a", "A/m", 1e-3, 1e7)
    k: float = param(550.0, "pinning (energy-loss) constant k", "A/m", 1e-3, 1e7)
    c: float = param(0.25, "reversibility factor c", "", 0.0, 0.99)
    alpha: float = param(2e-5, "mean-field constant alpha", "", 0.0, 1.0)
    ki: float = param(1.5e4, *_LATM_IO["ki"], 1e-3, 1e9)
    mu0: float = param(3.4e-7, *_LATM_IO["mu0"], 1e-15, 1e3)
    offset: float = param(0.0, *_LATM_IO["offset"], -10.0, 10.0)
    max_field_step: float = param(2.0, "largest H increment of one integration step",
                                  "A/m", 1e-6, 1e6)

    def validate(self) -> None:
        """Well-posedness of the model (see the module docstring)."""
        chi_an = self.ms / (3.0 * self.a)
        if self.alpha * chi_an >= 1.0:
            raise ParameterError(
                f"parameters 'alpha' = {self.alpha!r}, 'ms' = {self.ms!r}, 'a' = {self.a!r}: "
                f"alpha*ms/(3a) = {self.alpha * chi_an:g} must be < 1 (multi-valued "
                f"anhysteretic)")
        if self.k <= self.alpha * (2.0 * self.ms + self.k * self.c * chi_an):
            raise ParameterError(
                f"parameters 'k' = {self.k!r}, 'alpha' = {self.alpha!r}: k must exceed "
                f"alpha*(2 ms + k c ms/(3a)) = "
                f"{self.alpha * (2.0 * self.ms + self.k * self.c * chi_an):g} A/m "
                f"(otherwise the susceptibility can turn negative or infinite)")


#: Entries of :func:`ja_constants`, the parameters as the kernels read them.
C_MS, C_A, C_K, C_C, C_ALPHA, C_KI, C_MU0, C_OFFSET, C_MAX_STEP = range(9)


def ja_constants(p: JilesAthertonParams) -> np.ndarray:
    """The parameters as a float array (entries :data:`C_MS` ... :data:`C_MAX_STEP`)."""
    return np.array([p.ms, p.a, p.k, p.c, p.alpha, p.ki, p.mu0, p.offset, p.max_field_step])


@kernel
def ja_slope_of(h: float, m: float, delta: float, c: np.ndarray) -> float:
    """Differential susceptibility ``dM/dH`` at ``(H, M)`` moving in ``delta``.

    Parameters
    ----------
    h : float
        Field ``H``, A/m.
    m : float
        Magnetisation ``M``, A/m.
    delta : float
        +1 for a rising, -1 for a falling field.
    c : numpy.ndarray
        Model parameters (:func:`ja_constants`).

    Returns
    -------
    float
        ``dM/dH`` (dimensionless), with the irreversible clamp applied.
    """
    ms, a, k, alpha = c[C_MS], c[C_A], c[C_K], c[C_ALPHA]
    x = (h + alpha * m) / a
    man = ms * langevin(x)
    dman = ms / a * langevin_derivative(x)
    rev = k * c[C_C] * delta * dman
    if (man - m) * delta > 0.0:
        eta = man - m + rev
    else:  # clamp: no irreversible change away from the anhysteretic
        eta = rev
    return eta / (k * delta - alpha * eta)


@kernel
def ja_advance_of(h0: float, m0: float, h1: float, c: np.ndarray) -> float:
    """Magnetisation after a monotone field move from ``h0`` to ``h1``.

    Classical RK4 in ``H`` over ``ceil(|h1 - h0| / max_field_step)`` equal
    steps, ``delta = sign(h1 - h0)``: :func:`hyst_common.rk4.rk4_monotone_advance`
    with the slope :func:`ja_slope_of`.

    Parameters
    ----------
    h0, m0 : float
        Field and magnetisation at the start, A/m.
    h1 : float
        Field at the end, A/m.
    c : numpy.ndarray
        Model parameters (:func:`ja_constants`).

    Returns
    -------
    float
        Magnetisation at ``h1``, A/m (``m0`` if ``h1 == h0``).
    """
    return rk4_monotone_advance(ja_slope_of, h0, m0, h1, c, c[C_MAX_STEP], np.inf)


def ja_slope(h: float, m: float, delta: float, p: JilesAthertonParams) -> float:
    """:func:`ja_slope_of` with the parameter set ``p``."""
    return ja_slope_of(h, m, delta, ja_constants(p))


def ja_advance(h0: float, m0: float, h1: float, p: JilesAthertonParams) -> float:
    """:func:`ja_advance_of` with the parameter set ``p``."""
    return ja_advance_of(h0, m0, h1, ja_constants(p))


def ja_output(h: float, m: float, p: JilesAthertonParams) -> float:
    """Model output ``mu0 (H + M) + offset``."""
    return p.mu0 * (h + m) + p.offset


def ja_preset(*, current: str, output: str, output_unit: str, gain_unit: str,
              offset_symbol: str = "", **defaults: float) -> Callable[[type], type]:
    """Class decorator: a plant's JA parameter set, :class:`JilesAthertonParams` with its values.

    The decorated class (a subclass of :class:`JilesAthertonParams`, its body
    a docstring) gets every field of :class:`JilesAthertonParams` with the
    same range, the plant's defaults, and the descriptions and units of
    ``ki``, ``mu0`` and ``offset`` written with the plant's names of the
    model's input and output (:func:`~hyst_common.params.preset`).

    Parameters
    ----------
    current : str
        Symbol of the input current (``H = ki * current``).
    output : str
        Symbol of the output (``output = mu0 (H + M) + offset``).
    output_unit, gain_unit : str
        Units of ``offset`` (the output's) and of ``mu0``.
    offset_symbol : str, optional
        The offset's symbol in its description.
    **defaults
        Field name -> the plant's default (default: :class:`JilesAthertonParams`').
    """
    texts = _io_texts(current, output, output_unit, gain_unit, offset_symbol)
    return preset(JilesAthertonParams, docs={k: doc for k, (doc, _) in texts.items()},
                  units={k: unit for k, (_, unit) in texts.items()}, **defaults)


@ja_preset(current="r", output="y", output_unit="A", gain_unit="A/(A/m)", ms=1.6e6, a=2000.0,
           k=20.0, c=0.2, alpha=1e-6, ki=1000.0, mu0=4.0e-6, offset=0.0)
class JaCoreParams(JilesAthertonParams):
    """JA model as the core hysteresis of the reluctance actuator (``hysteresis.model: ja``).

    The output is the magnetising-current equivalent ``y = mu0 (H + M) +
    offset`` (A) of a coil current ``r`` (A), the quantity the force law
    ``F = k y^2 / xg^2`` uses. Defaults: ``y`` about equal to ``r`` on the
    first rise (``y(2 A) = 2 A``), saturating above about 2 A (``y(2.5 A)``
    about 2.43 A), a loop about 33 mA wide at 1 A (the Lambert-W default is
    40 mA), remanence about 17 mA.
    """


#: Row indices of the JA core state (the rows 3 and 4 match :mod:`.lambert_w`).
JA_H, JA_M, JA_DIRECTION, JA_R_LAST, JA_Y_LAST = range(5)


def ja_core_initial_state(n: int) -> np.ndarray:
    """State of ``n`` demagnetised JA cores at zero current, shape ``(5, n)``."""
    return np.zeros((5, n))


@kernel
def ja_core_advance(x: np.ndarray, r: np.ndarray, c: np.ndarray, y: np.ndarray) -> None:
    """Advance independent JA cores over a block of substep currents (in place).

    Parameters
    ----------
    x : numpy.ndarray, shape (5, n)
        Core states (rows ``H, M, direction, r_last, y_last``), advanced to
        the state after the last row of ``r``.
    r : numpy.ndarray, shape (S, n)
        ``S`` successive currents of each core, A.
    c : numpy.ndarray
        Model parameters (:func:`ja_constants`, shared by all cores).
    y : numpy.ndarray, shape (S, n)
        Filled with the outputs ``mu0 (H + M) + offset``.
    """
    ki, mu0, offset = c[C_KI], c[C_MU0], c[C_OFFSET]
    for j in range(x.shape[1]):
        h, m = x[JA_H, j], x[JA_M, j]
        for s in range(r.shape[0]):
            h_new = ki * r[s, j]
            if h_new != h:
                x[JA_DIRECTION, j] = 1.0 if h_new > h else -1.0
                m = ja_advance_of(h, m, h_new, c)
                h = h_new
            y[s, j] = mu0 * (h + m) + offset
        x[JA_H, j], x[JA_M, j] = h, m
        x[JA_R_LAST, j], x[JA_Y_LAST, j] = r[r.shape[0] - 1, j], y[r.shape[0] - 1, j]


@kernel
def _ja_fields(h_in: np.ndarray, c: np.ndarray, h0: float, m0: float, m_out: np.ndarray) -> None:
    h, m = h0, m0
    for j in range(h_in.shape[0]):
        m = ja_advance_of(h, m, h_in[j], c)
        h = h_in[j]
        m_out[j] = m


def ja_sequence(i: np.ndarray, p: JilesAthertonParams, h0: float = 0.0,
                m0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Response of the model to a current sequence, from the state ``(h0, m0)``.

    Consecutive samples are joined by monotone moves (:func:`ja_advance_of`).

    Parameters
    ----------
    i : array_like, shape (N,)
        Current samples, A.
    p : JilesAthertonParams
        Model parameters.
    h0, m0 : float, optional
        Initial field and magnetisation, A/m (default: demagnetised at 0).

    Returns
    -------
    theta : numpy.ndarray, shape (N,)
        Output ``mu0 (H + M) + offset``.
    h, m : numpy.ndarray, shape (N,)
        Field and magnetisation, A/m.
    """
    currents = np.asarray(i, dtype=float).ravel()
    hs = p.ki * currents
    ms = np.empty_like(hs)
    _ja_fields(hs, ja_constants(p), float(h0), float(m0), ms)
    return p.mu0 * (hs + ms) + p.offset, hs, ms


__all__ = ["SERIES_LIMIT", "JilesAthertonParams", "JaCoreParams", "langevin",
           "langevin_derivative", "ja_constants", "ja_slope_of", "ja_advance_of", "ja_slope",
           "ja_advance", "ja_output", "ja_sequence", "JA_H", "JA_M", "JA_DIRECTION",
           "JA_R_LAST", "JA_Y_LAST", "ja_core_initial_state", "ja_core_advance"]
