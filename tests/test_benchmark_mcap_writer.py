"""The MCAP writer benchmark: both write paths timed on the same messages, the bound it reports."""

from __future__ import annotations

import math

from hyst_benchmarks.mcap_writer import STEP_TOPICS, main, measure, own_writer_bound


def test_both_write_paths_are_timed_and_the_bound_follows_the_loop_rate():
    r = measure(steps=200, repeats=1)
    assert r["messages_per_step"] == len(STEP_TOPICS) == 5
    assert r["mcap_us_per_step"] > 0.0 and r["bag_writer_us_per_step"] > 0.0
    # a step of 100 us (10,000 steps/s) of which the writer takes 20 us: a copy that cost
    # nothing would make it 80 us, 25 % faster
    fake = dict(r, mcap_us_per_step=20.0)
    assert math.isclose(own_writer_bound(fake, 10_000.0), 0.25)
    assert math.isnan(own_writer_bound(dict(r, mcap_us_per_step=200.0), 10_000.0))


def test_the_command_line_refuses_no_steps(capsys):
    assert main(["--steps", "0"]) == 2
    assert "--steps" in capsys.readouterr().err
