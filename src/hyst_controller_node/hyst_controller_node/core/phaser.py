"""Constant and variable phaser (Cruz-Hernandez and Hayward): lead filters against hysteresis.

For periodic inputs a hysteresis behaves like a phase lag that depends on
the input amplitude (the loops open up or close with it). A *phaser* shifts
a periodic signal by a constant angle ``phi`` with unit magnitude; a causal
approximation over a band ``[w1, w2]`` is the lead filter (paper eq. 7)::

    L(s) = k (s^n + a_{n-1} s^{n-1} + ... + a_0) / (s^n + b_{n-1} s^{n-1} + ... + b_0)

with its ``n`` zeros fixed between ``w1`` and ``w2`` and its ``n`` poles
chosen so that the phase is about ``phi`` over the band. The **variable
phaser** (eq. 8) keeps the numerator and makes the denominator depend on
the input magnitude ``|u|``: for ``m`` magnitudes ``A_j`` a phaser of angle
``phi(A_j)`` (the measured lag of the plant at that amplitude) is designed,
and each coefficient ``b_i(|u|)`` is a polynomial fitted through the
``b_i^j`` (the paper: quadratics in ``|u|``, ``n = 4``). The
**constant phaser** is one of them, of a fixed angle.

Deviation from the paper, kept explicit: a gain ``k`` (also a polynomial in
``|u|``) makes the magnitude 1 at the geometric centre of the band, so the
cascade does not change the loop gain there (the paper's filters, monic
over monic, have a magnitude below 1 in the band).

Discrete realisation (:class:`PhaserFilter`): controllable canonical form
of ``L(s) = k (1 + (a - b)(s) / den(s))``, discretised per sample by the
bilinear (Tustin) rule with the coefficients of that sample's ``|u|``
(clipped to the design range ``[A_min, A_max]``: the fitted polynomials are
not used outside it)::

    M  = (I - A T / 2)^-1
    x+ = M (I + A T / 2) x + M B T u
    y  = k (C M x + (1 + C M B T / 2) u)

The magnitude ``|u|`` is ``|u - u_centre|`` of this sample
(``amplitude_source: instantaneous``, the paper's implementation) or the
half peak-to-peak of the last completed half cycle of ``u``
(``reversal``: the angle changes at reversals only, the improvement the
paper suggests).

Design (:func:`design_phaser`): zeros log-spaced over the band, poles by
least squares on the phase error over a log grid of the band (scipy), from
the recursive lead start ``p_i = z_i alpha``. Model file
(:func:`load_phaser_model`): ``.npz``, ``format = "hyst_phaser"``,
``format_version = 1``; ``numerator`` (n,) ``a_{n-1} .. a_0``; ``b_poly``
(n, q) coefficients (highest power first, numpy ``polyval`` order) of each
``b_{n-1} .. b_0`` in ``|u|`` (V); ``k_poly`` (q,); ``amplitude_range`` (2,)
V; ``constant_denominator`` (n,), ``constant_gain`` (1,),
``constant_angle_rad`` (1,); ``band_rad_s`` (2,); the design data
``amplitudes_v`` (m,), ``angles_rad`` (m,); and the plant's nominal static
gain ``plant_gain_m_per_v`` (1,), ``u_centre_v`` (1,), ``y_centre_m`` (1,)
for the feedforward scaling. Every denominator over the amplitude range is
checked Hurwitz on load.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hyst_common.jit import kernel

from .model_files import ModelFileError, read_model_file

PHASER_MODEL_FORMAT = "hyst_phaser"
PHASER_MODEL_VERSION = 1


def lead_response(numerator: np.ndarray, denominator: np.ndarray, gain: float,
                  w: np.ndarray) -> np.ndarray:
    """``L(j w)`` of ``gain (s^n + num) / (s^n + den)`` (coefficients highest power first)."""
    s = 1j * np.asarray(w, dtype=float)
    return gain * np.polyval(np.concatenate(([1.0], numerator)), s) / np.polyval(
        np.concatenate(([1.0], denominator)), s)


def design_phaser(angle_rad: float, band_rad_s: tuple[float, float], order: int = 4,
                  zeros: np.ndarray | None = None,
                  grid: int = 200) -> tuple[np.ndarray, np.ndarray, float]:
    """A lead filter of nearly constant phase ``angle_rad`` over the band.

    Parameters
    ----------
    angle_rad : float
        Phase lead wanted, rad (0 <= angle < pi / 2).
    band_rad_s : tuple of float
        ``(w1, w2)``, rad/s.
    order : int
        ``n``.
    zeros : array_like, optional
        The ``n`` zeros (positive, rad/s: factors ``s + z``); default
        log-spaced between ``w1`` and ``w2``.
    grid : int
        Frequencies of the phase fit.

    Returns
    -------
    numerator, denominator : numpy.ndarray, shape (n,)
        ``a_{n-1} .. a_0`` and ``b_{n-1} .. b_0``.
    gain : float
        ``k`` for magnitude 1 at ``sqrt(w1 w2)``.
    """
    # heavy import: scipy.optimize, only for the fit
    from scipy.optimize import least_squares

    w1, w2 = band_rad_s
    z = np.geomspace(w1, w2, order) if zeros is None else np.asarray(zeros, float)
    num = np.poly(-z)[1:].real
    w = np.geomspace(w1, w2, grid)
    if angle_rad <= 0.0:
        den = num.copy()
    else:
        alpha0 = math.exp(2.0 * math.tan(min(angle_rad, 1.4)) * math.log(w2 / w1) /
                          max(order, 1) / math.pi) if order else 1.0

        def residual(logp):
            phase = np.sum(np.arctan(w[:, None] / z) - np.arctan(w[:, None] / np.exp(logp)),
                           axis=1)
            return phase - angle_rad

        sol = least_squares(residual, np.log(z * max(alpha0, 1.0 + 1e-3)), method="lm")
        den = np.poly(-np.exp(sol.x))[1:].real
    wc = math.sqrt(w1 * w2)
    gain = 1.0 / abs(lead_response(num, den, 1.0, np.array([wc]))[0])
    return num, den, gain


class PhaserModel(NamedTuple):
    """A constant and a variable phaser with their design data (see module docstring)."""

    numerator: np.ndarray
    b_poly: np.ndarray
    k_poly: np.ndarray
    amplitude_range: np.ndarray
    constant_denominator: np.ndarray
    constant_gain: float
    constant_angle_rad: float
    band_rad_s: np.ndarray
    amplitudes_v: np.ndarray
    angles_rad: np.ndarray
    plant_gain_m_per_v: float
    u_centre_v: float
    y_centre_m: float

    def variable_coefficients(self, magnitude: float) -> tuple[np.ndarray, float]:
        """Denominator ``b_{n-1} .. b_0`` and gain ``k`` at the input magnitude (V)."""
        a = min(max(magnitude, self.amplitude_range[0]), self.amplitude_range[1])
        den = np.empty(self.b_poly.shape[0])
        k = polyval_rows(self.b_poly, self.k_poly, float(a), den)
        return den, k


@kernel
def polyval_rows(rows: np.ndarray, last: np.ndarray, x: float, out: np.ndarray) -> float:
    """Each row of ``rows`` as a polynomial at ``x`` into ``out``, and ``last`` at ``x``.

    Horner's scheme from the highest coefficient, as :func:`numpy.polyval` evaluates it.

    Parameters
    ----------
    rows : numpy.ndarray, shape (m, d + 1)
        Coefficients, highest power first, one polynomial per row.
    last : numpy.ndarray, shape (e + 1,)
        One more polynomial, highest power first.
    x : float
        Where to evaluate.
    out : numpy.ndarray, shape (m,)
        Filled with the rows' values.

    Returns
    -------
    float
        Value of ``last`` at ``x``.
    """
    for i in range(rows.shape[0]):
        y = 0.0
        for j in range(rows.shape[1]):
            y = y * x + rows[i, j]
        out[i] = y
    y = 0.0
    for j in range(last.shape[0]):
        y = y * x + last[j]
    return y


@kernel
def state_space_step(ad: np.ndarray, bd: np.ndarray, cd: np.ndarray, dd: float,
                     x: np.ndarray, u: float) -> float:
    """Output ``cd x + dd u`` of a discrete state-space filter, then ``x <- ad x + bd u``.

    Parameters
    ----------
    ad : numpy.ndarray, shape (n, n)
        Transition matrix.
    bd, cd : numpy.ndarray, shape (n,)
        Input and output vectors.
    dd : float
        Feed-through.
    x : numpy.ndarray, shape (n,)
        State, updated in place.
    u : float
        Input of this sample.

    Returns
    -------
    float
        Output of this sample (from the state before the update).
    """
    n = x.shape[0]
    y = 0.0
    for j in range(n):
        y += cd[j] * x[j]
    y += dd * u
    new = np.empty(n)
    for i in range(n):
        acc = bd[i] * u
        for j in range(n):
            acc += ad[i, j] * x[j]
        new[i] = acc
    x[:] = new
    return y


def make_phaser_model(amplitudes_v: np.ndarray, angles_rad: np.ndarray,
                      band_rad_s: tuple[float, float], constant_angle_rad: float,
                      order: int = 4, degree: int = 2, plant_gain_m_per_v: float = 1.0,
                      u_centre_v: float = 0.0, y_centre_m: float = 0.0) -> PhaserModel:
    """Design the ``m`` phasers, fit ``b_i(|u|)`` and ``k(|u|)``, add the constant phaser.

    Parameters
    ----------
    amplitudes_v, angles_rad : array_like, shape (m,)
        Magnitudes ``A_j`` (V) and the lead wanted at each (rad).
    band_rad_s : tuple of float
        ``(w1, w2)``, rad/s.
    constant_angle_rad : float
        Angle of the constant phaser, rad.
    order, degree : int
        Filter order ``n``; polynomial degree of ``b_i(|u|)`` (``m > degree``).
    plant_gain_m_per_v, u_centre_v, y_centre_m : float
        Feedforward scaling stored with the model.
    """
    amps = np.asarray(amplitudes_v, float)
    angles = np.asarray(angles_rad, float)
    designs = [design_phaser(a, band_rad_s, order) for a in angles]
    num = designs[0][0]
    dens = np.array([d[1] for d in designs])          # (m, n)
    gains = np.array([d[2] for d in designs])
    deg = min(degree, amps.size - 1)
    b_poly = np.array([np.polyfit(amps, dens[:, i], deg) for i in range(order)])
    k_poly = np.polyfit(amps, gains, deg)
    _, cden, cgain = design_phaser(constant_angle_rad, band_rad_s, order)
    return PhaserModel(num, b_poly, k_poly, np.array([amps.min(), amps.max()]), cden,
                       float(cgain), float(constant_angle_rad), np.asarray(band_rad_s, float),
                       amps, angles, float(plant_gain_m_per_v), float(u_centre_v),
                       float(y_centre_m))


def _hurwitz(den: np.ndarray) -> bool:
    return bool(np.all(np.roots(np.concatenate(([1.0], den))).real < 0.0))


class PhaserFilter:
    """Time-varying lead filter, one sample at a time (Tustin, coefficients per sample).

    Parameters
    ----------
    model : PhaserModel
        The phasers.
    variable : bool
        Variable phaser (denominator from ``|u|``) or the constant one.
    dt : float
        Sample time, s.
    u_centre : float
        Centre the magnitude is measured from, V.
    amplitude_source : str
        ``instantaneous`` (``|u - u_centre|``) or ``reversal``.
    """

    def __init__(self, model: PhaserModel, variable: bool, dt: float, u_centre: float = 0.0,
                 amplitude_source: str = "instantaneous") -> None:
        self.model = model
        self.variable = variable
        self.dt = dt
        self.u_centre = u_centre
        self.amplitude_source = amplitude_source
        n = model.numerator.size
        self._n = n
        self._eye = np.eye(n)
        self._b_vec = np.zeros(n)
        self._b_vec[-1] = 1.0
        self._key = None
        self.reset()

    def reset(self) -> None:
        """Filter state to zero (input and output 0), magnitude memory to 0."""
        self.x = np.zeros(self._n)
        self._last = None
        self._dir = 0
        self._extreme = None
        self._magnitude = 0.0

    def magnitude(self, u: float) -> float:
        """The ``|u|`` of this sample (updates the reversal memory), V."""
        d = u - self.u_centre
        if self.amplitude_source == "instantaneous":
            return abs(d)
        if self._last is not None and u != self._last:
            direction = 1 if u > self._last else -1
            if self._dir != 0 and direction != self._dir:
                if self._extreme is not None:
                    self._magnitude = 0.5 * abs(self._last - self._extreme)
                self._extreme = self._last
            elif self._extreme is None:
                self._extreme = self._last
            self._dir = direction
        self._last = u
        return self._magnitude

    def coefficients(self, u: float) -> tuple[np.ndarray, float, float]:
        """Denominator, gain and magnitude for a magnitude signal ``u``."""
        mag = self.magnitude(u)
        if self.variable:
            den, k = self.model.variable_coefficients(mag)
        else:
            den, k = self.model.constant_denominator, self.model.constant_gain
        return den, k, mag

    def step(self, u: float, m: float | None = None) -> tuple[float, float]:
        """Filter output for the input ``u`` and the magnitude it used.

        ``m``: the signal whose magnitude sets the coefficients (default
        ``u`` itself).
        """
        den, k, mag = self.coefficients(u if m is None else m)
        key = den.tobytes()
        if key != self._key:  # the discretisation only changes with the coefficients
            self._key = key
            n, T = self._n, self.dt
            a = np.zeros((n, n))
            a[:-1, 1:] = np.eye(n - 1)
            a[-1, :] = -den[::-1]
            c = (self.model.numerator - den)[::-1]
            minv = np.linalg.inv(self._eye - 0.5 * T * a)
            mb = minv @ self._b_vec
            self._ad = minv @ (self._eye + 0.5 * T * a)
            self._bd = T * mb
            self._cd = c @ minv
            self._dd = 1.0 + 0.5 * T * (c @ mb)
        y = state_space_step(self._ad, self._bd, self._cd, float(self._dd), self.x, float(u))
        return float(k * y), mag


def save_phaser_model(path: Path, model: PhaserModel, **extra: np.ndarray) -> Path:
    """Write a phaser model file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {f: np.asarray(getattr(model, f), dtype=float) for f in PhaserModel._fields}
    for f in ("constant_gain", "constant_angle_rad", "plant_gain_m_per_v", "u_centre_v",
              "y_centre_m"):
        arrays[f] = np.array([getattr(model, f)])
    np.savez(path, format=np.array(PHASER_MODEL_FORMAT),
             format_version=np.int64(PHASER_MODEL_VERSION), **arrays, **extra)
    return path


