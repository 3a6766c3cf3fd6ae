"""Domain-id reservation: concurrent holders never get the same id."""

from __future__ import annotations

import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import pytest

from hyst_interfaces.domains import BENCH_PROFILES, isolate_run, reserve_domain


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
    chosen = {"ROS_DOMAIN_ID": "7", "FASTDDS_BUILTIN_TRANSPORTS": "SHM",
              "FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"}
    before = dict(chosen)
    assert isolate_run(chosen) is None
    assert chosen == before
    env: dict = {}
    held = isolate_run(env)
    try:
        assert env["ROS_DOMAIN_ID"] == str(held.domain_id)
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
        assert env["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"
        assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(BENCH_PROFILES)
    finally:
        held.release()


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
