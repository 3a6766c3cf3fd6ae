"""Identification of the LATM inverses: PSO, the JA fit's loss, NN training and its export."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_identification.identify import JA_FILE, NN_FILE, default_models_dir
from hyst_identification.ja_fit import (SEARCH_SPACE, model_to_unit, particles_loss,
                                        rms_loss, rms_losses, unit_to_model)
from hyst_identification.nn_train import (split_indices, torch_predict,
                                                  train_nn_inverse)
from hyst_identification.pso import pso_minimise
from hyst_controller_node.core.ja_inverse import (JaInverseModel, ja_inverse_sequence,
                                                  load_ja_model)
from hyst_controller_node.core.nn_inverse import (load_nn_model, nn_feature_sequence,
                                                  nn_network_features, nn_predict,
                                                  save_nn_model)
from hyst_plant_node.core.backlash import play_sequence
from hyst_plant_node.core.hysteresis.jiles_atherton import JilesAthertonParams, ja_sequence

TRUTH = JilesAthertonParams()


def _synthetic_run(width_a: float, n: int = 20000, seed: int = 0):
    """Angle, direction and current of a JA + backlash plant on a stepped-amplitude sine."""
    t = np.arange(n) / n * 4.0
    i = np.sin(2 * np.pi * t) * np.repeat([0.2, 0.35, 0.5, 0.3], n // 4)
    theta, _, _ = ja_sequence(play_sequence(i, width_a), JilesAthertonParams(max_field_step=5.0))
    angle = np.round(theta / 1.047e-3) * 1.047e-3
    step = np.sign(np.diff(i, prepend=i[0]))
    direction = np.where(step == 0.0, 1.0, step)
    return angle, direction, i + np.random.default_rng(seed).normal(0.0, 2e-4, n)


def test_pso_finds_the_minimum_of_a_bounded_problem_and_skips_failures():
    target = np.array([0.2, 0.7, 0.55])

    def loss(x):
        out = np.sum((x - target) ** 2, axis=1)
        out[x[:, 0] > 0.8] = math.inf  # a region where the model "fails"
        return out

    a = pso_minimise(loss, 3, particles=16, iterations=60, seed=3)
    b = pso_minimise(loss, 3, particles=16, iterations=60, seed=3)
    np.testing.assert_allclose(a.x, target, atol=1e-3)
    assert a.loss == b.loss and np.array_equal(a.x, b.x)  # seeded: reproducible
    assert np.all(np.diff(a.history) <= 0.0) and a.evaluations == 16 * 61


def test_search_space_mapping_and_the_infinite_loss():
    truth = JaInverseModel(TRUTH.ms, TRUTH.a, TRUTH.k, TRUTH.c, TRUTH.alpha, TRUTH.ki,
                           TRUTH.mu0, 0.0)
    z = model_to_unit(truth)
    assert np.all((z > 0.0) & (z < 1.0))  # the bench's truth lies inside the space
    np.testing.assert_allclose(unit_to_model(z), truth, rtol=1e-12)
    assert unit_to_model(np.zeros(8)).ms == pytest.approx(SEARCH_SPACE["ms"][0], rel=1e-12)
    angle, _, current = _synthetic_run(0.0, 4000)
    assert rms_loss(truth, angle, current, 1e-3) < 3e-3  # the encoder's quantisation
    assert rms_loss(truth._replace(k=2 * truth.k), angle, current, 1e-3) > 5e-3
    assert rms_loss(truth._replace(alpha=1.5), angle, current, 1e-3) == math.inf
    assert rms_loss(truth._replace(mu0=-1.0), angle, current, 1e-3) == math.inf


def test_the_swarm_losses_are_each_models_rms_error_bit_for_bit():
    # the swarm's losses in one compiled call = each model's own inverse run and RMS error
    # (the loss as it was computed before the swarm's call, issue 18), inf for a failure
    angle, _, current = _synthetic_run(0.025, 4000)
    z = np.random.default_rng(5).random((7, 8))
    models = [unit_to_model(zi) for zi in z]
    models[3] = models[3]._replace(alpha=1.5)  # rejected by check_ja_model
    losses = rms_losses(models, angle, current, 1e-3)
    for j, model in enumerate(models):
        if j == 3:
            assert losses[j] == math.inf == rms_loss(model, angle, current, 1e-3)
            continue
        predicted = ja_inverse_sequence(angle, model, 1e-3)
        expected = float(np.sqrt(np.mean((predicted - current) ** 2)))
        assert losses[j] == expected == rms_loss(model, angle, current, 1e-3)
    data = {"angle": angle, "current": current, "max_step": 1e-3}
    assert np.array_equal(particles_loss(np.delete(z, 3, axis=0), data), np.delete(losses, 3))
    assert np.all(rms_losses(models, angle, current, 0.0) == math.inf)  # every run raised
    assert rms_losses([], angle, current, 1e-3).shape == (0,)


def test_split_is_70_15_15_by_blocks_and_seeded():
    train, val, test = split_indices(100000, seed=1, block=1000)
    assert (len(train), len(val), len(test)) == (70000, 15000, 15000)
    assert len(np.intersect1d(train, val)) == len(np.intersect1d(train, test)) == 0
    assert np.all(np.isin(np.arange(0, 100000, 1000), np.concatenate((train, val, test))))
    assert np.array_equal(split_indices(100000, seed=1, block=1000)[2], test)
    assert not np.array_equal(split_indices(100000, seed=2, block=1000)[2], test)


@pytest.fixture(scope="module")
def trained():
    runs = [_synthetic_run(w, 8000, seed=j) for j, w in enumerate((0.0, 0.025, 0.05))]
    x = np.concatenate([nn_feature_sequence(a, d) for a, d, _ in runs])
    y = np.concatenate([c for _, _, c in runs])
    return train_nn_inverse(x, y, max_epochs=4, patience=2, block=500, batch=256, verbose=False), x, y


def test_numpy_inference_matches_the_torch_model_on_the_test_set(trained, tmp_path):
    tr, _, _ = trained
    model = load_nn_model(save_nn_model(tmp_path / "nn.npz", tr.model))
    ours = nn_predict(model, tr.x_test)
    reference = torch_predict(tr.net, tr.model, tr.x_test)
    np.testing.assert_allclose(ours, reference, rtol=1e-6, atol=1e-12)
    # the float32 network itself (as trained) agrees to its own precision
    import torch
    with torch.no_grad():
        z = nn_network_features(tr.x_test, model.lag_limit)
        xn = torch.from_numpy(((z - model.x_mean) / model.x_scale).astype(np.float32))
        out32 = tr.net(xn)[:, 0].numpy().astype(float) * model.y_scale + model.y_mean
    np.testing.assert_allclose(ours, out32, atol=1e-5 * np.max(np.abs(ours)))
    assert len(tr.x_test) == pytest.approx(0.15 * 24000, abs=500)


def test_training_learns_early_stops_and_is_seeded(trained):
    tr, x, y = trained
    assert tr.train_loss.size <= 4 and 1 <= tr.best_epoch <= tr.train_loss.size
    assert tr.val_loss[tr.best_epoch - 1] == tr.val_loss.min()
    assert tr.test_rms_a < 0.3 * np.std(y)  # far better than a constant
    again = train_nn_inverse(x, y, max_epochs=4, patience=2, block=500, batch=256, verbose=False)
    np.testing.assert_array_equal(again.model.w1, tr.model.w1)


def test_committed_model_files_load_and_match_torch():
    """The model files in src/hyst_bringup/models (what a fresh clone runs)."""
    import torch

    ja = load_ja_model(default_models_dir() / JA_FILE)
    assert ja.alpha < 1.0
    model = load_nn_model(default_models_dir() / NN_FILE)
    assert model.w1.shape == (128, 5)
    hidden = model.w1.shape[0]
    net = torch.nn.Sequential(torch.nn.Linear(5, hidden), torch.nn.Tanh(),
                              torch.nn.Linear(hidden, 1))
    with torch.no_grad():
        net[0].weight.copy_(torch.from_numpy(model.w1))
        net[0].bias.copy_(torch.from_numpy(model.b1))
        net[2].weight.copy_(torch.from_numpy(model.w2[None, :]))
        net[2].bias.copy_(torch.tensor([model.b2]))
    angle, direction, _ = _synthetic_run(0.025, 4000)
    x = nn_feature_sequence(angle, direction)
    np.testing.assert_allclose(nn_predict(model, x), torch_predict(net, model, x), rtol=1e-6,
                               atol=1e-12)


def test_training_features_are_the_controllers_online_features():
    """The same rule in training (measured angle) and in the loop (reference)."""
    from hyst_identification.nn_train import run_features
    from hyst_controller_node.core.nn_inverse import NnFeatures

    angle, _, _ = _synthetic_run(0.03, 6000)
    online = NnFeatures()
    np.testing.assert_array_equal(run_features(angle),
                                  np.array([online.step(v) for v in angle.tolist()]))
