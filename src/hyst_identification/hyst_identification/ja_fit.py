"""Fit of the inverse Jiles-Atherton model to one characterisation run by PSO (ja_nn 3.2).

Data: the run of the data set at ``dispersion_a`` (the paper: 25 mA, the
middle of the range), every ``decimate``-th sample (default 20: 2 ms, 500
samples per 1 Hz period; the inverse is rate independent, so decimation only
coarsens the reversals).

Model: :func:`hyst_controller_node.core.ja_inverse.ja_inverse_sequence`, the
code the controller runs, from the demagnetised state, on the recorded
encoder angle; its output is compared with the recorded clamp current. A
block of particles runs in one compiled call
(:func:`~hyst_controller_node.core.ja_inverse.ja_inverse_sequences`: the
same kernel per model, the same currents bit for bit).

Loss: the RMS current error over the run, A. A parameter set the inverse
rejects (:func:`check_ja_model`) or whose output is not finite gets an
infinite loss, so PSO never keeps it.

Search space (:data:`SEARCH_SPACE`): each parameter on its own interval, on
a log scale for the positive scale factors (``ms, a, k, alpha, ki, mu0``:
they span decades) and linear for ``c`` and ``offset``; PSO works in the
unit box that maps onto it. The intervals hold the bench's loop with wide
margins (about a decade on either side of a plausible value). The model has
one exact degeneracy (``H``, ``M``, ``a``, ``k``, ``ms`` times ``s``,
``ki`` times ``s``, ``mu0`` over ``s`` give the same ``theta(i)``), so the
fitted values are one point of a valley and only their loop is meaningful.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hyst_controller_node.core.ja_inverse import (JA_MODEL_KEYS, JaInverseModel,
                                                  check_ja_model, ja_inverse_sequences)

from hyst_identification.pso import PsoResult, pso_minimise
from hyst_experiments.progress import ProgressBar
from hyst_experiments.study.engine import dask_client, map_tasks

#: Parameter -> (low, high, log scale).
SEARCH_SPACE: dict[str, tuple[float, float, bool]] = {
    "ms": (2e5, 5e6, True),
    "a": (100.0, 1e4, True),
    "k": (50.0, 5e3, True),
    "c": (0.0, 0.9, False),
    "alpha": (1e-7, 1e-3, True),
    "ki": (2e3, 1e5, True),
    "mu0": (5e-8, 5e-6, True),
    "offset": (-0.02, 0.02, False),
}


def unit_to_model(z: np.ndarray) -> JaInverseModel:
    """Map a point of the unit box onto :data:`SEARCH_SPACE`."""
    values = []
    for zi, key in zip(np.asarray(z, dtype=float).tolist(), JA_MODEL_KEYS):
        low, high, log = SEARCH_SPACE[key]
        values.append(math.exp(math.log(low) + zi * (math.log(high) - math.log(low)))
                      if log else low + zi * (high - low))
    return JaInverseModel(*values)


def model_to_unit(model: JaInverseModel) -> np.ndarray:
    """Inverse of :func:`unit_to_model` (clipped to the box)."""
    z = []
    for value, key in zip(model, JA_MODEL_KEYS):
        low, high, log = SEARCH_SPACE[key]
        z.append((math.log(value) - math.log(low)) / (math.log(high) - math.log(low))
                 if log else (value - low) / (high - low))
    return np.clip(np.array(z), 0.0, 1.0)


def rms_losses(models: Sequence[JaInverseModel], angle: np.ndarray, current: np.ndarray,
               max_step: float) -> np.ndarray:
    """RMS current errors of the inverse on a run for several models, A (``inf``: the model fails).

    The usable models (:func:`check_ja_model`) run in one compiled call
    (:func:`ja_inverse_sequences`); a run that raised or whose error is not
    finite gets ``inf``.
    """
    losses = np.full(len(models), math.inf)
    usable = [j for j, model in enumerate(models) if not check_ja_model(model)]
    predicted, failed = ja_inverse_sequences(angle, np.array([models[j] for j in usable],
                                                             dtype=float), max_step)
    with np.errstate(all="ignore"):
        for row, j in enumerate(usable):
            if not failed[row]:
                loss = float(np.sqrt(np.mean((predicted[row] - current) ** 2)))
                losses[j] = loss if math.isfinite(loss) else math.inf
    return losses


def rms_loss(model: JaInverseModel, angle: np.ndarray, current: np.ndarray,
             max_step: float) -> float:
    """RMS current error of the inverse on a run, A (``inf`` when the model fails)."""
    return float(rms_losses([model], angle, current, max_step)[0])


def particles_loss(z: np.ndarray, data: dict) -> np.ndarray:
    """The losses of the particles ``z``, shape (k, d): a task of the swarm's evaluation."""
    return rms_losses([unit_to_model(zi) for zi in z], data["angle"], data["current"],
                      data["max_step"])


