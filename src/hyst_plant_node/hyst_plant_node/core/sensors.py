"""Bench sensors: encoder, accelerometer, coil current sense, load cell.

Every reading is ``quantise(value + noise_std * w, resolution)`` with ``w`` a
standard normal draw supplied by the caller (noise as an explicit input, so a
measurement is a pure function ``h(x, w, p)``). Quantisation rounds to the
nearest multiple of the resolution (halves round up); a resolution of 0 means
no quantisation. The accelerometer and the load cell have a first-order
low-pass (bandwidth in Hz); its state lives in the plant state and is advanced
with :func:`lowpass_factor`, exact for an input held over each substep.

Bench choices (defaults)
------------------------
=================  ===========  ==============  ==============
sensor             bandwidth    noise (rms)     resolution
=================  ===========  ==============  ==============
encoder            --           0               1 nm (paper)
accelerometer      2 kHz        1e-3 m/s^2      1e-5 m/s^2
coil current sense --           1e-4 A          1e-5 A
load cell          5 kHz        0.01 N          1e-3 N
=================  ===========  ==============  ==============

They are typical of a piezoelectric accelerometer with a 24-bit acquisition,
a Hall current clamp with a 16-bit ADC and a stiff piezo load cell; the
encoder resolution is the paper's.
"""

from __future__ import annotations

import math

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import group, param, parameter_set


@parameter_set
class EncoderParams:
    """Linear encoder of the stage position."""

    resolution_m: float = param(1e-9, "position resolution (from 1 pm: finer than any encoder)",
                                "m", 1e-12, 1e-3)
    noise_std_m: float = param(0.0, "additive position noise, rms", "m", 0.0, 1e-3)


@parameter_set
class AccelerometerParams:
    """Accelerometer on the stage."""

    bandwidth_hz: float = param(2000.0, "first-order low-pass bandwidth", "Hz", 1.0, 1e6)
    noise_std_m_s2: float = param(1e-3, "additive noise, rms", "m/s^2", 0.0, 10.0)
    resolution_m_s2: float = param(1e-5, "quantisation step (1e-12: effectively none)",
                                   "m/s^2", 1e-12, 1.0)


@parameter_set
class CurrentSenseParams:
    """Coil current sense (same for every coil)."""

    noise_std_a: float = param(1e-4, "additive noise, rms", "A", 0.0, 1.0)
    resolution_a: float = param(1e-5, "quantisation step (1e-12: effectively none)",
                                "A", 1e-12, 0.1)


@parameter_set
class LoadCellParams:
    """Load cell under the fixed I-target."""

    bandwidth_hz: float = param(5000.0, "first-order low-pass bandwidth", "Hz", 1.0, 1e6)
    noise_std_n: float = param(0.01, "additive noise, rms", "N", 0.0, 100.0)
    resolution_n: float = param(1e-3, "quantisation step (1e-12: effectively none)",
                                "N", 1e-12, 10.0)


@parameter_set
class SensorParams:
    """All bench sensors."""

    encoder: EncoderParams = group(EncoderParams)
    accelerometer: AccelerometerParams = group(AccelerometerParams)
    current_sense: CurrentSenseParams = group(CurrentSenseParams)
    load_cell: LoadCellParams = group(LoadCellParams)


def lowpass_factor(bandwidth_hz: float, h: float) -> float:
    """Factor ``beta = 1 - exp(-2*pi*f*h)`` of the exact first-order low-pass update.

    ``z += beta * (u - z)`` is exact for the input ``u`` held over ``h``.

    Parameters
    ----------
    bandwidth_hz : float
        Bandwidth ``f``, Hz.
    h : float
        Hold interval, s.
    """
    return -math.expm1(-2.0 * math.pi * bandwidth_hz * h)


@kernel
def quantise_value(value: float, resolution: float) -> float:
    """``value`` rounded to the nearest multiple of ``resolution`` (halves up; 0: unchanged).

    Infinite and NaN values pass unchanged (``floor`` keeps them).
    """
    if resolution > 0.0:
        return resolution * np.floor(value / resolution + 0.5)
    return value


@kernel
def _quantise_all(value: np.ndarray, resolution: np.ndarray, out: np.ndarray) -> None:
    for i in range(value.shape[0]):
        out[i] = quantise_value(value[i], resolution[i])


def quantise(value: np.ndarray | float, resolution: np.ndarray | float) -> np.ndarray:
    """:func:`quantise_value` elementwise (``resolution`` broadcast against ``value``).

    Parameters
    ----------
    value : array_like
        Values.
    resolution : array_like
        Quantisation steps (>= 0), broadcast against ``value``.
    """
    v, r = np.broadcast_arrays(np.asarray(value, dtype=float), np.asarray(resolution, dtype=float))
    out = np.empty(v.shape)
    _quantise_all(np.ascontiguousarray(v).reshape(-1), np.ascontiguousarray(r).reshape(-1),
                  out.reshape(-1))
    return out


@kernel
def sensor_readings(values: np.ndarray, w: np.ndarray, noise_std: np.ndarray,
                    resolution: np.ndarray, out: np.ndarray) -> None:
    """Readings ``quantise(value + noise_std * w, resolution)``, elementwise, into ``out``.

    Parameters
    ----------
    values : numpy.ndarray
        Noise-free sensed quantities (SI).
    w : numpy.ndarray
        Standard normal draws, one per entry.
    noise_std : numpy.ndarray
        Noise standard deviations (0 where noise is off).
    resolution : numpy.ndarray
        Quantisation steps (0: none).
    out : numpy.ndarray
        Filled with the readings.
    """
    for i in range(values.shape[0]):
        out[i] = quantise_value(values[i] + noise_std[i] * w[i], resolution[i])


def sensor_reading(value: np.ndarray, w: np.ndarray, noise_std: np.ndarray,
                   resolution: np.ndarray) -> np.ndarray:
    """:func:`sensor_readings` into a new array."""
    out = np.empty(len(value))
    sensor_readings(np.asarray(value, dtype=float), np.asarray(w, dtype=float),
                    np.asarray(noise_std, dtype=float), np.asarray(resolution, dtype=float), out)
    return out
