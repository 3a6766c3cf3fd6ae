"""Piezo stage through the node graph: the bag equals the batch path, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from graph_batch import graph_equals_batch

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("scenario, overrides", [
    ("piezo_stage_characterise", ["hyst_plant.duration_s=0.5",
                                  "hyst_plant.hysteresis.model=bouc_wen"]),
    ("backlash_sum_example", ["hyst_plant.duration_s=0.5"]),
])
def test_graph_equals_batch_path(tmp_path, capsys, scenario, overrides):
    direct = graph_equals_batch(tmp_path, capsys, scenario, overrides)
    assert direct.fault is None
    assert np.ptp(direct.sensors[:, 0]) > 0.0
