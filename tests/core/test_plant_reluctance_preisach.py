"""The Preisach core of the reluctance actuators (``hysteresis.model: preisach``, issue 17)."""

from __future__ import annotations

import numpy as np
import pytest

from hyst_common.params import build
from hyst_plant_node.core.hysteresis.preisach import preisach_sequence
from hyst_plant_node.core.plant import ReluctancePlantParams, ReluctancePreisachParams
from hyst_plant_node.core.simulator import PlantSimulator


def _magnetising(values: dict, volts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    sim = PlantSimulator(build(ReluctancePlantParams, values))
    i_y = [sim.truth_channels.index("true_coil1_current"),
           sim.truth_channels.index("coil1_magnetising_current")]
    out = []
    for v in volts:
        sim.advance(np.array([v] * len(sim.command_channels)))
        out.append(sim.truth()[i_y])
    a = np.array(out)
    return a[:, 0], a[:, 1]


@pytest.mark.parametrize("configuration", ["fixed_target", "stage"])
def test_preisach_core_is_the_preisach_model_of_the_coil_current(configuration):
    """One substep per sample: the magnetising current is the Preisach model of the coil current."""
    values = {"configuration": configuration, "noise_enabled": False, "substeps": 1,
              "hysteresis.model": "preisach"}
    volts = np.concatenate([np.linspace(0, 6, 200), np.linspace(6, 1, 150),
                            np.linspace(1, 4, 100), np.linspace(4, 0, 150)])
    i, y = _magnetising(values, volts)
    expected = preisach_sequence(i, ReluctancePreisachParams())
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-13)
    lw_i, lw_y = _magnetising({**values, "hysteresis.model": "lambert_w"}, volts)
    np.testing.assert_array_equal(lw_i, i)  # the same currents, another core
    assert not np.allclose(lw_y, y, atol=1e-4)
    # the loops are like the Lambert-W operator's (the calibration): within 10 mA here
    assert np.max(np.abs(lw_y - y)[len(volts) // 2:]) < 0.01