@dataclass(frozen=True)
class JaFit:
    """Result of :func:`fit_ja_inverse`.

    Attributes
    ----------
    model : JaInverseModel
        Fitted parameters.
    loss_a : float
        RMS current error on the fitting data, A.
    pso : PsoResult
        The optimiser's record.
    dispersion_a, decimate, max_step : float, int, float
        What was fitted and how.
    """

    model: JaInverseModel
    loss_a: float
    pso: PsoResult
    dispersion_a: float
    decimate: int
    max_step: float


def run_samples(data: dict, dispersion_a: float, frequency_hz: float = 1.0) -> slice:
    """Sample range of the run of ``data`` at ``dispersion_a`` and ``frequency_hz``.

    The JA inverse is fitted to the paper's characterisation: the 1 Hz run.
    """
    runs = np.flatnonzero(np.isclose(data["run_dispersion_a"], dispersion_a, atol=1e-9)
                          & np.isclose(data["run_frequency_hz"], frequency_hz, atol=1e-9))
    if runs.size != 1:
        raise ValueError(f"no single run at dispersion {dispersion_a} A and {frequency_hz} Hz "
                         f"in the data set (runs: {data['run_dispersion_a'].tolist()} A, "
                         f"{data['run_frequency_hz'].tolist()} Hz)")
    r = int(runs[0])
    start = int(data["run_start"][r])
    stop = int(data["run_start"][r + 1]) if r + 1 < len(data["run_start"]) \
        else data["angle"].size
    return slice(start, stop)


def fit_ja_inverse(data: dict, *, dispersion_a: float = 0.025, decimate: int = 20,
                   max_step: float = 1e-3, particles: int = 40, iterations: int = 150,
                   seed: int = 0, scheduler: str | None = None, workers: int | None = None,
                   verbose: bool = True) -> JaFit:
    """Fit the inverse JA model to one run of a characterisation data set.

    Parameters
    ----------
    data : dict
        The data set (:func:`~hyst_identification.dataset.load_dataset`).
    dispersion_a : float
        Dispersion of the run to fit, A.
    decimate : int
        Keep every ``decimate``-th sample.
    max_step : float
        Integration step of the inverse, rad (the controller's
        ``ja_max_angle_step``).
    particles, iterations, seed : int
        PSO settings.
    scheduler, workers : str, int, optional
        Where the particles run: each iteration's swarm in blocks, one task
        per worker thread (:func:`hyst_experiments.study.engine.dask_client`:
        a local cluster of ``workers`` processes, default one per core, or
        the cluster at ``scheduler``).
    verbose : bool
        Progress bar on stderr.
    """
    part = run_samples(data, dispersion_a)
    fit_data = {"angle": data["angle"][part][::decimate],
                "current": data["current"][part][::decimate], "max_step": max_step}
    with dask_client(scheduler, workers) as client, \
            ProgressBar("PSO JA fit", iterations, enabled=verbose, unit="iteration") as bar:
        shared = client.scatter(fit_data, broadcast=True)  # sent to each worker once
        tasks = sum(client.nthreads().values())  # one block of particles per worker thread

        def evaluate(x: np.ndarray) -> np.ndarray:
            blocks = np.array_split(x, min(tasks, len(x)))
            return np.concatenate(map_tasks(client, particles_loss, blocks, label="PSO particles",
                                            progress=False, args=(shared,)))
        result = pso_minimise(evaluate, len(JA_MODEL_KEYS), particles=particles,
                              iterations=iterations, seed=seed,
                              progress=lambda it, best: bar.update(it, f"rms {1e3 * best:.2f} mA"))
    model = unit_to_model(result.x)
    if verbose:
        print(f"ja fit: rms {1e3 * result.loss:.3f} mA, "
              + ", ".join(f"{k}={v:.4g}" for k, v in zip(JA_MODEL_KEYS, model)), file=sys.stderr)
    return JaFit(model, result.loss, result, dispersion_a, decimate, max_step)


__all__ = ["SEARCH_SPACE", "unit_to_model", "model_to_unit", "rms_losses", "rms_loss",
           "particles_loss", "JaFit", "run_samples", "fit_ja_inverse"]
