"""The adaptive MNN current compensator: update sign, projection, zero rates, resets.

The plant here is the test's own: a reluctance actuator whose effective
current lags the coil current by a fixed offset (a hysteresis-sized force
error the inverse does not know), with the bench's timing: the force
measured at step k answers the command of step k - 2.
"""

import math

import numpy as np
import pytest

from hyst_controller_node.core.current_compensation import make_compensator
from hyst_controller_node.core.force_controller import ForceController, ForceControllerParams
from hyst_controller_node.core.mnn import MnnCompensator, MnnParams
from hyst_controller_node.core.stage_controller import StageController, StageControllerParams
from hyst_common.params import build

K, GAP, OFFSET = 7.73e-6, 400e-6, 0.02


def _force(i):
    y = max(i - OFFSET, 0.0)
    return K * y * y / GAP ** 2


def _track(comp, f_demand, n):
    """Closed loop on the offset actuator; returns the aligned errors F_d(k-2) - F(k)."""
    held = [0.0, 0.0]  # currents of the last two commands
    fd_hist = [0.0, 0.0]
    errors = []
    for k in range(n):
        f = _force(held[0])
        errors.append(fd_hist[0] - f)
        fd = f_demand(k)
        i_d = GAP * math.sqrt(fd / K)
        i_c, = comp.step(k * 0.5e-3, (fd,), (f,), (i_d,))
        held = [held[1], i_d + i_c]
        fd_hist = [fd_hist[1], fd]
    return np.array(errors[2:])


def test_update_reduces_the_force_error():
    comp = MnnCompensator(MnnParams(), current_limit_a=3.0)
    e = _track(comp, lambda k: 100.0, 2000)
    assert e[0] > 2.0                        # the offset costs a few newtons
    assert abs(e[-1]) < 1e-3 * e[0]          # the update removed it (sign check)
    assert np.all(np.abs(e[1:]) <= np.abs(e[0]) + 1e-9)   # and never made it worse
    assert comp.W.sum() > 0.0                # it learned a positive current


def test_update_reduces_the_error_on_a_ramp_with_the_papers_unnormalised_law():
    comp = MnnCompensator(MnnParams(sensitivity_floor_n_a=0.0, gamma_w=1e-4), 3.0)
    e = _track(comp, lambda k: 20.0 + 0.025 * k, 4000)
    assert np.max(np.abs(e[-500:])) < 0.05 * np.max(np.abs(e[:10]))


def test_projection_keeps_every_weight_in_bounds_under_a_hostile_reference():
    p = MnnParams(gamma_w=1.0, gamma_v=1000.0, w_bound_a=0.01, v_bound=0.5,
                  sensitivity_floor_n_a=0.0, force_scale_n=1.0)
    comp = MnnCompensator(p, current_limit_a=3.0)
    rng = np.random.default_rng(5)
    for k in range(3000):
        fd, f = rng.uniform(0.0, 250.0), rng.uniform(0.0, 250.0)
        i_d = rng.uniform(0.0, 3.0)
        i_c, = comp.step(k * 0.5e-3, (fd,), (f,), (i_d,))
        assert np.all(np.abs(comp.W) <= p.w_bound_a)
        assert np.all(np.abs(comp.V) <= p.v_bound)
        assert -i_d <= i_c <= 3.0 - i_d
    assert np.max(np.abs(comp.W)) == p.w_bound_a and np.max(np.abs(comp.V)) == p.v_bound


def test_zero_learning_rates_keep_the_output_zero():
    comp = MnnCompensator(MnnParams(gamma_w=0.0, gamma_v=0.0), current_limit_a=3.0)
    rng = np.random.default_rng(1)
    out = [comp.step(0.0, (rng.uniform(0, 200),), (rng.uniform(0, 200),), (1.0,))[0]
           for _ in range(500)]
    assert out == [0.0] * 500
    assert comp.norms() == [(0.0, 0.0)]


def test_hidden_units_stay_identical_from_zero_weights():
    comp = MnnCompensator(MnnParams(), current_limit_a=3.0)
    _track(comp, lambda k: 50.0 + 40.0 * math.sin(k * 1e-3), 3000)
    assert np.any(comp.V != 0.0)
    assert np.all(comp.V[0] == comp.V[0, :, :1]) and np.all(comp.W[0, :-1] == comp.W[0, 0])


def test_reset_and_determinism():
    comp = make_compensator("mnn", 1, MnnParams(), 3.0)
    a = _track(comp, lambda k: 80.0, 300)
    assert comp.norms()[0][0] > 0.0
    comp.reset()
    assert comp.norms() == [(0.0, 0.0)]
    b = _track(comp, lambda k: 80.0, 300)
    np.testing.assert_array_equal(a, b)


def test_runtime_parameter_change_keeps_the_weights_unless_the_shape_changes():
    comp = MnnCompensator(MnnParams(), 3.0)
    _track(comp, lambda k: 80.0, 300)
    w = comp.W.copy()
    comp.set_params(MnnParams(gamma_w=0.002), 3.0)
    np.testing.assert_array_equal(comp.W, w)
    comp.set_params(MnnParams(w_bound_a=1e-5), 3.0)
    assert np.max(np.abs(comp.W)) <= 1e-5
    comp.set_params(MnnParams(hidden_units=10), 3.0)
    assert comp.W.shape == (1, 11) and comp.norms() == [(0.0, 0.0)]


