"""LATM controller cores: JA inverse, NN inference, model files, PI with anti-windup."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_controller_node.core.ja_inverse import (JaInverseModel, ja_inverse_sequence,
                                                  ja_inverse_sequences, ja_inverse_slope,
                                                  load_ja_model, save_ja_model)
from hyst_controller_node.core.model_files import ModelFileError
from hyst_controller_node.core.nn_inverse import (NnFeatures, NnInverse, NnInverseModel,
                                                  load_nn_model, nn_feature_sequence,
                                                  nn_network_features, nn_predict,
                                                  save_nn_model)
from hyst_controller_node.core.pi_feedforward import (LATM_PI_INTERNAL_CHANNELS,
                                                      LatmPiController, LatmPiParams,
                                                      LatmReferenceParams, latm_reference)
from hyst_controller_node.core.registry import CONTROLLERS
from hyst_common.params import build
from hyst_plant_node.core.hysteresis.jiles_atherton import JilesAthertonParams, ja_sequence

TRUTH = JilesAthertonParams()
TRUTH_MODEL = JaInverseModel(TRUTH.ms, TRUTH.a, TRUTH.k, TRUTH.c, TRUTH.alpha, TRUTH.ki,
                             TRUTH.mu0, 0.01)


def test_ja_inverse_recovers_the_current_of_the_direct_model():
    # a major loop with minor loops inside: the direct model (the plant's code) gives
    # the angle; the inverse with the same parameters must give the current back
    t = np.linspace(0.0, 3.0, 6001)
    i = 0.5 * np.sin(2 * np.pi * t) * (0.6 + 0.4 * np.cos(2 * np.pi * 2.3 * t))
    p = JilesAthertonParams(offset=0.01, max_field_step=0.2)
    theta, _, _ = ja_sequence(i, p)
    recovered = ja_inverse_sequence(theta, TRUTH_MODEL, 1e-4)
    np.testing.assert_allclose(recovered, i, atol=2e-4)  # 0.04 % of 0.5 A


def test_ja_inverse_slope_is_bounded_for_any_state():
    rng = np.random.default_rng(1)
    bound = 1.0 / (TRUTH_MODEL.mu0 * (1.0 - TRUTH_MODEL.alpha))
    for b, m, d in zip(rng.uniform(-0.8, 0.8, 2000), rng.uniform(-1.2e6, 1.2e6, 2000),
                       rng.choice([-1.0, 1.0], 2000)):
        s = ja_inverse_slope(b, m, d, TRUTH_MODEL)
        assert 0.0 <= s < bound


def test_ja_inverse_is_rate_independent():
    # a path whose reversals fall on samples of both the fine and the coarse sequence
    theta = np.interp(np.arange(2001), [0, 400, 1000, 1300, 2000], [0.0, 0.3, -0.3, 0.1, -0.2])
    fine = ja_inverse_sequence(theta, TRUTH_MODEL, 1e-3)
    coarse = ja_inverse_sequence(theta[::10], TRUTH_MODEL, 1e-3)
    np.testing.assert_allclose(coarse, fine[::10], atol=5e-5)


def test_ja_inverse_sequences_are_the_sequences_of_each_model_bit_for_bit():
    # several models in one compiled call (the PSO fit's swarm) = each alone, from demagnetised
    theta = np.interp(np.arange(1500), [0, 300, 800, 1100, 1499], [0.0, 0.3, -0.3, 0.1, -0.2])
    models = [TRUTH_MODEL, TRUTH_MODEL._replace(k=3 * TRUTH_MODEL.k, c=0.5),
              TRUTH_MODEL._replace(alpha=0.5, offset=-0.02), TRUTH_MODEL]
    currents, failed = ja_inverse_sequences(theta[::3], np.array(models), 1e-3)
    assert currents.shape == (4, 500) and not failed.any()
    for row, model in zip(currents, models):
        assert row.tobytes() == ja_inverse_sequence(theta[::3], model, 1e-3).tobytes()
    assert not np.array_equal(currents[0], currents[1])
    # a model whose run raises (here a zero step: a division by zero) is flagged, not fatal
    with pytest.raises(ZeroDivisionError):
        ja_inverse_sequence(theta, TRUTH_MODEL, 0.0)
    assert ja_inverse_sequences(theta, np.array(models), 0.0)[1].all()
    assert ja_inverse_sequences(theta, np.zeros((0, 8)), 1e-3)[0].shape == (0, 1500)


def test_online_features_equal_the_sequence_features():
    rng = np.random.default_rng(2)
    theta = np.cumsum(rng.choice([-1.0, 0.0, 0.0, 1.0], 500)) * 1e-3
    f = NnFeatures()
    online = np.array([f.step(v) for v in theta])
    step = np.sign(np.diff(theta, prepend=theta[0]))
    direction = np.empty_like(step)
    last = 1.0
    for k, s in enumerate(step):
        last = s if s != 0.0 else last
        direction[k] = last
    np.testing.assert_array_equal(online, nn_feature_sequence(theta, direction))
    assert np.any(online[:, 3] != theta[0])  # reversals happened


def _random_nn(hidden=16, seed=0) -> NnInverseModel:
    rng = np.random.default_rng(seed)
    return NnInverseModel(rng.normal(size=(hidden, 5)), rng.normal(size=hidden),
                          rng.normal(size=hidden) * 0.1, 0.05, rng.normal(size=5) * 0.1,
                          rng.uniform(0.1, 1.0, 5), 0.01, 0.2, np.array([2e-3, 4e-3]),
                          2 * np.pi / 6000)


def test_nn_online_step_equals_the_batch_prediction(tmp_path):
    model = load_nn_model(save_nn_model(tmp_path / "nn.npz", _random_nn()))
    theta = 0.2 * np.sin(np.linspace(0, 6, 300))
    inv = NnInverse(model)
    online = np.array([inv.step(v) for v in theta])
    # the online path reads the angle as the encoder would: rounded to the resolution
    res = model.input_resolution
    counts = res * np.floor(theta / res + 0.5)
    assert np.any(counts != theta)
    f = NnFeatures()
    batch = nn_predict(model, np.array([f.step(v) for v in counts]))
    np.testing.assert_allclose(online, batch, rtol=1e-12, atol=1e-15)


def test_nn_lag_inputs_are_limited_to_the_training_range():
    """A reference step reads as the fastest move of the training data, not beyond."""
    model = _random_nn()
    l1, l2 = model.lag_limit
    x = np.array([[0.2, 0.2 - 0.3, 0.2 - 0.3, 0.0, 1.0],   # a 0.3 rad step
                  [0.2, 0.2 - l1, 0.2 - l2, 0.0, 1.0],     # the limits themselves
                  [0.2, 0.2 - 0.5 * l1, 0.2 - 0.5 * l2, 0.0, 1.0]])  # inside: unchanged
    z = nn_network_features(x, model.lag_limit)
    np.testing.assert_allclose(z[0], z[1], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(z[2], x[2])
    i = nn_predict(model, x)
    assert i[0] == pytest.approx(i[1], abs=1e-12) and i[2] != pytest.approx(i[1], abs=1e-9)
    # online: the step sample of the controller's path gives the same current
    res = model.input_resolution
    low, high = -100 * res, 200 * res  # whole counts
    inv = NnInverse(model)
    inv.step(low)
    inv.step(low)
    f = NnFeatures()
    f.step(low)
    f.step(low)
    x = np.array([f.step(high)])
    assert x[0, 1] == low  # the raw lag: 300 counts away
    assert inv.step(high) == pytest.approx(float(nn_predict(model, x)[0]), rel=1e-12)


@pytest.mark.parametrize("change, message", [
    ({"w1": np.zeros((16, 4))}, "'w1' has shape (16, 4), expected (*, 5)"),
    ({"b1": np.zeros(15)}, "'b1' has shape (15,), expected (16,)"),
    ({"x_scale": None}, "'x_scale' is missing"),
    ({"x_mean": None}, "'x_mean' is missing"),
    ({"y_scale": np.array([0.0])}, "'y_scale' must be > 0"),
    ({"w2": np.full(16, np.nan)}, "'w2' is not finite"),
    ({"format": np.array("hyst_ja_inverse")}, "format 'hyst_ja_inverse', expected "
                                              "'hyst_nn_inverse'"),
    ({"format_version": np.int64(1)}, "format version 1, expected 2"),
    ({"lag_limit": None}, "'lag_limit' is missing"),
    ({"lag_limit": np.array([1e-3, 0.0])}, "'lag_limit' must be > 0"),
    ({"input_resolution": None}, "'input_resolution' is missing"),
])
def test_a_mismatching_nn_model_file_is_refused(tmp_path, change, message):
    good = tmp_path / "good.npz"
    save_nn_model(good, _random_nn())
    with np.load(good) as f:
        arrays = {k: f[k] for k in f.files}
    for k, v in change.items():
        if v is None:
            del arrays[k]
        else:
            arrays[k] = v
    bad = tmp_path / "bad.npz"
    np.savez(bad, **arrays)
    with pytest.raises(ModelFileError, match="bad.npz") as info:
        load_nn_model(bad)
    assert message in str(info.value)


def test_a_mismatching_ja_model_file_is_refused(tmp_path):
    path = save_ja_model(tmp_path / "ja.npz", TRUTH_MODEL)
    assert load_ja_model(path) == TRUTH_MODEL
    with np.load(path) as f:
        arrays = {k: f[k] for k in f.files}
    np.savez(tmp_path / "no_k.npz", **{k: v for k, v in arrays.items() if k != "k"})
    with pytest.raises(ModelFileError, match="'k' is missing"):
        load_ja_model(tmp_path / "no_k.npz")
    save_ja_model(tmp_path / "alpha.npz", TRUTH_MODEL._replace(alpha=1.5))
    with pytest.raises(ModelFileError, match="'alpha' = 1.5 must lie in"):
        load_ja_model(tmp_path / "alpha.npz")
    with pytest.raises(ModelFileError, match="format 'hyst_ja_inverse', expected"):
        load_nn_model(path)
    with pytest.raises(ModelFileError, match="cannot be read"):
        load_ja_model(tmp_path / "missing.npz")


def test_the_controller_refuses_a_bad_model_file_at_start(tmp_path):
    np.savez(tmp_path / "junk.npz", w1=np.zeros((3, 5)))
    p = build(LatmPiParams, {"feedforward": "nn", "nn_model_file": str(tmp_path / "junk.npz")})
    with pytest.raises(ModelFileError, match="format '<none>'"):
        LatmPiController(p)
    # no feedforward: no file needed
    LatmPiController(build(LatmPiParams, {"feedforward": "none",
                                          "nn_model_file": str(tmp_path / "junk.npz")}))


def test_references():
    steps = LatmReferenceParams(kind="steps", step_levels_rad=(0.1, -0.2), hold_s=1.0,
                                start_s=0.5)
    assert [latm_reference(t, steps) for t in (0.2, 0.5, 1.49, 1.5, 2.49, 2.5)] == \
        [0.0, 0.1, 0.1, -0.2, -0.2, 0.0]
    assert steps.signal_duration_s == 2.0
    sine = LatmReferenceParams(frequency_hz=2.0, amplitudes_rad=(0.1, 0.3),
                               periods_per_amplitude=2)
    assert latm_reference(0.125, sine) == pytest.approx(0.1)
    assert latm_reference(1.125, sine) == pytest.approx(0.3)
    assert latm_reference(2.125, sine) == 0.0


def _controller(**values) -> LatmPiController:
    return LatmPiController(build(LatmPiParams, {"feedforward": "none", **values}))


def test_pi_law_and_conditional_integration():
    c = _controller(**{"pi.kp": 2.0, "pi.ki": 100.0, "pi.kp_factor": 0.5,
                       "reference.kind": "steps", "reference.step_levels_rad": [0.1]})
    u, w = c.step(0.0, np.array([0.04, 0.0]))
    e = 0.1 - 0.04
    integral = 100.0 * 1e-4 * e
    assert w[LATM_PI_INTERNAL_CHANNELS.index("pi_integral")] == pytest.approx(integral)
    assert u[0] == pytest.approx((1.0 * e + integral) / 0.05)
    # integral action alone: the integral grows until the command saturates (0.5 A
    # = 10 V), then stops (clamping) however long the error stays
    big = _controller(**{"pi.kp": 0.0, "pi.ki": 1000.0, "reference.kind": "steps",
                         "reference.step_levels_rad": [0.5]})
    for k in range(100):
        u, w = big.step(k * 1e-4, np.array([0.0, 0.0]))
    assert u[0] == 10.0 and w[LATM_PI_INTERNAL_CHANNELS.index("saturated")] == 1.0
    assert 0.5 - 0.05 < big.integral <= 0.5 + 0.05  # within one increment of 0.5 A
    held = big.integral
    # an error of the other sign unwinds it at once, saturated or not
    u, w = big.step(0.0101, np.array([0.6, 0.0]))
    assert big.integral == pytest.approx(held - 1000.0 * 1e-4 * 0.1)


def test_registry_entry():
    entry = CONTROLLERS["latm_pi"]
    assert entry.params is LatmPiParams and entry.driver is LatmPiController
    p = LatmPiParams()
    assert (p.pi.kp * 0.05 * 180 / math.pi / 0.05 ** 2) > 0  # defaults build
    assert p.pi.ki / p.pi.kp == pytest.approx(175.0)  # the paper's ratio


def test_inline_ja_inverse_advance_is_bit_identical_to_the_slope_form():
    from hyst_controller_node.core.ja_inverse import ja_inverse_advance

    rng = np.random.default_rng(4)
    b, m = 0.0, 0.0
    for b1 in (0.3 * np.sin(np.linspace(0, 15, 800)) + rng.uniform(-3e-3, 3e-3, 800)).tolist():
        db = b1 - b
        delta = 1.0 if db > 0.0 else -1.0
        n = max(1, math.ceil(abs(db) / 1e-3))
        step, ref = db / n, m
        for j in range(n if db != 0.0 else 0):
            bj = b + j * step
            s1 = ja_inverse_slope(bj, ref, delta, TRUTH_MODEL)
            s2 = ja_inverse_slope(bj + 0.5 * step, ref + 0.5 * step * s1, delta, TRUTH_MODEL)
            s3 = ja_inverse_slope(bj + 0.5 * step, ref + 0.5 * step * s2, delta, TRUTH_MODEL)
            s4 = ja_inverse_slope(bj + step, ref + step * s3, delta, TRUTH_MODEL)
            ref += step / 6.0 * (s1 + 2.0 * s2 + 2.0 * s3 + s4)
        m_new = ja_inverse_advance(b, m, b1, TRUTH_MODEL, 1e-3)
        assert m_new == ref
        b, m = b1, m_new
