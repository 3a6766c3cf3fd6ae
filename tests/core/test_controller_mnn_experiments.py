"""The reluctance experiments' analysis, the experiment-type check, and (slow) the goals.

The slow tests run liu2014's two experiments on the batch path (the graph's
numbers bit for bit) with and without the MNN and check the project's goals.
"""

import numpy as np
import pytest

from hyst_experiments.analysis.reluctance import force_error_figures, settling_time
from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.scenarios import ExperimentParams, load_scenario
from hyst_common.params import ParameterError, build


def test_experiment_type_must_have_an_analysis():
    assert build(ExperimentParams, {"analysis": "force_tracking"}).analysis == "force_tracking"
    assert build(ExperimentParams, {}).analysis == ""
    with pytest.raises(ParameterError, match="'analysis' = 'nonsense' is not one of"):
        build(ExperimentParams, {"analysis": "nonsense"})


def test_settling_time():
    t = np.arange(0.0, 0.1, 0.001)
    e = np.where(t < 0.03, 2e-6, 0.5e-6)
    e[45] = -1.5e-6
    assert settling_time(t, e, 0.0, 0.1) == pytest.approx(0.046)
    assert settling_time(t, e, 0.05, 0.1) == pytest.approx(0.05)     # inside from the start
    assert settling_time(t, e, 0.0, 0.02) is None                    # never inside
    assert settling_time(t, e, 0.2, 0.3) is None                     # no samples


def test_force_error_figures():
    t = np.linspace(0.0, 4.0, 4001)
    ref = 50.0 * t
    force = ref - np.where(t < 1.0, 1.0, 0.02)
    f = force_error_figures(t, ref, force)
    assert f["max_abs_error_n"] == pytest.approx(1.0)
    assert f["max_abs_error_after_transient_n"] == pytest.approx(0.02)
    assert f["ratio_max"] < 1.0 < f["ratio_min"] + 0.01


def _stage(comp, seed=0):
    sc = load_scenario("reluctance_stage_move", [f"hyst_controller.compensation={comp}",
                                                 f"hyst_plant.seed={seed}"])
    rec = run_batch(*scenario_cores(sc))
    t = rec.t_ns * 1e-9
    e = rec.internals[:, rec.internal_channels.index("ref_position")] \
        - rec.truth[:, rec.truth_channels.index("true_position")]
    return t, e, scenario_cores(sc)[1].plan


@pytest.mark.slow
def test_force_tracking_goal_with_the_mnn():
    out = {}
    for comp in ("none", "mnn"):
        sc = load_scenario("reluctance_force_tracking", [f"hyst_controller.compensation={comp}"])
        rec = run_batch(*scenario_cores(sc))
        ref = rec.internals[:, rec.internal_channels.index("ref_force")]
        force = rec.truth[:, rec.truth_channels.index("actuator1_force")]
        out[comp] = force_error_figures(rec.t_ns * 1e-9, ref, force)
    assert out["none"]["max_abs_error_after_transient_n"] > 1.0
    assert out["mnn"]["max_abs_error_after_transient_n"] <= 0.05


@pytest.mark.slow
def test_stage_settling_ratios_reach_the_papers():
    settle = {}
    for comp in ("none", "mnn"):
        t, e, plan = _stage(comp)
        # a segment still outside 1 um at its end settles at its end at the earliest
        cv = settling_time(t, e, plan.t_accel_end_s, plan.t_decel_start_s)
        stop = settling_time(t, e, plan.t_decel_end_s, np.inf)
        settle[comp] = [(plan.t_decel_start_s if cv is None else cv) - plan.t_accel_start_s,
                        stop - plan.t_accel_start_s]
    assert settle["mnn"][0] == pytest.approx(plan.t_accel_end_s - plan.t_accel_start_s)
    assert settle["none"][0] / settle["mnn"][0] >= 0.0198 / 0.015
    assert settle["none"][1] / settle["mnn"][1] >= 0.05945 / 0.0516
