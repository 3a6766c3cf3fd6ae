"""The MCAP writer benchmark: both writers timed on the same messages, the share it reports."""

from __future__ import annotations

import math

from hyst_benchmarks.mcap_writer import STEP_TOPICS, loop_share, measure


def test_both_writers_are_timed_and_the_share_follows_the_loop_rate():
    r = measure(steps=200, repeats=1)
    assert r["messages_per_step"] == len(STEP_TOPICS) == 5
    assert r["own_us_per_step"] > 0.0 and r["mcap_us_per_step"] > 0.0
    assert math.isclose(r["delta_us_per_step"], r["mcap_us_per_step"] - r["own_us_per_step"])
    # a step of 100 us (10,000 steps/s) and a difference of d us: d % of the rate
    fake = dict(r, delta_us_per_step=12.5)
    assert math.isclose(loop_share(fake, 10_000.0), 0.125)
