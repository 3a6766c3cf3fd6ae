"""``NUMBA_DISABLE_JIT=1`` runs the same kernels as plain Python, with the same numbers.

Short scenarios run on the batch path in two child processes, compiled and
with the JIT disabled, and their records are compared (within 1e-12, relative
to each channel's scale): the reluctance stage with the MNN, the fixed target
with a Jiles-Atherton core, the LATM with the JA-inverse and the NN-inverse
feedforwards, the hysteretic stage (Prandtl-Ishlinskii, Bouc-Wen, backlash sum)
under the LS-SVM with RST, the phaser and the pseudo-control.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

#: (scenario, overrides, samples) run both ways.
CASES = [
    ("reluctance_stage_move", ["hyst_controller.compensation=mnn"], 300),
    ("reluctance_force_tracking", ["hyst_plant.hysteresis.model=ja",
                                   "hyst_controller.compensation=mnn"], 300),
    ("latm_sine", ["hyst_controller.feedforward=ja"], 600),
    ("latm_steps", ["hyst_controller.feedforward=nn"], 600),
    ("piezo_rst_lssvm", ["hyst_controller.compensation=lssvm"], 200),
    ("compare_piezo_bouc_wen_phaser", [], 300),
    ("pseudo_control_example", [], 300),
]

_SCRIPT = """
import sys
import numpy as np
from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.scenarios import load_scenario
import numba
out, scenario, samples, *overrides = sys.argv[1:]
sim, ctl, n = scenario_cores(load_scenario(scenario, overrides))
rec = run_batch(sim, ctl, min(int(samples), n))
np.savez(out, sensors=rec.sensors, truth=rec.truth, commands=rec.commands,
         internals=rec.internals, jit=not numba.config.DISABLE_JIT)
"""


def _run(tmp_path: Path, name: str, disable: bool, scenario: str, overrides: list[str],
         samples: int) -> dict[str, np.ndarray]:
    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    if disable:
        env["NUMBA_DISABLE_JIT"] = "1"
    out = tmp_path / f"{name}.npz"
    subprocess.run([sys.executable, "-c", _SCRIPT, str(out), scenario, str(samples),
                    *overrides], env=env, check=True, timeout=600)
    with np.load(out) as data:
        return {k: data[k] for k in data.files}


@pytest.mark.parametrize("scenario, overrides, samples", CASES)
def test_the_kernels_as_plain_python_give_the_compiled_numbers(tmp_path, scenario, overrides,
                                                                samples):
    compiled = _run(tmp_path, "compiled", False, scenario, overrides, samples)
    python = _run(tmp_path, "python", True, scenario, overrides, samples)
    assert bool(compiled["jit"]) and not bool(python["jit"])
    for name in ("sensors", "truth", "commands", "internals"):
        a, b = compiled[name], python[name]
        assert a.shape == b.shape and a.shape[0] == samples, name
        scale = np.maximum(np.max(np.abs(a), axis=0), 1e-300)
        np.testing.assert_allclose(b / scale, a / scale, rtol=0.0, atol=1e-12, err_msg=name)
