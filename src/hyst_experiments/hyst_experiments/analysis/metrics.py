"""Tracking-error metrics shared by the result commands (one definition of RMSE, MAE, max)."""

from __future__ import annotations

import numpy as np


def error_metrics(e: np.ndarray, scale: float = 1.0) -> dict[str, float]:
    """RMSE, MAE, max absolute error and MSE of an error sequence divided by ``scale``.

    Parameters
    ----------
    e : array_like
        Errors (any unit).
    scale : float
        Divisor of the errors (1: the errors' own unit).

    Returns
    -------
    dict
        ``rmse``, ``mae``, ``max_error``, ``mse`` (NaN for an empty sequence).
    """
    e = np.asarray(e, dtype=float) / scale
    if e.size == 0:
        return {"rmse": float("nan"), "mae": float("nan"), "max_error": float("nan"),
                "mse": float("nan")}
    mse = float(np.mean(e * e))
    return {"rmse": float(np.sqrt(mse)), "mae": float(np.mean(np.abs(e))),
            "max_error": float(np.max(np.abs(e))), "mse": mse}
