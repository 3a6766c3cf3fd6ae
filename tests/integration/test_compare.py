"""``hyst_compare``: applicability, tuned values only, one case through the batch path, report."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from hyst_results import compare
from hyst_results.compare import cases, tune
from hyst_controller_node.core.registry import CONTROLLERS

PLANTS = {p.name: p for p in compare.PLANTS}


def test_applicability_rule():
    ok, why = compare.applies("open_loop_signal", PLANTS["piezo_pi"])
    assert not ok and "not a SISO loop" in why
    loops = [n for n, m in CONTROLLERS.items() if compare.is_siso_loop(m.params)]
    assert loops, "no SISO compensator registered"
    for v in compare.variants():
        ok, why = compare.applies(v, PLANTS["latm"])
        assert not ok and "encoder_angle" in why
        ok, why = compare.applies(v, PLANTS["backlash_sum_example"])
        assert ok, why
        ok, why = compare.applies(v, PLANTS["piezo_pi"])
        assert ok == (v.name not in cases.METHOD_LIMITS), (v.name, why)
    ok, why = compare.applies(cases.VARIANTS[5], PLANTS["piezo_bouc_wen"])
    assert cases.VARIANTS[5].controller == "pseudo_control" and not ok
    assert "relative degree 0" in why
    assert {v.controller for v in compare.variants()} == set(loops)


def test_tuning_reference_is_not_a_test_reference():
    for p in compare.PLANTS:
        if p.tuning_reference is not None:
            assert all(p.tuning_reference.values != r.values for r in p.references)


def test_committed_tuned_scenarios_are_for_their_plant():
    """Every applicable (controller, plant) has a tuned file whose plant is that plant."""
    from hyst_experiments.scenarios import PLANT, load_scenario
    for p in compare.PLANTS:
        if p.tuning_reference is None:
            continue
        for controller in {v.controller for v in compare.variants() if compare.applies(v, p)[0]}:
            path = cases.tuned_scenario_path(controller, p)
            assert path.exists(), f"{path.name}: run hyst_compare --identify"
            plant = load_scenario(str(path)).resolved[PLANT]
            ref = load_scenario(p.scenario, p.override_list()).resolved[PLANT]
            assert {k: v for k, v in plant.items() if k not in ("duration_s", "seed")} == \
                {k: v for k, v in ref.items() if k not in ("duration_s", "seed")}
            values = cases.tuning(controller, p)[1]
            files = [v for k, v in values.items() if k.endswith("model_file") and v]
            assert all(p.model_stem in f for f in files), files


def test_run_case_is_the_batch_path_of_its_scenario(tmp_path):
    """The metrics of a case are those of its scenario file run by run_batch."""
    from hyst_experiments.batch import run_batch, scenario_cores
    from hyst_experiments.scenarios import load_scenario
    from hyst_controller_node.core.references import ReferenceParams, reference
    plant = PLANTS["piezo_pi"]
    ref = plant.references[1]
    variant = cases.VARIANTS[0]
    name, values = compare.tuning(variant.controller, plant)
    assert name == "compare_piezo_pi_lssvm_loop"
    row = compare.run_case(variant, plant, ref, tmp_path, 1.0, values, name)
    assert row["status"] == "ok", row["reason"]
    sc = load_scenario(str(compare.case_scenario(variant, plant, ref, tmp_path, 1.0, values)))
    rec = run_batch(*scenario_cores(sc))
    t = rec.t_ns * 1e-9
    rp = ReferenceParams(**{k: (tuple(v) if isinstance(v, list) else v)
                            for k, v in ref.values.items()})
    e = np.array([reference(tk, rp)[0] for tk in t]) - rec.truth[:, 0]
    e = e[t >= plant.settle_s]
    assert row["samples"] == 500
    assert row["rmse"] == np.sqrt(np.mean(e * e)) and row["max_error"] == np.max(np.abs(e))


def test_grid_search_and_tuned_scenario(tmp_path):
    """A two-point PID grid on the example plant picks the lower RMSE; the file loads."""
    from hyst_experiments.scenarios import CONTROLLER, load_scenario
    plant = PLANTS["backlash_sum_example"]
    short = cases.RefCase("short tuning", plant.tuning_reference.values, 3.0)
    plant3 = dataclasses.replace(plant, tuning_reference=short)
    grid = [{"law": "pid", "pid.kp": 3.0, "pid.ki": 30.0, "pid.kd": 0.3},
            {"law": "pid", "pid.kp": 0.0, "pid.ki": 0.0, "pid.kd": 0.0}]
    best, rows = tune.grid_search("pseudo_control", plant3, {}, grid, tmp_path)
    assert len(rows) == 2 and rows[0]["rmse"] < rows[1]["rmse"] and best == grid[0]
    path = tune.write_tuned_scenario("pseudo_control", plant3, best, tmp_path)
    assert path.name == "compare_backlash_sum_example_pseudo_control.yaml"
    resolved = load_scenario(str(path)).resolved[CONTROLLER]
    assert resolved["pid.kp"] == 3.0 and resolved["reference.kind"] == "reversals"
    assert compare.tuning("pseudo_control", plant3, tmp_path)[1]["pid.ki"] == 30.0


def test_untuned_pairs_are_not_run_and_the_report(tmp_path):
    """Without tuned files nothing runs with another plant's values; the report says so."""
    name = "PID of the hysteretic-operator paper"
    out = tmp_path / "out"
    assert compare.main(["--quick", "--only", name, "--out", str(out), "--config-dir",
                         str(tmp_path / "empty"), "--report", str(tmp_path / "docs")]) == 0
    results = json.loads((out / "results.json").read_text())
    rows = results["cases"]
    assert rows and all(r["status"] == "untuned" and r["variant"] == name for r in rows)
    assert {r["plant"] for r in rows} == {"backlash_sum_example"}
    fig = results["plants"]["piezo_pi"]
    assert abs(fig["span"] - 35e-6) < 0.1e-6 and 0.05 < fig["loop_width_fraction"] < 0.3
    fig = results["plants"]["piezo_preisach"]  # the creep adds to the hysteresis' 35 um
    assert 35e-6 < fig["span"] < 37e-6 and 0.05 < fig["loop_width_fraction"] < 0.3
    md = (tmp_path / "docs" / "compare.md").read_text()
    assert "## Applicability" in md and "untuned" in md and "0.0186 um" in md
    assert "baseline of its pseudo-control" in md


