"""The ``lssvm_loop`` controller driver: channels, laws, model files and the RST check."""

import numpy as np
import pytest

from hyst_controller_node.core import lssvm as L
from hyst_controller_node.core.lssvm_loop import (LSSVM_LOOP_INTERNAL_CHANNELS, LssvmLoop,
                                                  LssvmLoopParams)
from hyst_controller_node.core.model_files import ModelFileError
from hyst_controller_node.core.references import ReferenceParams
from hyst_controller_node.core.rst import (LinearPlant, RstDesignParams, load_linear_plant,
                                           save_linear_plant)
from hyst_controller_node.core.siso import SisoIoParams
from hyst_common.params import ParameterError

TS = 0.002
GAIN = 0.25e-6  # m/V of the toy plant
RADII = np.linspace(0.0, 40.0, 8)
WEIGHTS = np.linspace(1.0, 0.3, 8) / np.linspace(1.0, 0.3, 8).sum()


class ToyStage:
    """Static PI hysteresis with the bench's two-sample command-to-output delay."""

    def __init__(self):
        self.p = np.zeros(RADII.size)
        self.queue = [0.0, 0.0]

    def output(self) -> float:
        return GAIN * float(WEIGHTS @ self.p)

    def advance(self, u: float) -> None:
        self.queue.append(u)
        v = self.queue.pop(0)
        self.p = np.clip(self.p, v - RADII, v + RADII)


def _files(tmp_path):
    t = np.arange(0.0, 12.0, TS)
    v = np.clip(50.0 + 69.0 * np.sin(2 * np.pi * t) * np.exp(-t / 4.0), -20.0, 120.0)
    st = ToyStage()
    y = []
    for vk in v:
        y.append(st.output())
        st.advance(vk)
    y = np.array(y)
    lag = 2
    base = L.LssvmInverseModel(L.stop_thresholds(20), np.zeros((1, 21)), np.zeros(1), 0.0, 1.0,
                               1.0, y.min(), np.ptp(y), 50.0, 70.0)
    feats = L.lssvm_features(base, y)[lag:]
    idx = np.linspace(0, feats.shape[0] - 1, 200).astype(int)
    w = (v[:-lag] - 50.0) / 70.0
    alpha, b = L.lssvm_fit(feats[idx], w[idx], 1e5, 20.0)
    m = base._replace(support=feats[idx], alpha=alpha, bias=b, sigma2=20.0, gamma=1e5)
    mf = L.save_lssvm_model(tmp_path / "inv.npz", m)
    design_plant = LinearPlant(np.array([1.0, -0.2]),
                               np.array([0.0, 0.5 * GAIN, 0.1 * GAIN]), 1, TS)
    pf = save_linear_plant(tmp_path / "plant.npz", design_plant)
    return str(mf), str(pf)


def _run(params, n=1500):
    ctl = LssvmLoop(params)
    st = ToyStage()
    err = []
    for k in range(n):
        u, w = ctl.step(k * TS, np.array([st.output()]))
        assert params.io.command_min <= u[0] <= params.io.command_max
        st.advance(float(u[0]))
        err.append(w[1])
    return ctl, np.array(err)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return _files(tmp_path_factory.mktemp("lssvm_loop"))


REF = ReferenceParams(kind="sine", offset=17.5e-6, amplitude=8e-6, frequency_hz=1.0)


def test_channels_and_internals(files):
    mf, pf = files
    io = SisoIoParams(sensor_channel="y_meas", command_channel="u_cmd", command_min=-10.0,
                      command_max=100.0)
    ctl = LssvmLoop(LssvmLoopParams(model_file=mf, plant_model_file=pf, io=io, reference=REF))
    assert ctl.sensor_channels == ("y_meas",) and ctl.command_channels == ("u_cmd",)
    u, w = ctl.step(0.0, np.array([1e-6]))
    assert w.shape == (len(LSSVM_LOOP_INTERNAL_CHANNELS),)
    assert u[0] == pytest.approx(w[2] + w[3]) and w[4] == u[0]


@pytest.mark.parametrize("law", ["rst", "pid"])
def test_feedback_with_feedforward_tracks_better_than_either_alone(files, law):
    mf, pf = files
    common = dict(model_file=mf, plant_model_file=pf, reference=REF, law=law)
    _, both = _run(LssvmLoopParams(**common))
    _, fb_only = _run(LssvmLoopParams(**dict(common, compensation="none")))
    _, ff_only = _run(LssvmLoopParams(**dict(common, law="none")))
    rms = lambda e: float(np.sqrt(np.mean(e[500:] ** 2)))  # noqa: E731
    assert rms(both) < 0.5 * rms(fb_only) and rms(both) < 0.5 * rms(ff_only)


def test_memory_inputs_both_compensate(files):
    """Feedforward alone, memory on the reference or on the measurement: both well below the
    8 um amplitude the stage would miss uncompensated; they take different paths."""
    mf, pf = files
    out = {}
    for mem in ("reference", "measurement"):
        _, e = _run(LssvmLoopParams(model_file=mf, plant_model_file=pf, reference=REF,
                                    memory_input=mem, law="none"))
        out[mem] = e
        assert np.sqrt(np.mean(e[500:] ** 2)) < 1e-6
    assert not np.array_equal(out["reference"], out["measurement"])


def test_reset_repeats_the_run(files):
    mf, pf = files
    p = LssvmLoopParams(model_file=mf, plant_model_file=pf, reference=REF)
    ctl, e1 = _run(p, 300)
    ctl.reset()
    st = ToyStage()
    e2 = []
    for k in range(300):
        u, w = ctl.step(k * TS, np.array([st.output()]))
        st.advance(float(u[0]))
        e2.append(w[1])
    np.testing.assert_array_equal(e1, e2)


def test_model_file_errors(files, tmp_path):
    mf, pf = files
    with pytest.raises(ModelFileError, match="cannot be read"):
        LssvmLoop(LssvmLoopParams(model_file=str(tmp_path / "none.npz"), plant_model_file=pf))
    # the plant file where the inverse is expected: wrong format, named
    with pytest.raises(ModelFileError, match="format 'hyst_linear_plant'"):
        LssvmLoop(LssvmLoopParams(model_file=pf, plant_model_file=pf))
    # a file not needed is not read
    LssvmLoop(LssvmLoopParams(model_file=mf, plant_model_file="", law="pid"))
    LssvmLoop(LssvmLoopParams(model_file="", plant_model_file=pf, compensation="none"))
    bad = dict(np.load(pf))
    bad["b"] = np.array([1e-7, 1e-7])  # B with a direct term
    np.savez(tmp_path / "bad_plant.npz", **bad)
    with pytest.raises(ModelFileError, match="plant B"):
        load_linear_plant(tmp_path / "bad_plant.npz")


def test_rst_design_checked_at_start(files, tmp_path):
    mf, pf = files
    with pytest.raises(ParameterError, match="robustness bounds: modulus margin"):
        LssvmLoop(LssvmLoopParams(model_file=mf, plant_model_file=pf,
                                  rst=RstDesignParams(natural_frequency_hz=150.0, damping=0.2,
                                                      auxiliary_count=0)))
    other = save_linear_plant(tmp_path / "p1ms.npz", LinearPlant(
        np.array([1.0]), np.array([0.0, 1e-7]), 1, 0.001))
    with pytest.raises(ParameterError, match="sample_time_s"):
        LssvmLoop(LssvmLoopParams(model_file=mf, plant_model_file=str(other)))