def test_output_keeps_the_amplifier_command_in_range():
    params = build(ForceControllerParams, {"compensation": "mnn", "limits.voltage_v": 7.0,
                                           "mnn.gamma_w": 1.0})
    ctl = ForceController(params)
    for k in range(200):   # the load cell reads nothing: the net pushes to the limit
        u, internals = ctl.step(4.0 + k * 0.5e-3, np.array([0.0]))
        assert abs(u[0]) <= 7.0
        named = dict(zip(ctl.internal_channels, internals))
        assert named["current_demand"] + named["current_compensation"] <= 0.3 * 7.0 + 1e-12
    assert named["current_compensation"] > 0.0 and named["mnn_w_norm"] > 0.0


@pytest.mark.parametrize("cls, params_cls, y", [
    (ForceController, ForceControllerParams, np.array([10.0])),
    (StageController, StageControllerParams, np.array([0.0, 0.1])),
])
def test_controllers_start_each_run_from_the_initial_weights(cls, params_cls, y):
    params = build(params_cls, {"compensation": "mnn"})
    runs = []
    for _ in range(2):   # a fresh driver, as every scenario start makes
        ctl = cls(params)
        runs.append(np.array([ctl.step(0.06 + k * 0.5e-3, y)[1] for k in range(100)]))
        norms = [i for i, n in enumerate(ctl.internal_channels) if n.endswith("_norm")]
        assert runs[-1][0, norms].tolist() == [0.0] * len(norms)
        assert np.any(runs[-1][-1, norms] > 0.0)
        ctl.reset()
        again = np.array([ctl.step(0.06 + k * 0.5e-3, y)[1] for k in range(100)])
        np.testing.assert_array_equal(again, runs[-1])
    np.testing.assert_array_equal(runs[0], runs[1])


def _inputs(n_steps: int, seed: int) -> list[tuple[list[float], list[float], list[float]]]:
    """Demands, measured forces and currents of two actuators, with output-limit hits."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n_steps):
        f_d = [15.0 + 10.0 * math.sin(0.01 * k), 15.0 - 10.0 * math.sin(0.01 * k)]
        f_m = [f + rng.normal(0.0, 2.0) for f in f_d]
        i_d = [0.4 + 0.1 * math.sin(0.01 * k), 0.4 - 0.1 * math.sin(0.01 * k)]
        if k % 37 < 5:
            i_d[1] = 0.0  # actuator 2 off: its net hits the lower output limit alone
        out.append((f_d, f_m, i_d))
    return out


@pytest.mark.parametrize("params", [
    MnnParams(), MnnParams(gamma_w=0.05, w_bound_a=0.02, hidden_units=7),
    MnnParams(gamma_v=0.0, delay_samples=3), MnnParams(sensitivity_floor_n_a=0.0)])
def test_the_nets_of_two_actuators_are_independent(params):
    pair = MnnCompensator(params, 3.0, 2)
    lone = [MnnCompensator(params, 3.0), MnnCompensator(params, 3.0)]
    for k, (f_d, f_m, i_d) in enumerate(_inputs(400, 11)):
        t = k * 5e-4
        got = pair.step(t, f_d, f_m, i_d)
        ref = [lone[j].step(t, f_d[j:j + 1], f_m[j:j + 1], i_d[j:j + 1])[0] for j in range(2)]
        assert got == ref
        assert pair.norms() == [c.norms()[0] for c in lone]
    for j in range(2):
        np.testing.assert_array_equal(pair.W[j], lone[j].W[0])
        np.testing.assert_array_equal(pair.V[j], lone[j].V[0])
    assert np.any(pair.W != 0.0)


def test_norms_are_the_numpy_norms_and_runtime_changes_apply_to_every_net():
    comp = make_compensator("mnn", 2, MnnParams(), 3.0)
    for f_d, f_m, i_d in _inputs(200, 2):
        comp.step(0.0, f_d, f_m, i_d)
    for j, (w, v) in enumerate(comp.norms()):
        assert w == pytest.approx(float(np.linalg.norm(comp.W[j])), rel=1e-15)
        assert v == pytest.approx(float(np.linalg.norm(comp.V[j])), rel=1e-15)
    comp.set_params(MnnParams(w_bound_a=1e-5, v_bound=1e-4), 3.0)  # same shape: projected
    assert np.max(np.abs(comp.W)) <= 1e-5 and np.max(np.abs(comp.V)) <= 1e-4
    assert comp.norms()[1][0] == pytest.approx(float(np.linalg.norm(comp.W[1])), rel=1e-15)
    comp.set_params(MnnParams(hidden_units=5), 3.0)                 # new shape: restarted
    assert comp.W.shape == (2, 6) and comp.norms() == [(0.0, 0.0), (0.0, 0.0)]
    none = make_compensator("none", 2)
    assert none.step(0.0, [1.0, 2.0], [1.0, 2.0], [0.1, 0.2]) == [0.0, 0.0]
    assert none.norms() == [(0.0, 0.0), (0.0, 0.0)]
    with pytest.raises(ValueError, match="unknown current compensator"):
        make_compensator("lssvm-typo", 2)
