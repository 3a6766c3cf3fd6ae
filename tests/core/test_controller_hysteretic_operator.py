"""Hysteretic operator h(x), the (v, h[v]) network and the KP model (no plant imports)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_controller_node.core.hysteretic_operator import (
    HystereticOperator, OperatorNn, h_falling, h_rising, hysteretic_operator_sequence,
    load_operator_nn_model, operator_nn_features, operator_nn_predict, operator_nn_simulate,
    save_operator_nn_model)
from hyst_controller_node.core.kp_operator import (fit_kp_model, kp_simulate, load_kp_model,
                                                   save_kp_model)
from hyst_controller_node.core.model_files import ModelFileError


def _play_sum(v: np.ndarray, widths=np.linspace(0.02, 1.0, 50)) -> np.ndarray:
    """Test-only hysteresis: sum of backlash (play) operators, initial outputs 0."""
    u = np.zeros(widths.size)
    out = np.empty(v.size)
    for k, vk in enumerate(v):
        u = np.clip(u, vk - widths / 2, vk + widths / 2)
        out[k] = u.sum() / widths.size
    return out


def _loop_input(n: int = 1200) -> np.ndarray:
    t = np.arange(n) * 1e-3
    return np.exp(-t / 0.4) * np.sin(2 * math.pi * 5 * t)


def test_branches_are_monotone_and_through_the_extremum():
    x = np.linspace(-2, 2, 401)
    up, down = h_rising(x[x >= 0.3], 0.3, 0.1), h_falling(x[x <= 0.3], 0.3, 0.1)
    assert np.all(np.diff(up) > 0) and np.all(np.diff(down) > 0)
    assert h_rising(0.3, 0.3, 0.1) == h_falling(0.3, 0.3, 0.1) == 0.1
    assert np.all(up[1:] > 0.1) and np.all(down[:-1] < 0.1)
    # h_d0(x) = -h_i0(-x)
    np.testing.assert_allclose(h_falling(-x, 0.0, 0.0), -h_rising(x, 0.0, 0.0))


def test_operator_resets_at_the_last_extremum():
    seq = np.concatenate((np.linspace(0, 1, 11), np.linspace(0.9, -0.5, 15),
                          np.linspace(-0.4, 0.6, 11)))
    h = hysteretic_operator_sequence(seq)
    assert h[0] == 0.0
    np.testing.assert_allclose(h[:11], h_rising(seq[:11], 0.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(h[11:26], h_falling(seq[11:26], 1.0, h[10]), atol=1e-15)
    np.testing.assert_allclose(h[26:], h_rising(seq[26:], -0.5, h[25]), atol=1e-15)
    op = HystereticOperator()
    for v in seq:
        op.step(v)
    assert op.x_p == -0.5 and op.direction == 1
    op.reset()
    assert op.step(3.0) == 0.0


def test_closed_minor_loops_are_wiped_out():
    """After a minor loop closes, h is what it would have been without it (dominant extrema)."""
    a = np.concatenate((np.linspace(0, 1, 11), np.linspace(0.9, -1, 20), np.linspace(-0.9, 0.5, 15)))
    minor = np.concatenate((np.linspace(-0.9, 0.2, 12), np.linspace(0.15, 0.0, 4),
                            np.linspace(0.05, 0.5, 10)))
    b = np.concatenate((a[:31], minor))
    ha, hb = hysteretic_operator_sequence(a), hysteretic_operator_sequence(b)
    assert abs(ha[-1] - hb[-1]) < 1e-12
    # inside the minor loop h differs from the outer branch (it has memory)
    assert abs(hb[31 + 14] - h_rising(b[31 + 14], -1.0, ha[30])) > 1e-2
    op = HystereticOperator()
    for v in b:
        op.step(v)
    assert [e[0] for e in op.extrema] == [0.0, 1.0, -1.0]


def test_h_stays_bounded_under_rippled_periodic_input():
    t = np.arange(20000) * 1e-3
    rng = np.random.default_rng(0)
    x = 0.5 * (np.sin(2 * t) - np.cos(t)) + 1e-3 * rng.standard_normal(t.size)
    h = hysteretic_operator_sequence(x)
    first, last = h[2 * 6283:3 * 6283], h[-6283:]     # one slow period each
    assert abs(first.max() - last.max()) < 0.01 and abs(first.min() - last.min()) < 0.01


def test_v_h_pair_is_one_to_one_on_a_loop():
    """After the first reversal, samples with (almost) equal (x, h) have (almost) equal output.

    The virgin curve (before the first extremum) is not covered: there the
    hysteresis starts from its initial state, which (x, h) does not see (a
    sample of it and a later one share (x, h) but not the output; measured).
    """
    x = _loop_input()
    y = _play_sum(x)
    z = np.column_stack((x, hysteretic_operator_sequence(x)))
    d_in = np.abs(z[:, None, :] - z[None, :, :]).max(axis=2)
    d_out = np.abs(y[:, None] - y[None, :])
    close = (d_in < 2e-3) & ~np.eye(x.size, dtype=bool)
    assert d_out[close].max() > 0.1          # with the virgin curve: not one-to-one
    k0 = int(np.argmax(np.diff(x) < 0))      # first reversal
    after = np.arange(x.size) >= k0
    close &= after[:, None] & after[None, :]
    assert close.sum() > 500
    assert d_out[close].max() < 0.005
    # the input alone is not: equal x, different output on different branches
    same_x = (np.abs(x[:, None] - x[None, :]) < 2e-3) & ~np.eye(x.size, dtype=bool)
    assert d_out[same_x].max() > 0.2


def test_network_numpy_equals_torch_and_model_file(tmp_path):
    torch = pytest.importorskip("torch")
    from hyst_identification.operator_nn import (first_reversal,
                                                         torch_operator_nn_predict,
                                                         train_operator_nn)
    torch.set_num_threads(1)
    v = 60.0 + 50.0 * _loop_input()
    y = 1e-5 * _play_sum((v - 60.0) / 50.0)
    k0 = first_reversal(v)
    assert 40 < k0 < 60   # quarter period of 5 Hz at 1 kHz
    res = train_operator_nn(v, y, hidden=12, epochs=300, seed=0, start=k0)
    m = res.model
    assert m.w1.shape == (12, 2)
    z = operator_nn_features(m, v)
    np.testing.assert_allclose(operator_nn_predict(m, z), torch_operator_nn_predict(res.net, m, z),
                               rtol=1e-6, atol=1e-6 * np.abs(y).max())
    half = 0.5 * (y.max() - y.min())
    assert np.max(np.abs(operator_nn_simulate(m, v) - y)[k0:]) / half < 0.05
    path = save_operator_nn_model(tmp_path / "nn.npz", m)
    loaded = load_operator_nn_model(path)
    online = OperatorNn(loaded)
    np.testing.assert_allclose([online.step(vk) for vk in v], operator_nn_simulate(m, v),
                               rtol=0, atol=1e-15)
    np.savez(tmp_path / "bad.npz", format=np.array("hyst_operator_nn"),
             format_version=np.int64(1), w1=m.w1, b1=m.b1[:-1], w2=m.w2, b2=[m.b2],
             z_mean=m.z_mean, z_scale=m.z_scale, y_mean=[m.y_mean], y_scale=[m.y_scale],
             v_offset=[0.0], v_scale=[1.0])
    with pytest.raises(ModelFileError, match="'b1'"):
        load_operator_nn_model(tmp_path / "bad.npz")


def test_kp_model_fits_the_play_sum(tmp_path):
    x = _loop_input()
    y = _play_sum(x)
    m = fit_kp_model(x, y, levels=20)
    assert m.p1.size == 210 and np.all(m.p1 <= m.p2)
    e = kp_simulate(m, x) - y
    assert np.max(np.abs(e)) / (0.5 * np.ptp(y)) < 0.1
    # without operators (the linear terms only) the loop is not followed
    lin = fit_kp_model(x, y, levels=1)
    assert np.max(np.abs(kp_simulate(lin, x) - y)) > 3 * np.max(np.abs(e))
    loaded = load_kp_model(save_kp_model(tmp_path / "kp.npz", m))
    np.testing.assert_array_equal(kp_simulate(loaded, x), kp_simulate(m, x))
    with pytest.raises(ModelFileError, match="format"):
        load_operator_nn_model(tmp_path / "kp.npz")