def load_phaser_model(path: str | Path) -> PhaserModel:
    """Read and validate a phaser model file.

    Raises
    ------
    ModelFileError
        On a format, version or shape mismatch, an empty or reversed
        amplitude range, or a denominator that is not Hurwitz somewhere on
        the amplitude range (or for the constant phaser).
    """
    data = read_model_file(path, PHASER_MODEL_FORMAT, PHASER_MODEL_VERSION, {
        "numerator": (None,), "b_poly": (None, None), "k_poly": (None,),
        "amplitude_range": (2,), "constant_denominator": (None,), "constant_gain": (1,),
        "constant_angle_rad": (1,), "band_rad_s": (2,), "amplitudes_v": (None,),
        "angles_rad": (None,), "plant_gain_m_per_v": (1,), "u_centre_v": (1,),
        "y_centre_m": (1,)})
    n = data["numerator"].size
    if data["b_poly"].shape[0] != n or data["constant_denominator"].size != n:
        raise ModelFileError(f"model file {path}: 'b_poly' and 'constant_denominator' need "
                             f"{n} rows like 'numerator'")
    if data["k_poly"].size != data["b_poly"].shape[1]:
        raise ModelFileError(f"model file {path}: 'k_poly' has another degree than 'b_poly'")
    lo, hi = data["amplitude_range"]
    if not 0.0 <= lo <= hi:
        raise ModelFileError(f"model file {path}: 'amplitude_range' must be 0 <= low <= high")
    if data["plant_gain_m_per_v"][0] == 0.0:
        raise ModelFileError(f"model file {path}: 'plant_gain_m_per_v' must not be 0")
    model = PhaserModel(
        data["numerator"], data["b_poly"], data["k_poly"], data["amplitude_range"],
        data["constant_denominator"], float(data["constant_gain"][0]),
        float(data["constant_angle_rad"][0]), data["band_rad_s"], data["amplitudes_v"],
        data["angles_rad"], float(data["plant_gain_m_per_v"][0]), float(data["u_centre_v"][0]),
        float(data["y_centre_m"][0]))
    if not _hurwitz(model.numerator) or not _hurwitz(model.constant_denominator):
        raise ModelFileError(f"model file {path}: numerator or constant denominator not Hurwitz")
    for a in np.linspace(lo, hi, 21):
        if not _hurwitz(model.variable_coefficients(a)[0]):
            raise ModelFileError(f"model file {path}: the variable denominator is not Hurwitz "
                                 f"at |u| = {a:g} V")
    return model


__all__ = ["PHASER_MODEL_FORMAT", "PHASER_MODEL_VERSION", "lead_response", "design_phaser",
           "PhaserModel", "make_phaser_model", "PhaserFilter", "save_phaser_model",
           "load_phaser_model"]
