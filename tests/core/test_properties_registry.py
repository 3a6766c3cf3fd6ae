"""Property-based tests (hypothesis) of every core in the plant and controller registries.

Generic over the registries, so a model or controller added to them is
covered without a new test:

* every plant model, in every variant its choice parameters select (e.g.
  ``configuration``, ``hysteresis.model``), driven by random commands inside
  its accepted range: sensors and truth stay finite, no command is refused;
* every scenario of the bench (plant and controller cores of
  ``config/*.yaml``, the pairs the bench runs), closed loop with random
  disturbances and spikes added to the sensor samples: the controller's
  commands and internals stay finite and inside the plant's accepted range
  (the plant never enters its safe state for a bad command);
* every registered controller, with its default parameters, fed random
  finite sensor samples: finite commands and internals, the right sizes.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyst_controller_node.core.registry import CONTROLLERS
from hyst_common.params import build, describe
from hyst_plant_node.core.registry import PLANT_MODELS

#: Fixed examples in the test suite (reproducible); random ones when the reliability
#: report (hyst_reliability) sets HYST_HYPOTHESIS_RANDOM=1 for its repetitions.
DERANDOMIZE = os.environ.get("HYST_HYPOTHESIS_RANDOM") != "1"
FEW = settings(max_examples=8, deadline=None, derandomize=DERANDOMIZE)
#: Samples of each closed-loop example (a few sample times of every loop).
STEPS = 300


def _variants() -> list[tuple[str, dict]]:
    """Every plant model with its defaults, and once per value of each choice parameter."""
    out = []
    for name, entry in PLANT_MODELS.items():
        out.append((name, {}))
        for info in describe(entry.params):
            for choice in info.choices:
                if choice != info.default:
                    out.append((name, {info.name: choice}))
    return out


def _command_range(params) -> tuple[float, float]:
    """The commands the plant accepts: ``amplifier.command_min_v/max_v`` or +-voltage limit."""
    amp = getattr(params, "amplifier", None)
    if amp is not None and hasattr(amp, "command_min_v"):
        return amp.command_min_v, amp.command_max_v
    if amp is not None and hasattr(amp, "voltage_limit_v"):
        return -amp.voltage_limit_v, amp.voltage_limit_v
    return -10.0, 10.0


def _plant_params(name: str, values: dict, **extra):
    entry = PLANT_MODELS[name]
    return build(entry.params, {**values, **extra})


@FEW
@given(data=st.data(), seed=st.integers(0, 2**31 - 1))
@pytest.mark.parametrize("name, values", _variants(),
                         ids=lambda v: v if isinstance(v, str) else
                         ",".join(f"{k}={x}" for k, x in v.items()) or "defaults")
def test_every_plant_variant_stays_finite_under_any_valid_command(name, values, data, seed):
    p = _plant_params(name, values, seed=seed)
    sim = PLANT_MODELS[name].simulator(p)
    lo, hi = _command_range(p)
    n = len(sim.command_channels)
    u = data.draw(st.lists(st.lists(st.floats(lo, hi), min_size=n, max_size=n),
                           min_size=1, max_size=40))
    for row in u:
        for _ in range(5):  # hold each command a few samples: the plant responds
            sim.advance(np.array(row))
            assert np.all(np.isfinite(sim.measure())) and np.all(np.isfinite(sim.truth()))
    assert sim.bad_commands == 0 and not sim.safe_state, sim.fault


def _scenarios() -> list[str]:
    from hyst_experiments.scenarios import config_dir
    return sorted(p.stem for p in Path(config_dir()).glob("*.yaml"))


@pytest.mark.parametrize("scenario", _scenarios())
def test_every_scenario_loop_stays_finite_with_disturbed_sensors(scenario):
    """Sensor samples y (1 + relative n) + spikes of `spike` times the running |y| scale."""
    from hyst_experiments.batch import scenario_cores
    from hyst_experiments.scenarios import load_scenario
    sc = load_scenario(scenario)
    scenario_cores(sc)  # a scenario that cannot be built fails here, once

    @FEW
    @given(seed=st.integers(0, 2**31 - 1), relative=st.floats(0.0, 0.5),
           spike_every=st.integers(5, 200), spike=st.floats(-10.0, 10.0))
    def disturbed_loop(seed, relative, spike_every, spike):
        sim, ctl, n = scenario_cores(sc)
        index = [sim.sensor_channels.index(c) for c in ctl.sensor_channels]
        lo, hi = _command_range(sim.params)
        rng = np.random.default_rng(seed)
        scale = np.full(len(index), 1e-12)
        for k in range(min(n, STEPS)):
            y = sim.measure()[index]
            scale = np.maximum(scale, np.abs(y))
            y = y * (1.0 + relative * rng.standard_normal(y.size))
            if k % spike_every == spike_every - 1:
                y = y + spike * scale
            u, internals = ctl.step(sim.t_ns * 1e-9, y)
            u = np.asarray(u, dtype=float)
            assert u.shape == (len(ctl.command_channels),) and np.all(np.isfinite(u)), (k, u)
            assert np.all((u >= lo) & (u <= hi)), (k, u, (lo, hi))
            assert np.all(np.isfinite(np.asarray(internals, dtype=float))), k
            sim.advance(u)
            assert np.all(np.isfinite(sim.measure())), k
        assert sim.bad_commands == 0, sim.fault

    disturbed_loop()


@FEW
@given(data=st.data(), t0=st.floats(0.0, 10.0))
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_every_controller_answers_any_finite_sample_finitely(name, data, t0):
    """Default parameters, random finite samples of moderate size, then extremes."""
    try:
        ctl = CONTROLLERS[name].driver(CONTROLLERS[name].params())
    except (FileNotFoundError, ValueError) as e:  # needs a model file or scenario values
        pytest.skip(f"{name} has no usable defaults on its own: {e}")
    m = len(ctl.sensor_channels)
    samples = data.draw(st.lists(st.lists(st.floats(-1e3, 1e3), min_size=m, max_size=m),
                                 min_size=1, max_size=30))
    samples += [[1e12] * m, [-1e12] * m, [0.0] * m]
    dt = 1e-3
    for k, y in enumerate(samples):
        u, internals = ctl.step(t0 + k * dt, np.array(y))
        u = np.asarray(u, dtype=float)
        assert u.shape == (len(ctl.command_channels),) and np.all(np.isfinite(u)), (k, y, u)
        w = np.asarray(internals, dtype=float)
        assert w.shape == (len(ctl.internal_channels),) and np.all(np.isfinite(w)), (k, y, w)


def test_every_registered_core_is_exercised_by_a_scenario_or_its_defaults():
    """No registered controller escapes the tests above: a scenario runs it, or its defaults do."""
    from hyst_experiments.scenarios import load_scenario
    used = {load_scenario(s).resolved["hyst_controller"]["controller"] for s in _scenarios()}
    assert used <= set(CONTROLLERS)
    for name in set(CONTROLLERS) - used:
        CONTROLLERS[name].driver(CONTROLLERS[name].params())  # raises if it cannot run
    assert {n for n, _ in _variants()} == set(PLANT_MODELS)
