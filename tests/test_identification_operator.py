"""``hyst_identify_operator``: its default scenario exists, the drive follows the plant's range."""

from __future__ import annotations

import json

import numpy as np

from hyst_identification import operator_nn
from hyst_identification.open_loop_runs import plant_command_range
from hyst_experiments.scenarios import scenario_path


def test_default_scenario_exists():
    assert scenario_path(operator_nn.DEFAULT_SCENARIO).exists()
    assert plant_command_range(operator_nn.DEFAULT_SCENARIO) == (-20.0, 120.0)


def test_identification_on_the_example_plant_stays_in_its_range(tmp_path, capsys):
    """A short run on the +-5 V example plant (the piezo's -20 .. 120 V would overdrive it)."""
    assert operator_nn.main(["--scenario", "backlash_sum_example", "--samples", "300",
                             "--epochs", "20", "--levels", "5", "--out", str(tmp_path),
                             "--name", "op", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["scenario"] == "backlash_sum_example" and rep["kp_operators"] == 15
    assert 0.0 < rep["output_half_range_m"] < 5.0
    for key in ("nn", "kp"):
        assert np.isfinite(rep[key]["validation"]["max_error"])
    assert (tmp_path / "op_nn.npz").exists() and (tmp_path / "op_identification.json").exists()


def test_the_sigmoid_network_trains_on_the_trainings_thread_count():
    import torch

    from hyst_identification.sigmoid_net import fit_sigmoid_network
    from hyst_identification.torch_setup import TRAINING_THREADS

    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        x = np.linspace(-1.0, 1.0, 40)[:, None]
        fit_sigmoid_network(x, np.tanh(2.0 * x[:, 0]), hidden=3, iterations=20, seed=0)
        assert torch.get_num_threads() == TRAINING_THREADS == 1
    finally:
        torch.set_num_threads(before)
