"""Pseudo-control with the neural residual estimator on a test-only example plant.

The plant is re-implemented here (the controller package never sees plant
code): the hysteretic-operator paper's example hysteresis, a sum of 50
backlash operators with dead-bands over [0.02, 1] (mean, unit slope), then a
2 Hz, zeta 0.7 second-order lag of unit gain (the bench's reading of the
example plant), one-sample command delay, 1 ms sampling.
"""

from __future__ import annotations

import math

import numpy as np

from hyst_controller_node.core.pseudo_control import (PSEUDO_CONTROL_INTERNAL_CHANNELS,
                                                      PseudoControlParams, PseudoController)
from hyst_common.params import build

WN = 2 * math.pi * 2.0
B_HAT = WN * WN
DT = 1e-3


def _run(overrides: dict, seconds: float = 10.0) -> np.ndarray:
    values = {"law_gains.b_hat": B_HAT, "reference.kind": "sin_minus_cos",
              "reference.offset": 0.0, "reference.amplitude": 0.1 * math.pi,
              "reference.frequency_hz": 1 / (2 * math.pi), "io.command_min": -5.0,
              "io.command_max": 5.0, "pid.kp": 22 / B_HAT, "pid.ki": 1 / B_HAT,
              "pid.kd": 13 / B_HAT}
    values.update(overrides)
    ctl = PseudoController(build(PseudoControlParams, values))
    widths = np.linspace(0.02, 1.0, 50)
    ops = np.zeros(50)
    y = vel = 0.0
    pending = 0.0
    errors = []
    n_sub = 10
    for k in range(int(seconds / DT)):
        u, w = ctl.step(k * DT, np.array([y]))
        assert w.shape == (len(PSEUDO_CONTROL_INTERNAL_CHANNELS),)
        errors.append(w[1])
        applied, pending = pending, float(u[0])
        ops = np.clip(ops, applied - widths / 2, applied + widths / 2)
        h = ops.mean()
        for _ in range(n_sub):
            acc = WN * WN * (h - y) - 2 * 0.7 * WN * vel
            vel += acc * DT / n_sub
            y += vel * DT / n_sub
    return np.asarray(errors)


def _rmse(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e[e.size // 2:] ** 2)))


def test_estimator_beats_the_papers_pid_and_the_bare_pseudo_control():
    """Measured on the bench's example plant (docs): the adaptive estimator lowers the
    second-half RMSE below both the pseudo-control without it and the paper's PID gains
    (scaled by 1 / b_hat). A PID tuned for this plant does better still (see the report)."""
    pid = _rmse(_run({"law": "pid"}))
    bare = _rmse(_run({"estimator.enabled": False, "robust.enabled": False}))
    full = _rmse(_run({}))
    assert full < 0.95 * bare
    assert full < 0.5 * pid
    assert np.isfinite([pid, bare, full]).all()


def test_adaptation_moves_the_weights_and_reset_restores_them():
    p = build(PseudoControlParams, {"law_gains.b_hat": B_HAT})
    ctl = PseudoController(p)
    v0, w0 = ctl.V.copy(), ctl.W.copy()
    assert not w0.any()
    for k in range(200):
        ctl.step(k * DT, np.array([0.0]))
    assert np.linalg.norm(ctl.W) > 0 and not np.array_equal(ctl.V, v0)
    ctl.reset()
    np.testing.assert_array_equal(ctl.V, v0)
    np.testing.assert_array_equal(ctl.W, w0)


def test_command_stays_in_the_io_range():
    p = build(PseudoControlParams, {"law_gains.b_hat": 1e-3, "io.command_min": -1.0,
                                    "io.command_max": 2.0})
    ctl = PseudoController(p)
    for k in range(100):
        u, _ = ctl.step(k * DT, np.array([1.0]))
        assert -1.0 <= u[0] <= 2.0


def test_offline_weights_are_loaded_and_validated(tmp_path):
    import pytest

    from hyst_controller_node.core.model_files import ModelFileError
    from hyst_controller_node.core.pseudo_control import save_residual_model

    rng = np.random.default_rng(1)
    v, w = rng.standard_normal((5, 35)), rng.standard_normal(36)
    path = save_residual_model(tmp_path / "r.npz", v, w, 2.0, 3.0)
    ctl = PseudoController(build(PseudoControlParams, {"estimator.model_file": str(path)}))
    np.testing.assert_array_equal(ctl.V, v)
    np.testing.assert_array_equal(ctl.W, w)
    assert (ctl._y_scale, ctl._v_scale) == (2.0, 3.0)
    bad = save_residual_model(tmp_path / "bad.npz", v, w[:-1], 2.0, 3.0)
    with pytest.raises(ModelFileError, match="'w'"):
        PseudoController(build(PseudoControlParams, {"estimator.model_file": str(bad)}))
    with pytest.raises(ModelFileError, match="hidden units"):
        PseudoController(build(PseudoControlParams, {"estimator.model_file": str(path),
                                                     "estimator.hidden": 12}))
