"""hyst_benchmark_pso: the PSO JA fit's row, quick on a small data set (make bench: the real fit)."""

from __future__ import annotations

import json

import numpy as np

from hyst_benchmarks import pso_fit
from hyst_identification.dataset import FORMAT_VERSION


def _dataset(path):
    t = np.linspace(0.0, 1.0, 400)
    np.savez(path, angle=0.2 * np.sin(2 * np.pi * t), current=0.3 * np.sin(2 * np.pi * t + 0.2),
             run_dispersion_a=np.array([0.025]), run_frequency_hz=np.array([1.0]),
             run_start=np.array([0]), format_version=np.int64(FORMAT_VERSION))
    return path


def test_the_row_times_a_real_fit_and_gives_no_verdict_on_a_quick_run(tmp_path):
    row = pso_fit.measure(quick=True, dataset=_dataset(tmp_path / "dataset.npz"), workers=1)
    json.dumps(row)  # plain JSON types
    assert row["iterations"] == pso_fit.QUICK_ITERATIONS and row["particles"] == 40
    assert row["evaluations"] == 40 * (pso_fit.QUICK_ITERATIONS + 1)
    assert row["wall_s"] > 0.0 and row["cpu_s"] > 0.0 and np.isfinite(row["loss_a"])
    assert row["target_s"] == pso_fit.PSO_FIT_TARGET_S == 60.0 and row["target_met"] is None
    line = pso_fit.pso_fit_line(row)
    assert "40 particles x 10 iterations (440 losses)" in line and "no verdict" in line
    assert "NOT met" in pso_fit.pso_fit_line({**row, "target_met": False})


def test_without_a_data_set_the_row_says_so_and_the_tool_exits_2(tmp_path, capsys):
    missing = tmp_path / "none.npz"
    row = pso_fit.measure(dataset=missing)
    assert "error" in row and "wall_s" not in row
    assert pso_fit.main(["--dataset", str(missing)]) == 2
    out = capsys.readouterr().out
    assert out.startswith("PSO JA fit (hyst_identify, 25 mA run): not measured: no data set")
    assert str(missing) in out and not (tmp_path / "none.npz").exists()
