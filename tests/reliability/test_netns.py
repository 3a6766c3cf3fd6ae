"""Plant and controller on two emulated hosts: network namespaces joined by a veth pair.

The plant runs in one namespace, the controller and the recorder in the
other; DDS discovery (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, UDP only)
and every message cross the link. The namespaces are deleted after each test
whatever happens. Latency and loss come from ``tc netem`` where the kernel
has it, and from the userspace relay in a router namespace where it has a
TUN device (this machine's kernel has no ``sch_netem``). Skipped, with the
reason, where neither is possible.
"""

from __future__ import annotations

import subprocess

import pytest

from hyst_reliability.netns import (TwoHosts, netem_unavailable, netns_unavailable,
                                            relay_unavailable, split_run)

pytestmark = pytest.mark.ros

NETNS = netns_unavailable()
NETEM = NETNS or netem_unavailable()
RELAY = NETNS or relay_unavailable()


def _namespaces() -> set[str]:
    out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    return {line.split()[0] for line in out.splitlines() if line.strip()}


@pytest.fixture
def no_leftover_namespaces():
    """Every namespace a test makes is gone after it."""
    before = _namespaces()
    yield
    assert _namespaces() <= before


@pytest.mark.skipif(NETNS is not None, reason=f"network namespaces unavailable: {NETNS}")
@pytest.mark.parametrize("delay_ms, loss_percent, shaper", [
    (0.0, 0.0, "netem"),
    pytest.param(1.0, 1.0, "netem", marks=pytest.mark.skipif(
        NETEM is not None, reason=f"no latency/loss emulation: {NETEM}")),
    pytest.param(1.0, 2.0, "relay", marks=pytest.mark.skipif(
        RELAY is not None, reason=f"no userspace relay: {RELAY}")),
])
def test_loop_runs_across_two_hosts_and_reports_its_round_trip(
        tmp_path, no_leftover_namespaces, delay_ms, loss_percent, shaper):
    outcome = split_run(tmp_path, delay_ms, loss_percent, shaper=shaper)
    # losses are counted by the report, not asserted (see test_faults.py)
    essential = {k: v for k, v in outcome.checks.items() if k != "no message lost"}
    assert all(essential.values()), (outcome.failed(), outcome.measures, outcome.detail)
    assert outcome.lost >= 0
    assert outcome.measures["round trip mean [ms]"] > 0
    if shaper == "relay":  # packets were really dropped, and the loop survived them
        assert outcome.measures["packets dropped by the relay"] > 0


@pytest.mark.skipif(NETNS is not None, reason=f"network namespaces unavailable: {NETNS}")
@pytest.mark.parametrize("shaper", ["netem", "relay"])
def test_namespaces_are_removed_when_setting_up_fails(no_leftover_namespaces, shaper):
    hosts = TwoHosts(delay_ms=1.0, loss_percent=1.0, shaper=shaper)
    hosts._links = ("x" * 20, "y" * 20)  # longer than IFNAMSIZ: 'ip link add' fails
    with pytest.raises(subprocess.CalledProcessError):
        with hosts:
            pass
