"""``hyst_identify_lssvm``: excitation, fit, ARX design plant and the model files it writes."""

import numpy as np
import pytest

from hyst_identification import lssvm_fit as F
from hyst_identification.pso import pso_minimise
from hyst_controller_node.core.lssvm import load_lssvm_model
from hyst_controller_node.core.lssvm_loop import LssvmLoop, LssvmLoopParams
from hyst_controller_node.core.rst import LinearPlant, load_linear_plant


def test_excitation_segments_and_range():
    u, seg = F.excitation(0.002, -20.0, 120.0, seed=3)
    assert set(seg) == set(F.SEGMENTS)
    assert u.min() >= -20.0 and u.max() <= 120.0
    stops = [seg[s].stop for s in F.SEGMENTS]
    assert stops[-1] == u.size and all(a < b for a, b in zip(stops, stops[1:]))
    # reversal-rich training and continuity between segments (no jump above 10 V/sample,
    # the small-signal steps of 4 V aside)
    assert np.max(np.abs(np.diff(u[:seg["small_signal"].start]))) < 10.0
    again, _ = F.excitation(0.002, -20.0, 120.0, seed=3)
    np.testing.assert_array_equal(u, again)


def test_arx_recovers_a_known_plant():
    rng = np.random.default_rng(0)
    u = np.repeat(rng.choice((-1.0, 1.0), 400), 5)
    a1, a2, b1, b2, d = -0.5, 0.06, 2e-7, -0.5e-7, 1
    y = np.zeros(u.size)
    for k in range(3, u.size):
        y[k] = -a1 * y[k - 1] - a2 * y[k - 2] + b1 * u[k - 1 - d] + b2 * u[k - 2 - d] + 1e-6
    plant, res = F.fit_arx(u, y, 0.002)
    assert plant.delay == d and res < 1e-15
    np.testing.assert_allclose(plant.a, (1.0, a1, a2), atol=1e-9)
    np.testing.assert_allclose(plant.b, (0.0, b1, b2), rtol=1e-6)


def test_pso_inertia_schedule_is_additive():
    f = lambda x: np.sum((x - 0.3) ** 2, axis=1)  # noqa: E731
    plain = pso_minimise(f, 2, particles=6, iterations=5, seed=1, inertia=0.7)
    same = pso_minimise(f, 2, particles=6, iterations=5, seed=1, inertia=0.7, inertia_end=0.7)
    np.testing.assert_array_equal(plain.history, same.history)
    sched = pso_minimise(f, 2, particles=30, iterations=100, seed=0, inertia=0.9,
                         inertia_end=0.4, cognitive=2.0, social=2.0)
    assert sched.loss < 1e-8 and np.all(np.diff(sched.history) <= 0.0)


def test_identify_command_writes_files_the_controller_loads(tmp_path, capsys):
    """A small PSO (the paper's 30 x 100 is the default) on the piezo scenario's plant."""
    rc = F.main(["--models-dir", str(tmp_path), "--particles", "4", "--iterations", "2",
                 "--support-vectors", "60", "--stops", "20", "--no-progress"])
    out = capsys.readouterr().out
    assert rc == 0 and "accepted" in out
    model = load_lssvm_model(tmp_path / F.LSSVM_FILE)
    assert model.support.shape == (60, 21)
    arrays = np.load(tmp_path / F.LSSVM_FILE)
    assert arrays["pso_history"].shape == (3,) and float(arrays["rms_test_v"]) < 1.0
    plant = load_linear_plant(tmp_path / F.PLANT_FILE)
    assert isinstance(plant, LinearPlant) and plant.sample_time_s == 0.002
    assert 0.05e-6 < plant.b.sum() / plant.a.sum() < 0.5e-6  # m/V, small-signal gain
    ctl = LssvmLoop(LssvmLoopParams(model_file=str(tmp_path / F.LSSVM_FILE),
                                    plant_model_file=str(tmp_path / F.PLANT_FILE)))
    u, _ = ctl.step(0.0, np.array([1e-6]))
    assert -20.0 <= u[0] <= 120.0


def test_installed_models_match_the_scenario():
    """The committed model files load, and the default RST design on them is accepted."""
    ctl = LssvmLoop(LssvmLoopParams())
    assert ctl.inverse.model.support.shape[1] == 56 and ctl.rst is not None
