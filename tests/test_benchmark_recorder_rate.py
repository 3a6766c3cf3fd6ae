"""The recorder-throughput benchmark ends by itself and fills its row (docs/PERFORMANCE.md 4)."""

from __future__ import annotations

from hyst_benchmarks.recorder_rate import measure


def test_a_short_rate_reaches_the_bag_and_the_recorder_ends_by_itself():
    r = measure(2000.0, duration_s=0.5)
    assert r.error == ""  # the recorder exited 5 (only the truth it was not sent is missing)
    assert r.published == 1000
    assert (r.recorded, r.lost) == (1000, 0)
    assert r.bag_bytes_per_message > 0.0
