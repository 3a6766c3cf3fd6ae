"""``hyst_truth_sensitivity``: the family of LATM truths, its cache and its bad input.

The family holds A (the defaults at bed3409), B (the installed defaults) and
hybrids that differ from their base in one parameter group only; a truth
whose result file matches its parameters and budget is not run again; bad
input exits with 2 and one line. The real runs (minutes per truth) are the
command's, recorded in ``docs/results/latm_truth_sensitivity.md``; one
tiny-budget run of a truth is ``slow``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess

import pytest

from hyst_common.params import flatten
from hyst_identification.calibrate_truth import loop_check
from hyst_identification.latm_truths import (COORDINATES, GROUPS, KAPPA, TRUTH_A,
                                             fit_coordinates, hybrid, mean_field_fraction,
                                             truth_a, truth_b)
from hyst_plant_node.core.latm import LatmPreisachParams
from hyst_results import truth_sensitivity as ts


def test_the_family_holds_a_b_and_one_hybrid_per_group():
    names = [s.name for s in ts.FAMILY]
    assert len(set(names)) == len(names)
    assert names[:3] == ["A", "B", "B_mean_field_of_A"]  # the likeliest cause runs early
    assert {f"B_{g}_of_A" for g in GROUPS} <= set(names)
    specs = {s.name: s for s in ts.FAMILY}
    a = specs["A"].params()
    assert a == LatmPreisachParams(**TRUTH_A) and a.mean_field == 0.7773
    assert specs["B"].params() == LatmPreisachParams()
    assert not specs["B_committed_models"].identify
    assert specs["B_committed_models"].params() == LatmPreisachParams()
    assert ts.family(["B", "A", "B"]) == [specs["B"], specs["A"]]  # as given, once each
    assert ts.family(None) == list(ts.FAMILY)


@pytest.mark.parametrize("group", list(GROUPS))
def test_a_hybrid_differs_from_b_only_in_its_group(group):
    a, b = truth_a(), truth_b()
    h = {s.name: s for s in ts.FAMILY}[f"B_{group}_of_A"].params()
    ch, cb, ca = fit_coordinates(h), fit_coordinates(b), fit_coordinates(a)
    for name in COORDINATES:
        expected = ca[name] if name in GROUPS[group] else cb[name]
        assert math.isclose(ch[name], expected, rel_tol=1e-12), name
    assert any(ch[n] != cb[n] for n in GROUPS[group])
    # in the parameters: the group's fields, and the mean field only when kappa or the
    # interaction density's width moves it; every other field B's, bit for bit
    moved = {n for n in GROUPS[group] if n != KAPPA}
    if KAPPA in GROUPS[group] or "interaction_sigma" in moved:
        moved.add("mean_field")
    differ = {k for k, v in flatten(h).items() if v != flatten(b)[k]}
    assert differ == moved


def test_a_mean_field_of_a_does_not_carry_over_in_amperes():
    # A's mean field in A on B's narrower density would be ill-posed; its kappa carries
    a, b = truth_a(), truth_b()
    assert a.mean_field * 2.0 / (math.pi * b.interaction_sigma) > 1.0
    h = hybrid(b, a, "mean_field")
    assert math.isclose(mean_field_fraction(h), mean_field_fraction(a), rel_tol=1e-12)
    back = hybrid(a, b, "mean_field")
    assert math.isclose(mean_field_fraction(back), mean_field_fraction(b), rel_tol=1e-12)
    with pytest.raises(KeyError, match="unknown parameter group"):
        hybrid(b, a, "eddy")


def test_the_loop_check_counts_and_names_the_worst_loop():
    rows = [{"dispersion_ma": 0.0, "amplitude_a": 0.1, "ja_height_rad": 1.0,
             "preisach_height_rad": 1.05, "ja_width_a": 0.05, "preisach_width_a": 0.05},
            {"dispersion_ma": 45.0, "amplitude_a": 0.03, "ja_height_rad": 1.0,
             "preisach_height_rad": 1.0, "ja_width_a": 0.05, "preisach_width_a": 0.044}]
    within, worst = loop_check(rows, 0.10)
    assert within == 1 and worst["dispersion_ma"] == 45.0
    assert math.isclose(worst["difference"], 0.12)
    s = ts.loop_summary(rows)
    assert s["within"] == 1 and s["loops"] == 2


def _fake_result(name: str, ratio: float, within: int = 55) -> dict:
    spec = {s.name: s for s in ts.FAMILY}[name]
    return {"name": name, "description": spec.description,
            "key": ts.run_key(spec, ts.BUDGETS["reduced"]),
            "coordinates": fit_coordinates(spec.params()),
            "check": {"loops": 55, "within": within, "tolerance": 0.1,
                      "worst": {"dispersion_ma": 20.0, "amplitude_a": 0.0318,
                                "difference": 0.084 if within == 55 else 0.13}},
            "identification": {"ja_loss_a": 0.011, "nn_test_a": 0.012},
            "matrix": {"ratio": ratio, "held_out_ratio": ratio, "unstable": 0, "cases": 30,
                       "mean_error_rad": {"ja": 0.01, "nn": 0.01 * ratio, "none": 0.1}},
            "seconds": {"check": 1.0, "identification": 1.0, "matrix": 1.0},
            "load_average": [1.0, 2.0], "cpus": 2}


def test_a_matching_result_is_not_run_again_and_a_changed_one_is(tmp_path, monkeypatch):
    ran = []
    monkeypatch.setattr(ts, "check", lambda *a, **k: ran.append("check") or [
        {"dispersion_ma": 0.0, "amplitude_a": 0.5, "ja_height_rad": 1.0,
         "preisach_height_rad": 1.0, "ja_width_a": 0.05, "preisach_width_a": 0.05}])
    monkeypatch.setattr(ts, "identify_on", lambda *a, **k: ran.append("identify") or (
        tmp_path, {"ja_loss_a": 0.01, "nn_test_a": 0.01}))
    monkeypatch.setattr(ts, "run_quick_matrix", lambda *a, **k: ran.append("matrix") or {
        "ratio": 0.9, "held_out_ratio": 0.9, "mean_error_rad": {}, "unstable": 0, "cases": 0})
    spec = ts.family(["B"])[0]
    budget = ts.BUDGETS["reduced"]
    (tmp_path / "B").mkdir()
    (tmp_path / "B" / ts.RESULT_FILE).write_text(json.dumps(_fake_result("B", 1.2)))
    assert ts.run_truth(spec, tmp_path, budget)["matrix"]["ratio"] == 1.2
    assert ran == []
    # another budget (or other parameters) is another key: the truth runs again
    other = {**budget, "iterations": 41}
    assert ts.run_truth(spec, tmp_path, other)["matrix"]["ratio"] == 0.9
    assert ran == ["check", "identify", "matrix"]
    assert ts.cached(tmp_path / "B", ts.run_key(spec, other)) is not None
    changed = dataclasses.replace(spec, params=lambda: truth_a())
    assert ts.cached(tmp_path / "B", ts.run_key(changed, other)) is None


def test_the_report_marks_a_truth_outside_the_tolerance_and_lists_what_ran(tmp_path):
    results = [_fake_result("A", 0.8), _fake_result("B", 1.1),
               _fake_result("B_mean_field_of_A", 0.85, within=53)]
    path = ts.write_report(results, ["B_coercive_of_A"], "reduced", tmp_path,
                           "hyst_truth_sensitivity --report x")
    text = path.read_text()
    assert "Generated by `hyst_truth_sensitivity --report x`" in text
    assert "53 of 55" in text and "**outside the calibration tolerance**" in text
    assert "Not run: `B_coercive_of_A`" in text
    assert "1 of 1 hybrids are outside the calibration tolerance (B_mean_field_of_A)" in text
    assert "B_mean_field_of_A: ratio 0.850, -0.250 from B, 83 % of the way from B to A" in text
    saved = json.loads((tmp_path / f"{ts.DOCUMENT}.json").read_text())
    assert [r["name"] for r in saved["truths"]] == ["A", "B", "B_mean_field_of_A"]


def test_bad_input_exits_with_2_and_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    for args, named in ((["--truths", "C"], "unknown truth 'C'"),
                        (["--budget", "huge"], "unknown budget 'huge'"),
                        (["--out", str(blocker / "sub")], "cannot create"),
                        (["--report-only", "--out", str(tmp_path), "--report",
                          str(blocker)], "cannot create")):
        proc = subprocess.run(["hyst_truth_sensitivity", *args], capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stderr.startswith(f"hyst_truth_sensitivity: {named}"), proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


@pytest.mark.slow
def test_one_truth_runs_through_the_pipeline_on_a_tiny_budget(tmp_path):
    tiny = {"particles": 4, "iterations": 2, "max_epochs": 2, "patience": 1,
            "nn_decimate": 50, "seed": 0}
    spec = ts.family(["B_saturation_of_A"])[0]
    result = ts.run_truth(spec, tmp_path, tiny, workers=2)
    assert result["check"]["loops"] == 55
    assert result["matrix"]["cases"] == 30 and math.isfinite(result["matrix"]["ratio"])
    assert (tmp_path / spec.name / "models" / "latm_nn_inverse.npz").exists()
    assert ts.run_truth(spec, tmp_path, tiny) == result  # resumed


def test_a_half_written_or_foreign_result_is_no_finished_truth(tmp_path):
    spec = ts.family(["B"])[0]
    key = ts.run_key(spec, ts.BUDGETS["reduced"])
    (tmp_path / "B").mkdir()
    path = tmp_path / "B" / ts.RESULT_FILE
    whole = json.dumps({**_fake_result("B", 1.2), "key": key})
    for text in (whole[: len(whole) // 2], "[1, 2]", ""):  # killed mid-write, other format
        path.write_text(text)
        assert ts.cached(tmp_path / "B", key) is None
    path.write_text(whole)
    assert ts.cached(tmp_path / "B", key) is not None
