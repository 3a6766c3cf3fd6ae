"""``hyst_truth_sensitivity``: the family of LATM truths, its cache and its bad input.

The family holds A (the defaults at bed3409), B (the installed defaults) and
hybrids that differ from their base in one parameter group only; a truth
whose result file matches its parameters and budget is not run again; bad
input exits with 2 and one line. ``--family``'s members are refits from
seeded starts: their fits are cached, a member outside the loop tolerance
is rejected before anything else runs on it (the pipeline monkeypatched).
The real runs (minutes per truth) are the command's, recorded in
``docs/results/latm_truth_sensitivity.md``; one tiny-budget run of a truth
is ``slow``.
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


@pytest.mark.parametrize("args, named", [
    (["--family", "0"], "--family 0: must be at least 1"),
    (["--family", "2", "--seed", "-1"], "--seed -1: must be at least 0"),
    (["--family", "2", "--fit-evaluations", "0"], "--fit-evaluations 0: must be at least 1"),
    (["--family", "2", "--start-spread", "nan"], "--start-spread nan: must lie in (0, 2]"),
    (["--family", "2", "--start-spread", "3"], "--start-spread 3: must lie in (0, 2]")])
def test_bad_family_options_exit_with_2_and_one_line_before_anything_runs(
        args, named, tmp_path, capsys):
    assert ts.main([*args, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err == f"hyst_truth_sensitivity: {named}\n"
    assert not (tmp_path / "out").exists()  # refused before the folder is made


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


def test_seeded_starts_are_reproducible_and_move_every_coordinate():
    from hyst_identification.calibrate_truth import START, fit_vector, seeded_start

    a = seeded_start(3, 1, 0.2)
    assert a == seeded_start(3, 1, 0.2) and a != seeded_start(3, 2, 0.2)
    assert a != seeded_start(4, 1, 0.2)
    moved = fit_vector(a) - fit_vector(START)
    assert all(m != 0.0 for m in moved) and max(abs(moved)) < 1.5  # 0.2 sigma, 7 draws
    centre = ts.start_centre("B")
    near = seeded_start(3, 1, 1e-9, centre)
    assert all(math.isclose(x, c, rel_tol=1e-6) for x, c in zip(near, centre))
    with pytest.raises(ValueError, match="must not be negative"):
        seeded_start(-1, 0, 0.2)


def _check_rows(p) -> list[dict]:
    """One loop: within the tolerance on truth B, 20 % off on any other truth."""
    return [{"dispersion_ma": 0.0, "amplitude_a": 0.5, "ja_height_rad": 1.0,
             "preisach_height_rad": 1.0 if p == truth_b() else 1.2, "ja_width_a": 0.05,
             "preisach_width_a": 0.05}]


@pytest.fixture
def pipeline(monkeypatch, tmp_path):
    """The pipeline and the fits monkeypatched; what ran, in order."""
    from hyst_experiments.study.engine import TaskFailure
    from hyst_identification import calibrate_truth

    ran = []
    fitted = {0: truth_b(), 1: truth_a()}  # member 2's fit raises

    def fake_fit(ja, dispersions, *, start, max_evaluations):
        member = next(k for k in range(3) if ts.seeded_start(
            0, k, 0.2, ts.start_centre("B")) == start)
        ran.append(f"fit {member}")
        if member not in fitted:
            raise FloatingPointError("no parameter set")
        return {"params": fitted[member], "evaluations": max_evaluations, "status": 0,
                "seconds": 0.5, "cost": 0.03, "worst": 0.08, "worst_scaled": 0.9}

    def fake_run_tasks(fn, items, *, label, on_result, on_failure, **kw):
        for j, item in enumerate(items):  # in this process, as the engine calls back
            try:
                on_result(j, fn(item))
            except FloatingPointError as e:
                on_failure(TaskFailure(j, f"{type(e).__name__}: {e}", ""))

    monkeypatch.setattr(calibrate_truth, "fit", fake_fit)
    monkeypatch.setattr(ts, "run_tasks", fake_run_tasks)
    monkeypatch.setattr(ts, "check", lambda p, *a, **k: ran.append("check") or _check_rows(p))
    monkeypatch.setattr(ts, "identify_on", lambda *a, **k: ran.append("identify") or (
        tmp_path, {"ja_loss_a": 0.01, "nn_test_a": 0.01}))
    monkeypatch.setattr(ts, "run_quick_matrix", lambda *a, **k: ran.append("matrix") or {
        "ratio": 1.1, "held_out_ratio": 1.2, "mean_error_rad": {}, "unstable": 0, "cases": 30})
    return ran


def test_a_family_keeps_members_within_the_tolerance_and_reuses_its_cache(tmp_path,
                                                                          pipeline):
    out, report = tmp_path / "out", tmp_path / "report"
    (out / "B").mkdir(parents=True)
    (out / "B" / ts.RESULT_FILE).write_text(json.dumps(_fake_result("B", 1.2)))
    argv = ["--truths", "B", "--family", "3", "--start-from", "B", "--fit-evaluations", "4",
            "--out", str(out), "--report", str(report)]
    assert ts.main(argv) == 0  # a rejected member is no failure
    # every fit first (no compensator before the parameters are fixed); member 0 (B's
    # loops) runs the pipeline; member 1 fails the loop check and runs nothing more;
    # member 2's fit raised: rejected without a check
    assert pipeline == ["fit 0", "fit 1", "fit 2", "check", "identify", "matrix", "check"]
    saved = json.loads((report / f"{ts.DOCUMENT}.json").read_text())
    summary = saved["family"]["summary"]
    assert summary["members"] == 3 and summary["kept"] == 1
    assert summary["ratios"] == {"family_B_s0_0": 1.1}
    assert (summary["min"], summary["median"], summary["max"]) == (1.1, 1.1, 1.1)
    reasons = {r["name"]: r["reason"] for r in summary["rejected"]}
    assert reasons["family_B_s0_1"].startswith("loop check: 0 of 1 loops within 10 %, worst "
                                               "20.0 %")
    assert reasons["family_B_s0_2"] == "calibration: FloatingPointError: no parameter set"
    text = (report / f"{ts.DOCUMENT}.md").read_text()
    assert ("3 members: 1 kept, 2 rejected (family_B_s0_1: loop check: 0 of 1 loops within "
            "10 %") in text
    assert "min **1.100**, median **1.100**, max **1.100**" in text
    assert "max **1.100** (goal of issue 17: at most 0.85); truth B 1.200." in text
    # the rerun reads every fit and every result: nothing runs again
    del pipeline[:]
    assert ts.main(argv) == 0 and pipeline == []
    assert json.loads((report / f"{ts.DOCUMENT}.json").read_text())["family"] == saved["family"]
    # another budget of the fits is another family: it fits again
    assert ts.main([*argv[:-4], "--fit-evaluations", "5", *argv[-4:]]) == 0
    assert pipeline[:3] == ["fit 0", "fit 1", "fit 2"]


def test_report_only_lists_the_members_not_fitted_yet(tmp_path, pipeline):
    assert ts.main(["--truths", "B", "--family", "2", "--report-only", "--out",
                    str(tmp_path), "--report", str(tmp_path)]) == 0
    assert pipeline == []
    summary = json.loads((tmp_path / f"{ts.DOCUMENT}.json").read_text())["family"]["summary"]
    assert summary["not_run"] == ["family_A_s0_0", "family_A_s0_1"] and summary["kept"] == 0
    assert math.isnan(summary["median"])


def test_a_truth_whose_run_fails_is_exit_1_and_the_others_are_reported(tmp_path, monkeypatch,
                                                                         capsys):
    def run_truth(spec, out, budget, **kwargs):
        if spec.name == "A":
            raise ValueError("a stage refused the truth")
        return _fake_result(spec.name, 1.2)

    monkeypatch.setattr(ts, "run_truth", run_truth)
    report = tmp_path / "report"
    assert ts.main(["--truths", "A", "B", "--out", str(tmp_path / "out"),
                    "--report", str(report)]) == 1
    assert "hyst_truth_sensitivity: A: a stage refused the truth" in capsys.readouterr().err
    saved = json.loads((report / f"{ts.DOCUMENT}.json").read_text())
    assert [r["name"] for r in saved["truths"]] == ["B"]


def test_a_report_that_cannot_be_written_is_one_line_and_exit_1(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(ts, "run_truth", lambda spec, *a, **k: _fake_result(spec.name, 1.2))
    report = tmp_path / "report"
    (report / f"{ts.DOCUMENT}.json").mkdir(parents=True)  # the file's name is taken
    assert ts.main(["--truths", "B", "--out", str(tmp_path / "out"),
                    "--report", str(report)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[-1].startswith("hyst_truth_sensitivity: cannot write the report in ")
