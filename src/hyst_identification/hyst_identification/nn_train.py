"""Training of the NN inverse (ja_nn 3.3) with torch, export to the controller's numpy form.

Data: every sample of every run of the characterisation data set: by
default the paper's 1 Hz runs at the 11 dispersions (11 x 250,000 = 2.75
million, the paper's count), each playing five amplitude levels staggered
per dispersion (``hyst_characterise``: 44 reversal amplitudes over the data
set, from 0.03 A up, besides the maximum current). Inputs: the five
features of :func:`hyst_controller_node.core.nn_inverse.nn_feature_sequence`
built per run from the encoder angle and its own direction (:func:`run_features`:
the controller's rule, applied to the measured angle); the network
sees them as :func:`~hyst_controller_node.core.nn_inverse.nn_network_features`
(lags limited to the largest moves of the training split); target: the
clamp current.

What the network can learn is bounded by what the data shows: it knows a
reversal curve only near the reversal angles (``theta_inv``) it was
trained on. The paper's fixed levels 0.1-0.5 A reverse at 7.9-20 deg (at
0 mA), so the matrix's sines (4-16 deg) reverse outside the data (4 deg)
or between its loops; the staggered levels reverse at 0.4-19 deg. Runs at other
frequencies can be added (``hyst_characterise --frequencies-hz``, the
data set then holds them too); the plant is rate independent below 10 Hz
and the default keeps the paper's 1 Hz.

Split 70/15/15 (train / validation / test) by blocks of ``block`` samples
(default 2500: 0.25 s), blocks assigned by a seeded permutation: whole
stretches of the loops go to one split, so neighbouring, almost equal
samples do not sit on both sides of it.

Network: 5 -> ``hidden`` tanh -> 1 (default 128, the paper's), inputs and
output normalised by the training split's mean and standard deviation (they
go into the model file). Adam, mean squared error of the normalised
current, batch 4096, at most ``max_epochs`` epochs, early stopping: the
weights of the epoch with the lowest validation loss are kept and training
stops after ``patience`` epochs without improvement. Seeded (torch and the
split); one torch thread by default (``threads``,
:data:`.torch_setup.TRAINING_THREADS`: see :mod:`.torch_setup`). The epoch
times of the committed training are in docs/results/latm.md.
"""

from __future__ import annotations

import copy
import sys
import time
from dataclasses import dataclass

import numpy as np

from hyst_controller_node.core.nn_inverse import (NN_INPUTS, NnInverseModel, lag_limits,
                                                  nn_feature_sequence, nn_network_features)
from hyst_experiments.analysis.latm_characterisation import command_direction

from hyst_experiments.progress import ProgressBar
from hyst_identification.torch_setup import TRAINING_THREADS, seeded_torch


def run_features(angle: np.ndarray) -> np.ndarray:
    """Inputs (N, 5) of one run's encoder angles, built as the controller builds them.

    The direction is the angle's own (the sign of its last non-zero change,
    :func:`~hyst_experiments.analysis.latm_characterisation.command_direction` of the
    angle), exactly what :class:`~hyst_controller_node.core.nn_inverse.NnFeatures`
    computes online from the reference. Not the played command's direction:
    after a reversal the command first crosses the backlash while the angle
    stands still, so with the command's direction the network learns the
    middle of the dead band as the current at the reversal, while the
    controller flips the direction only when the reference moves back, where
    the plant needs the dead band crossed.
    """
    angle = np.asarray(angle, dtype=float)
    return nn_feature_sequence(angle, command_direction(angle).astype(float))


def dataset_features(data: dict) -> tuple[np.ndarray, np.ndarray]:
    """Inputs (N, 5) and target currents (N,) of every run of a data set."""
    starts = list(data["run_start"]) + [data["angle"].size]
    xs = [run_features(data["angle"][a:b]) for a, b in zip(starts[:-1], starts[1:])]
    return np.concatenate(xs), np.asarray(data["current"], dtype=float)


def split_indices(n: int, seed: int, block: int = 2500,
                  fractions: tuple[float, float] = (0.70, 0.15)) -> tuple[np.ndarray, ...]:
    """Train, validation and test sample indices: seeded permutation of ``block``-sample blocks."""
    blocks = np.arange(0, n, block)
    order = np.random.default_rng(seed).permutation(blocks.size)
    n_train = int(round(fractions[0] * blocks.size))
    n_val = int(round(fractions[1] * blocks.size))
    parts = (order[:n_train], order[n_train:n_train + n_val], order[n_train + n_val:])
    return tuple(np.sort(np.concatenate([np.arange(blocks[b], min(blocks[b] + block, n))
                                         for b in part])) for part in parts)


@dataclass
class NnTraining:
    """Result of :func:`train_nn_inverse`.

    Attributes
    ----------
    model : NnInverseModel
        Exported network (float64), the controller's form.
    net : torch.nn.Module
        The trained torch network (float32), normalised input to normalised output.
    train_loss, val_loss : numpy.ndarray
        Mean squared error (normalised units) per epoch.
    best_epoch : int
        Epoch whose weights were kept (1-based).
    test_rms_a : float
        RMS current error on the test split, A.
    x_test, y_test : numpy.ndarray
        Test inputs and currents.
    train_time_s : float
        Wall time of the training loop, s.
    seconds_per_epoch : float
    """

    model: NnInverseModel
    net: object
    train_loss: np.ndarray
    val_loss: np.ndarray
    best_epoch: int
    test_rms_a: float
    x_test: np.ndarray
    y_test: np.ndarray
    train_time_s: float
    seconds_per_epoch: float


