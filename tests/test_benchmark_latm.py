"""hyst_benchmark_latm's rows (what docs/PERFORMANCE.md quotes): measured, typed, with targets."""

from __future__ import annotations

import json

from hyst_benchmarks import latm


def test_measure_returns_rows_with_measured_costs_and_targets():
    rows = latm.measure(samples=1000, jobs=2, step_samples=1000)
    by_name = {r["figure"]: r for r in rows}
    for ff in ("none", "ja", "nn"):
        r = by_name[f"LATM batch path, feedforward {ff} (1 Hz, 25 mA)"]
        assert r["unit"] == "us per sample (CPU)" and r["value"] > 0.0
    assert by_name["LATM batch path, feedforward nn (1 Hz, 25 mA)"]["target"] == 20.0
    for ff in ("ja", "nn"):
        assert by_name[f"LATM batch path, feedforward {ff} (5 s steps, 25 mA)"]["value"] > 0.0
    estimate = by_name["LATM matrix, estimated from the measured costs"]
    assert estimate["target"] == latm.SWEEP_TARGET_S and estimate["value"] > 0.0
    # 252 runs of the matrix (5 s steps) and 264 cross-class sines (issue 17)
    assert "118,568,400 samples" in estimate["note"]
    assert by_name["LATM batch path, feedforward nn (10 Hz, 25 mA)"]["value"] > 0.0
    assert latm.matrix_samples(False, "steps") + latm.matrix_samples(False, "sine") \
        == latm.matrix_samples(False) == 118_568_400
    json.dumps(rows)  # plain JSON types
    for r in rows:
        assert set(r) == {"figure", "value", "unit", "target", "target_met", "note"}
        if r["target"] is not None:
            assert r["target_met"] == (r["value"] <= r["target"])