def test_quick_run_with_the_committed_tuning(tmp_path):
    name = "variable phaser"
    out = tmp_path / "out"
    assert compare.main(["--quick", "--only", name, "--out", str(out)]) == 0
    rows = json.loads((out / "results.json").read_text())["cases"]
    assert {r["plant"] for r in rows} == {"piezo_preisach", "piezo_preisach_no_creep",
                                          "piezo_pi", "piezo_bouc_wen", "backlash_sum_example"}
    for r in rows:
        assert r["status"] == "ok", r["reason"]
        assert r["tuning"] == f"compare_{r['plant']}_phaser"
        assert np.isfinite(r["rmse"]) and 0 < r["mae"] <= r["rmse"] <= r["max_error"]


@pytest.mark.slow
def test_identify_quick_writes_what_the_comparison_runs(tmp_path):
    """``--identify --quick`` on the example plant: tuned files and models the cases load."""
    cfg, models = tmp_path / "cfg", tmp_path / "models"
    assert compare.main(["--identify", "--quick", "--identify-plants", "backlash_sum_example",
                         "--config-dir", str(cfg), "--models-dir", str(models)]) == 0
    names = sorted(p.name for p in cfg.glob("*.yaml"))
    assert names == ["compare_backlash_sum_example_lssvm_loop.yaml",
                     "compare_backlash_sum_example_phaser.yaml",
                     "compare_backlash_sum_example_pseudo_control.yaml"]
    summary = json.loads((models / tune.SUMMARY_FILE).read_text())
    ident = summary["plants"]["backlash_sum_example"]["lssvm_loop"]["identification"]
    assert ident["design_plant_sample_time_s"] == 0.001
    out = tmp_path / "out"
    assert compare.main(["--quick", "--only", "RST-LSSVM", "variable phaser", "--out", str(out),
                         "--config-dir", str(cfg), "--models-dir", str(models)]) == 0
    rows = [r for r in json.loads((out / "results.json").read_text())["cases"]
            if r["plant"] == "backlash_sum_example"]
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows), rows


def test_cross_class_table_marks_the_own_class():
    """The cross-class table: one row per compensator, bold where the truth is its own class."""
    import importlib
    report = importlib.import_module("hyst_results.compare.report")
    rows = [{"plant": p, "variant": v, "status": "ok", "rmse": r * 1e-9, "mae": r * 1e-9,
             "max_error": 2 * r * 1e-9, "tuning": "t", "reference": "ref"}
            for p in ("piezo_preisach", "piezo_pi")
            for v, r in (("RST-LSSVM", 8.0), ("variable phaser", 150.0))]
    lines = report._cross_class_section({}, report.rankings(rows))
    text = "\n".join(lines)
    assert "## Every compensator on every plant truth" in text
    lssvm = next(line for line in lines if line.startswith("| RST-LSSVM |"))
    cells = [c.strip() for c in lssvm.strip("|").split("|")]
    assert "stop operators" in cells[1]
    assert cells[2] == "8 (1/2)" and cells[3] == "**8 (1/2)**"  # preisach, pi
    phaser = next(line for line in lines if line.startswith("| variable phaser |"))
    assert "**" not in phaser and "150 (2/2)" in phaser


