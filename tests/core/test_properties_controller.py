"""Property-based tests (hypothesis) of the controller's cores.

Random but valid inputs and parameters never give NaN or unbounded outputs:
the PID law stays within its analytic bound, the setpoint generator keeps
its limits and ends where it should, the force split and the current law
keep their invariants, the adaptive MNN keeps its weights and its output in
their boxes, the open-loop signal stays in the command range.
"""

from __future__ import annotations

import math
import os
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from hyst_controller_node.core.allocation import split_force
from hyst_controller_node.core.current_compensation import current_for_force, voltage_for_current
from hyst_controller_node.core.mnn import MnnCompensator, MnnParams
from hyst_controller_node.core.latm_open_loop import (AmplifierModelParams, OpenLoopSine,
                                                 OpenLoopSineParams, stepped_sine)
from hyst_controller_node.core.pid import PID_ZERO_STATE, max_derivative_filter_hz, pid_step
from hyst_controller_node.core.setpoint import (MIN_DISTANCE_M, SetpointParams, plan_setpoint,
                                                setpoint_array)
from hyst_common.params import ParameterError, describe

#: Fixed examples in the test suite (reproducible); random ones when the reliability
#: report (hyst_reliability) sets HYST_HYPOTHESIS_RANDOM=1 for its repetitions.
DERANDOMIZE = os.environ.get("HYST_HYPOTHESIS_RANDOM") != "1"
FAST = settings(max_examples=60, deadline=None, derandomize=DERANDOMIZE)


@FAST
@given(kp=st.floats(0.0, 1e8), ki=st.floats(0.0, 1e9), kd=st.floats(0.0, 1e5),
       dt=st.floats(1e-5, 1e-2), f_frac=st.floats(1e-3, 1.0),
       e=st.lists(st.floats(-1e-3, 1e-3), min_size=1, max_size=50))
def test_pid_output_is_finite_and_within_its_bound(kp, ki, kd, dt, f_frac, e):
    gains = SimpleNamespace(kp=kp, ki=ki, kd=kd,
                            derivative_filter_hz=f_frac * max_derivative_filter_hz(dt))
    e_max = max(abs(v) for v in e)
    x = PID_ZERO_STATE
    for k, ek in enumerate(e, start=1):
        x, u = pid_step(x, ek, gains, dt)
        # |D| <= 2 kd e_max / dt (Tustin pole in [0, 1)), |I| <= ki dt k e_max
        bound = kp * e_max + ki * dt * k * e_max + 2 * kd * e_max / dt
        assert math.isfinite(u) and abs(u) <= bound * (1 + 1e-9) + 1e-300


def _range(name: str) -> st.SearchStrategy[float]:
    """Every value the parameter set accepts for ``name`` (its declared range)."""
    info = next(i for i in describe(SetpointParams) if i.name == name)
    return st.floats(info.low, info.high)


# the whole declared ranges; a move is none or at least MIN_DISTANCE_M long
_d = _range("distance_m")
distances = st.one_of(st.just(0.0), _d.filter(lambda d: abs(d) >= MIN_DISTANCE_M),
                      st.sampled_from([MIN_DISTANCE_M, -MIN_DISTANCE_M]))
setpoints = st.builds(SetpointParams, distance_m=distances, v_max_m_s=_range("v_max_m_s"),
                      a_max_m_s2=_range("a_max_m_s2"), j_max_m_s3=_range("j_max_m_s3"),
                      t_start_s=st.floats(0.0, 0.1), x_start_m=_range("x_start_m"))


@FAST
@given(p=setpoints)
def test_setpoint_keeps_its_limits_and_ends_at_the_target(p):
    plan = plan_setpoint(p)
    t_end = plan.t_decel_end_s
    assert math.isfinite(t_end)
    assume(t_end < 100.0)  # slow limits: long moves, too many samples to check here
    t = np.linspace(0.0, t_end + 0.01, 2001)
    x, v, a, j = setpoint_array(t, plan)
    assert all(np.all(np.isfinite(s)) for s in (x, v, a, j))
    tol = 1e-9
    assert np.all(np.abs(v) <= p.v_max_m_s * (1 + 1e-6) + tol)
    assert np.all(np.abs(a) <= p.a_max_m_s2 * (1 + 1e-6) + tol)
    assert np.all(np.abs(j) <= p.j_max_m_s3 * (1 + 1e-9))
    lo, hi = sorted((p.x_start_m, p.x_start_m + p.distance_m))
    assert np.all((x >= lo - 1e-12) & (x <= hi + 1e-12))
    assert abs(x[-1] - (p.x_start_m + p.distance_m)) <= 1e-12 + 1e-9 * abs(p.distance_m)


