"""Domain-id reservation: concurrent holders never get the same id."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from hyst_interfaces.domains import isolate_run, reserve_domain


def test_two_reservations_differ_and_a_released_id_is_free_again():
    a = reserve_domain(120, 121)
    b = reserve_domain(120, 121)
    assert {a.domain_id, b.domain_id} == {120, 121}
    with pytest.raises(RuntimeError, match="held by another bench process"):
        reserve_domain(120, 121)
    a.release()
    a.release()  # idempotent
    with reserve_domain(120, 121) as c:
        assert c.domain_id == a.domain_id
    b.release()


def test_an_id_held_by_another_process_is_skipped_until_it_exits():
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\n"
         "from hyst_interfaces.domains import reserve_domain\n"
         "r = reserve_domain(122, 122); print(r.domain_id, flush=True); time.sleep(30)"],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "122"
        with pytest.raises(RuntimeError):
            reserve_domain(122, 122)
    finally:
        holder.kill()  # the OS drops the lock even on SIGKILL
        holder.wait()
    deadline = time.monotonic() + 5
    while True:
        try:
            reserve_domain(122, 122).release()
            break
        except RuntimeError:
            assert time.monotonic() < deadline
            time.sleep(0.05)


def test_isolate_run_respects_a_chosen_domain_and_fills_in_an_unset_one():
    chosen = {"ROS_DOMAIN_ID": "7", "FASTDDS_BUILTIN_TRANSPORTS": "SHM"}
    assert isolate_run(chosen) is None
    assert chosen == {"ROS_DOMAIN_ID": "7", "FASTDDS_BUILTIN_TRANSPORTS": "SHM"}
    env: dict = {}
    held = isolate_run(env)
    try:
        assert env["ROS_DOMAIN_ID"] == str(held.domain_id)
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
        assert env["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"
    finally:
        held.release()
