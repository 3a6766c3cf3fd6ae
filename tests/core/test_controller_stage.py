"""Stage position controller: closed loop on a minimal test plant, API, params.

The plant here is the test's own minimal model (not hyst_plant_node): a 10 kg
mass between two attracting actuators ``F = k y^2/gap^2`` (negative stiffness
included), amplifiers with transconductance and a first-order lag, the
command applied one sample late and held, a 1 nm encoder and an accelerometer.
``y = max(i - offset, 0)`` optionally models a crude current offset, a
hysteresis-sized force disturbance the controller does not know about.
"""

import math

import numpy as np
import pytest

from hyst_common.params import ParameterError, build, describe
from hyst_common.topics import (ACCELEROMETER, AMP1_VOLTAGE, AMP2_VOLTAGE,
                                    ENCODER_POSITION)
from hyst_controller_node.core.stage_controller import (StageController,
                                                        StageControllerParams)


def run_closed_loop(params, t_end=0.3, k=7.73e-6, mass=10.0, g=0.3, bandwidth_hz=5e3,
                    offset_a=0.0, substeps=20, seed=0):
    """Closed-loop run; returns times, true positions, internals."""
    ctl = StageController(params)
    dt = params.sample_time_s
    h = dt / substeps
    alpha = 1.0 - math.exp(-2.0 * math.pi * bandwidth_hz * h)
    rng = np.random.default_rng(seed)
    x = v = acc = i1 = i2 = 0.0
    u_held = (0.0, 0.0)
    n = int(round(t_end / dt))
    times, xs, internals = np.empty(n), np.empty(n), []
    for step in range(n):
        t = step * dt
        y = np.array([round(x / 1e-9) * 1e-9, acc + 1e-3 * rng.standard_normal()])
        u, inner = ctl.step(t, y)
        times[step], xs[step] = t, x
        internals.append(inner)
        for _ in range(substeps):
            i1 += (g * u_held[0] - i1) * alpha
            i2 += (g * u_held[1] - i2) * alpha
            y1, y2 = max(i1 - offset_a, 0.0), max(i2 - offset_a, 0.0)
            f1 = k * y1 * y1 / (400e-6 - x) ** 2
            f2 = k * y2 * y2 / (50e-6 + x) ** 2
            acc = (f1 - f2) / mass
            v += acc * h
            x += v * h
        u_held = (float(u[0]), float(u[1]))
    return times, xs, np.array(internals)


def _error(params, **plant):
    t, x, internals = run_closed_loop(params, **plant)
    ref = internals[:, StageController.internal_channels.index("ref_position")]
    return t, ref - x, internals


def test_channels():
    ctl = StageController(StageControllerParams())
    assert ctl.sensor_channels == (ENCODER_POSITION, ACCELEROMETER)
    assert ctl.command_channels == (AMP1_VOLTAGE, AMP2_VOLTAGE)
    u, internals = ctl.step(0.0, np.array([0.0, 0.0]))
    assert len(u) == 2 and len(internals) == len(ctl.internal_channels)
    assert len(set(ctl.internal_channels)) == len(ctl.internal_channels)
    for name in ("ref_position", "ref_velocity", "ref_acceleration", "position_error",
                 "force_demand", "force1_demand", "force2_demand", "gap1", "gap2",
                 "current1_demand", "current2_demand", "current1_compensation",
                 "current2_compensation", "voltage1", "voltage2"):
        assert name in ctl.internal_channels


def test_at_rest_both_actuators_carry_the_bias():
    ctl = StageController(StageControllerParams())
    u, internals = ctl.step(0.0, np.array([0.0, 0.0]))
    named = dict(zip(ctl.internal_channels, internals))
    assert named["force1_demand"] == named["force2_demand"] == 15.0
    # i = gap sqrt(F0/k), u = i/0.3
    assert u[0] == pytest.approx(400e-6 * math.sqrt(15 / 7.73e-6) / 0.3, rel=1e-12)
    assert u[1] == pytest.approx(50e-6 * math.sqrt(15 / 7.73e-6) / 0.3, rel=1e-12)


