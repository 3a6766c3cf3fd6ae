"""Jerk-limited setpoint generator: plan, limits, continuity, short moves."""

import math

import numpy as np
import pytest

from hyst_controller_node.core.setpoint import (SetpointParams, plan_setpoint,
                                                setpoint, setpoint_array)

CASES = {
    "paper": SetpointParams(),  # all limits reached
    "v_not_reached": SetpointParams(distance_m=100e-6),  # a_max reached, v_max not
    "neither_reached": SetpointParams(distance_m=20e-6),
    "a_not_reached": SetpointParams(v_max_m_s=2e-3, distance_m=300e-6),  # v_max < a^2/j
    "negative": SetpointParams(distance_m=-40e-6, x_start_m=10e-6, t_start_s=0.0),
}


def _grid(plan, n=20001):
    return np.linspace(plan.t_accel_start_s - 0.01, plan.t_decel_end_s + 0.01, n)


def test_paper_move_segments_by_hand():
    # T1 = a/j = 5 ms, T2 = v/a - T1 = 5 ms, accel phase 15 ms covering v*15ms/2 = 75 um,
    # so constant velocity covers 350 - 150 = 200 um in 20 ms: the move ends at 0.05 + 0.05 s.
    plan = plan_setpoint(SetpointParams())
    assert plan.jerk_time_s == pytest.approx(5e-3, rel=1e-12)
    assert plan.const_accel_time_s == pytest.approx(5e-3, rel=1e-9)
    assert plan.const_vel_time_s == pytest.approx(20e-3, rel=1e-9)
    assert (plan.v_peak_m_s, plan.a_peak_m_s2) == (10e-3, 1.0)
    bounds = (plan.t_accel_start_s, plan.t_accel_end_s, plan.t_decel_start_s, plan.t_decel_end_s)
    assert bounds == pytest.approx((0.05, 0.065, 0.085, 0.1), abs=1e-12)
    x, v, a, j = setpoint(0.075, plan)  # middle of the constant-velocity phase
    assert (v, a, j) == (10e-3, 0.0, 0.0)
    assert x == pytest.approx(175e-6, abs=1e-15)


@pytest.mark.parametrize("name", sorted(CASES))
def test_limits_hold_and_final_position_is_exact(name):
    p = CASES[name]
    plan = plan_setpoint(p)
    x, v, a, j = setpoint_array(_grid(plan), plan)
    assert np.max(np.abs(v)) <= p.v_max_m_s * (1 + 1e-12)
    assert np.max(np.abs(a)) <= p.a_max_m_s2 * (1 + 1e-12)
    assert np.max(np.abs(j)) <= p.j_max_m_s3
    assert x[0] == p.x_start_m and x[-1] == p.x_start_m + p.distance_m
    assert setpoint(plan.t_decel_end_s, plan) == (p.x_start_m + p.distance_m, 0.0, 0.0, 0.0)
    # the last segment lands on the target up to rounding, so x is continuous at the end
    x_end_left = setpoint(plan.t_decel_end_s - 1e-13, plan)[0]
    assert x_end_left == pytest.approx(p.x_start_m + p.distance_m, abs=1e-15)
    # monotone in the direction of the move
    assert np.all(np.sign(p.distance_m) * np.diff(x) >= -1e-18)


@pytest.mark.parametrize("name", sorted(CASES))
def test_x_v_a_continuous_and_consistent(name):
    p = CASES[name]
    plan = plan_setpoint(p)
    eps = 1e-12
    for tb in plan.times_s:
        left = setpoint(tb - eps, plan)
        right = setpoint(tb + eps, plan)
        # across 2 eps each quantity may change by at most (its slope limit) * 2 eps
        assert abs(left[0] - right[0]) <= 2.01 * eps * p.v_max_m_s + 1e-18
        assert abs(left[1] - right[1]) <= 2.01 * eps * p.a_max_m_s2 + 1e-18
        assert abs(left[2] - right[2]) <= 2.01 * eps * p.j_max_m_s3 + 1e-15
    t = _grid(plan, 200001)
    x, v, a, _ = setpoint_array(t, plan)
    dt = t[1] - t[0]
    # velocity and acceleration are the derivatives of position and velocity
    assert np.max(np.abs(np.gradient(x, dt) - v)) < 1e-3 * p.v_max_m_s
    assert np.max(np.abs(np.gradient(v, dt) - a)) < 5e-3 * p.a_max_m_s2


def test_short_moves_do_not_reach_the_limits():
    # 100 um: a_max reached, v = (-a^2/j + sqrt(a^4/j^2 + 4 a D)) / 2 = 7.808 mm/s
    plan = plan_setpoint(CASES["v_not_reached"])
    v_hand = 0.5 * (-1 / 200 + math.sqrt(1 / 200 ** 2 + 4 * 100e-6))
    assert plan.v_peak_m_s == pytest.approx(v_hand, rel=1e-12) and plan.v_peak_m_s < 10e-3
    assert plan.a_peak_m_s2 == 1.0 and plan.const_vel_time_s == 0.0
    assert plan.t_accel_end_s == plan.t_decel_start_s
    _, v, a, _ = setpoint_array(_grid(plan), plan)
    assert np.max(v) == pytest.approx(v_hand, rel=1e-6)
    # 20 um: neither limit, D = 2 v^(3/2)/sqrt(j)
    plan = plan_setpoint(CASES["neither_reached"])
    v_hand = (0.5 * 20e-6 * math.sqrt(200.0)) ** (2 / 3)
    assert plan.v_peak_m_s == pytest.approx(v_hand, rel=1e-12)
    assert plan.a_peak_m_s2 < 1.0 and plan.const_accel_time_s == 0.0
    _, v, a, _ = setpoint_array(_grid(plan), plan)
    assert np.max(v) == pytest.approx(v_hand, rel=1e-6)
    assert np.max(a) == pytest.approx(math.sqrt(v_hand * 200.0), rel=1e-3)


def test_scalar_and_vector_evaluation_agree_exactly():
    plan = plan_setpoint(CASES["negative"])
    t = _grid(plan, 997)
    vec = setpoint_array(t, plan)
    for k in range(t.size):
        assert setpoint(float(t[k]), plan) == tuple(float(c[k]) for c in vec)


def test_zero_distance_stays_put():
    plan = plan_setpoint(SetpointParams(distance_m=0.0, x_start_m=5e-6))
    x, v, a, j = setpoint_array(np.linspace(0, 1, 11), plan)
    assert np.all(x == 5e-6) and not v.any() and not a.any() and not j.any()
