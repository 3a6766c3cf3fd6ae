"""The per-sample scalar and banked forms equal the array forms they replace, bit for bit.

The plant advances with plain floats (:func:`substep_currents`,
:func:`lambert_w_monotone_lists`, :func:`sensor_readings`) and the stage
controller steps its two MNN compensators as one :class:`MnnBank`; these
tests hold them to the numpy forms (``amplifier_substep_currents``,
``lambert_w_monotone_block``, ``sensor_reading``, lone ``MnnCompensator``
objects) with exact equality. The last test checks the shape of the rows of
the core step-cost benchmark (no timing is asserted).
"""

import json
import math

import numpy as np
import pytest

from hyst_controller_node.core.current import NoCompensationBank, make_compensator_bank
from hyst_controller_node.core.mnn import MnnBank, MnnCompensator, MnnParams
from hyst_plant_node.core.amplifier import (AmplifierParams, amplifier_substep_currents,
                                            decay_powers, substep_currents)
from hyst_plant_node.core.lambert_w import (LambertWParams, lambert_w_initial_state,
                                            lambert_w_monotone_block, lambert_w_monotone_lists,
                                            lambert_w_step)
from hyst_plant_node.core.sensors import sensor_reading, sensor_readings


def _as_lists(x: np.ndarray) -> tuple:
    return tuple(tuple(row) for row in x.tolist())


@pytest.mark.parametrize("n", [2, 1])
@pytest.mark.parametrize("l1, l2", [(0.02, 10.0), (0.3, 1e4), (1e-3, 2.0)])
def test_lambert_w_lists_equal_the_block_form_bit_for_bit(l1, l2, n):
    p = LambertWParams(l1, l2)
    rng = np.random.default_rng(3)
    x = lambert_w_initial_state(np.zeros(n))
    r_last = np.zeros(n)
    for k in range(300):
        # monotone blocks per column: random direction and length, with some
        # leading repeats of the last input, some reversals and long runs
        steps = np.abs(rng.standard_normal((10, n))) * rng.choice([0.0, 1e-3, 0.05], size=(1, n))
        steps[: rng.integers(0, 4)] = 0.0
        sign = rng.choice([-1.0, 1.0], size=n)
        block = r_last + sign * np.cumsum(steps, axis=0)
        x_ref, y_ref = lambert_w_monotone_block(x, block, p)
        x_new, y_new = lambert_w_monotone_lists(_as_lists(x), block.T.tolist(), l1, l2)
        assert x_new == _as_lists(x_ref)
        assert y_new == y_ref.T.tolist()
        x, r_last = x_ref, block[-1]


def test_lambert_w_lists_on_one_operator_equal_stepping_it():
    p = LambertWParams()
    x = lambert_w_initial_state(0.0)
    state = _as_lists(x.reshape(5, 1))
    for r in (0.1, 0.1, 0.3, 0.2, 0.2, -0.4, -0.4, 0.5):
        x, y = lambert_w_step(x, r, p)
        state, ys = lambert_w_monotone_lists(state, [[r]], p.l1, p.l2)
        assert ys == [[float(y)]]
        assert state == _as_lists(x.reshape(5, 1))


@pytest.mark.parametrize("amp", [AmplifierParams(), AmplifierParams(ideal=True),
                                 AmplifierParams(transconductance_a_per_v=1.0,
                                                 current_limit_a=2.0)])
def test_scalar_substep_currents_equal_the_array_form(amp):
    h, s = 5e-5, 10
    powers = decay_powers(amp, h, s)
    rng = np.random.default_rng(5)
    for _ in range(200):
        i0 = rng.uniform(-amp.current_limit_a, amp.current_limit_a, size=2)
        u = rng.uniform(-12.0, 12.0, size=2)  # beyond the voltage limit too
        ref = amplifier_substep_currents(i0, u, powers, amp)
        for j in range(2):
            got = substep_currents(float(i0[j]), float(u[j]), tuple(powers[:, 0].tolist()),
                                   amp.transconductance_a_per_v, amp.voltage_limit_v,
                                   amp.current_limit_a)
            assert got == ref[:, j].tolist()


def test_scalar_sensor_readings_equal_the_array_form():
    rng = np.random.default_rng(7)
    std = np.array([0.0, 1e-3, 1e-4, 0.01])
    res = np.array([1e-9, 1e-5, 0.0, 1e-3])
    for _ in range(500):
        value = rng.standard_normal(4) * rng.choice([1e-6, 1.0, 100.0])
        w = rng.standard_normal(4)
        ref = sensor_reading(value, w, std, res)
        assert sensor_readings(value.tolist(), w.tolist(), tuple(std), tuple(res)) == ref.tolist()
    got = sensor_readings([math.inf, -math.inf, 1e300], [0.0] * 3, (0.0,) * 3, (1e-9,) * 3)
    with np.errstate(over="ignore"):  # 1e300 / 1e-9 overflows in both forms
        ref = sensor_reading(np.array([math.inf, -math.inf, 1e300]), np.zeros(3), np.zeros(3),
                             np.full(3, 1e-9))
    assert got == ref.tolist()


