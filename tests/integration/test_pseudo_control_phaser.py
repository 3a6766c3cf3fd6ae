"""Pseudo-control and phaser loops through the node graph: bag equals the batch path."""

from __future__ import annotations

import numpy as np
import pytest
from graph_batch import graph_equals_batch

pytestmark = pytest.mark.ros


def _graph_equals_batch(tmp_path, capsys, scenario: str, overrides: list[str]):
    return graph_equals_batch(tmp_path, capsys, scenario, overrides, with_truth=False)


def test_pseudo_control_example_graph_equals_batch(tmp_path, capsys):
    rec = _graph_equals_batch(tmp_path, capsys, "pseudo_control_example",
                              ["hyst_plant.duration_s=0.5"])
    w = rec.internals[:, rec.internal_channels.index("w_norm")]
    assert w[-1] > 0.0          # the estimator adapted
    assert rec.fault is None


def test_variable_phaser_piezo_graph_equals_batch(tmp_path, capsys):
    rec = _graph_equals_batch(tmp_path, capsys, "phaser_piezo",
                              ["hyst_plant.duration_s=1.2", "hyst_controller.phaser.mode=variable"])
    e = rec.internals[:, rec.internal_channels.index("tracking_error")]
    assert rec.fault is None and np.abs(e[-100:]).max() < 2e-6
