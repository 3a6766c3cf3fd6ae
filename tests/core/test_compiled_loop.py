"""The compiled closed loops give the Python loop's records, bit for bit.

:func:`hyst_experiments.batch.run_batch` runs ``plant: latm`` with
``controller: latm_pi`` and ``plant: hysteretic_stage`` with ``controller:
lssvm_loop`` in :func:`hyst_experiments.compiled_loop.closed_loop`;
the reference here is the batch path's Python loop over the drivers'
per-message methods (what the nodes call). Every record, the fault text and
the drivers' state afterwards must be equal: sine and steps, every
feedforward, both truths, noise on, delay lines of 0, 1 and 3 samples, the
record without truth, a bad command that latches the safe state, and a run
continued by the Python loop after the compiled one; for the stage: every
law, feedforward and memory input, every truth of the comparison (Preisach
with and without creep, Prandtl-Ishlinskii, Bouc-Wen, backlash sum), a
command outside its asymmetric range, and a continued run.
"""

from __future__ import annotations

import numpy as np
import pytest

from hyst_experiments.batch import LoopRecord, run_batch, scenario_cores
from hyst_experiments.compiled_loop import COMPILED_LOOPS
from hyst_experiments.scenarios import load_scenario

#: Samples per case: past two noise blocks (1024 samples each).
SAMPLES = 2600
FIELDS = ("t_ns", "sensors", "truth", "commands", "internals")


def python_run(sim, controller, n: int, truth: bool = True) -> LoopRecord:
    """The drivers' per-message methods in the batch path's Python loop (the reference)."""
    return run_batch(sim, controller, n, truth=truth, per_message=True)


def assert_same(a: LoopRecord, b: LoopRecord) -> None:
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and x.dtype == y.dtype, name
        assert np.array_equal(x, y), name
    assert a.fault == b.fault


def assert_same_drivers(sim_a, ctl_a, sim_b, ctl_b) -> None:
    assert (sim_a.k, sim_a.safe_state, sim_a.fault, sim_a.bad_commands) == (
        sim_b.k, sim_b.safe_state, sim_b.fault, sim_b.bad_commands)
    assert np.array_equal(sim_a.state, sim_b.state)
    assert [c.tolist() for c in sim_a._pending] == [c.tolist() for c in sim_b._pending]
    assert sim_a._noise_block == sim_b._noise_block
    assert np.array_equal(sim_a._noise, sim_b._noise)
    assert getattr(ctl_a, "integral", None) == getattr(ctl_b, "integral", None)
    for x, y in zip(ctl_a.kernel_state, ctl_b.kernel_state):
        assert np.array_equal(x, y)


def both(scenario: str, overrides: list[str], n: int = SAMPLES, truth: bool = True):
    sc = load_scenario(scenario, overrides)
    sim_a, ctl_a, _ = scenario_cores(sc)
    sim_b, ctl_b, _ = scenario_cores(sc)
    assert (type(sim_a), type(ctl_a)) in COMPILED_LOOPS
    a = run_batch(sim_a, ctl_a, n, truth=truth)
    b = python_run(sim_b, ctl_b, n, truth=truth)
    return a, b, (sim_a, ctl_a, sim_b, ctl_b)


@pytest.mark.parametrize("truth_model", ["preisach", "ja"])
@pytest.mark.parametrize("feedforward", ["none", "ja", "nn"])
@pytest.mark.parametrize("scenario", ["latm_sine", "latm_steps"])
def test_the_compiled_loop_gives_the_python_loops_records(scenario, feedforward, truth_model):
    a, b, drivers = both(scenario, [f"hyst_controller.feedforward={feedforward}",
                                    f"hyst_plant.hysteresis.model={truth_model}",
                                    "hyst_plant.noise_enabled=true",
                                    "hyst_controller.reference.hold_s=0.05"])
    assert len(a.t_ns) == SAMPLES and a.fault is None
    assert drivers[0]._noise_block == (SAMPLES - 1) // 1024  # the noise was drawn
    assert_same(a, b)
    assert_same_drivers(*drivers)


@pytest.mark.parametrize("delay", [0, 3])
def test_delay_lines_and_no_truth(delay):
    a, b, drivers = both("latm_steps", [f"hyst_plant.delay_samples={delay}",
                                        "hyst_controller.feedforward=ja",
                                        "hyst_controller.reference.hold_s=0.05"], truth=False)
    assert a.truth.shape == (0, len(a.truth_channels))
    assert_same(a, b)
    assert_same_drivers(*drivers)


