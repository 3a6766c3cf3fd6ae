"""Position-loop design check: the documented margins hold for the default gains.

The numbers are the ones in the docstring of
``hyst_controller_node.core.stage_controller``; if the gains change, this test
and that docstring change together.
"""

import cmath
import dataclasses

import numpy as np
import pytest

from hyst_controller_node.core import loop_design as ld
from hyst_controller_node.core.pid import PID_ZERO_STATE, pid_step
from hyst_controller_node.core.stage_controller import (PositionPidParams,
                                                        StageControllerParams)

P = StageControllerParams()


def test_negative_stiffness_at_the_start_by_hand():
    # 2*15/400e-6 + 2*15/50e-6 = 75000 + 600000 N/m
    assert ld.start_stiffness(P) == pytest.approx(6.75e5, rel=1e-12)
    # mid stroke (both gaps 225 um) it is 2.67e5 N/m
    assert ld.negative_stiffness(15, 15, 225e-6, 225e-6) == pytest.approx(2.6667e5, rel=1e-4)


def test_margins_at_the_pid_output():
    m = ld.loop_margins(P, "pid")
    assert 72.0 <= m.crossover_hz <= 78.0
    assert m.phase_margin_deg >= 44.0
    assert m.gain_margin_upper >= 3.0
    assert m.gain_margin_lower <= 0.2


def test_margins_at_the_actuator_input():
    m = ld.loop_margins(P, "actuator")
    assert 60.0 <= m.crossover_hz <= 66.0
    assert m.phase_margin_deg >= 36.0
    assert m.gain_margin_upper >= 2.8
    assert m.gain_margin_lower <= 0.65


@pytest.mark.parametrize("stiffness", [2.67e5, 4.0e5, 6.75e5])
def test_closed_loop_stable_over_the_stroke(stiffness):
    assert ld.closed_loop_spectral_radius(P, stiffness=stiffness) < 0.99


def test_the_model_contains_the_negative_stiffness():
    # without the measured-gap current compensation kp = 4.5e5 < k_n = 6.75e5
    # cannot hold the stage at the start of the stroke
    assert ld.closed_loop_spectral_radius(P, gap_compensation=False) > 1.0
    # and a stiff enough PID would (kp well above k_n), as the static argument says
    stiff = dataclasses.replace(P, pid=PositionPidParams(kp=2.0e6, ki=1e7, kd=8e3,
                                                         derivative_filter_hz=600.0))
    assert ld.closed_loop_spectral_radius(stiff, gap_compensation=False) < 1.0


def test_extra_amplifier_lag_costs_its_phase():
    # a 300 Hz amplifier instead of 5 kHz lags by atan(fc/300) - atan(fc/5000),
    # about 11 deg at the 61-63 Hz crossover
    nominal = ld.loop_margins(P, "actuator")
    slow = ld.loop_margins(P, "actuator", amplifier_bandwidth_hz=300.0)
    assert nominal.phase_margin_deg - slow.phase_margin_deg == pytest.approx(11.0, abs=1.0)


def test_margin_transfer_function_is_the_implemented_law():
    # drive pid_step with a growing complex exponential z0^k: after the
    # transients u[k]/e[k] is C(z0), the transfer function the margins use
    dt = P.sample_time_s
    z0 = 1.3 * cmath.exp(0.4j)
    x = PID_ZERO_STATE
    e = 1.0 + 0j
    for _ in range(120):
        x, u = pid_step(x, e, P.pid, dt)
        ratio = u / e
        e *= z0
    c = ld._pid_tf(np.array([z0]), P.pid, dt)[0]
    assert ratio == pytest.approx(c, rel=1e-9)
