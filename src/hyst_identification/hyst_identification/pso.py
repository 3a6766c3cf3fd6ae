"""Particle swarm optimisation (Kennedy and Eberhart 1995), seeded and bounded.

Global-best PSO with an inertia weight, in the unit box: each particle ``x``
lies in ``[0, 1]^d`` and the caller maps it to its parameters (so a bounded
or logarithmic parametrisation is a property of the mapping, not of the
swarm). Per iteration::

    v <- w v + c1 r1 (p_best - x) + c2 r2 (g_best - x),   |v| <= v_max
    x <- clip(x + v, 0, 1)   (a particle that hits a wall loses that velocity)

with ``r1, r2`` uniform in ``[0, 1)`` from one seeded generator, so a run
is reproducible. A loss may be ``inf`` (the model failed); such a particle
never becomes a best. The losses of a whole swarm are computed by one call
of ``evaluate`` (which may use several processes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class PsoResult:
    """Outcome of :func:`pso_minimise`.

    Attributes
    ----------
    x : numpy.ndarray, shape (d,)
        Best point in the unit box.
    loss : float
        Its loss.
    history : numpy.ndarray, shape (iterations + 1,)
        Best loss after the initial swarm and after each iteration.
    evaluations : int
        Loss evaluations made.
    """

    x: np.ndarray
    loss: float
    history: np.ndarray
    evaluations: int


def pso_minimise(evaluate: Callable[[np.ndarray], np.ndarray], dim: int, *, particles: int = 24,
                 iterations: int = 30, seed: int = 0, inertia: float = 0.72,
                 cognitive: float = 1.49, social: float = 1.49, v_max: float = 0.2,
                 initial: np.ndarray | None = None,
                 progress: Callable[[int, float], None] | None = None,
                 inertia_end: float | None = None) -> PsoResult:
    """Minimise a loss over the unit box ``[0, 1]^dim``.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(X)`` with ``X`` of shape (n, dim) returns the n losses
        (``inf`` for a failed model).
    dim : int
        Dimension.
    particles, iterations : int
        Swarm size and number of iterations.
    seed : int
        Seed of the generator (initial swarm and the random factors).
    inertia, cognitive, social : float
        ``w``, ``c1``, ``c2`` (defaults: the constriction-equivalent values of
        Clerc and Kennedy 2002).
    v_max : float
        Largest velocity component (box units per iteration).
    initial : numpy.ndarray, shape (k, dim), optional
        Points placed in the initial swarm (the rest is uniform random).
    progress : callable, optional
        Called with ``(iteration, best loss)`` after each iteration.
    inertia_end : float, optional
        If given, the inertia weight decreases linearly from ``inertia`` at
        the first iteration to ``inertia_end`` at the last (Shi and Eberhart
        1998; e.g. 0.9 -> 0.4); by default it stays ``inertia``.
    """
    rng = np.random.default_rng(seed)
    x = rng.random((particles, dim))
    if initial is not None:
        x[:len(initial)] = np.clip(initial, 0.0, 1.0)
    v = rng.uniform(-v_max, v_max, (particles, dim))
    loss = np.asarray(evaluate(x), dtype=float)
    best_x, best_loss = x.copy(), loss.copy()
    g = int(np.argmin(best_loss))
    history = [best_loss[g]]
    for it in range(iterations):
        w = inertia if inertia_end is None else (
            inertia + (inertia_end - inertia) * it / max(iterations - 1, 1))
        r1, r2 = rng.random((particles, dim)), rng.random((particles, dim))
        v = (w * v + cognitive * r1 * (best_x - x) + social * r2 * (best_x[g] - x))
        v = np.clip(v, -v_max, v_max)
        x = x + v
        wall = (x < 0.0) | (x > 1.0)
        x = np.clip(x, 0.0, 1.0)
        v[wall] = 0.0
        loss = np.asarray(evaluate(x), dtype=float)
        better = loss < best_loss
        best_x[better], best_loss[better] = x[better], loss[better]
        g = int(np.argmin(best_loss))
        history.append(best_loss[g])
        if progress is not None:
            progress(it + 1, float(best_loss[g]))
    return PsoResult(best_x[g].copy(), float(best_loss[g]), np.array(history),
                     particles * (iterations + 1))


__all__ = ["PsoResult", "pso_minimise"]
