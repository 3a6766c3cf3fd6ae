"""``hyst_benchmark_cores``: its rows and its before/after helpers."""

from __future__ import annotations

import json

import pytest


def test_core_bench_rows_have_the_documented_fields():
    from hyst_benchmarks.cores import TARGET_US, measure

    rows = measure(steps=30, repeats=1,
                   only=lambda plant, ctl: plant == "reluctance" and ctl == "force")
    variants = {(r["scenario"], r["variant"]) for r in rows}
    assert ("reluctance_force_tracking", "compensation=mnn") in variants
    assert ("reluctance_force_tracking", "compensation=none") in variants
    json.dumps(rows)  # plain JSON types
    for r in rows:
        assert r["error"] is None and r["steps"] == 30 and r["target_us"] == TARGET_US
        assert r["plant_us"] > 0.0 and r["controller_us"] > 0.0 and r["loop_us"] > 0.0
        assert r["pair_us"] == r["plant_us"] + r["controller_us"]
        assert r["target_met"] == (r["pair_us"] <= TARGET_US)
        assert r["loop_steps_per_s"] == pytest.approx(1e6 / r["loop_us"])


def test_core_bench_before_after_helpers():
    from hyst_benchmarks.cores import _package_paths, median_rows, only_filter, ratio_table

    only = only_filter("reluctance:stage")
    assert only("reluctance", "stage") and not only("reluctance", "force")
    assert only_filter("latm")("latm", "pi") and only_filter(None) is None

    def row(plant_us, controller_us, loop_us):
        return {"plant": "p", "controller": "c", "scenario": "s", "variant": "", "steps": 5,
                "repeats": 1, "clock": "wall", "plant_us": plant_us,
                "controller_us": controller_us, "pair_us": plant_us + controller_us,
                "loop_us": loop_us, "loop_steps_per_s": 1e6 / loop_us, "target_us": 20.0,
                "target_met": plant_us + controller_us <= 20.0, "error": None}

    merged = median_rows([[row(10.0, 4.0, 20.0)], [row(12.0, 30.0, 40.0)],
                          [row(11.0, 6.0, 30.0)]])
    assert merged[0]["plant_us"] == 11.0 and merged[0]["controller_us"] == 6.0
    assert merged[0]["pair_us"] == 17.0 and merged[0]["target_met"] is True
    assert merged[0]["loop_steps_per_s"] == pytest.approx(1e6 / 30.0)
    text = ratio_table(merged, [row(5.5, 3.0, 15.0)])
    assert text.splitlines()[1].split()[-4:] == ["0.50", "0.50", "0.50", "0.50"]
    with pytest.raises(FileNotFoundError):
        _package_paths("/nonexistent/tree")
