"""RST-LSSVM / PID-LSSVM on the piezo stage: the node graph equals the batch path."""

from __future__ import annotations

import numpy as np
import pytest
from graph_batch import graph_equals_batch

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("scenario", ["piezo_rst_lssvm", "piezo_pid_lssvm"])
def test_piezo_lssvm_graph_equals_batch_path(tmp_path, capsys, scenario):
    """First 1.5 s of the scenario through the composed graph and through the batch path."""
    overrides = ["hyst_plant.duration_s=1.5"]
    direct = graph_equals_batch(tmp_path, capsys, scenario, overrides)
    assert direct.fault is None and len(direct.t_ns) == 750
    # it tracks: RMSE of r - y_true after 0.5 s below 0.1 um (the stroke is 35 um)
    r = direct.internals[:, direct.internal_channels.index("ref_displacement")]
    y = direct.truth[:, direct.truth_channels.index("true_displacement")]
    assert np.sqrt(np.mean((r - y)[250:] ** 2)) < 0.1e-6
