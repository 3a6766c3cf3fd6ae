"""The plant's wall-clock cores (hyst_plant_node.wallclock), driven without rclpy."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from hyst_common import topics
from hyst_plant_node.wallclock import (MissedCommandPolicy, RoundTripTimes, TickSchedule,
                                       TickTimes)


def test_the_cores_import_no_rclpy():
    code = ("import sys, hyst_plant_node.wallclock, hyst_controller_node.watchdog; "
            "sys.exit('rclpy' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_schedule_ticks_once_per_period_and_times_each_tick():
    s = TickSchedule(period_s=0.01, spin_s=0.002, capacity=10)
    s.start(100.0)
    assert s.next() == pytest.approx(100.008)  # input until spin_s before the tick
    assert s.due_s == pytest.approx(100.01)
    s.begin(100.0101)                          # 0.1 ms late
    s.end(100.0131)                            # a 3 ms tick
    s.next()
    s.begin(100.0200)
    s.end(100.0210)
    assert s.overruns == 0 and s.max_tick_s == pytest.approx(0.003)
    st = s.times.stats()
    assert st["ticks"] == "2"
    assert float(st["period_mean_s"]) == pytest.approx(0.0099)
    assert float(st["jitter_max_s"]) == pytest.approx(1e-4)
    assert float(st["exec_max_s"]) == pytest.approx(0.003)


def test_an_overrun_skips_the_ticks_already_past():
    s = TickSchedule(period_s=0.01, spin_s=0.0, capacity=4)
    s.start(0.0)
    s.next()
    s.begin(0.01)
    s.end(0.045)           # ends after ticks 0.02 and 0.03 and 0.04 were due
    assert s.overruns == 1
    s.next()
    assert s.due_s == pytest.approx(0.05)  # the next tick after the overrun, not 0.02
    s.begin(0.05)
    s.end(0.051)
    assert s.overruns == 1


def test_spin_is_at_most_the_period():
    assert TickSchedule(0.001, 0.01, 1).spin_s == 0.001


def test_tick_times_keep_the_extremes_beyond_the_capacity():
    t = TickTimes(capacity=2)
    assert t.stats() == {}
    for i, ex in enumerate([1e-3, 5e-3, 2e-3]):
        t.add(i * 0.01, 0.0, ex)
    st = t.stats(percentile=False)
    assert st["ticks"] == "3" and float(st["exec_max_s"]) == pytest.approx(5e-3)
    assert "exec_p99_s" not in st and "exec_p99_s" in t.stats()


def test_round_trip_times():
    r = RoundTripTimes(capacity=2)
    assert r.stats() == {"rtt_samples": "0"}
    for v in (1e-4, 3e-4, 9.0):  # the third is beyond the capacity: dropped
        r.add(v)
    st = r.stats()
    assert st["rtt_samples"] == "2" and float(st["rtt_max_s"]) == pytest.approx(3e-4)


def _policy(hold: bool, **kw) -> MissedCommandPolicy:
    args = dict(max_missed=3, start_timeout_s=0.05, max_missed_fraction=0.1, period_s=0.01)
    args.update(kw)
    return MissedCommandPolicy(2, hold, **args)


@pytest.mark.parametrize("hold", [False, True])
def test_a_miss_applies_zero_or_holds_the_last_command(hold):
    p = _policy(hold)
    u = np.array([1.0, -2.0])
    assert p.command(u) is u
    applied = p.command(None)
    np.testing.assert_array_equal(applied, u if hold else np.zeros(2))
    assert (p.received, p.missed, p.missed_in_row) == (1, 1, 1)
    p.command(np.array([3.0, 4.0]))
    assert p.missed_in_row == 0


def test_consecutive_misses_after_the_first_answer_end_the_run():
    p = _policy(False)
    p.command(np.ones(2))
    for _ in range(2):
        p.command(None)
        assert p.timeout() is None
    p.command(None)
    assert p.timeout() == "3 consecutive missed commands (bench.max_missed_commands=3)"


def test_before_the_first_answer_the_start_timeout_counts():
    p = _policy(False, max_missed=1)
    for _ in range(4):  # 40 ms of misses < 50 ms: a controller still starting up
        p.command(None)
        assert p.timeout() is None
    p.command(None)
    assert "bench.start_timeout_s=0.05 s" in p.timeout()


def test_end_state_by_the_fraction_missed():
    p = _policy(True, max_missed=100)
    for i in range(20):
        p.command(None if i < 2 else np.ones(2))
    assert p.end_state(20) == (topics.STATE_FINISHED, None)
    p.command(None)
    state, fault = p.end_state(21)
    assert state == topics.STATE_MISSED_COMMANDS and fault.startswith("missed 3 of 21")
