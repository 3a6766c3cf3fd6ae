"""The node graph in lockstep gives the same samples, bit for bit, as the cores in a loop."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hyst_experiments import runner as experiment
from hyst_recorder.bag import read_channel_vectors
from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.scenarios import load_scenario
from hyst_common import topics

pytestmark = pytest.mark.ros

#: Shorter than the default scenario to keep the test quick; noise stays on.
OVERRIDES = ["hyst_plant.duration_s=0.2", "hyst_plant.seed=7"]


@pytest.mark.parametrize("scenario, executor, compensation", [
    ("reluctance_stage_move", "single_threaded", "none"),
    ("reluctance_stage_move", "events", "none"),
    ("reluctance_force_tracking", "single_threaded", "none"),
    ("reluctance_stage_move", "events", "mnn"),
    ("reluctance_force_tracking", "events", "mnn"),
])
def test_composed_graph_equals_direct_loop(tmp_path, capsys, scenario, executor, compensation):
    overrides = OVERRIDES
    if scenario == "reluctance_force_tracking":
        overrides = ["hyst_plant.duration_s=0.5", "hyst_plant.seed=7"]
    overrides = overrides + [f"hyst_controller.compensation={compensation}"]
    args = [scenario, "--launch", "composed", "--executor", executor, "--bags-dir",
            str(tmp_path), "--run-name", "run", "--json"] \
        + [a for o in overrides for a in ("--set", o)]
    assert experiment.main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["state"] == "finished"

    sim, controller, n = scenario_cores(load_scenario(scenario, overrides))
    direct = run_batch(sim, controller, n)
    bag = tmp_path / "run"
    for topic, values, names in [
            (topics.SENSORS, direct.sensors, direct.sensor_channels),
            (topics.TRUTH, direct.truth, direct.truth_channels),
            (topics.COMMAND, direct.commands, direct.command_channels),
            (topics.INTERNALS, direct.internals, direct.internal_channels)]:
        recorded = read_channel_vectors(bag, topic)
        assert recorded.names == names, topic
        np.testing.assert_array_equal(recorded.t_ns, direct.t_ns, err_msg=topic)
        # bit for bit: compare the float64 bit patterns, not values with a tolerance
        np.testing.assert_array_equal(recorded.values.view(np.int64), values.view(np.int64),
                                      err_msg=topic)
    assert len(direct.t_ns) == n == summary["steps"]
