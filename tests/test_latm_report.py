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
