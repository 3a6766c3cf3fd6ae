"""PID law, force split, nonlinear current compensator and amplifier command."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from hyst_controller_node.core.allocation import split_force
from hyst_controller_node.core.current_compensation import (NoCompensation, current_for_force,
                                               make_compensator, voltage_for_current)
from hyst_controller_node.core.pid import PID_ZERO_STATE, max_derivative_filter_hz, pid_step


@dataclass(frozen=True)
class Gains:
    kp: float
    ki: float
    kd: float
    derivative_filter_hz: float


# 2 tau = 1/(pi f_d) = 0.03 s, dt = 0.01 s: (2 tau - dt)/(2 tau + dt) = 1/2, 2 kd/(2 tau + dt) = 25
GAINS = Gains(kp=2.0, ki=10.0, kd=0.5, derivative_filter_hz=1.0 / (0.03 * math.pi))
DT = 0.01


def test_pid_unit_step_first_samples_by_hand():
    x = PID_ZERO_STATE
    outputs = []
    for _ in range(4):
        x, u = pid_step(x, 1.0, GAINS, DT)
        outputs.append(u)
    # u = kp + ki dt (k+1) + 25 * (1/2)^k
    assert outputs == pytest.approx([27.1, 14.7, 8.55, 5.525], rel=1e-12)
    assert x == pytest.approx((0.4, 3.125, 1.0), rel=1e-12)


def test_pid_terms_separately():
    x, u = pid_step(PID_ZERO_STATE, -3.0, Gains(1.5, 0.0, 0.0, 100.0), DT)
    assert u == -4.5 and x == (0.0, 0.0, -3.0)
    x, u = pid_step(x, -3.0, Gains(0.0, 0.0, 1.0, 100.0), DT)
    assert u == 0.0  # no change in the error: no derivative
    x = PID_ZERO_STATE
    for _ in range(100):
        x, u = pid_step(x, 2.0, Gains(0.0, 5.0, 0.0, 100.0), DT)
    assert u == pytest.approx(2.0 * 5.0 * DT * 100, rel=1e-12)


def test_tustin_filter_pole_limit():
    dt = 0.5e-3
    f = max_derivative_filter_hz(dt)
    assert f == pytest.approx(636.62, rel=1e-4)
    # at the limit 2 tau = dt: the derivative term has no memory
    x, _ = pid_step(PID_ZERO_STATE, 1.0, Gains(0.0, 0.0, 1.0, f), dt)
    x, u = pid_step(x, 1.0, Gains(0.0, 0.0, 1.0, f), dt)
    assert u == pytest.approx(0.0, abs=1e-9)


def test_split_force_invariants_on_random_demands():
    rng = np.random.default_rng(1)
    f0 = 15.0
    demands = np.concatenate([rng.uniform(-120, 120, 2000), [0.0, 30.0, -30.0, 29.999, -30.001]])
    for f_d in demands:
        f1, f2 = split_force(float(f_d), f0)
        assert f1 >= 0.0 and f2 >= 0.0
        assert f1 - f2 == pytest.approx(f_d, abs=1e-12)
        if abs(f_d) <= 2 * f0:
            assert (f1, f2) == pytest.approx((f0 + f_d / 2, f0 - f_d / 2), abs=1e-12)
        else:
            assert min(f1, f2) == 0.0


def test_split_force_continuous_at_the_switch():
    a = split_force(30.0 - 1e-9, 15.0)
    b = split_force(30.0 + 1e-9, 15.0)
    assert a == pytest.approx(b, abs=1e-8)
    assert split_force(-40.0, 15.0) == (0.0, 40.0)
    assert split_force(0.0, 0.0) == (0.0, 0.0)


def test_current_compensator_inverts_the_force_law():
    k = 7.73e-6
    rng = np.random.default_rng(2)
    for f, gap in zip(rng.uniform(0.0, 250.0, 500), rng.uniform(10e-6, 450e-6, 500)):
        i = current_for_force(float(f), float(gap), k)
        assert k * i * i / gap ** 2 == pytest.approx(f, rel=1e-12, abs=1e-12)
    # the paper's numbers: 200 N at 0.4 mm needs 0.4e-3*sqrt(200/7.73e-6) = 2.0346 A
    assert current_for_force(200.0, 400e-6, k) == pytest.approx(2.0346, rel=1e-4)
    assert current_for_force(-5.0, 400e-6, k) == 0.0
    assert current_for_force(0.0, 400e-6, k) == 0.0


def test_voltage_saturates():
    assert voltage_for_current(0.6, 0.3, 10.0) == pytest.approx(2.0)
    assert voltage_for_current(-0.6, 0.3, 10.0) == pytest.approx(-2.0)
    assert voltage_for_current(3.3, 0.3, 10.0) == 10.0
    assert voltage_for_current(-4.0, 0.3, 10.0) == -10.0
    assert voltage_for_current(1.0, 0.3, 2.5) == 2.5


def test_no_compensation_and_factory():
    c = make_compensator("none")  # one actuator
    assert isinstance(c, NoCompensation)
    assert c.step(0.1, (15.0,), (14.0,), (0.5,)) == [0.0]
    c.reset()
    with pytest.raises(ValueError, match="mnn"):
        make_compensator("lssvm")
