"""Fixed-target force controller: reference profile, command law, validation."""

import math

import numpy as np
import pytest

from hyst_common.params import ParameterError, build, describe
from hyst_common.topics import AMP1_VOLTAGE, LOAD_CELL_FORCE
from hyst_controller_node.core.force_controller import (ForceController,
                                                        ForceControllerParams,
                                                        ReferenceProfileParams,
                                                        reference_force)

K = 7.73e-6
GAP = 400e-6


def _reversals(forces):
    d = np.sign(np.diff(forces))
    d = d[d != 0]
    return int(np.count_nonzero(d[1:] != d[:-1]))


def test_default_reference_profile():
    ref = ForceControllerParams().reference
    t = np.linspace(-1.0, 17.0, 18001)
    f = np.array([reference_force(float(s), ref.times_s, ref.forces_n) for s in t])
    assert f[0] == 0.0 and f[-1] == 0.0 and np.max(f) == 200.0 and np.min(f) == 0.0
    assert ref.times_s[-1] == 16.0
    assert _reversals(f) >= 8  # first- and higher-order reversal curves
    # the breakpoints are hit exactly and the ramps in between are linear
    for tk, fk in zip(ref.times_s, ref.forces_n):
        assert reference_force(tk, ref.times_s, ref.forces_n) == fk
    assert reference_force(5.0, ref.times_s, ref.forces_n) == pytest.approx(150.0)


def test_command_inverts_the_force_law():
    ctl = ForceController(ForceControllerParams())
    assert ctl.sensor_channels == (LOAD_CELL_FORCE,) and ctl.command_channels == (AMP1_VOLTAGE,)
    for t in np.linspace(0.0, 16.0, 33):
        u, internals = ctl.step(float(t), np.array([12.5]))
        named = dict(zip(ctl.internal_channels, internals))
        i = 0.3 * u[0]
        assert K * i * i / GAP ** 2 == pytest.approx(named["ref_force"], rel=1e-12, abs=1e-12)
        assert named["measured_force"] == 12.5
        assert named["force_error"] == named["ref_force"] - 12.5
        assert named["current_compensation"] == 0.0 and named["voltage"] == u[0]


def test_force_tracking_on_an_ideal_actuator():
    # no hysteresis: only the one-sample delay and the 5 kHz lag separate F from F_ref
    params = ForceControllerParams()
    ctl = ForceController(params)
    dt = params.sample_time_s
    alpha = 1.0 - math.exp(-2 * math.pi * 5e3 * dt / 10)
    i, u_held, f, worst = 0.0, 0.0, 0.0, 0.0
    for k in range(int(16.5 / dt)):
        u, internals = ctl.step(k * dt, np.array([f]))
        worst = max(worst, abs(internals[2]))
        for _ in range(10):
            i += (0.3 * u_held - i) * alpha
        f = K * i * i / GAP ** 2
        u_held = float(u[0])
    # the load cell at t_k reads the force of the command computed at t_{k-2}
    # (one sample of delay, then held one sample): on the steepest ramp,
    # 50 N/s, two samples are 0.05 N
    assert worst == pytest.approx(0.05, rel=0.01)


def test_voltage_saturates():
    params = build(ForceControllerParams, {"limits.voltage_v": 2.0})
    u, _ = ForceController(params).step(4.0, np.array([0.0]))  # 200 N needs 6.8 V
    assert u[0] == 2.0


def test_deterministic_and_reset():
    ctl = ForceController(ForceControllerParams())
    ys = np.random.default_rng(3).uniform(0, 200, 100)
    a = [ctl.step(0.1 * k, np.array([y])) for k, y in enumerate(ys)]
    ctl.reset()
    b = [ctl.step(0.1 * k, np.array([y])) for k, y in enumerate(ys)]
    for (ua, ia), (ub, ib) in zip(a, b):
        assert np.array_equal(ua, ub) and np.array_equal(ia, ib)


def test_every_parameter_has_a_range_and_a_doc():
    for info in describe(ForceControllerParams):
        assert info.doc
        assert info.choices or (info.low is not None and info.high is not None), info.name


def test_lists_become_tuples_of_float():
    ref = ReferenceProfileParams(times_s=[0, 1, 2], forces_n=[0, 10, 5])
    assert ref.times_s == (0.0, 1.0, 2.0) and isinstance(ref.forces_n, tuple)
    params = build(ForceControllerParams, {"reference.times_s": [0, 2],
                                           "reference.forces_n": [10, 20]})
    assert params.reference.forces_n == (10.0, 20.0)


@pytest.mark.parametrize("values, text", [
    ({"reference.times_s": [0.0, 1.0, 2.0], "reference.forces_n": [0.0, 5.0]},
     r"'reference\.forces_n' has 2 values but 'reference\.times_s' has 3"),
    ({"reference.times_s": [0.0], "reference.forces_n": [0.0]},
     r"'reference\.times_s' needs at least 2 breakpoints"),
    ({"reference.times_s": [0.0, 2.0, 2.0], "reference.forces_n": [0.0, 5.0, 6.0]},
     r"'reference\.times_s' must strictly increase; element 2"),
    ({"reference.times_s": [0.0, 1.0], "reference.forces_n": [0.0, 300.0]},
     r"'reference\.forces_n' = 300\.0 is outside its range \[0, 250\] N"),
    ({"reference.times_s": [0.0, 1.0], "reference.forces_n": [-1.0, 3.0]},
     r"'reference\.forces_n' = -1\.0 is outside its range"),
    ({"model.gap_m": 0.0}, r"'model\.gap_m' = 0\.0 is outside its range \[1e-06, 0\.002\] m"),
    ({"compensation": "lssvm"}, r"'compensation' = 'lssvm' is not one of \{none, mnn\}"),
])
def test_parameter_errors_name_the_dotted_parameter(values, text):
    with pytest.raises(ParameterError, match=text):
        build(ForceControllerParams, values)
