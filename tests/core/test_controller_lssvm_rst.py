"""Stop-operator memory, LS-SVM inverse (fit, inference, model file) and the RST design."""

import math

import numpy as np
import pytest

from hyst_controller_node.core import lssvm as L
from hyst_controller_node.core.model_files import ModelFileError
from hyst_controller_node.core.rst import (LinearPlant, RstBounds, RstDesignParams,
                                           check_design, closed_loop_poles, design_rst,
                                           desired_poles, rst_step, rst_zero_state,
                                           sensitivity_report, solve_diophantine)
from hyst_common.params import ParameterError

# ---------------------------------------------------------------- stop memory


def test_stop_thresholds():
    r = L.stop_thresholds()
    assert r.shape == (55,) and r[0] == pytest.approx(0.5 / 55) and r[-1] == 0.5
    with pytest.raises(ValueError):
        L.stop_thresholds(0)


def test_stop_operator_properties():
    rng = np.random.default_rng(1)
    r = L.stop_thresholds(10, 0.5)
    z = np.cumsum(rng.normal(scale=0.05, size=2000))
    s = L.stop_sequence(z, r)
    # bounded by the thresholds
    assert np.all(np.abs(s) <= r + 1e-15)
    # inside the band a stop follows the input increments exactly (slope 1)
    ds, dz = np.diff(s, axis=0), np.diff(z)
    inside = (np.abs(s[1:]) < r - 1e-12) & (np.abs(s[:-1]) < r - 1e-12)
    np.testing.assert_allclose(ds[inside], np.broadcast_to(dz[:, None], ds.shape)[inside],
                               atol=1e-12)
    # the sample-by-sample memory gives the same numbers
    mem = L.StopMemory(r)
    online = np.array([mem.step(float(v)).copy() for v in z])
    np.testing.assert_array_equal(online, s)
    # wiping out: after a move larger than 2 r_max every stop sits at its bound,
    # whatever the history was, so the memory of the earlier input is erased
    a = L.stop_sequence(np.concatenate((z, z[-1] + np.linspace(0.0, 1.2, 50))), r)[-1]
    b = L.stop_sequence(np.concatenate((-z, -z[-1] + np.linspace(0.0, 1.2, 50))), r)[-1]
    np.testing.assert_array_equal(a, r)
    np.testing.assert_array_equal(a, b)
    # rate independence: inserting intermediate samples of a monotone move changes nothing
    coarse = L.stop_sequence(np.array([0.0, 0.3, -0.1, 0.25]), r)
    fine = L.stop_sequence(np.concatenate((np.linspace(0, 0.3, 7), np.linspace(0.3, -0.1, 9)[1:],
                                           np.linspace(-0.1, 0.25, 5)[1:])), r)
    np.testing.assert_allclose(fine[[0, 6, 14, 18]], coarse, atol=1e-15)


def test_stop_memory_reset():
    mem = L.StopMemory(L.stop_thresholds(5))
    mem.step(0.0)
    mem.step(0.4)
    assert np.any(mem.state != 0.0)
    mem.reset()
    assert np.all(mem.step(0.7) == 0.0)  # z(-1) = z(0): no jump at the first sample


# ---------------------------------------------------------------- LS-SVM


def test_lssvm_fit_known_function():
    rng = np.random.default_rng(0)
    x = rng.uniform(-1.0, 1.0, (200, 2))
    f = lambda p: np.sin(2.0 * p[:, 0]) + 0.5 * p[:, 1] ** 2  # noqa: E731
    alpha, b = L.lssvm_fit(x, f(x), gamma=1e5, sigma2=0.5)
    # the LS-SVM conditions: sum(alpha) = 0 and K alpha + alpha/gamma + b = w
    assert abs(alpha.sum()) < 1e-8
    k = L.rbf_kernel(x, x, 0.5)
    np.testing.assert_allclose(k @ alpha + alpha / 1e5 + b, f(x), atol=1e-8)
    xt = rng.uniform(-0.9, 0.9, (500, 2))
    err = L.lssvm_predict(xt, x, alpha, b, 0.5) - f(xt)
    assert np.sqrt(np.mean(err ** 2)) < 5e-3
    # strong regularisation: flat, close to the mean
    alpha0, b0 = L.lssvm_fit(x, f(x), gamma=1e-6, sigma2=0.5)
    assert np.max(np.abs(L.lssvm_predict(xt, x, alpha0, b0, 0.5) - f(x).mean())) < 1e-3


