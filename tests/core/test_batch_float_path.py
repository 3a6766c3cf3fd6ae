"""The plain-float forms of the LATM cores and of run_direct equal the array forms, bit for bit.

``measure_values`` / ``truth_values`` / ``advance_values`` of the simulator,
``step_values`` of the LATM PI controller and the float loop of
:func:`hyst_bringup.batch.run_direct` must give the numbers (and the safe
state, the fault and the counters) of the array forms the node graph uses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_bringup.batch import run_direct, scenario_cores
from hyst_bringup.results.latm import Case, Timing, case_overrides
from hyst_bringup.scenarios import load_scenario
from hyst_interfaces.params import build
from hyst_plant_node.core.latm import LatmPlantParams, LatmSimulator
from hyst_plant_node.core.plant import ReluctancePlantParams
from hyst_plant_node.core.simulator import PlantSimulator


def bits(values) -> np.ndarray:
    return np.asarray(values, dtype=float).view(np.int64)


def drive_both(make, commands, as_values):
    """Drive one simulator through the array forms and one through the float forms."""
    a, b = make(), make()
    for u in commands:
        np.testing.assert_array_equal(bits(a.measure()), bits(b.measure_values()))
        np.testing.assert_array_equal(bits(a.truth()), bits(b.truth_values()))
        a.advance(np.array(u, dtype=float))
        b.advance_values(as_values(u))
        assert (a.k, a.safe_state, a.fault, a.bad_commands) == \
            (b.k, b.safe_state, b.fault, b.bad_commands)
    np.testing.assert_array_equal(bits(a.measure()), bits(b.measure_values()))
    np.testing.assert_array_equal(bits(a.truth()), bits(b.truth_values()))
    return b


def latm(**values) -> LatmSimulator:
    return LatmSimulator(build(LatmPlantParams, {"backlash.width_a": 0.02, **values}))


def test_latm_float_forms_equal_the_array_forms_across_noise_blocks():
    volts = (9.0 * np.sin(np.arange(2500) * 3e-3)).tolist()  # crosses two noise blocks
    sim = drive_both(lambda: latm(seed=3), [(v,) for v in volts], tuple)
    assert not sim.safe_state and sim.k == 2500
    drive_both(lambda: latm(noise_enabled=False), [(v,) for v in volts[:300]], list)


@pytest.mark.parametrize("bad, what", [
    ((math.nan,), "not finite"), ((10.5,), "voltage limit"), ((-math.inf,), "not finite"),
    ((1.0, 2.0), "shape"), ((), "shape")])
def test_a_bad_float_command_latches_the_safe_state_as_an_array_does(bad, what):
    commands = [(1.0,)] * 5 + [bad] + [(2.0,)] * 5
    sim = drive_both(latm, commands, tuple)
    assert sim.safe_state and what in sim.fault and sim.bad_commands == 1
    assert sim.truth_values()[-1] == 0.0  # 0 V applied


def test_float_commands_of_other_types_take_the_array_check():
    sim, ref = latm(), latm()
    sim.advance_values([np.float64(2.0)])  # not a Python float: checked as an array
    sim.advance_values((3,))  # an int
    ref.advance(np.array([2.0]))
    ref.advance(np.array([3.0]))
    assert sim.state == ref.state and sim.k == 2 and not sim.safe_state
    sim.advance_values("x")  # not numeric: the safe state, no exception
    assert sim.safe_state and "not numeric" in sim.fault and sim.bad_commands == 1


def test_a_plant_without_float_commands_gets_the_array_path():
    make = lambda: PlantSimulator(build(ReluctancePlantParams, {"seed": 2}))  # noqa: E731
    rng = np.random.default_rng(0)
    commands = (0.3 + 0.05 * rng.standard_normal((200, 2))).tolist() + [[math.nan, 0.0]]
    sim = drive_both(make, commands, list)
    assert not PlantSimulator.float_commands and sim.safe_state


class ArrayOnly:
    """A controller driver without ``step_values`` (run_direct takes its array loop)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.sensor_channels = inner.sensor_channels
        self.command_channels = inner.command_channels
        self.internal_channels = inner.internal_channels

    def step(self, t, y):
        return self.inner.step(t, y)


class Reversed(ArrayOnly):
    """A driver that asks for the sensor channels in the other order (the index path)."""

    def __init__(self, inner) -> None:
        super().__init__(inner)
        self.sensor_channels = tuple(reversed(inner.sensor_channels))

    def step(self, t, y):
        return self.inner.step(t, y[::-1])

    def step_values(self, t, y):
        return self.inner.step_values(t, y[::-1])


@pytest.mark.parametrize("feedforward, test", [("none", "steps"), ("ja", "sine"),
                                               ("nn", "steps")])
def test_run_direct_float_loop_equals_the_array_loop(feedforward, test):
    case = Case(test, feedforward, 25.0, 10.0 if test == "sine" else 0.0, 1.5)
    scenario = load_scenario(*case_overrides(case, Timing(step_hold_s=0.02,
                                                          sine_periods_per_hz=0.2)))
    records = []
    for wrap in (ArrayOnly, lambda c: c, Reversed):
        sim, controller, n = scenario_cores(scenario)
        records.append(run_direct(sim, wrap(controller), n))
    arrays, floats, reordered = records
    assert not hasattr(ArrayOnly, "step_values") and hasattr(Reversed, "step_values")
    for rec in (floats, reordered):
        for name in ("t_ns", "sensors", "truth", "commands", "internals"):
            a, b = getattr(arrays, name), getattr(rec, name)
            assert a.shape == b.shape and a.dtype == b.dtype, name
            np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64), err_msg=name)
        assert rec.fault == arrays.fault
    assert floats.truth.shape == (len(floats.t_ns), len(floats.truth_channels))
    sim, controller, n = scenario_cores(scenario)
    untruthful = run_direct(sim, controller, n, truth=False)
    assert untruthful.truth.shape == (0, len(untruthful.truth_channels))
    np.testing.assert_array_equal(untruthful.internals, floats.internals)


def test_run_direct_float_loop_stops_at_the_safe_state():
    sim, controller, _ = scenario_cores(load_scenario("latm_steps", [
        "hyst_controller.feedforward=none", "hyst_plant.duration_s=0.01"]))

    class Bad(ArrayOnly):
        def step_values(self, t, y):
            u, w = self.inner.step_values(t, y)
            return ((math.nan,) if t >= 0.002 else u), w

    rec = run_direct(sim, Bad(controller), 100)
    assert sim.safe_state and "not finite" in rec.fault
    assert len(rec.t_ns) == 21 and rec.commands.shape == (21, 1)
    assert math.isnan(rec.commands[-1, 0])


def test_a_model_with_checks_of_its_own_keeps_them_on_the_float_path():
    class Narrow(LatmSimulator):
        def _checked(self, u):
            command, reason = super()._checked(u)
            if command is not None and command[0] > 5.0:
                return None, "above 5 V"
            return command, reason

    sim = Narrow(build(LatmPlantParams, {}))
    sim.advance_values((4.0,))
    assert not sim.safe_state
    sim.advance_values((6.0,))  # within the 10 V limit, refused by the model's own check
    assert sim.safe_state and "above 5 V" in sim.fault