def test_the_creep_split_separates_creep_from_the_hysteresis_class():
    """The no-creep Preisach plant is the default truth without creep; the split's factors."""
    import importlib
    from hyst_experiments.scenarios import PLANT, load_scenario
    report = importlib.import_module("hyst_results.compare.report")
    default, no_creep, pi = (PLANTS[n] for n in report.CREEP_SPLIT)
    resolved = {p.name: load_scenario(p.scenario, p.override_list()).resolved[PLANT]
                for p in (default, no_creep, pi)}
    creep = {k: v for k, v in resolved[pi.name].items() if k.startswith("creep.")}
    assert creep and all(resolved[no_creep.name][k] == v for k, v in creep.items())
    core = {k: v for k, v in resolved[default.name].items() if k.startswith("hysteresis.")}
    assert core["hysteresis.model"] == "preisach"
    assert all(resolved[no_creep.name][k] == v for k, v in core.items())
    assert resolved[default.name]["creep.gains"] != creep["creep.gains"]
    rmse = {(default.name, "RST-LSSVM"): 1000.0, (no_creep.name, "RST-LSSVM"): 250.0,
            (pi.name, "RST-LSSVM"): 10.0, (default.name, "variable phaser"): 1400.0,
            (no_creep.name, "variable phaser"): 200.0, (pi.name, "variable phaser"): 190.0}
    rows = [{"plant": p, "variant": v, "status": "ok", "rmse": r * 1e-9, "mae": r * 1e-9,
             "max_error": 2 * r * 1e-9, "tuning": "t", "reference": "ref"}
            for (p, v), r in rmse.items()]
    text = "\n".join(report._creep_split_section(report.rankings(rows)))
    assert "| RST-LSSVM | 10 | 250 | 1000 | 25 | 4 |" in text
    assert "| variable phaser | 190 | 200 | 1400 | 1.05 | 7 |" in text
    assert "creep multiplies the mean RMSE by 5.5 (median; 4 to 7)" in text
    assert "the creep factor is the larger one (further from 1) for 1 of them " \
           "(variable phaser)." in text
    assert report._creep_split_section(report.rankings(rows[:2])) == []
    assert "Left out" not in text
    failed = [{**r, "status": "failed"} if (r["plant"], r["variant"]) == (pi.name, "RST-LSSVM")
              else r for r in rows]
    zero = [{**r, "rmse": 0.0} if (r["plant"], r["variant"]) == (no_creep.name, "RST-LSSVM")
            else r for r in rows]
    for changed, why in ((failed, f"1 failed case(s) on `{pi.name}`"),
                         (zero, f"zero RMSE on `{no_creep.name}`")):
        text = "\n".join(report._creep_split_section(report.rankings(changed)))
        assert f"Left out: RST-LSSVM ({why})" in text and "| RST-LSSVM |" not in text


def test_a_partial_identification_keeps_the_other_plants_and_says_when():
    """``--identify-plants``: the summary keeps the other plants, the report both runs."""
    import importlib
    report = importlib.import_module("hyst_results.compare.report")
    old = {"date": "2026-01-01 00:00 UTC", "wall_s": 100.0, "quick": False,
           "plants": {"a": {"x": 1}, "b": {"x": 2}}}
    new = {"date": "2026-01-02 00:00 UTC", "wall_s": 10.0, "quick": False,
           "plants": {"b": {"x": 3}}}
    merged = tune.merged_summary(old, new)
    assert merged["plants"] == {"a": {"x": 1}, "b": {"x": 3}}
    assert [(r["date"], r["plants"]) for r in merged["runs"]] == [
        ("2026-01-01 00:00 UTC", ["a"]), ("2026-01-02 00:00 UTC", ["b"])]
    again = tune.merged_summary(merged, {**new, "plants": {"a": {"x": 4}}})
    assert [r["plants"] for r in again["runs"]] == [["b"], ["a"]]
    text = "\n".join(report._tuning_section({**merged, "plants": {}}))
    assert "(2026-01-01 00:00 UTC, 100 s: `a`; 2026-01-02 00:00 UTC, 10 s: `b`)" in text


def test_an_older_summary_without_date_or_time_merges_and_renders_as_unknown():
    """A summary written before ``date``/``wall_s`` existed: no KeyError, said unknown."""
    import importlib
    report = importlib.import_module("hyst_results.compare.report")
    old = {"plants": {"a": {"x": 1}}}
    new = {"date": "2026-01-02 00:00 UTC", "wall_s": 10.0, "plants": {"b": {"x": 3}}}
    merged = tune.merged_summary(old, new)
    assert merged["runs"][0] == {"date": "unknown", "wall_s": "unknown", "quick": False,
                                 "plants": ["a"]}
    text = "\n".join(report._tuning_section({**merged, "plants": {}}))
    assert "(unknown, time unknown: `a`; 2026-01-02 00:00 UTC, 10 s: `b`)" in text
    assert "(unknown, time unknown)" in "\n".join(report._tuning_section(old))