def angle_resolution(theta: np.ndarray) -> float:
    """Quantisation step of recorded angles: the smallest gap between distinct values, rad."""
    gaps = np.diff(np.unique(np.asarray(theta, dtype=float)))
    return float(np.min(gaps[gaps > 0.0]))


def export_model(net, x_mean: np.ndarray, x_scale: np.ndarray, y_mean: float,
                 y_scale: float, lag_limit: np.ndarray,
                 input_resolution: float) -> NnInverseModel:
    """The numpy model of a torch ``Sequential(Linear, Tanh, Linear)``."""
    first, last = net[0], net[2]
    as64 = lambda t: t.detach().cpu().double().numpy().copy()  # noqa: E731
    return NnInverseModel(as64(first.weight), as64(first.bias), as64(last.weight)[0],
                          float(as64(last.bias)[0]), np.asarray(x_mean, float),
                          np.asarray(x_scale, float), float(y_mean), float(y_scale),
                          np.asarray(lag_limit, float), float(input_resolution))


def torch_predict(net, model: NnInverseModel, x: np.ndarray) -> np.ndarray:
    """Currents of the torch network for input rows ``x`` (evaluated in float64), A."""
    # heavy import: torch, only to train or run a network
    import torch

    net64 = copy.deepcopy(net).double()
    with torch.no_grad():
        xn = torch.from_numpy((nn_network_features(x, model.lag_limit) - model.x_mean)
                              / model.x_scale)
        out = net64(xn)[:, 0].numpy()
    return model.y_mean + model.y_scale * out


def train_nn_inverse(x: np.ndarray, y: np.ndarray, *, hidden: int = 128, seed: int = 0,
                     max_epochs: int = 60, patience: int = 6, batch: int = 4096,
                     lr: float = 2e-3, block: int = 2500, threads: int = TRAINING_THREADS,
                     verbose: bool = True) -> NnTraining:
    """Train the NN inverse on inputs ``x`` (N, 5) and currents ``y`` (N,).

    Parameters
    ----------
    x, y : numpy.ndarray
        Features (:func:`dataset_features`) and target currents, A.
    hidden : int
        Hidden units.
    seed : int
        Seed of the split, the initial weights and the batch order.
    max_epochs, patience : int
        Epoch cap and early-stopping patience (epochs without a better
        validation loss).
    batch : int
        Mini-batch size.
    lr : float
        Adam learning rate.
    block : int
        Split block length, samples.
    threads : int
        torch intra-op CPU threads (default :data:`.torch_setup.TRAINING_THREADS`, 1).
    verbose : bool
        Progress bar on stderr.
    """
    torch = seeded_torch(seed, threads)
    train, val, test = split_indices(len(y), seed, block)
    lag_limit = lag_limits(x[train])
    z = nn_network_features(x, lag_limit)  # the network's features (lags limited)
    x_mean = z[train].mean(axis=0)
    x_scale = z[train].std(axis=0)
    x_scale[x_scale == 0.0] = 1.0
    y_mean, y_scale = float(y[train].mean()), float(y[train].std())
    norm_x = lambda idx: torch.from_numpy(((z[idx] - x_mean) / x_scale).astype(np.float32))  # noqa
    norm_y = lambda idx: torch.from_numpy(((y[idx] - y_mean) / y_scale).astype(np.float32))  # noqa
    xt, yt, xv, yv = norm_x(train), norm_y(train), norm_x(val), norm_y(val)
    net = torch.nn.Sequential(torch.nn.Linear(len(NN_INPUTS), hidden), torch.nn.Tanh(),
                              torch.nn.Linear(hidden, 1))
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt, factor=0.5, patience=2)
    gen = torch.Generator().manual_seed(seed)
    train_loss, val_loss = [], []
    best, best_state, best_epoch, stale = float("inf"), None, 0, 0
    bar = ProgressBar("NN training", max_epochs, enabled=verbose, unit="epoch")
    t0 = time.monotonic()
    for epoch in range(1, max_epochs + 1):
        net.train()
        order = torch.randperm(len(yt), generator=gen)
        total = 0.0
        for start in range(0, len(yt), batch):
            idx = order[start:start + batch]
            opt.zero_grad()
            loss = torch.mean((net(xt[idx])[:, 0] - yt[idx]) ** 2)
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        net.eval()
        with torch.no_grad():
            v = float(torch.mean((net(xv)[:, 0] - yv) ** 2))
        train_loss.append(total / len(yt))
        val_loss.append(v)
        sched.step(v)
        if v < best:
            best, best_state, best_epoch, stale = v, copy.deepcopy(net.state_dict()), epoch, 0
        else:
            stale += 1
        bar.update(epoch, f"train {train_loss[-1]:.2e} val {v:.2e}")
        if stale >= patience:
            break
    bar.close()
    train_time = time.monotonic() - t0
    net.load_state_dict(best_state)
    model = export_model(net, x_mean, x_scale, y_mean, y_scale, lag_limit,
                         angle_resolution(x[train, 0]))
    x_test, y_test = x[test], y[test]
    rms = float(np.sqrt(np.mean((torch_predict(net, model, x_test) - y_test) ** 2)))
    if verbose:
        print(f"nn training: {len(train_loss)} epochs in {train_time:.1f} s, best epoch "
              f"{best_epoch}, test rms {1e3 * rms:.3f} mA", file=sys.stderr)
    return NnTraining(model, net, np.array(train_loss), np.array(val_loss), best_epoch, rms,
                      x_test, y_test, train_time, train_time / len(train_loss))


__all__ = ["run_features", "dataset_features", "angle_resolution", "split_indices", "NnTraining", "export_model", "torch_predict",
           "train_nn_inverse"]
