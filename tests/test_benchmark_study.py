"""hyst_benchmark_study: the engine's overhead row (the quick matrix; the full one is make bench)."""

from __future__ import annotations

import pytest

from hyst_benchmarks import study_engine


@pytest.mark.slow  # the quick matrix twice, about a minute and a half on 2 cores
def test_the_overhead_row_compares_identical_rows():
    (row,) = study_engine.measure(quick=True)
    assert row["rows_identical"] and row["cases"] == 24 and row["processes"] >= 1
    assert row["direct_s"] > 0 and row["engine_s"] > 0
    assert row["value"] == round(100 * (row["engine_s"] / row["direct_s"] - 1), 1)
    assert row["target"] == 10.0
    assert row["target_met"] == (row["value"] <= 10.0)