def test_tracks_the_move_on_the_nominal_plant():
    params = StageControllerParams()
    t, e, internals = _error(params)
    plan = StageController(params).plan
    assert np.max(np.abs(e)) < 0.3e-6  # << the 350 um move
    assert np.max(np.abs(e[t > plan.t_decel_end_s + 0.02])) < 50e-9
    assert np.max(np.abs(e[-20:])) < 2e-9  # settled to the encoder resolution
    u = internals[:, [StageController.internal_channels.index(c) for c in ("voltage1", "voltage2")]]
    assert np.max(np.abs(u)) < 10.0  # never saturated


def test_tracks_and_settles_with_model_errors_and_a_force_disturbance():
    # k 10 % high, mass 5 % high, amplifier 10 % low and a 10 mA current offset:
    # the loop must stay stable, keep the error small and settle below 1 um
    params = StageControllerParams()
    t, e, _ = _error(params, k=1.1 * 7.73e-6, mass=10.5, g=0.27, offset_a=0.01, t_end=0.35)
    plan = StageController(params).plan
    assert np.max(np.abs(e)) < 15e-6
    late = e[t > plan.t_decel_end_s + 0.15]
    assert np.max(np.abs(late)) < 1e-6
    # still converging at the end, not oscillating
    assert np.max(np.abs(e[-40:])) <= np.max(np.abs(e[-200:-160]))


def test_position_loop_without_feedforward_is_still_stable():
    params = build(StageControllerParams, {"feedforward.gain": 0.0, "feedforward.lead_s": 0.0})
    t, e, _ = _error(params)
    assert np.max(np.abs(e)) < 30e-6
    assert np.max(np.abs(e[t > 0.25])) < 1e-6


def test_deterministic_and_reset():
    params = StageControllerParams()
    rng = np.random.default_rng(5)
    ys = np.column_stack([rng.uniform(0, 350e-6, 300), rng.normal(0, 1, 300)])
    times = np.arange(300) * params.sample_time_s + 0.04
    a, b = StageController(params), StageController(params)
    out_a = [a.step(float(t), y) for t, y in zip(times, ys)]
    out_b = [b.step(float(t), y) for t, y in zip(times, ys)]
    a.reset()
    out_c = [a.step(float(t), y) for t, y in zip(times, ys)]
    for (ua, ia), (ub, ib), (uc, ic) in zip(out_a, out_b, out_c):
        assert np.array_equal(ua, ub) and np.array_equal(ia, ib)
        assert np.array_equal(ua, uc) and np.array_equal(ia, ic)


def test_step_returns_floats_that_later_steps_leave_alone():
    ctl = StageController(StageControllerParams())
    y = np.array([1e-6, 0.0])
    u1, i1 = ctl.step(0.0, y)
    kept = (tuple(u1), tuple(i1))
    ctl.step(0.0005, y)
    assert (tuple(u1), tuple(i1)) == kept
    assert all(type(v) is float for v in (*u1, *i1))


def test_voltages_saturate():
    ctl = StageController(StageControllerParams())
    u, _ = ctl.step(0.0, np.array([-40e-6, 0.0]))  # 40 um error: a huge force demand
    assert u[0] == 10.0 and u[1] == 0.0


def test_every_parameter_has_a_range_and_a_doc():
    for info in describe(StageControllerParams):
        assert info.doc
        assert info.choices or (info.low is not None and info.high is not None), info.name


@pytest.mark.parametrize("name, value, text", [
    ("pid.kp", -1.0, r"'pid\.kp' = -1\.0 is outside its range \[0, 1e\+08\] N/m"),
    ("model.mass_kg", 0.0, r"'model\.mass_kg'.*\[0\.001, 1000\] kg"),
    ("setpoint.j_max_m_s3", 1e9, r"'setpoint\.j_max_m_s3'.*m/s\^3"),
    ("compensation", "lssvm", r"'compensation' = 'lssvm' is not one of \{none, mnn\}"),
    ("pid.derivative_filter_hz", 700.0, r"'pid\.derivative_filter_hz' = 700\.0 must be <= "),
    ("setpoint.distance_m", 500e-6, r"'setpoint\.distance_m' = 0\.0005 ends the move"),
    ("setpoint.x_start_m", -60e-6, r"'setpoint\.x_start_m' = -6e-05 must lie inside"),
])
def test_parameter_errors_name_the_dotted_parameter(name, value, text):
    with pytest.raises(ParameterError, match=text):
        build(StageControllerParams, {name: value})