def _pi_hysteresis(v, radii, weights):
    """A Prandtl-Ishlinskii play sum (the plant side of the test), from rest."""
    p = np.zeros(radii.size)
    out = np.empty(v.size)
    for k, vk in enumerate(v):
        p = np.clip(p, vk - radii, vk + radii)
        out[k] = weights @ p
    return out


def _toy_model(n_sv=150, seed=0):
    """LS-SVM inverse of a PI hysteresis (volts -> normalised displacement), fitted here."""
    t = np.linspace(0.0, 6.0, 3000)
    v = 50.0 + 50.0 * np.sin(2 * np.pi * t) * np.exp(-0.3 * t)
    radii = np.linspace(0.0, 40.0, 8)
    weights = np.linspace(1.0, 0.3, 8)
    weights /= weights.sum()
    y = _pi_hysteresis(v, radii, weights) * 0.3e-6
    y_off, y_sc = y.min(), np.ptp(y)
    base = L.LssvmInverseModel(L.stop_thresholds(55), np.zeros((1, 56)), np.zeros(1), 0.0,
                               1.0, 1.0, y_off, y_sc, 50.0, 50.0)
    feats = L.lssvm_features(base, y)
    idx = np.linspace(0, y.size - 1, n_sv).astype(int)
    alpha, b = L.lssvm_fit(feats[idx], (v[idx] - 50.0) / 50.0, 1e4, 2.0)
    return base._replace(support=feats[idx], alpha=alpha, bias=b, sigma2=2.0, gamma=1e4), y, v


def test_lssvm_inverse_online_equals_batch_and_inverts():
    model, y, v = _toy_model()
    batch = L.lssvm_inverse_sequence(model, y)
    inv = L.LssvmInverse(model)
    online = np.array([inv.step(float(yk)) for yk in y])
    np.testing.assert_allclose(online, batch, rtol=0, atol=1e-9)
    # it inverts the hysteresis: the voltage is recovered on the record within 2 % of the span
    assert np.sqrt(np.mean((batch - v) ** 2)) < 0.02 * np.ptp(v)
    inv.reset()
    assert inv.step(float(y[0])) == pytest.approx(online[0], abs=1e-12)


def test_lssvm_model_file_roundtrip_and_validation(tmp_path):
    model, _, _ = _toy_model(40)
    path = L.save_lssvm_model(tmp_path / "m.npz", model, pso_history=np.ones(3))
    back = L.load_lssvm_model(path)
    np.testing.assert_array_equal(back.support, model.support)
    assert back.bias == model.bias and back.sigma2 == model.sigma2
    arrays = dict(np.load(path))

    def broken(**change):
        a = dict(arrays)
        for k, v in change.items():
            if v is None:
                a.pop(k)
            else:
                a[k] = v
        p = tmp_path / "bad.npz"
        np.savez(p, **a)
        return p

    with pytest.raises(ModelFileError, match="'alpha' is missing"):
        L.load_lssvm_model(broken(alpha=None))
    with pytest.raises(ModelFileError, match="'support' has shape"):
        L.load_lssvm_model(broken(support=arrays["support"][:, :10]))
    with pytest.raises(ModelFileError, match="'alpha' has shape"):
        L.load_lssvm_model(broken(alpha=arrays["alpha"][:-1]))
    with pytest.raises(ModelFileError, match="'sigma2' must be > 0"):
        L.load_lssvm_model(broken(sigma2=np.array([0.0])))
    with pytest.raises(ModelFileError, match="increasing"):
        L.load_lssvm_model(broken(thresholds=arrays["thresholds"][::-1].copy()))
    with pytest.raises(ModelFileError, match="format"):
        L.load_lssvm_model(broken(format=np.array("hyst_nn_inverse")))
    with pytest.raises(ModelFileError, match="cannot be read"):
        L.load_lssvm_model(tmp_path / "missing.npz")


# ---------------------------------------------------------------- RST

TS = 0.002
PLANT = LinearPlant(np.array([1.0, -0.3]), np.array([0.0, 0.2e-6, 0.05e-6]), 1, TS)


