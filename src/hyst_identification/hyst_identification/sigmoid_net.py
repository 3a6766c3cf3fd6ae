"""Full-batch L-BFGS fit of a one-hidden-layer sigmoid network (torch, float64).

Shared by the offline trainings of the hysteretic-operator paper's networks:
the (v, h[v]) hysteresis model (:mod:`.operator_nn`) and the pseudo-control's
residual estimator (:mod:`.residual_nn`). The paper trains both by conjugate
gradient; torch has none, so a quasi-Newton method (L-BFGS with strong-Wolfe
line search) stands in.
"""

from __future__ import annotations

import numpy as np

from hyst_identification.torch_setup import seeded_torch


def fit_sigmoid_network(x: np.ndarray, t: np.ndarray, hidden: int, iterations: int,
                        seed: int):
    """Fit ``n_in -> hidden sigmoid -> 1 linear`` to ``t`` by full-batch L-BFGS.

    Parameters
    ----------
    x : numpy.ndarray, shape (N, n_in)
        Inputs (already scaled).
    t : numpy.ndarray, shape (N,)
        Targets (already scaled).
    hidden : int
        Hidden units.
    iterations : int
        L-BFGS iterations (``iterations // 20`` steps of 20, at least one).
    seed : int
        Seed of the initial weights (``torch.manual_seed``; torch runs on
        :data:`.torch_setup.TRAINING_THREADS` intra-op threads).

    Returns
    -------
    net : torch.nn.Sequential
        The network (``net[0]``: hidden layer, ``net[2]``: output layer).
    losses : numpy.ndarray
        Mean squared error after each step.
    """
    torch = seeded_torch(seed)  # one intra-op thread (see .torch_setup)
    net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], hidden), torch.nn.Sigmoid(),
                              torch.nn.Linear(hidden, 1)).double()
    xt = torch.from_numpy(np.ascontiguousarray(x, dtype=float))
    tt = torch.from_numpy(np.ascontiguousarray(t, dtype=float)).unsqueeze(1)
    opt = torch.optim.LBFGS(net.parameters(), lr=1.0, max_iter=20, history_size=50,
                            line_search_fn="strong_wolfe")

    def closure():
        opt.zero_grad()
        loss = torch.mean((net(xt) - tt) ** 2)
        loss.backward()
        return loss

    losses = [opt.step(closure).item() for _ in range(max(1, iterations // 20))]
    return net, np.array(losses)
