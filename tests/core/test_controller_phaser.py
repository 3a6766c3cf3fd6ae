"""Constant and variable phaser: design, phase lead versus amplitude, model file, loop driver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_controller_node.core.model_files import ModelFileError
from hyst_controller_node.core.phaser import (PhaserFilter, design_phaser, lead_response,
                                              load_phaser_model, make_phaser_model,
                                              save_phaser_model)
from hyst_controller_node.core.phaser_loop import PhaserLoop, PhaserLoopParams
from hyst_common.params import build

BAND = (2 * math.pi * 0.1, 2 * math.pi * 20.0)
AMPS = np.array([5.0, 15.0, 30.0, 45.0, 60.0, 70.0])
ANGLES = np.radians([0.5, 3.3, 5.8, 6.9, 7.2, 7.1])


def _model():
    return make_phaser_model(AMPS, ANGLES, BAND, math.radians(6.9), plant_gain_m_per_v=0.2e-6,
                             u_centre_v=50.0, y_centre_m=17e-6)


def _harmonic_phase_deg(y, u, t, f):
    c = np.exp(-2j * math.pi * f * t)
    return math.degrees(np.angle(np.sum(y * c) / np.sum(u * c)))


@pytest.mark.parametrize("deg", [2.0, 7.0, 15.0])
def test_designed_phase_is_flat_over_the_band(deg):
    num, den, k = design_phaser(math.radians(deg), BAND, 4)
    w = np.geomspace(*BAND, 60)
    resp = lead_response(num, den, k, w)
    assert np.max(np.abs(np.degrees(np.angle(resp)) - deg)) < 0.1 * deg + 0.2
    centre = np.array([math.sqrt(BAND[0] * BAND[1])])
    assert abs(abs(lead_response(num, den, k, centre)[0]) - 1.0) < 1e-12
    assert np.all(np.roots(np.r_[1.0, den]).real < 0)


def test_variable_phase_lead_follows_the_amplitude():
    """Sines of each design amplitude: the variable phaser leads by that amplitude's angle,
    the constant one by its single angle whatever the amplitude."""
    m = _model()
    dt, f = 2e-3, 1.0
    t = np.arange(4000) * dt
    last = slice(3500, 4000)
    leads_var, leads_const = [], []
    for a, ang in zip(AMPS, np.degrees(ANGLES)):
        u = a * np.sin(2 * math.pi * f * t)
        for variable, out in ((True, leads_var), (False, leads_const)):
            flt = PhaserFilter(m, variable, dt, 0.0, "reversal")
            y = np.array([flt.step(x)[0] for x in u])
            out.append(_harmonic_phase_deg(y[last], u[last], t[last], f))
    fitted = np.degrees([np.angle(lead_response(m.numerator, *m.variable_coefficients(a),
                                                np.array([2 * math.pi * f])))[0]
                         for a in AMPS])
    np.testing.assert_allclose(leads_var, fitted, atol=0.1)
    np.testing.assert_allclose(leads_var, np.degrees(ANGLES), atol=0.6)
    assert np.all(np.diff(leads_var[:4]) > 0)      # more lead for larger amplitudes
    np.testing.assert_allclose(leads_const, leads_const[0], atol=0.05)
    assert abs(leads_const[0] - 6.9) < 0.5


def test_instantaneous_magnitude_gives_less_lead_than_the_reversal_one():
    m = _model()
    dt, f = 2e-3, 1.0
    t = np.arange(3000) * dt
    u = 45.0 * np.sin(2 * math.pi * f * t)
    leads = {}
    for src in ("instantaneous", "reversal"):
        flt = PhaserFilter(m, True, dt, 0.0, src)
        y = np.array([flt.step(x)[0] for x in u])
        leads[src] = _harmonic_phase_deg(y[2500:], u[2500:], t[2500:], f)
    assert 0.0 < leads["instantaneous"] < leads["reversal"] - 1.0


def test_model_file_round_trip_and_validation(tmp_path):
    m = _model()
    loaded = load_phaser_model(save_phaser_model(tmp_path / "p.npz", m))
    np.testing.assert_array_equal(loaded.b_poly, m.b_poly)
    assert loaded.u_centre_v == 50.0
    bad = m._replace(constant_denominator=np.array([-1.0, 1.0, 1.0, 1.0]))
    with pytest.raises(ModelFileError, match="Hurwitz"):
        load_phaser_model(save_phaser_model(tmp_path / "bad.npz", bad))


def test_loop_driver_tracks_with_a_static_gain_plant(tmp_path):
    """A static linear plant y = y_c + G (v - u_c): the loop converges on a constant reference."""
    m = _model()
    path = save_phaser_model(tmp_path / "p.npz", m)
    p = build(PhaserLoopParams, {"phaser.model_file": str(path), "phaser.mode": "variable",
                                 "reference.kind": "constant", "reference.offset": 20e-6})
    ctl = PhaserLoop(p)
    y = m.y_centre_m
    for k in range(2000):
        u, w = ctl.step(k * 2e-3, np.array([y]))
        y = m.y_centre_m + 0.8 * m.plant_gain_m_per_v * (u[0] - m.u_centre_v)  # 20 % gain error
        assert len(w) == len(ctl.internal_channels)
    assert abs(y - 20e-6) < 1e-9
