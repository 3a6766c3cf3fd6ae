"""Property-based tests (hypothesis) of the plant's physics cores.

Random but valid inputs and parameters never give NaN or unbounded outputs,
and the hysteresis operators keep their invariants: the Lambert-W operator
stays in its band, passes through its reversal points and moves with its
input; the play (backlash) operator stays in its band and wipes out its
history after a large enough move; the Jiles-Atherton model stays below
saturation and moves with its field.
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyst_plant_node.core.amplifier import AmplifierParams, amplifier_step
from hyst_plant_node.core.backlash import play, play_sequence
from hyst_plant_node.core.hysteresis.jiles_atherton import JaCoreParams, ja_sequence
from hyst_plant_node.core.hysteresis.lambert_w import (LambertWParams, R0, Y0,
                                                       lambert_w_initial_state, lambert_w_step)
from hyst_common.params import ParameterError, describe
from hyst_plant_node.core.sensors import (AccelerometerParams, CurrentSenseParams, EncoderParams,
                                          LoadCellParams, lowpass_factor, quantise)

#: Fixed examples in the test suite (reproducible); random ones when the reliability
#: report (hyst_reliability) sets HYST_HYPOTHESIS_RANDOM=1 for its repetitions.
DERANDOMIZE = os.environ.get("HYST_HYPOTHESIS_RANDOM") != "1"
FAST = settings(max_examples=60, deadline=None, derandomize=DERANDOMIZE)
currents = st.floats(-3.0, 3.0, allow_nan=False)
current_paths = st.lists(currents, min_size=1, max_size=40)
lambert_params = st.builds(LambertWParams, l1=st.floats(1e-4, 0.5), l2=st.floats(0.1, 1e4))


@FAST
@given(p=lambert_params, r=current_paths)
def test_lambert_w_stays_in_its_band_and_moves_with_its_input(p, r):
    x = lambert_w_initial_state(0.0)
    r_prev, y_prev = 0.0, 0.0
    for r_k in r:
        x, y = lambert_w_step(x, r_k, p)
        y = float(y)
        assert math.isfinite(y)
        slack = 1e-9 * (1.0 + abs(r_k))
        assert r_k - p.l1 - slack <= y <= r_k + p.l1 + slack
        dr, dy = r_k - r_prev, y - y_prev
        # 0 <= dy/dr <= 1: the output never moves against the input nor faster
        assert dy * dr >= -slack * abs(dr) and abs(dy) <= abs(dr) + slack
        r_prev, y_prev = r_k, y


@FAST
@given(p=lambert_params, r=current_paths)
def test_lambert_w_reversal_point_is_the_last_sample_before_a_turn(p, r):
    x = lambert_w_initial_state(0.0)
    seen = [(0.0, 0.0)]
    for r_k in r:
        x, y = lambert_w_step(x, r_k, p)
        seen.append((r_k, float(y)))
        # the stored reversal point is a sample the operator went through
        assert (float(x[R0]), float(x[Y0])) in seen


@FAST
@given(w=st.floats(0.0, 1.0), x=current_paths, y0=st.floats(-0.5, 0.5))
def test_play_operator_keeps_its_band_and_is_one_lipschitz(w, x, y0):
    y0 = float(np.clip(y0, -w / 2, w / 2))
    y = play_sequence(np.array(x), w, y0)
    assert np.all(np.isfinite(y))
    assert np.all(np.abs(y - np.array(x)) <= w / 2 + 1e-12)
    prev_x, prev_y = 0.0, y0
    for xk, yk in zip(x, y.tolist()):
        assert abs(yk - prev_y) <= abs(xk - prev_x) + 1e-12
        prev_x, prev_y = xk, yk


@FAST
@given(w=st.floats(0.0, 1.0), history=current_paths, top=st.floats(3.5, 5.0))
def test_play_operator_wipes_out_its_history_after_a_large_move(w, history, top):
    """After a rise past every earlier input by more than w, y = x - w/2 whatever came before."""
    y = 0.0
    for xk in history:
        y = play(y, xk, w / 2)
    y = play(y, top, w / 2)
    assert y == top - w / 2


@settings(max_examples=25, deadline=None, derandomize=DERANDOMIZE)
@given(i=st.lists(st.floats(-2.0, 2.0), min_size=1, max_size=12))
def test_ja_core_stays_below_saturation_and_moves_with_its_field(i):
    p = dataclasses.replace(JaCoreParams(), max_field_step=20.0)
    theta, h, m = ja_sequence(np.array(i), p)
    assert np.all(np.isfinite(theta)) and np.all(np.isfinite(m))
    assert np.all(np.abs(m) <= p.ms * (1 + 1e-9))
    dh = np.diff(np.concatenate([[0.0], h]))
    dtheta = np.diff(np.concatenate([[p.offset], theta]))
    assert np.all(dtheta * dh >= -1e-12 * (1 + np.abs(dh)))


amplifiers = st.builds(AmplifierParams, bandwidth_hz=st.floats(1.0, 1e6),
                       transconductance_a_per_v=st.floats(1e-3, 10.0),
                       current_limit_a=st.floats(1e-3, 100.0), ideal=st.booleans())


@FAST
@given(p=amplifiers, i0=st.floats(-100.0, 100.0), u=st.floats(-1e6, 1e6),
       dt=st.floats(1e-7, 1.0))
def test_amplifier_current_is_finite_clamped_and_approaches_its_target(p, i0, u, dt):
    i0 = float(np.clip(i0, -p.current_limit_a, p.current_limit_a))
    i1 = float(amplifier_step(i0, u, p, dt))
    assert math.isfinite(i1) and abs(i1) <= p.current_limit_a
    u_in = float(np.clip(u, -p.voltage_limit_v, p.voltage_limit_v))
    target = float(np.clip(p.transconductance_a_per_v * u_in,
                           -p.current_limit_a, p.current_limit_a))
    assert abs(i1 - target) <= abs(i0 - target) + 1e-12


#: Every sensor resolution parameter: (set, field).
RESOLUTIONS = [(EncoderParams, "resolution_m"), (AccelerometerParams, "resolution_m_s2"),
               (CurrentSenseParams, "resolution_a"), (LoadCellParams, "resolution_n")]
SMALLEST_STEP = min(next(i.low for i in describe(cls) if i.name == name)
                    for cls, name in RESOLUTIONS)
LARGEST_STEP = max(next(i.high for i in describe(cls) if i.name == name)
                   for cls, name in RESOLUTIONS)


@pytest.mark.parametrize("cls, name", RESOLUTIONS)
def test_a_subnormal_sensor_resolution_is_rejected_naming_it(cls, name):
    """Found by hypothesis: a 5e-324 step made quantise() overflow to inf."""
    with pytest.raises(ParameterError, match=name):
        cls(**{name: 5e-324})
    assert next(i.low for i in describe(cls) if i.name == name) >= 1e-12


# every resolution the parameter sets accept (and 0, the quantiser's "none")
@FAST
@given(v=st.floats(-1e3, 1e3),
       res=st.one_of(st.just(0.0), st.floats(SMALLEST_STEP, LARGEST_STEP)),
       f=st.floats(1.0, 1e6),
       h=st.floats(1e-7, 1.0))
def test_quantiser_error_is_half_a_step_and_lowpass_factor_is_a_fraction(v, res, f, h):
    q = float(quantise(v, res))
    assert math.isfinite(q) and abs(q - v) <= res / 2 + 1e-12 * (1 + abs(v))
    beta = lowpass_factor(f, h)
    assert 0.0 < beta <= 1.0


@settings(max_examples=20, deadline=None, derandomize=DERANDOMIZE)
@given(model=st.sampled_from(["reluctance", "latm"]),
       configuration=st.sampled_from(["stage", "fixed_target"]),
       u=st.lists(st.floats(-10.0, 10.0), min_size=1, max_size=30), seed=st.integers(0, 2**31 - 1))
def test_every_plant_model_stays_finite_under_any_valid_command(model, configuration, u, seed):
    from hyst_plant_node.core.registry import PLANT_MODELS
    entry = PLANT_MODELS[model]
    extra = {"configuration": configuration} if model == "reluctance" else {}
    sim = entry.simulator(entry.params(duration_s=0.05, seed=seed, **extra))
    n = len(sim.command_channels)
    for v in u:
        sim.advance(np.full(n, v))
        assert np.all(np.isfinite(sim.measure())) and np.all(np.isfinite(sim.truth()))
    assert not sim.safe_state and sim.bad_commands == 0
