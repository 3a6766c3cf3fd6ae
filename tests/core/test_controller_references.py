"""Reference signals of the SISO loops (hyst_controller_node.core.references) and the
open-loop signal driver on configurable channels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_controller_node.core.open_loop_signal import OpenLoopSignal, OpenLoopSignalParams
from hyst_controller_node.core.references import (REFERENCE_KINDS, ReferenceParams,
                                                  count_reversals, reference,
                                                  reference_duration_s, reference_sequence)
from hyst_common.params import ParameterError, build

T = np.arange(0.0, 8.0, 1e-3)


@pytest.mark.parametrize("kind", [k for k in REFERENCE_KINDS if k not in ("steps", "constant")])
def test_derivatives_are_those_of_the_value(kind):
    p = ReferenceParams(kind=kind, start_s=0.5)
    r = np.array([reference(t, p) for t in T])
    d1 = np.gradient(r[:, 0], T)
    d2 = np.gradient(r[:, 1], T)
    jump = np.abs(np.diff(r[:, 1])) > 1e-3 * np.max(np.abs(r[:, 1]) )  # segment ends
    ok = np.ones(len(T), bool)
    for k in np.nonzero(jump)[0]:
        ok[max(k - 3, 0):k + 4] = False
    ok[:10] = ok[-10:] = False
    scale1 = np.max(np.abs(r[:, 1])) 
    scale2 = np.max(np.abs(r[:, 2])) 
    assert np.max(np.abs(d1 - r[:, 1])[ok]) < 1e-3 * scale1
    assert np.max(np.abs(d2 - r[:, 2])[ok]) < 1e-2 * scale2


def test_values_of_each_kind():
    assert reference(3.0, ReferenceParams(kind="constant", offset=2.0))[0] == 2.0
    p = ReferenceParams(kind="sine", offset=1.0, amplitude=0.5, frequency_hz=2.0)
    assert reference(0.125, p)[0] == pytest.approx(1.5)
    paper = ReferenceParams(kind="sin_minus_cos", offset=0.0, amplitude=0.1 * math.pi,
                            frequency_hz=1 / (2 * math.pi))
    for t in (0.0, 1.3, 7.9):
        assert reference(t, paper)[0] == pytest.approx(0.1 * math.pi * (math.sin(2 * t)
                                                                         - math.cos(t)))
    steps = ReferenceParams(kind="steps", offset=1.0, levels=(0.1, -0.2), hold_s=1.0)
    assert [reference(t, steps)[0] for t in (0.5, 1.5, 9.0)] == pytest.approx([1.1, 0.8, 0.8])
    assert reference_duration_s(steps) == 2.0
    stepped = ReferenceParams(kind="stepped_sine", amplitudes=(1.0, 2.0), frequency_hz=1.0,
                              periods_per_amplitude=1, offset=0.0)
    assert reference(1.25, stepped)[0] == pytest.approx(2.0)
    assert reference(2.25, stepped)[0] == 0.0 and reference_duration_s(stepped) == 2.0
    assert reference_duration_s(p) is None
    # before the start the value is the value at the start
    delayed = ReferenceParams(kind="sine", offset=1.0, start_s=1.0)
    assert reference(0.3, delayed) == (1.0, 0.0, -0.0)


def test_reversal_profile_is_bounded_and_rich():
    p = ReferenceParams(kind="reversals", offset=0.0, amplitude=1.0, frequency_hz=0.5)
    r = reference_sequence(T, p)
    assert np.max(np.abs(r)) <= 1.0
    sine = reference_sequence(T, ReferenceParams(kind="sine", offset=0.0, amplitude=1.0,
                                                 frequency_hz=0.5))
    assert count_reversals(sine) == 8
    assert count_reversals(r) > 3 * count_reversals(sine)


def test_parameter_checks():
    with pytest.raises(ParameterError, match="reference.kind"):
        build(ReferenceParams, {"reference.kind": "ramp"}, prefix="reference")
    with pytest.raises(ParameterError, match="levels"):
        ReferenceParams(kind="steps", levels=())


def test_open_loop_signal_on_configured_channels():
    p = build(OpenLoopSignalParams, {"io.sensor_channel": "encoder_angle",
                                     "io.command_channel": "amp_voltage",
                                     "io.command_min": -10.0, "io.command_max": 10.0,
                                     "offset_v": 0.0, "amplitude_v": 20.0})
    d = OpenLoopSignal(p)
    assert d.sensor_channels == ("encoder_angle",) and d.command_channels == ("amp_voltage",)
    u, w = d.step(0.25, np.zeros(1))
    assert u[0] == 10.0 and w[0] == pytest.approx(20.0)  # limited to the command range
    with pytest.raises(ParameterError, match="levels"):
        OpenLoopSignalParams(kind="steps", levels_v=())
