"""Domain-id reservation: concurrent holders never get the same id."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import pytest

from hyst_common.domains import (BENCH_PROFILES, DomainBusy, isolate_run,
                                     reserve_domain, reserve_domain_id)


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


def _holder(reservation: str) -> subprocess.Popen:
    """Another process that makes ``reservation`` (a call of hyst_common.domains),
    prints the id and holds it for 30 s."""
    return subprocess.Popen(
        [sys.executable, "-c", "import time\n"
         "from hyst_common.domains import reserve_domain, reserve_domain_id\n"
         f"r = {reservation}; print(r.domain_id, flush=True); time.sleep(30)"],
        stdout=subprocess.PIPE, text=True)


def test_an_id_held_by_another_process_is_skipped_until_it_exits():
    holder = _holder("reserve_domain(122, 122)")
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


def test_isolate_run_fills_in_an_unset_domain():
    env: dict = {}
    held = isolate_run(env)
    try:
        assert env["ROS_DOMAIN_ID"] == str(held.domain_id)
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
        assert env["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"
        assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(BENCH_PROFILES)
    finally:
        held.release()


def _isolate_in_child(env: dict) -> subprocess.CompletedProcess:
    code = ("import sys\n"
            "from hyst_common.domains import DomainBusy, isolate_run\n"
            "try:\n"
            "    r = isolate_run()\n"
            "except DomainBusy as e:\n"
            "    print(e); sys.exit(3)\n"
            "print('joined' if r.joined else 'reserved', r.domain_id, r.holder)\n")
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=30)


def test_a_preset_domain_id_is_reserved():
    chosen = {"ROS_DOMAIN_ID": "123", "FASTDDS_BUILTIN_TRANSPORTS": "SHM",
              "FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"}
    before = dict(chosen)
    held = isolate_run(chosen)
    try:
        assert chosen == before  # the user's choices are kept
        assert held.domain_id == 123 and not held.joined
        with pytest.raises(RuntimeError):
            reserve_domain(123, 123)  # the random pick skips it too
    finally:
        held.release()


def test_a_child_joins_its_ancestors_reservation_and_a_later_stranger_is_refused():
    env = {**os.environ, "ROS_DOMAIN_ID": "124"}
    with reserve_domain_id(124):
        child = _isolate_in_child(env)
        assert child.returncode == 0 and child.stdout.split()[:2] == ["joined", "124"], \
            child.stderr
    # a holder that is not an ancestor: another process holds it, this one asks
    holder = _holder("reserve_domain_id(124)")
    try:
        assert holder.stdout.readline().strip() == "124"
        with pytest.raises(DomainBusy, match=rf"ROS_DOMAIN_ID=124 is held by a live bench "
                                             rf"run \(process {holder.pid}"):
            isolate_run({"ROS_DOMAIN_ID": "124"})
    finally:
        holder.kill()
        holder.wait()


def test_a_preset_domain_id_that_is_not_an_id_is_refused():
    for bad in ("abc", "-1", "233"):
        with pytest.raises(DomainBusy, match="is not a domain id"):
            isolate_run({"ROS_DOMAIN_ID": bad})


def test_children_that_inherit_the_lock_keep_the_id_reserved_after_the_holder_died():
    # the holder starts a child that inherits its lock descriptor, then dies by SIGKILL
    code = ("import os, subprocess, sys, time\n"
            "from hyst_common.domains import reserve_domain_id\n"
            "r = reserve_domain_id(125)\n"
            "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(30)'],\n"
            "                         pass_fds=r.pass_fds(), env=r.child_env(os.environ))\n"
            "print(child.pid, flush=True); time.sleep(30)\n")
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    child_pid = int(holder.stdout.readline())
    holder.kill()
    holder.wait()
    try:
        with pytest.raises(DomainBusy):
            reserve_domain_id(125)  # the child still holds it
    finally:
        os.kill(child_pid, signal.SIGKILL)
    deadline = time.monotonic() + 5
    while True:
        try:
            reserve_domain_id(125).release()
            break
        except DomainBusy:
            assert time.monotonic() < deadline
            time.sleep(0.05)


def test_the_bench_profile_sets_socket_sizes_and_heartbeat_for_every_participant_and_writer():
    ns = {"d": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(BENCH_PROFILES).getroot()
    udp = root.find("d:profiles/d:transport_descriptors/d:transport_descriptor", ns)
    assert udp.findtext("d:type", namespaces=ns) == "UDPv4"
    assert int(udp.findtext("d:receiveBufferSize", namespaces=ns)) == 4 * 2**20
    assert int(udp.findtext("d:sendBufferSize", namespaces=ns)) == 4 * 2**20
    participant = root.find("d:profiles/d:participant", ns)
    assert participant.get("is_default_profile") == "true"
    assert participant.findtext("d:rtps/d:userTransports/d:transport_id", namespaces=ns) \
        == udp.findtext("d:transport_id", namespaces=ns)
    writer = root.find("d:profiles/d:data_writer", ns)
    assert writer.get("is_default_profile") == "true"
    period = writer.find("d:times/d:heartbeatPeriod", ns)
    assert (int(period.findtext("d:sec", namespaces=ns)),
            int(period.findtext("d:nanosec", namespaces=ns))) == (0, 20_000_000)
