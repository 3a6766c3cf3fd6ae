"""The controller's watchdog state machine (hyst_controller_node.watchdog), without rclpy."""

from __future__ import annotations

import numpy as np
import pytest

from hyst_common import topics
from hyst_common.exec_times import ExecTimes
from hyst_controller_node.watchdog import (STATE_FOREIGN, STATE_PLANT_ENDED, STATE_RUNNING,
                                           STATE_SENSOR_TIMEOUT, STATE_WAITING,
                                           SensorWatchdog)


def test_first_sample_starts_the_stream_and_silence_times_out():
    w = SensorWatchdog(sensor_timeout_s=0.5)
    assert w.state == STATE_WAITING
    assert w.check(10.0) is None          # no timeout before the first sample
    assert w.sample(1.0)                  # the first sample (re)starts the stream
    change = w.resume(1.2)                # after the wait for the command subscribers
    assert (change.state, change.error) == (STATE_RUNNING, False)
    assert not w.sample(1.3)              # a running stream
    assert w.check(1.7) is None
    change = w.check(1.81)
    assert change.state == STATE_SENSOR_TIMEOUT and change.error
    assert "no sensor sample for 0.510 s (sensor_timeout_s=0.5 s)" in change.message
    assert w.sensor_timeouts == 1 and w.check(5.0) is None  # counted once
    assert w.sample(6.0)                  # samples come again
    assert w.resume(6.0).state == STATE_RUNNING
    assert w.interval_max_s == pytest.approx(4.7)  # 6.0 - 1.3


def test_the_plant_final_state_ends_the_run():
    w = SensorWatchdog(0.5)
    w.sample(0.0)
    w.resume(0.0)
    assert w.plant_state(topics.STATE_RUNNING, 3) is None
    change = w.plant_state(topics.STATE_FINISHED, 42)
    assert change.state == STATE_PLANT_ENDED and "after 42 steps" in change.message
    assert not w.listens_to_plant and w.plant_state(topics.STATE_FINISHED, 43) is None
    assert w.check(100.0) is None         # the silence after the end is expected
    assert not w.sample(101.0)            # and a late sample does not restart the stream


def test_a_foreign_publisher_latches():
    w = SensorWatchdog(0.5)
    change = w.latch_foreign("a stranger on /bench/sensors")
    assert change.state == STATE_FOREIGN and change.error and "output 0 V" in change.message
    assert w.latch_foreign("another") is None and w.foreign == "a stranger on /bench/sensors"
    assert not w.sample(1.0) and w.state == STATE_FOREIGN
    assert w.plant_state(topics.STATE_FINISHED, 1) is None  # its status is not trusted


def test_exec_times_of_the_answered_samples():
    t = ExecTimes()
    assert t.stats() == {}
    for v in (2e-6, 4e-6):
        t.add(v)
    assert t.stats() == t.stats(percentile=True) == {
        "exec_min_s": "0.000002000", "exec_mean_s": "0.000003000", "exec_max_s": "0.000004000"}


def test_exec_times_keep_the_percentile_of_their_capacity():
    t = ExecTimes(capacity=2)
    for v in (1e-3, 3e-3, 9.0):  # the third is beyond the capacity: in the extremes only
        t.add(v)
    st = t.stats(percentile=True)
    assert st["exec_max_s"] == "9.000000000" and "exec_p99_s" not in t.stats()
    assert float(st["exec_p99_s"]) == pytest.approx(np.percentile([1e-3, 3e-3], 99))