@pytest.mark.parametrize("d", [5e-324, -5e-324, 1e-300, 0.99e-12])
def test_setpoint_rejects_a_move_shorter_than_a_picometre(d):
    """Found by hypothesis: a 5e-324 m move divided by an underflowed peak acceleration."""
    with pytest.raises(ParameterError, match=r"'setpoint\.distance_m' .* use 0 \(no move\)"):
        SetpointParams(distance_m=d)


@pytest.mark.parametrize("v, a, j", [(1e-6, 1e-3, 0.1), (1.0, 100.0, 1e5), (1e-6, 100.0, 1e5),
                                     (1.0, 1e-3, 0.1)])
def test_the_shortest_move_plans_finitely_at_the_extreme_limits(v, a, j):
    for d in (MIN_DISTANCE_M, -MIN_DISTANCE_M):
        plan = plan_setpoint(SetpointParams(distance_m=d, v_max_m_s=v, a_max_m_s2=a,
                                            j_max_m_s3=j, t_start_s=0.0))
        assert 0.0 < plan.t_decel_end_s < math.inf and 0.0 < plan.v_peak_m_s <= v
        assert plan.x_end_m == d


@FAST
@given(f_d=st.floats(-1e4, 1e4), f_bias=st.floats(0.0, 1e3))
def test_force_split_is_non_negative_and_exact(f_d, f_bias):
    f1, f2 = split_force(f_d, f_bias)
    assert f1 >= 0.0 and f2 >= 0.0
    assert math.isclose(f1 - f2, f_d, rel_tol=1e-12, abs_tol=1e-9)


@FAST
@given(f=st.floats(-1e4, 1e4), gap=st.floats(1e-6, 1e-2), k_hat=st.floats(1e-8, 1e-3),
       g_hat=st.floats(1e-3, 10.0), u_max=st.floats(0.1, 100.0))
def test_current_law_inverts_the_force_law_and_saturates_the_voltage(f, gap, k_hat, g_hat,
                                                                    u_max):
    i = current_for_force(f, gap, k_hat)
    assert math.isfinite(i) and i >= 0.0
    assert math.isclose(k_hat * i * i / (gap * gap), max(f, 0.0), rel_tol=1e-9, abs_tol=1e-12)
    u = voltage_for_current(i, g_hat, u_max)
    assert math.isfinite(u) and abs(u) <= u_max


@settings(max_examples=30, deadline=None, derandomize=DERANDOMIZE)
@given(hidden=st.integers(1, 60), gamma_w=st.floats(0.0, 1.0), gamma_v=st.floats(0.0, 1e3),
       i_max=st.floats(0.1, 10.0),
       steps=st.lists(st.tuples(st.floats(0.0, 500.0), st.floats(-1e3, 1e3),
                                st.floats(0.0, 10.0)), min_size=1, max_size=60))
def test_mnn_output_and_weights_stay_in_their_boxes(hidden, gamma_w, gamma_v, i_max, steps):
    p = MnnParams(hidden_units=hidden, gamma_w=gamma_w, gamma_v=gamma_v)
    net = MnnCompensator(p, current_limit_a=i_max)
    for k, (f_d, f_m, i_d) in enumerate(steps):
        i_d = min(i_d, i_max)
        i_c, = net.step(k * 5e-4, (f_d,), (f_m,), (i_d,))
        assert math.isfinite(i_c)
        assert -i_d - 1e-12 <= i_c <= i_max - i_d + 1e-12
        assert np.all(np.abs(net.W) <= p.w_bound_a) and np.all(np.abs(net.V) <= p.v_bound)


@FAST
@given(f=st.floats(1e-3, 1e3), amplitudes=st.lists(st.floats(0.0, 0.5), min_size=1, max_size=5),
       periods=st.integers(1, 10), start=st.floats(0.0, 1.0), t=st.floats(-1.0, 1e3))
def test_open_loop_signal_stays_in_the_command_range(f, amplitudes, periods, start, t):
    p = OpenLoopSineParams(frequency_hz=f, amplitudes_a=tuple(amplitudes),
                           periods_per_amplitude=periods, start_s=start,
                           model=AmplifierModelParams())
    i_ref, amplitude = stepped_sine(t, p)
    assert math.isfinite(i_ref) and abs(i_ref) <= amplitude <= max(amplitudes)
    u, internals = OpenLoopSine(p).step(t, np.zeros(2))
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(internals))
    assert np.all(np.abs(u) <= p.model.voltage_limit_v)
