"""Real-time scheduling of the wall-clock threads (hyst_common.realtime; no ROS)."""

from __future__ import annotations

import os
import sys
import threading
import time

import pytest

from hyst_common import realtime
from hyst_common.params import ParameterError
from hyst_common.realtime import RealtimeParams, RealtimeSession, spin_until


def _fifo_permitted() -> bool:
    try:
        before = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, before[0], before[1])
        return True
    except OSError:
        return False


needs_fifo = pytest.mark.skipif(not _fifo_permitted(), reason="SCHED_FIFO not permitted here")


def _policy(tid: int = 0) -> tuple[int, int]:
    return (os.sched_getscheduler(tid) & ~os.SCHED_RESET_ON_FORK,
            os.sched_getparam(tid).sched_priority)


def test_parameters_are_range_checked_by_name():
    with pytest.raises(ParameterError, match="priority"):
        RealtimeParams(priority=100)
    with pytest.raises(ParameterError, match="switch_interval_s"):
        RealtimeParams(switch_interval_s=0.0)


@needs_fifo
def test_session_raises_this_thread_and_the_others_one_below_then_restores_them():
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    other_tid = other.native_id
    before_self, before_other = _policy(), _policy(other_tid)
    switch = sys.getswitchinterval()
    try:
        with RealtimeSession(RealtimeParams(priority=20, switch_interval_s=1e-4)) as rt:
            assert rt.scheduling.policy == "SCHED_FIFO" and rt.scheduling.priority == 20
            assert rt.scheduling.note == "" and rt.scheduling.text.startswith("SCHED_FIFO 20")
            assert _policy() == (os.SCHED_FIFO, 20)
            assert _policy(other_tid) == (os.SCHED_FIFO, 19)
            assert sys.getswitchinterval() == pytest.approx(1e-4)
        assert _policy() == before_self and _policy(other_tid) == before_other
        assert sys.getswitchinterval() == switch
    finally:
        stop.set()
        other.join()


@needs_fifo
def test_a_second_session_in_the_process_does_not_demote_the_first():
    # plant loop and controller sample thread in one (composed) process
    entered, release = threading.Event(), threading.Event()
    seen = {}

    def first() -> None:
        with RealtimeSession(RealtimeParams(priority=30)):
            entered.set()
            release.wait()
            seen["first"] = _policy()

    t = threading.Thread(target=first)
    t.start()
    entered.wait()
    try:
        with RealtimeSession(RealtimeParams(priority=30)):
            assert _policy(t.native_id) == (os.SCHED_FIFO, 30)
    finally:
        release.set()
        t.join()
    assert seen["first"] == (os.SCHED_FIFO, 30)


def test_without_permission_the_thread_keeps_the_normal_scheduler_and_says_why(monkeypatch):
    def refuse(*args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(realtime.os, "sched_setscheduler", refuse)
    before = _policy()
    with RealtimeSession(RealtimeParams(priority=80)) as rt:
        assert rt.scheduling.policy == "SCHED_OTHER" and rt.scheduling.priority == 0
        assert "not permitted" in rt.scheduling.note and "rtprio" in rt.scheduling.note
        assert rt.scheduling.text.startswith("SCHED_OTHER")
    assert _policy() == before


def test_priority_zero_asks_for_nothing(monkeypatch):
    calls = []
    monkeypatch.setattr(realtime.os, "sched_setscheduler", lambda *a: calls.append(a))
    with RealtimeSession(RealtimeParams(priority=0)) as rt:
        assert rt.scheduling.policy == "SCHED_OTHER" and rt.scheduling.note == ""
    assert calls == []


def test_pinning_to_an_unavailable_cpu_is_reported_not_fatal():
    allowed = os.sched_getaffinity(0)
    with RealtimeSession(RealtimeParams(priority=0, cpu=1023)) as rt:
        assert "cpu 1023 not available" in rt.scheduling.note
        assert set(rt.scheduling.cpus) == allowed
    cpu = min(allowed)
    with RealtimeSession(RealtimeParams(priority=0, cpu=cpu)) as rt:
        assert rt.scheduling.cpus == (cpu,) and os.sched_getaffinity(0) == {cpu}
    assert os.sched_getaffinity(0) == allowed


def test_spin_until_returns_at_or_after_the_deadline():
    deadline = time.monotonic() + 2e-4
    assert spin_until(deadline) >= deadline
    past = time.monotonic() - 1.0
    assert spin_until(past) >= past