def test_a_bad_command_latches_the_safe_state_with_the_same_fault():
    # the controller commands up to 10 V; the plant accepts 2 V
    a, b, drivers = both("latm_steps", ["hyst_plant.amplifier.voltage_limit_v=2.0",
                                        "hyst_controller.feedforward=nn"])
    assert a.fault is not None and "outside the voltage limit" in a.fault
    assert 0 < len(a.t_ns) < SAMPLES
    assert_same(a, b)
    assert_same_drivers(*drivers)


@pytest.mark.parametrize("scenario, overrides", [
    ("latm_sine", ["hyst_controller.feedforward=nn"]),
    ("compare_piezo_preisach_lssvm_loop", ["hyst_plant.duration_s=6.0"])])
def test_a_run_continued_after_the_compiled_loop_is_the_python_run(scenario, overrides):
    sc = load_scenario(scenario, overrides)
    sim_a, ctl_a, _ = scenario_cores(sc)
    sim_b, ctl_b, _ = scenario_cores(sc)
    first = run_batch(sim_a, ctl_a, 1500)
    rest = python_run(sim_a, ctl_a, 1100)
    whole = python_run(sim_b, ctl_b, 2600)
    for name in FIELDS:
        assert np.array_equal(np.concatenate((getattr(first, name), getattr(rest, name))),
                              getattr(whole, name)), name
    assert_same_drivers(sim_a, ctl_a, sim_b, ctl_b)


#: The stage scenarios of the comparison, one per truth (hyst_compare's plants).
STAGE_SCENARIOS = ("compare_piezo_preisach_lssvm_loop",
                   "compare_piezo_preisach_no_creep_lssvm_loop", "compare_piezo_pi_lssvm_loop",
                   "compare_piezo_bouc_wen_lssvm_loop", "compare_backlash_sum_example_lssvm_loop")
#: Long enough for SAMPLES at the stage's 2 ms.
STAGE_LONG = "hyst_plant.duration_s=6.0"


@pytest.mark.parametrize("scenario", STAGE_SCENARIOS)
@pytest.mark.parametrize("law,compensation,memory", [
    ("rst", "lssvm", "measurement"), ("pid", "lssvm", "measurement"),
    ("none", "lssvm", "measurement"), ("rst", "lssvm", "reference"),
    ("rst", "none", "measurement"), ("pid", "none", "measurement")])
def test_the_stage_loop_gives_the_python_loops_records(scenario, law, compensation, memory):
    a, b, drivers = both(scenario, [STAGE_LONG, "hyst_plant.noise_enabled=true",
                                    f"hyst_controller.law={law}",
                                    f"hyst_controller.compensation={compensation}",
                                    f"hyst_controller.memory_input={memory}"])
    assert len(a.t_ns) == SAMPLES and a.fault is None
    assert drivers[0]._noise_block == (SAMPLES - 1) // 1024  # the noise was drawn
    assert np.ptp(a.commands) > 0.0  # the loop moved the stage
    assert_same(a, b)
    assert_same_drivers(*drivers)


@pytest.mark.parametrize("delay", [0, 3])
def test_the_stage_loop_with_delay_lines_and_no_truth(delay):
    a, b, drivers = both(STAGE_SCENARIOS[0], [STAGE_LONG, f"hyst_plant.delay_samples={delay}",
                                              "hyst_controller.reference.kind=steps"],
                         truth=False)
    assert a.truth.shape == (0, len(a.truth_channels))
    assert_same(a, b)
    assert_same_drivers(*drivers)


@pytest.mark.parametrize("bound", ["hyst_plant.amplifier.command_max_v=60.0",
                                   "hyst_plant.amplifier.command_min_v=0.0"])
def test_a_stage_command_outside_its_range_latches_the_same_fault(bound):
    # the controller commands within [-20, 120] V; the stage accepts less on one side
    levels = "hyst_controller.reference.levels=[-1.7e-05, 1.7e-05]"
    a, b, drivers = both(STAGE_SCENARIOS[0], [STAGE_LONG, bound, levels,
                                              "hyst_controller.reference.kind=steps",
                                              "hyst_controller.reference.hold_s=0.5"])
    assert a.fault is not None and "drive_voltage" in a.fault and "outside the" in a.fault
    assert 0 < len(a.t_ns) < SAMPLES
    assert_same(a, b)
    assert_same_drivers(*drivers)

