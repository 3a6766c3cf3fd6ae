"""docs/results/latm.md's reading of a missed goal comes from the cross-class numbers.

The text names the NN/JA ratio on each truth and the way it moved, each
compensator's error on both truths and the identification errors, each
measure by what it is; it claims no cause the numbers do not carry.
"""

from __future__ import annotations

import math

from hyst_identification.identify import default_models_dir
from hyst_results.latm_report import _not_met_text, cross_class_table, cross_ratios


def _cases(errors: dict[tuple[str, str], float]) -> list[dict]:
    """Sine cases at two (dispersion, frequency) pairs, error in mdeg per (truth, ff)."""
    return [{"test": "sine", "held_out": False, "truth": t, "feedforward": ff,
             "dispersion_ma": d, "frequency_hz": f, "unstable": False,
             "tracking_error_rad": math.radians(1e-3 * e)}
            for (t, ff), e in errors.items() for d in (0.0, 25.0) for f in (1.0, 5.0)]


def test_the_missed_goal_is_read_from_the_ratios_on_each_truth():
    cases = _cases({("preisach", "none"): 5000, ("preisach", "ja"): 400,
                    ("preisach", "nn"): 440, ("ja", "none"): 5000, ("ja", "ja"): 300,
                    ("ja", "nn"): 450})
    ratios = cross_ratios(cases)
    assert math.isclose(ratios["preisach"], 1.1) and math.isclose(ratios["ja"], 1.5)
    text = _not_met_text(cases, default_models_dir())
    assert "1.100 on the Preisach truth against 1.500 on the Jiles-Atherton truth" in text
    assert "(lower on the default truth)" in text
    assert "300 mdeg on the Jiles-Atherton truth, 400 mdeg on the Preisach truth (+33 %)" in text
    assert "a ratio above 1 on each" in text and "model class" not in text
    assert "PSO training loss" in text and "test-split error" in text
    # the other way round: the ratio rises on the default truth, the NN wins on the JA truth
    cases = _cases({("preisach", "ja"): 400, ("preisach", "nn"): 440,
                    ("ja", "ja"): 400, ("ja", "nn"): 360})
    text = _not_met_text(cases, default_models_dir())
    assert "(higher on the default truth)" in text and "a ratio above 1 on each" not in text
    # no other truth: nothing to read
    text = _not_met_text([c for c in cases if c["truth"] == "preisach"], default_models_dir())
    assert "no cross-class comparison" in text


def test_the_identification_row_names_each_measure():
    cases = _cases({("preisach", "none"): 5000, ("preisach", "ja"): 400,
                    ("preisach", "nn"): 440})
    row = next(line for line in cross_class_table(cases, default_models_dir())
               if line.startswith("| identification"))
    assert "JA: PSO training loss" in row and "th sample)" in row
    assert "NN: test-split error" in row and "runs |" in row


def test_the_missed_goal_cites_the_truth_sensitivity_figures_when_they_exist(tmp_path):
    import json

    from hyst_results.latm_report import SENSITIVITY_DOCUMENT, sensitivity_shifts

    cases = _cases({("preisach", "ja"): 400, ("preisach", "nn"): 440,
                    ("ja", "ja"): 300, ("ja", "nn"): 450})
    without = _not_met_text(cases, default_models_dir(), tmp_path)
    assert "holds no run that varies one possible cause" in without

    def truth(name: str, ratio: float, within: int = 55) -> dict:
        return {"name": name, "matrix": {"ratio": ratio},
                "check": {"loops": 55, "within": within}}

    truths = [truth("A", 0.8), truth("B", 1.1), truth("B_mean_field_of_A", 0.86, 53),
              truth("B_coercive_of_A", 1.07), {**truth("B_committed_models", 1.08),
                                               "check": None}]
    shifts = {s["name"]: s for s in sensitivity_shifts(truths)}
    assert set(shifts) == {"B_mean_field_of_A", "B_coercive_of_A"}
    assert math.isclose(shifts["B_mean_field_of_A"]["share"], 0.8)
    assert not shifts["B_mean_field_of_A"]["in_tolerance"]
    (tmp_path / f"{SENSITIVITY_DOCUMENT}.json").write_text(json.dumps(
        {"command": "hyst_truth_sensitivity --report docs/results", "budget": "reduced",
         "truths": truths}))
    text = _not_met_text(cases, default_models_dir(), tmp_path)
    assert "holds no run that varies one possible cause" not in text
    assert "NN/JA ratio 0.800 on truth A (the first calibration, 55 of 55 loops" in text
    assert "1.100 on truth B" in text
    assert "1 of 2 hybrids are outside the loop tolerance" in text
    assert "1.080 on B with the installed models" in text
    assert ("B_mean_field_of_A 0.860 (80 % of the way from B to A, outside the loop "
            "tolerance)") in text
    assert "The largest single-group move: B_mean_field_of_A, 80 % of the gap." in text
    assert "family of valid truths" not in text
    # the family of valid truths (--family), from its summary
    family = {"seed": 0, "start_from": "B", "start_spread": 0.2, "fit_evaluations": 10,
              "summary": {"members": 4, "kept": 3, "rejected": [{"name": "x", "reason": "y"}],
                          "not_run": [], "min": 0.95, "median": 1.1, "max": 1.3}}
    (tmp_path / f"{SENSITIVITY_DOCUMENT}.json").write_text(json.dumps(
        {"command": "hyst_truth_sensitivity --family 4", "budget": "reduced",
         "truths": truths, "family": family}))
    text = _not_met_text(cases, default_models_dir(), tmp_path)
    assert ("Its family of valid truths: 4 refits of `hyst_calibrate_truth`'s fit from seeded "
            "starts around truth B (seed 0, spread 0.2, at most 10 evaluations), each kept "
            "only if every loop of its check is within the tolerance: 3 kept, 1 rejected; "
            "NN/JA ratio over the kept members min 0.950, median 1.100, max 1.300 (goal at "
            "most 0.85; every kept member misses it).") in text
    family["summary"].update(kept=0, min=math.nan, median=math.nan, max=math.nan)
    (tmp_path / f"{SENSITIVITY_DOCUMENT}.json").write_text(json.dumps(
        {"command": "c", "budget": "reduced", "truths": truths, "family": family}))
    assert "no kept member, so the study gives no spread" in _not_met_text(
        cases, default_models_dir(), tmp_path)


def test_a_malformed_or_older_truth_sensitivity_file_is_said_not_a_traceback(tmp_path):
    import json

    from hyst_results.latm_report import SENSITIVITY_DOCUMENT

    cases = _cases({("preisach", "ja"): 400, ("preisach", "nn"): 440,
                    ("ja", "ja"): 300, ("ja", "nn"): 450})
    path = tmp_path / f"{SENSITIVITY_DOCUMENT}.json"
    older = {"truths": [{"name": "A", "matrix": {"ratio": 0.8}},
                        {"name": "B", "matrix": {"ratio": 1.1}}]}  # no command, no check
    for text in ('{"truths": [', json.dumps(older), json.dumps({"truths": 3})):
        path.write_text(text)
        said = _not_met_text(cases, default_models_dir(), tmp_path)
        assert f"({SENSITIVITY_DOCUMENT}.json) cannot be read" in said
