"""One path for parameters: scenario file -> one build -> params file -> the same sets."""

from __future__ import annotations

import yaml

from hyst_common.params import build, describe, dotted, nested
from hyst_experiments.batch import scenario_cores
from hyst_experiments.scenarios import CONTROLLER, PLANT, load_scenario, write_params_file


def test_the_params_file_holds_the_sets_built_once_by_dotted_name(tmp_path):
    sc = load_scenario("reluctance_stage_move", ["hyst_plant.bench.realtime.priority=7"])
    doc = yaml.safe_load(write_params_file(sc, tmp_path / "p.yaml",
                                           {PLANT: {"bench.clock_mode": "wallclock"}})
                         .read_text())
    plant = doc[PLANT]["ros__parameters"]
    assert plant["bench.realtime.priority"] == 7 and plant["bench.clock_mode"] == "wallclock"
    assert all(not isinstance(v, dict) for v in plant.values())  # no nesting: dotted names
    for section, sets in sc.sets.items():
        values = doc[section]["ros__parameters"]
        for prefix, built in sets:
            names = {i.name for i in describe(type(built), prefix)}
            if section == PLANT and prefix == "bench":
                values = {**values, "bench.clock_mode": built.clock_mode}
            rebuilt = build(type(built), {k: v for k, v in values.items() if k in names},
                            prefix)
            assert rebuilt == built  # what a node declares and builds is the runner's set


def test_the_batch_path_takes_the_built_sets():
    sc = load_scenario("reluctance_stage_move")
    sim, controller, n = scenario_cores(sc)
    assert sim.params is sc.parameter_set(PLANT, type(sim.params))
    assert n == sim.n_samples and controller is not None
    assert sc.resolved[CONTROLLER]["controller"]


def test_dotted_and_nested_are_inverse():
    tree = {"a": 1, "b": {"c": [1.0, 2.0], "d": {"e": "x"}}}
    assert dotted(tree) == {"a": 1, "b.c": [1.0, 2.0], "b.d.e": "x"}
    assert nested(dotted(tree)) == tree