def test_diophantine_solution_by_substitution():
    rng = np.random.default_rng(4)
    for _ in range(20):
        a = np.concatenate(([1.0], rng.normal(size=3)))
        b = np.concatenate(([0.0, 0.0], rng.normal(size=2)))
        p = np.concatenate(([1.0], rng.normal(size=5)))
        s, r = solve_diophantine(a, b, p)
        assert s.size == 3 and r.size == 3
        lhs = np.zeros(7)
        lhs[:6] += np.convolve(a, s)
        lhs[:7] += np.pad(np.convolve(b, r), (0, 7 - 6))[:7]
        np.testing.assert_allclose(lhs[:6], p, atol=1e-9)
    with pytest.raises(ValueError, match="common factor"):
        solve_diophantine(np.array([1.0, -0.5]), np.array([0.0, 1.0, -0.5]), np.array([1.0]))


@pytest.mark.parametrize("t_form", ["r_of_one", "error"])
def test_rst_closed_loop_poles_are_the_designed_ones(t_form):
    d = RstDesignParams(natural_frequency_hz=30.0, damping=0.8, auxiliary_pole=0.2,
                        auxiliary_count=2, t_form=t_form)
    c = design_rst(PLANT, d)
    assert c.s[0] == 1.0 and c.s.sum() == pytest.approx(0.0, abs=1e-12)  # integrator
    got = np.sort_complex(closed_loop_poles(c))
    want = np.sort_complex(np.roots(desired_poles(d, TS)))
    np.testing.assert_allclose(got[np.abs(got) > 1e-9], want, atol=1e-7)
    # dominant pair where asked
    w = 2 * math.pi * 30.0
    pair = np.exp(TS * w * (-0.8 + 1j * math.sqrt(1 - 0.64)))
    assert np.min(np.abs(got - pair)) < 1e-7
    if t_form == "r_of_one":
        assert c.t[0] == pytest.approx(c.r.sum())


def test_rst_step_response_simulated_unit_gain_and_no_static_error():
    c = design_rst(PLANT, RstDesignParams(natural_frequency_hz=30.0, damping=0.8,
                                          t_form="r_of_one"))
    x = rst_zero_state(c)
    bd = PLANT.b_delayed
    u_hist, y_hist = np.zeros(bd.size), np.zeros(PLANT.a.size - 1)
    y, ys = 0.0, []
    for k in range(600):
        dist = 5e-9 if k > 300 else 0.0        # output step disturbance
        x, u = rst_step(x, 1e-6, y + dist, c)
        u_hist = np.concatenate(((u,), u_hist[:-1]))
        # A y(k+1) = q^-d B u: y(k+1) = -a1 y(k) + sum_i bd_i u(k+1-i)
        y_new = -PLANT.a[1:] @ y_hist + bd[1:] @ u_hist[:bd.size - 1]
        y_hist = np.concatenate(((y_new,), y_hist[:-1]))
        y = y_new
        ys.append(y + dist)
    assert ys[299] == pytest.approx(1e-6, rel=1e-6)
    assert ys[-1] == pytest.approx(1e-6, rel=1e-6)  # disturbance rejected (integrator)


def test_rst_limits_are_respected():
    c = design_rst(PLANT, RstDesignParams())
    x = rst_zero_state(c)
    for _ in range(50):
        x, u = rst_step(x, 1.0, 0.0, c, -2.0, 3.0)
        assert -2.0 <= u <= 3.0
    assert u == 3.0 and x[0][0] == 3.0


def test_sensitivity_margins_of_the_design_meet_the_bounds():
    c = design_rst(PLANT, RstDesignParams())
    rep = sensitivity_report(c)
    bounds = RstBounds()
    assert check_design(c, bounds) == []
    assert rep.modulus_margin >= bounds.min_modulus_margin
    assert rep.delay_margin_s >= bounds.min_delay_margin_samples * TS
    assert rep.max_s_yb <= bounds.max_s_yb
    # consistency: the modulus margin bounds the gain and phase margins
    assert rep.gain_margin >= 1.0 / (1.0 - rep.modulus_margin) - 1e-6
    assert rep.phase_margin_deg >= math.degrees(2 * math.asin(rep.modulus_margin / 2)) - 1e-6
    # integrator: S_yp -> 0 at low frequency
    assert rep.s_yp[0] < 1e-3
    # an aggressive design fails the bounds, and says which
    bad = design_rst(PLANT, RstDesignParams(natural_frequency_hz=200.0, damping=0.2,
                                            auxiliary_count=0))
    assert any("modulus margin" in m for m in check_design(bad, bounds))


def test_rst_design_rejects_too_many_poles():
    with pytest.raises(ParameterError, match="auxiliary_count"):
        design_rst(LinearPlant(np.array([1.0]), np.array([0.0, 1e-7]), 0, TS),
                   RstDesignParams(auxiliary_count=3))
