"""The batch path (:func:`hyst_experiments.batch.run_batch`) and the plant's command check.

Channel selection by name, the record without truth, the stop at the safe
state, and commands of any sequence type (tuples and lists of floats or
ints from the controllers, non-numeric values latching the safe state).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hyst_experiments.batch import run_batch, scenario_cores
from hyst_results.latm import Case, Timing, case_overrides
from hyst_experiments.scenarios import load_scenario
from hyst_common.params import build
from hyst_plant_node.core.latm import LatmPlantParams, LatmSimulator


class Wrapped:
    """A controller driver that forwards to another."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.sensor_channels = inner.sensor_channels
        self.command_channels = inner.command_channels
        self.internal_channels = inner.internal_channels

    def step(self, t, y):
        return self.inner.step(t, y)


class Reversed(Wrapped):
    """A driver that asks for the sensor channels in the other order (the index path)."""

    def __init__(self, inner) -> None:
        super().__init__(inner)
        self.sensor_channels = tuple(reversed(inner.sensor_channels))

    def step(self, t, y):
        return self.inner.step(t, y[::-1])


@pytest.mark.parametrize("feedforward, test", [("none", "steps"), ("ja", "sine")])
def test_run_batch_selects_the_controllers_channels_by_name(feedforward, test):
    case = Case(test, feedforward, 25.0, 10.0 if test == "sine" else 0.0, 1.5)
    scenario = load_scenario(*case_overrides(case, Timing(step_hold_s=0.02,
                                                          sine_periods_per_hz=0.2)))
    records = []
    for wrap in (lambda c: c, Reversed):
        sim, controller, n = scenario_cores(scenario)
        records.append(run_batch(sim, wrap(controller), n))
    plain, reordered = records
    for name in ("t_ns", "sensors", "truth", "commands", "internals"):
        a, b = getattr(plain, name), getattr(reordered, name)
        assert a.shape == b.shape and a.dtype == b.dtype, name
        np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64), err_msg=name)
    assert plain.truth.shape == (len(plain.t_ns), len(plain.truth_channels))
    sim, controller, n = scenario_cores(scenario)
    untruthful = run_batch(sim, controller, n, truth=False)
    assert untruthful.truth.shape == (0, len(untruthful.truth_channels))
    np.testing.assert_array_equal(untruthful.internals, plain.internals)


def test_run_batch_stops_at_the_safe_state():
    sim, controller, _ = scenario_cores(load_scenario("latm_steps", [
        "hyst_controller.feedforward=none", "hyst_plant.duration_s=0.01"]))

    class Bad(Wrapped):
        def step(self, t, y):
            u, w = self.inner.step(t, y)
            return ((math.nan,) if t >= 0.002 else u), w

    rec = run_batch(sim, Bad(controller), 100)
    assert sim.safe_state and "not finite" in rec.fault
    assert len(rec.t_ns) == 21 and rec.commands.shape == (21, 1)
    assert math.isnan(rec.commands[-1, 0])


def latm(**values) -> LatmSimulator:
    return LatmSimulator(build(LatmPlantParams, {"backlash.width_a": 0.02, **values}))


@pytest.mark.parametrize("bad, what", [
    ((math.nan,), "not finite"), ((10.5,), "voltage limit"), ([-math.inf], "not finite"),
    ((1.0, 2.0), "shape"), ((), "shape"), ("x", "not numeric")])
def test_a_bad_command_of_any_sequence_type_latches_the_safe_state(bad, what):
    sim = latm()
    for _ in range(5):
        sim.advance((1.0,))
    sim.advance(bad)
    for _ in range(5):
        sim.advance((2.0,))
    assert sim.safe_state and what in sim.fault and sim.bad_commands == 1
    assert sim.truth()[-1] == 0.0  # 0 V applied


def test_commands_of_other_number_types_are_the_same_volts():
    sim, ref = latm(), latm()
    sim.advance([np.float64(2.0)])
    sim.advance((3,))  # an int
    ref.advance(np.array([2.0]))
    ref.advance(np.array([3.0]))
    np.testing.assert_array_equal(sim.state, ref.state)
    assert sim.k == 2 and not sim.safe_state


def test_a_model_with_checks_of_its_own_keeps_them():
    class Narrow(LatmSimulator):
        def _checked(self, u):
            command, reason = super()._checked(u)
            if command is not None and command[0] > 5.0:
                return None, "above 5 V"
            return command, reason

    sim = Narrow(build(LatmPlantParams, {}))
    sim.advance((4.0,))
    assert not sim.safe_state
    sim.advance((6.0,))  # within the 10 V limit, refused by the model's own check
    assert sim.safe_state and "above 5 V" in sim.fault
