"""One path for parameters: scenario file -> one build -> params file -> the same sets."""

from __future__ import annotations

import yaml

from hyst_common.params import as_tree, build, describe, dotted, flatten, nested
from hyst_experiments.batch import scenario_cores
from hyst_experiments.scenarios import CONTROLLER, PLANT, load_scenario, write_params_file


def test_the_params_file_holds_the_sets_built_once(tmp_path):
    sc = load_scenario("reluctance_stage_move", ["hyst_plant.bench.realtime.priority=7"])
    doc = yaml.safe_load(write_params_file(sc, tmp_path / "p.yaml",
                                           {PLANT: {"bench.clock_mode": "wallclock"}})
                         .read_text())
    plant = doc[PLANT]["ros__parameters"]  # nested, as the scenario file (and the bag)
    assert plant["bench"]["realtime"]["priority"] == 7
    assert plant["bench"]["clock_mode"] == "wallclock"
    for section, sets in sc.sets.items():
        values = dotted(doc[section]["ros__parameters"])  # as rcl reads the file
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


def test_as_tree_is_the_nested_flatten():
    sc = load_scenario("reluctance_stage_move")
    for prefix, built in sc.sets[PLANT]:
        flat = {k: list(v) if isinstance(v, tuple) else v
                for k, v in flatten(built, prefix).items()}
        assert dotted(as_tree(built, prefix)) == flat
