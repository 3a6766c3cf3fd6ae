"""PlantSimulator: determinism, noise, delay, safe state, parameters, physics sanity."""

import math

import numpy as np
import pytest

from hyst_common.params import ParameterError, build
from hyst_common.topics import (ACCELEROMETER, AMP1_VOLTAGE, AMP2_VOLTAGE, COIL1_CURRENT,
                                    COIL2_CURRENT, ENCODER_POSITION, LOAD_CELL_FORCE)
from hyst_plant_node.core.plant import (ACC_FILTERED, ReluctancePlantParams, discretise,
                                        initial_state, plant_step, plant_truth)
from hyst_plant_node.core.sensors import quantise
from hyst_plant_node.core.simulator import NOISE_BLOCK, PlantSimulator


def make(**values) -> PlantSimulator:
    return PlantSimulator(build(ReluctancePlantParams, values))


def run(sim: PlantSimulator, commands) -> tuple[np.ndarray, np.ndarray]:
    ys, zs = [], []
    for u in commands:
        ys.append(sim.measure())
        zs.append(sim.truth())
        sim.advance(u)
    return np.array(ys), np.array(zs)


def bias_commands(n: int, rng_seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(rng_seed)
    return 0.3 + 0.05 * rng.standard_normal((n, 2))


def test_channels():
    sim = make()
    assert sim.sensor_channels == (ENCODER_POSITION, ACCELEROMETER, COIL1_CURRENT, COIL2_CURRENT)
    assert sim.command_channels == (AMP1_VOLTAGE, AMP2_VOLTAGE)
    assert len(sim.truth()) == len(sim.truth_channels)
    fixed = make(configuration="fixed_target")
    assert fixed.sensor_channels == (LOAD_CELL_FORCE, COIL1_CURRENT)
    assert fixed.command_channels == (AMP1_VOLTAGE,)
    assert len(fixed.truth()) == len(fixed.truth_channels)
    assert sim.n_samples == 800 and sim.dt_ns == 500_000


def test_same_seed_gives_bit_identical_runs_and_other_seed_differs():
    u = bias_commands(NOISE_BLOCK + 50)  # crosses a noise block boundary
    y_a, z_a = run(make(seed=7), u)
    y_b, z_b = run(make(seed=7), u)
    np.testing.assert_array_equal(y_a, y_b)
    np.testing.assert_array_equal(z_a, z_b)
    y_c, z_c = run(make(seed=8), u)
    np.testing.assert_array_equal(z_a, z_c)  # noise does not touch the physics
    assert np.any(y_a[:, 1] != y_c[:, 1])
    sim = make(seed=7)
    assert np.array_equal(sim.measure(), sim.measure())  # same k, same values


def test_noise_statistics_of_the_current_sense():
    sim = make(seed=3)
    y, z = run(sim, np.zeros((2000, 2)))
    err = y[:, 2] - z[:, 3]
    assert np.std(err) == pytest.approx(1e-4, rel=0.1)
    assert abs(np.mean(err)) < 1e-5


def test_noise_off_gives_exact_truth_derived_values():
    sim = make(noise_enabled=False)
    for u in bias_commands(300):
        y, z = sim.measure(), dict(zip(sim.truth_channels, sim.truth()))
        assert y[0] == quantise(z["true_position"], 1e-9)
        assert y[1] == quantise(sim.state.values[ACC_FILTERED], 1e-5)
        assert y[2] == quantise(z["true_coil1_current"], 1e-5)
        assert y[3] == quantise(z["true_coil2_current"], 1e-5)
        sim.advance(u)
    fixed = make(configuration="fixed_target", noise_enabled=False,
                 **{"sensors.load_cell.bandwidth_hz": 1e6})
    for v in np.linspace(0.0, 9.0, 50):
        fixed.advance(np.array([v]))
    y, z = fixed.measure(), dict(zip(fixed.truth_channels, fixed.truth()))
    assert y[1] == quantise(z["true_coil1_current"], 1e-5)
    # at 1 MHz the load cell follows the force within the last substep
    assert y[0] == pytest.approx(z["actuator1_force"], abs=2e-3)


@pytest.mark.parametrize("d", [0, 1, 2])
def test_delay_semantics(d):
    sim = make(delay_samples=d, noise_enabled=False)
    commands = [np.array([0.1 * (k + 1), -0.05 * (k + 1)]) for k in range(6)]
    for k, u in enumerate(commands):
        sim.advance(u)
        applied = dict(zip(sim.truth_channels, sim.truth()))
        expected = commands[k - d] if k >= d else np.zeros(2)
        assert applied["amp1_applied_voltage"] == expected[0]
        assert applied["amp2_applied_voltage"] == expected[1]
    assert sim.k == 6 and sim.t_ns == 6 * 500_000


def test_direct_plant_step_loop_equals_the_simulator():
    params = ReluctancePlantParams(delay_samples=0)
    model = discretise(params)
    x = initial_state(model)
    sim = PlantSimulator(params)
    for k, u in enumerate(bias_commands(100)):
        np.testing.assert_array_equal(sim.truth(), plant_truth(x, model))
        sim.advance(u)
        plant_step(x, u, model)
    np.testing.assert_array_equal(sim.truth(), plant_truth(x, model))


@pytest.mark.parametrize("bad, what", [
    (np.array([np.nan, 0.0]), "amp1_voltage = nan"),
    (np.array([0.0, np.inf]), "amp2_voltage = inf"),
    (np.array([0.0, -10.5]), "amp2_voltage = -10.5 V is outside the voltage limit"),
    (np.array([1.0, 1.0, 1.0]), "shape (3,)"),
    (np.array([1.0]), "shape (1,)"),
    ("volts", "not numeric"),
])
def test_bad_command_latches_the_safe_state(bad, what):
    sim = make(delay_samples=1, noise_enabled=False)
    for _ in range(5):
        sim.advance(np.array([3.0, 3.0]))
    assert not sim.safe_state and sim.fault is None
    sim.advance(bad)
    assert sim.safe_state and sim.bad_commands == 1
    assert what in sim.fault and "sample 5" in sim.fault
    z = dict(zip(sim.truth_channels, sim.truth()))
    assert z["amp1_applied_voltage"] == 0.0 and z["amp2_applied_voltage"] == 0.0  # delay line too
    for _ in range(3):
        sim.advance(np.array([3.0, 3.0]))  # good commands do not release it
        z = dict(zip(sim.truth_channels, sim.truth()))
        assert z["amp1_applied_voltage"] == 0.0 and z["amp2_applied_voltage"] == 0.0
    sim.advance(np.array([np.nan, np.nan]))
    assert sim.bad_commands == 2 and what in sim.fault  # the first reason is kept
    assert sim.k == 10


def test_voltage_at_the_limit_is_accepted():
    sim = make()
    sim.advance(np.array([10.0, -10.0]))
    assert not sim.safe_state


@pytest.mark.parametrize("values, name", [
    ({"amplifier.bandwidth_hz": -1}, "'amplifier.bandwidth_hz' = -1.0 is outside its range"),
    ({"sample_time_s": 1.00000001e-4}, "'sample_time_s'"),
    ({"sample_time_s": 1e-1}, "'sample_time_s' = 0.1 is outside its range [1e-05, 0.01] s"),
    ({"substeps": 0}, "'substeps'"),
    ({"delay_samples": 11}, "'delay_samples'"),
    ({"configuration": "rotary"}, "one of {stage, fixed_target}"),
    ({"sensors.accelerometer.bandwidth_hz": 0.0}, "'sensors.accelerometer.bandwidth_hz'"),
    ({"actuator.min_gap_m": 1e-4, "actuator.gap2_0_m": 5e-5}, "'actuator.gap2_0_m'"),
])
def test_parameter_errors_name_the_parameter_and_range(values, name):
    with pytest.raises(ParameterError) as err:
        build(ReluctancePlantParams, values)
    assert name in str(err.value)


def test_open_loop_equal_bias_accelerates_towards_the_smaller_gap():
    # negative stiffness: equal currents, gap2 (50 um) << gap1 (400 um) -> moves in -x
    sim = make(noise_enabled=False, delay_samples=0, **{"amplifier.ideal": True})
    u = np.array([0.5, 0.5])
    x_prev, v_prev = 0.0, 0.0
    for _ in range(40):
        sim.advance(u)
        z = dict(zip(sim.truth_channels, sim.truth()))
        if z["end_stop"] != 0.0:
            break
        assert z["true_position"] < x_prev and z["true_velocity"] < v_prev
        x_prev, v_prev = z["true_position"], z["true_velocity"]
    assert z["end_stop"] == -1.0 and z["gap2"] == pytest.approx(5e-6)
    # nearly symmetric gaps: the stage leaves towards the smaller gap (unstable equilibrium);
    # offset > 0 widens gap 2, so actuator 1 wins and the stage moves in +x
    for offset in (+1e-6, -1e-6):
        sim = make(noise_enabled=False, **{"actuator.gap1_0_m": 200e-6,
                                           "actuator.gap2_0_m": 200e-6 + offset})
        for _ in range(20):
            sim.advance(np.array([0.5, 0.5]))
        assert math.copysign(1.0, sim.truth()[0]) == math.copysign(1.0, offset)