def _inputs(n_steps: int, seed: int) -> list[tuple[list[float], list[float], list[float]]]:
    """Demands, measured forces and currents of two actuators, with output-limit hits."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n_steps):
        f_d = [15.0 + 10.0 * math.sin(0.01 * k), 15.0 - 10.0 * math.sin(0.01 * k)]
        f_m = [f + rng.normal(0.0, 2.0) for f in f_d]
        i_d = [0.4 + 0.1 * math.sin(0.01 * k), 0.4 - 0.1 * math.sin(0.01 * k)]
        if k % 37 < 5:
            i_d[1] = 0.0  # actuator 2 off: its net hits the lower output limit alone
        out.append((f_d, f_m, i_d))
    return out


@pytest.mark.parametrize("params", [
    MnnParams(), MnnParams(gamma_w=0.05, w_bound_a=0.02, hidden_units=7),
    MnnParams(gamma_v=0.0, delay_samples=3), MnnParams(sensitivity_floor_n_a=0.0)])
def test_a_bank_of_two_nets_equals_two_lone_nets_bit_for_bit(params):
    bank = MnnBank(params, 3.0, 2)
    lone = [MnnCompensator(params, 3.0), MnnCompensator(params, 3.0)]
    for k, (f_d, f_m, i_d) in enumerate(_inputs(400, 11)):
        t = k * 5e-4
        got = bank.step(t, f_d, f_m, i_d)
        ref = [lone[j].step(t, f_d[j], f_m[j], i_d[j]) for j in range(2)]
        assert got == ref
        assert bank.norms() == [c.norms() for c in lone]
    for j in range(2):
        np.testing.assert_array_equal(bank.W[j], lone[j].W)
        np.testing.assert_array_equal(bank.V[j], lone[j].V)
    assert np.any(bank.W != 0.0)


def test_bank_norms_are_the_numpy_norms_and_runtime_changes_apply_to_every_net():
    bank = make_compensator_bank("mnn", 2, MnnParams(), 3.0)
    for f_d, f_m, i_d in _inputs(200, 2):
        bank.step(0.0, f_d, f_m, i_d)
    for j, (w, v) in enumerate(bank.norms()):
        assert w == float(np.linalg.norm(bank.W[j])) and v == float(np.linalg.norm(bank.V[j]))
    bank.set_params(MnnParams(w_bound_a=1e-5, v_bound=1e-4), 3.0)  # same shape: projected
    assert np.max(np.abs(bank.W)) <= 1e-5 and np.max(np.abs(bank.V)) <= 1e-4
    bank.set_params(MnnParams(hidden_units=5), 3.0)                 # new shape: restarted
    assert bank.W.shape == (2, 6) and bank.norms() == [(0.0, 0.0), (0.0, 0.0)]
    none = make_compensator_bank("none", 2)
    assert isinstance(none, NoCompensationBank)
    assert none.step(0.0, [1.0, 2.0], [1.0, 2.0], [0.1, 0.2]) == [0.0, 0.0]
    with pytest.raises(ValueError, match="unknown current compensator"):
        make_compensator_bank("lssvm-typo", 2)


def test_core_bench_rows_have_the_documented_fields():
    from hyst_bringup.bench.cores import TARGET_US, measure

    rows = measure(steps=30, repeats=1,
                   only=lambda plant, ctl: plant == "reluctance" and ctl == "force")
    variants = {(r["scenario"], r["variant"]) for r in rows}
    assert ("reluctance_force_tracking", "compensation=mnn") in variants
    assert ("reluctance_force_tracking", "compensation=none") in variants
    json.dumps(rows)  # plain JSON types
    for r in rows:
        assert r["error"] is None and r["steps"] == 30 and r["target_us"] == TARGET_US
        assert r["plant_us"] > 0.0 and r["controller_us"] > 0.0 and r["loop_us"] > 0.0
        assert r["pair_us"] == r["plant_us"] + r["controller_us"]
        assert r["target_met"] == (r["pair_us"] <= TARGET_US)
        assert r["loop_steps_per_s"] == pytest.approx(1e6 / r["loop_us"])


class _Counting(MnnBank):
    """A bank that counts its projections."""

    projections = 0

    def _clip_theta(self, refresh=True):
        self.projections += 1
        super()._clip_theta(refresh)


@pytest.mark.parametrize("n, params", [
    (2, MnnParams()),                                        # far inside the box
    (2, MnnParams(gamma_w=0.05, w_bound_a=0.02, hidden_units=7)),   # the W box binds
    (1, MnnParams(gamma_w=1.0, gamma_v=1000.0, w_bound_a=0.01, v_bound=0.5,
                  sensitivity_floor_n_a=0.0, force_scale_n=1.0)),   # both boxes bind
    (1, MnnParams(gamma_v=0.0, delay_samples=3))])
def test_skipping_the_projection_inside_the_box_changes_nothing(n, params):
    """The projection is skipped while the weight bounds stay in the box: same bits."""
    fast, ref = _Counting(params, 3.0, n), _Counting(params, 3.0, n)
    ref._wb = ref._vb = math.nan  # no bound is ever inside: it projects after every update
    clipped = 0
    for k, (f_d, f_m, i_d) in enumerate(_inputs(1500, 4)):
        if k % 500 == 250:  # a burst of large errors drives the weights to the bounds
            f_m = [0.0, 0.0]
        got = fast.step(k * 5e-4, f_d[:n], f_m[:n], i_d[:n])
        assert got == ref.step(k * 5e-4, f_d[:n], f_m[:n], i_d[:n])
        assert fast.norms() == ref.norms()
        assert max(fast._bw) >= float(np.max(np.abs(fast.W)))   # the bounds hold
        assert max(fast._bv) >= float(np.max(np.abs(fast.V)))
        clipped += bool(np.max(np.abs(ref.W)) == params.w_bound_a)
    assert ref.projections >= 1000  # the reference projected after every update (most steps)
    if params.w_bound_a >= 0.1:  # weights far inside the box: nearly every projection skipped
        assert fast.projections < ref.projections / 10
    np.testing.assert_array_equal(fast.W, ref.W)
    np.testing.assert_array_equal(fast.V, ref.V)
    assert np.any(fast.W != 0.0)
    if params.w_bound_a < 0.1:
        assert clipped > 0  # the case did exercise the projection


def test_the_weights_are_read_only_views():
    comp = MnnCompensator(MnnParams(), 3.0)
    with pytest.raises(ValueError):
        comp.W[0] = 1.0
    with pytest.raises(ValueError):
        comp.V[0, 0] = 1.0


@pytest.mark.parametrize("kind", ["stage", "force"])
@pytest.mark.parametrize("compensation", ["none", "mnn"])
def test_controller_step_values_equal_step(kind, compensation):
    from hyst_controller_node.core.force_controller import ForceController, ForceControllerParams
    from hyst_controller_node.core.stage_controller import StageController, StageControllerParams
    from hyst_interfaces.params import build

    cls, params_cls = ((StageController, StageControllerParams) if kind == "stage"
                       else (ForceController, ForceControllerParams))
    params = build(params_cls, {"compensation": compensation})
    a, b = cls(params), cls(params)
    rng = np.random.default_rng(9)
    for k in range(300):
        t = k * 5e-4
        y = (rng.normal(1e-4, 1e-5, 2) if kind == "stage" else rng.uniform(0.0, 80.0, 1))
        u, w = a.step(t, y)
        u2, w2 = b.step_values(t, y.tolist())
        assert type(u2) is tuple and type(w2) is tuple
        assert u.tolist() == list(u2) and w.tolist() == list(w2)


def test_plant_value_forms_equal_the_array_forms():
    from hyst_plant_node.core.plant import (ReluctancePlantParams, discretise, initial_state,
                                            plant_output, plant_output_values, plant_step,
                                            plant_truth, plant_truth_values)

    for configuration in ("stage", "fixed_target"):
        p = discretise(ReluctancePlantParams(configuration=configuration))
        x = initial_state(p)
        rng = np.random.default_rng(2)
        for k in range(100):
            w = rng.standard_normal(len(p.sensor_channels))
            assert plant_output(x, w, p).tolist() == plant_output_values(x, w.tolist(), p)
            assert plant_truth(x, p).tolist() == list(plant_truth_values(x, p))
            u = rng.uniform(0.0, 6.0, p.n_coils)
            assert plant_step(0.0, x, tuple(u.tolist()), p) == plant_step(0.0, x, u, p)
            x = plant_step(0.0, x, u, p)


def test_core_bench_before_after_helpers():
    from hyst_bringup.bench.cores import _package_paths, median_rows, only_filter, ratio_table

    only = only_filter("reluctance:stage")
    assert only("reluctance", "stage") and not only("reluctance", "force")
    assert only_filter("latm")("latm", "pi") and only_filter(None) is None

    def row(plant_us, controller_us, loop_us):
        return {"plant": "p", "controller": "c", "scenario": "s", "variant": "", "steps": 5,
                "repeats": 1, "clock": "wall", "plant_us": plant_us,
                "controller_us": controller_us, "pair_us": plant_us + controller_us,
                "loop_us": loop_us, "loop_steps_per_s": 1e6 / loop_us, "target_us": 20.0,
                "target_met": plant_us + controller_us <= 20.0, "error": None}

    merged = median_rows([[row(10.0, 4.0, 20.0)], [row(12.0, 30.0, 40.0)],
                          [row(11.0, 6.0, 30.0)]])
    assert merged[0]["plant_us"] == 11.0 and merged[0]["controller_us"] == 6.0
    assert merged[0]["pair_us"] == 17.0 and merged[0]["target_met"] is True
    assert merged[0]["loop_steps_per_s"] == pytest.approx(1e6 / 30.0)
    text = ratio_table(merged, [row(5.5, 3.0, 15.0)])
    assert text.splitlines()[1].split()[-4:] == ["0.50", "0.50", "0.50", "0.50"]
    with pytest.raises(FileNotFoundError):
        _package_paths("/nonexistent/tree")
