"""``hyst_calibrate_truth``: the LATM's Preisach truth keeps the JA truth's loop sizes.

The committed defaults of :class:`LatmPreisachParams` are the calibration's
printed fit: on the cores alone, at the amplitudes the characterisation's
loops leave behind the backlash, their loop heights and widths stay within
the issue's 10 % of the JA truth's, less the sensors' quantisation (the full check
through the characterisation runs is the command's, recorded in
``docs/models/latm_preisach.md``); bad arguments exit with 2.
"""

from __future__ import annotations

import subprocess

import numpy as np

from hyst_identification.calibrate_truth import (budgets, characterisation_loops, ja_targets,
                                                 measured_loops)
from hyst_plant_node.core.hysteresis.jiles_atherton import JilesAthertonParams
from hyst_plant_node.core.hysteresis.preisach import preisach_sequence
from hyst_plant_node.core.latm import LatmPlantParams, LatmPreisachParams


def test_the_default_preisach_truth_has_the_ja_truths_loops_within_10_percent():
    assert LatmPlantParams().hysteresis.model == "preisach"
    p = LatmPreisachParams()
    loops = characterisation_loops()
    assert len(loops) == 55  # 11 dispersions, 5 levels each
    h_ja, w_ja = ja_targets(JilesAthertonParams(), loops)
    b_h, b_w = budgets(h_ja, w_ja)
    h, w = measured_loops(lambda i: preisach_sequence(i, p), loops)
    assert np.all(np.abs(h / h_ja - 1.0) <= b_h)
    assert np.all(np.abs(w / w_ja - 1.0) <= b_w)
    # ... and the check can fail: the Preisach truth with a third less coercivity does
    h_soft, w_soft = measured_loops(lambda i: preisach_sequence(
        i, LatmPreisachParams(**{**_values(p), "coercive_median": p.coercive_median / 1.5})),
        loops)
    assert np.any(np.abs(w_soft / w_ja - 1.0) > b_w)


def _values(p: LatmPreisachParams) -> dict:
    from dataclasses import fields
    return {f.name: getattr(p, f.name) for f in fields(p)}


def test_bad_arguments_exit_with_2(tmp_path):
    # the dispersions are checked before the fit: each case ends at once, naming the value
    for args, named in ((["--no-fit", "--no-check"], "--no-fit"), (["--tolerance", "2"],
                                                                   "--tolerance"),
                        (["--out", str(tmp_path / "missing" / "x.md")], "--out"),
                        (["--dispersions-ma", "-5"], "-5: outside"),
                        (["--dispersions-ma", "55"], "55: outside"),
                        (["--dispersions-ma", "nan"], "nan: outside"),
                        (["--no-fit", "--dispersions-ma", "0", "5", "5"], "5: given twice"),
                        # the smallest loop's budget at 45 mA: 5 % less one count is < 0
                        (["--tolerance", "0.05"], "45: the loop at")):
        proc = subprocess.run(["hyst_calibrate_truth", *args], capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stderr.startswith("hyst_calibrate_truth: ") and "Traceback" not in proc.stderr
        assert named in proc.stderr and proc.stderr.count("\n") == 1, (args, proc.stderr)


def test_the_check_pairs_loops_by_amplitude_and_refuses_a_missing_one(monkeypatch):
    import pytest

    from hyst_identification import calibrate_truth

    def loop(amplitude, height):
        return {"amplitude_a": amplitude, "height_rad": height, "width_a": 0.05}

    done = [(0.0, [loop(0.1, 1.0), loop(0.5, 2.0)]), (0.0, [loop(0.5, 2.2), loop(0.1, 1.1)])]
    monkeypatch.setattr(calibrate_truth, "run_tasks", lambda *a, **k: done)
    rows = calibrate_truth.check(LatmPreisachParams(), [0.0])
    assert [(r["amplitude_a"], r["ja_height_rad"], r["preisach_height_rad"]) for r in rows] == [
        (0.1, 1.0, 1.1), (0.5, 2.0, 2.2)]
    done[1] = (0.0, [loop(0.5, 2.2)])  # the Preisach truth lost a loop
    with pytest.raises(RuntimeError, match="do not pair up"):
        calibrate_truth.check(LatmPreisachParams(), [0.0])


def test_the_fit_starts_from_truth_a_the_previous_defaults():
    # the recorded start is not the installed optimum (that would be circular) but truth A
    from hyst_identification.calibrate_truth import START, fit_vector, preisach_of
    from hyst_identification.latm_truths import truth_a

    start = preisach_of(fit_vector(START), digits=4)
    assert start == truth_a()
    assert start != LatmPreisachParams()


def test_an_out_file_that_cannot_be_written_is_one_line_and_exit_1(monkeypatch, capsys,
                                                                     tmp_path):
    from hyst_identification import calibrate_truth

    monkeypatch.setattr(calibrate_truth, "check", lambda *a, **k: [])
    monkeypatch.setattr(calibrate_truth, "report", lambda *a, **k: ("the report", 0.0))
    (tmp_path / "taken").mkdir()  # --out names a folder: writing it fails
    assert calibrate_truth.main(["--no-fit", "--out", str(tmp_path / "taken")]) == 1
    out, err = capsys.readouterr()
    assert out == "the report\n"  # printed before the write: nothing lost
    assert err.startswith("hyst_calibrate_truth: --out: cannot write ") and err.count("\n") == 1
