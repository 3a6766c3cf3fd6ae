"""Incremental (velocity-form) PID and the SISO I/O parameter group."""

import math

import numpy as np
import pytest

from hyst_controller_node.core.incremental_pid import (INCREMENTAL_PID_ZERO_STATE,
                                                       IncrementalPidGains,
                                                       incremental_pid_state,
                                                       incremental_pid_step)
from hyst_controller_node.core.siso import SisoIoParams, clamp_command
from hyst_common.params import ParameterError, build

T = 0.002


def positional_pid(errors, p, dt):
    """The positional PID the velocity form is the difference of."""
    out, s, e1 = [], 0.0, 0.0
    for e in errors:
        s += e
        out.append(p.kp * e + p.ki * dt * s + p.kd / dt * (e - e1))
        e1 = e
    return np.array(out)


def test_law_by_hand():
    p = IncrementalPidGains(kp=2.0, ki=50.0, kd=0.01)
    x = INCREMENTAL_PID_ZERO_STATE
    x, u0 = incremental_pid_step(x, 1.0, p, T)
    # du = 2*(1-0) + 50*0.002*1 + 0.01/0.002*(1 - 0 + 0) = 2 + 0.1 + 5
    assert u0 == pytest.approx(7.1, rel=1e-12)
    x, u1 = incremental_pid_step(x, 1.0, p, T)
    # du = 0 + 0.1 + 5*(1 - 2 + 0) = -4.9
    assert u1 == pytest.approx(2.2, rel=1e-12)
    x, u2 = incremental_pid_step(x, 0.5, p, T)
    # du = 2*(-0.5) + 0.05 + 5*(0.5 - 2 + 1) = -1 + 0.05 - 2.5
    assert u2 == pytest.approx(2.2 - 3.45, rel=1e-12)
    assert x == (u2, 0.5, 1.0)


def test_equals_positional_form_without_limits():
    rng = np.random.default_rng(3)
    errors = rng.normal(size=200) * 1e-6
    p = IncrementalPidGains(kp=3e5, ki=2e8, kd=40.0)
    x, out = INCREMENTAL_PID_ZERO_STATE, []
    for e in errors:
        x, u = incremental_pid_step(x, float(e), p, T)
        out.append(u)
    np.testing.assert_allclose(out, positional_pid(errors, p, T), rtol=1e-9, atol=1e-9)


def test_limits_and_no_windup():
    p = IncrementalPidGains(kp=0.0, ki=1000.0, kd=0.0)
    x = INCREMENTAL_PID_ZERO_STATE
    for _ in range(1000):  # a long positive error: a free integrator would reach 2000
        x, u = incremental_pid_step(x, 1.0, p, T, -1.0, 5.0)
    assert u == 5.0 and x[0] == 5.0
    # the first negative error moves the output off the limit at once
    x, u = incremental_pid_step(x, -1.0, p, T, -1.0, 5.0)
    assert u == pytest.approx(5.0 - 2.0, rel=1e-12)
    for _ in range(100):
        x, u = incremental_pid_step(x, -1.0, p, T, -1.0, 5.0)
    assert u == -1.0


def test_bumpless_start_and_integral_action_removes_a_constant_error():
    p = IncrementalPidGains(kp=0.5, ki=20.0, kd=0.0)
    x = incremental_pid_state(3.0)
    x, u = incremental_pid_step(x, 0.0, p, T)
    assert u == 3.0
    # closed loop with a static plant y = g u and a constant reference: e -> 0
    g, r, y = 0.8, 1.0, 0.0
    for _ in range(5000):
        x, u = incremental_pid_step(x, r - y, p, T)
        y = g * u
    assert abs(r - y) < 1e-9


def test_gains_are_ranged():
    with pytest.raises(ParameterError, match="kp"):
        IncrementalPidGains(kp=-1.0)
    with pytest.raises(ParameterError, match="ki"):
        IncrementalPidGains(ki=math.inf)


def test_siso_io_defaults_and_checks():
    io = SisoIoParams()
    assert (io.sensor_channel, io.command_channel) == ("displacement", "drive_voltage")
    assert (io.command_min, io.command_max) == (-20.0, 120.0)
    assert clamp_command(200.0, io) == 120.0 and clamp_command(-50.0, io) == -20.0
    assert clamp_command(3.5, io) == 3.5
    with pytest.raises(ParameterError, match="command_min"):
        SisoIoParams(command_min=10.0, command_max=10.0)
    with pytest.raises(ParameterError, match="sensor_channel"):
        SisoIoParams(sensor_channel="")
    with pytest.raises(ParameterError, match="command_max"):
        build(SisoIoParams, {"command_max": 2e4})
