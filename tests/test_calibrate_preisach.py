"""``hyst_calibrate_preisach``: the presets' Preisach truths keep their earlier truths' loops.

Without ``--fit`` the command checks the preset's defaults (the piezo
stage's characterisation loops against the Prandtl-Ishlinskii truth's, on
the batch path) and exits 0 within 10 %; a characterisation run that
faults ends it with one line naming the run and the fault, and the run's
exit code (3, safe stop), not with a traceback. The Preisach parameter sets
of the three plants are :class:`PreisachParams` with their own defaults.
"""

from __future__ import annotations

import dataclasses

import pytest

from hyst_common.params import describe
from hyst_common.topics import EXIT_SAFE_STOP
from hyst_identification import preisach_calibration
from hyst_plant_node.core.hysteresis.preisach import PreisachParams, preisach_preset
from hyst_plant_node.core.hysteretic_stage import PiezoPreisachParams
from hyst_plant_node.core.latm import LatmPreisachParams
from hyst_plant_node.core.plant import ReluctancePreisachParams


def test_the_piezo_defaults_pass_the_check(capsys):
    assert preisach_calibration.main([]) == 0
    out = capsys.readouterr().out
    assert "(tolerance 10%): within" in out and "| 70 V |" in out


def test_a_faulted_characterisation_run_is_one_line_and_the_safe_stop_code(monkeypatch, capsys):
    # the 70 V amplitude around 50 V drives the amplifier to 120 V: above 100 V it faults
    monkeypatch.setattr(preisach_calibration, "REFERENCE_TRUTH",
                        (*preisach_calibration.REFERENCE_TRUTH,
                         "hyst_plant.amplifier.command_max_v=100.0"))
    assert preisach_calibration.main([]) == EXIT_SAFE_STOP
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert "\n" not in err and err.startswith("hyst_calibrate_preisach: piezo_stage_characterise")
    assert "command_max_v=100.0" in err and "safe state" in err and "Traceback" not in err
    assert "parameters (hysteresis.preisach.*)" not in captured.out  # no fit printed


def test_the_preisach_overrides_select_the_truth_with_every_value():
    lines = preisach_calibration.preisach_overrides(
        {"coercive_median": 7.5, "interaction_density": "lorentzian"})
    assert lines == ["hyst_plant.hysteresis.model=preisach",
                     "hyst_plant.hysteresis.preisach.coercive_median=7.5",
                     "hyst_plant.hysteresis.preisach.interaction_density='lorentzian'"]


def test_the_plants_preisach_sets_are_the_base_set_with_their_own_values():
    base = {i.name: i for i in describe(PreisachParams)}
    for cls, unit in ((PiezoPreisachParams, ""), (ReluctancePreisachParams, "A"),
                      (LatmPreisachParams, "A")):
        infos = {i.name: i for i in describe(cls)}
        assert list(infos) == list(base)
        for name, i in infos.items():
            assert (i.doc, i.choices) == (base[name].doc, base[name].choices)
        assert infos["coercive_median"].unit == unit
        assert infos["eddy_coefficient"].unit == (f"{unit} s" if unit else "s")
    assert describe(ReluctancePreisachParams)[0].default == 7.92391
    assert LatmPreisachParams().interaction_density == "lorentzian"
    assert {i.name: (i.low, i.high) for i in describe(LatmPreisachParams)}["mean_field"] \
        == (-10.0, 10.0)
    with pytest.raises(TypeError, match="no field coercive_mean"):
        preisach_preset(coercive_mean=1.0)
    assert dataclasses.is_dataclass(PiezoPreisachParams)
