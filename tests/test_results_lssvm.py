"""``hyst_results_lssvm`` pieces: one case, YAML-safe overrides, tuned gains written back."""

import shutil

import yaml

from hyst_results import lssvm_rst as R
from hyst_experiments.scenarios import load_scenario


def test_yaml_values_read_back_as_numbers():
    for v in (1e-05, 1.5e8, 12e-6, 0.0, 3000000.0):
        assert yaml.safe_load(R._yaml_value(v)) == v
    assert R._yaml_value("rst") == "rst"


#: The PI control case (no creep) with the models identified on it by ``hyst_compare --identify``.
PI_CONTROL = {"hyst_plant.hysteresis.model": "prandtl_ishlinskii",
              "hyst_plant.creep.gains": "[0.0]", "hyst_plant.creep.time_constants_s": "[1.0]"}
PI_MODELS = {"model_file": "package://hyst_bringup/models/piezo_pi_lssvm_inverse.npz",
             "plant_model_file": "package://hyst_bringup/models/piezo_pi_linear_plant.npz"}


def test_one_case_and_the_paper_ratio_direction():
    """On the PI control case (the inverse's own class) the feedforward removes most of the error."""
    ref = {**R.TEST_REFS["sine 1 Hz, 10 um"], **PI_CONTROL}
    rst = R.run_case(ref, {"law": "rst", **PI_MODELS})
    none = R.run_case(ref, {"law": "rst", "compensation": "none", **PI_MODELS})
    # at most a few saturated samples: the initial step from rest (0.8 um) to the reference
    assert rst["fault"] is None and rst["saturated"] <= 5
    assert 0.0 < rst["rmse"] <= rst["max"] and rst["mae"] <= rst["rmse"]
    assert rst["rmse"] < 0.2 * none["rmse"]  # the feedforward removes most of the error


def test_the_default_truth_is_outside_the_inverse_class():
    """On the default Preisach-plus-creep stage the same loop keeps far more of its error."""
    ref = R.TEST_REFS["sine 1 Hz, 10 um"]
    rst = R.run_case(ref, {"law": "rst"})
    pi = R.run_case({**ref, **PI_CONTROL}, {"law": "rst", **PI_MODELS})
    assert rst["fault"] is None and rst["rmse"] > 5.0 * pi["rmse"]


def test_write_scenarios_round_trip(tmp_path):
    src = R.resolve_config_dir()
    for name in ("piezo_rst_lssvm.yaml", "piezo_pid_lssvm.yaml"):
        shutil.copy(src / name, tmp_path / name)
    R.write_scenarios({"pid.kp": 1.0e5, "pid.ki": 2.0e8},
                      {"rst.natural_frequency_hz": 40.0, "rst.damping": 0.8}, tmp_path)
    R.write_scenarios({"pid.kp": 2.0e5, "pid.ki": 3.0e8},
                      {"rst.natural_frequency_hz": 50.0, "rst.damping": 0.85}, tmp_path)
    sc = load_scenario(str(tmp_path / "piezo_pid_lssvm.yaml"))
    c = sc.resolved["hyst_controller"]
    assert (c["pid.kp"], c["pid.ki"], c["rst.natural_frequency_hz"], c["rst.damping"]) == (
        2.0e5, 3.0e8, 50.0, 0.85)
    assert (tmp_path / "piezo_pid_lssvm.yaml").read_text().count("    pid:") == 1
