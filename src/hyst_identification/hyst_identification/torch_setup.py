"""torch as every training of the project uses it: seeded, one intra-op thread by default.

The networks trained here are small, so a training step is many short
operations, which torch's intra-op (OpenMP) threads split into pieces too
small to gain much; on cores that other work shares, each operation waits
for the slowest of its threads, which spin meanwhile (on two shared cores
that made the NN inverse's training about 6 times slower). So the trainings
(:mod:`.nn_train`, :mod:`.sigmoid_net` for :mod:`.operator_nn` and
:mod:`.residual_nn`) run on :data:`TRAINING_THREADS` unless told otherwise.
"""

from __future__ import annotations

from types import ModuleType

#: torch intra-op CPU threads of a training (``torch.set_num_threads``).
TRAINING_THREADS = 1


def seeded_torch(seed: int, threads: int = TRAINING_THREADS) -> ModuleType:
    """Import torch, seed it and set its intra-op thread count; returns the module.

    Parameters
    ----------
    seed : int
        ``torch.manual_seed``.
    threads : int, optional
        ``torch.set_num_threads`` (process wide).
    """
    # heavy import: torch, only to train or run a network
    import torch

    torch.manual_seed(seed)
    torch.set_num_threads(threads)
    return torch


__all__ = ["TRAINING_THREADS", "seeded_torch"]
