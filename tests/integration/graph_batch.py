"""Shared check of the SISO-loop integration tests: a scenario through the composed node graph
records, bit for bit, what the batch path computes."""

from __future__ import annotations

import json

import numpy as np

from hyst_experiments import runner as experiment
from hyst_recorder.bag import read_channel_vectors
from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.scenarios import load_scenario
from hyst_common import topics


def graph_equals_batch(tmp_path, capsys, scenario: str, overrides: list[str],
                       with_truth: bool = True):
    """Run ``scenario`` through the graph into ``tmp_path/run`` and through ``run_batch``.

    Every recorded channel vector of ``/bench/sensors``, ``/bench/command``,
    ``/controller/internals`` (and ``/bench/truth`` with ``with_truth``)
    must equal the batch path's bit for bit. Returns the batch record.
    """
    args = [scenario, "--launch", "composed", "--executor", "events", "--bags-dir",
            str(tmp_path), "--run-name", "run", "--json"] \
        + [a for o in overrides for a in ("--set", o)]
    assert experiment.main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["state"] == "finished"
    sim, controller, n = scenario_cores(load_scenario(scenario, overrides))
    direct = run_batch(sim, controller, n)
    assert len(direct.t_ns) == n == summary["steps"]
    checked = [(topics.SENSORS, direct.sensors, direct.sensor_channels),
               (topics.COMMAND, direct.commands, direct.command_channels),
               (topics.INTERNALS, direct.internals, direct.internal_channels)]
    if with_truth:
        checked.append((topics.TRUTH, direct.truth, direct.truth_channels))
    for topic, values, names in checked:
        recorded = read_channel_vectors(tmp_path / "run", topic)
        assert recorded.names == names, topic
        np.testing.assert_array_equal(recorded.t_ns, direct.t_ns, err_msg=topic)
        np.testing.assert_array_equal(recorded.values.view(np.int64), values.view(np.int64),
                                      err_msg=topic)
    return direct
