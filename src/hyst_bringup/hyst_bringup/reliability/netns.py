"""Two emulated hosts on one machine: network namespaces joined by a veth pair.

:class:`TwoHosts` makes two network namespaces (the standard way to emulate
two machines on one: each has its own interfaces, addresses and routes),
joins them with a virtual Ethernet pair on a private /24, and adds latency
and loss to both ends with ``tc netem``. :func:`split_run` runs the plant in
one namespace and the controller and recorder in the other, so DDS discovery
and every bench message cross the link, and reports the loop's round-trip
latency as the plant measured it.

Needs root (``CAP_NET_ADMIN``) and iproute2; :func:`netns_unavailable` says
why it cannot run here. Fast DDS is told to use UDP only
(``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``): its shared-memory transport would
otherwise carry the messages between processes of one machine past the
emulated link.
"""

from __future__ import annotations

import os
import subprocess
import uuid
from pathlib import Path

from hyst_bringup.reliability.bench import BenchProcesses
from hyst_bringup.reliability.faults import SCENARIO, FaultOutcome, _lost, _readable
from hyst_bringup.scenarios import CONTROLLER, PLANT, RECORDER
from hyst_bringup.summary import final_statuses


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


def netns_unavailable() -> str | None:
    """Why network namespaces cannot be used here, or None when they can."""
    probe = f"hyst_probe_{uuid.uuid4().hex[:6]}"
    try:
        made = _ip("netns", "add", probe, check=False)
    except FileNotFoundError:
        return "iproute2 ('ip') is not installed"
    if made.returncode != 0:
        return f"'ip netns add' is not permitted: {made.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return None


def netem_unavailable() -> str | None:
    """Why ``tc netem`` cannot add latency and loss here, or None when it can."""
    probe = f"hyst_probe_{uuid.uuid4().hex[:6]}"
    if _ip("netns", "add", probe, check=False).returncode != 0:
        return "'ip netns add' is not permitted"
    try:
        _ip("-n", probe, "link", "set", "lo", "up", check=False)
        tried = subprocess.run(["ip", "netns", "exec", probe, "tc", "qdisc", "add", "dev", "lo",
                                "root", "netem", "delay", "1ms"], capture_output=True, text=True)
    except FileNotFoundError:
        return "'tc' (iproute2) is not installed"
    finally:
        _ip("netns", "del", probe, check=False)
    if tried.returncode != 0:
        return (f"'tc qdisc add ... netem' failed ({tried.stderr.strip()}): this kernel lacks "
                "the sch_netem module")
    return None


class TwoHosts:
    """Two network namespaces joined by a veth link with netem; a context manager.

    Parameters
    ----------
    delay_ms : float
        One-way delay added at each end of the link [ms].
    loss_percent : float
        Packet loss added at each end [%]. With both 0 no netem qdisc is
        added (a plain link, for kernels without ``sch_netem``).

    Attributes
    ----------
    names : tuple of str
        The two namespaces (plant side, controller side).
    addresses : tuple of str
        Their addresses on the link.
    """

    def __init__(self, delay_ms: float, loss_percent: float) -> None:
        tag = uuid.uuid4().hex[:6]
        self.names = (f"hyst_p_{tag}", f"hyst_c_{tag}")
        self._links = (f"hp{tag}", f"hc{tag}")
        self.addresses = ("10.231.77.1", "10.231.77.2")
        self.delay_ms = delay_ms
        self.loss_percent = loss_percent

    def exec_prefix(self, side: int) -> list[str]:
        """Command prefix that runs a program in namespace ``side`` (0 or 1)."""
        return ["ip", "netns", "exec", self.names[side]]

    def __enter__(self) -> "TwoHosts":
        try:
            for ns in self.names:
                _ip("netns", "add", ns)
            _ip("link", "add", self._links[0], "type", "veth", "peer", "name", self._links[1])
            for ns, link, addr in zip(self.names, self._links, self.addresses):
                _ip("link", "set", link, "netns", ns)
                _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", link)
                _ip("-n", ns, "link", "set", link, "up")
                _ip("-n", ns, "link", "set", "lo", "up")
                # multicast (DDS discovery) leaves by the link
                _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", link)
                if self.delay_ms == 0 and self.loss_percent == 0:
                    continue
                subprocess.run(["ip", "netns", "exec", ns, "tc", "qdisc", "add", "dev", link,
                                "root", "netem", "delay", f"{self.delay_ms}ms",
                                "loss", f"{self.loss_percent}%"],
                               capture_output=True, text=True, check=True)
        except BaseException:
            self.close()
            raise
        return self

    def close(self) -> None:
        """Delete both namespaces (the veth pair goes with them); idempotent."""
        for ns in self.names:
            _ip("netns", "del", ns, check=False)

    def __exit__(self, *exc) -> None:
        self.close()


def split_run(workdir: Path, delay_ms: float = 1.0, loss_percent: float = 1.0,
              duration_s: float = 0.05) -> FaultOutcome:
    """Plant in one namespace, controller and recorder in the other, lockstep.

    With ``delay_ms = loss_percent = 0`` the link is plain (no netem).

    Specified: discovery works across the link, the run finishes with every
    message in the bag (reliable QoS retransmits what the link loses), and
    the plant measures the round trip (at least the link's two added delays).
    """
    shaped = f"{delay_ms:g} ms, {loss_percent:g}% loss each way" if delay_ms or loss_percent \
        else "no netem"
    out = FaultOutcome(f"two hosts over veth ({shaped})")
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
           "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
    with TwoHosts(delay_ms, loss_percent) as hosts:
        wrappers = {PLANT: hosts.exec_prefix(0), CONTROLLER: hosts.exec_prefix(1),
                    RECORDER: hosts.exec_prefix(1)}
        with BenchProcesses(SCENARIO, [f"hyst_plant.duration_s={duration_s}"], workdir,
                            "lockstep", wrappers=wrappers, env=env) as b:
            plant = b.wait(PLANT, 120)
            recorder = b.wait(RECORDER, 30)
    out.checks["plant finished (exit 0)"] = plant == 0
    # exit 1: finished with messages missing (counted by "no message lost")
    out.checks["recorder finished the bag"] = recorder in (0, 1)
    out.checks["bag readable by rosbags"] = (b.bag / "metadata.yaml").exists() and _readable(b.bag)
    if not out.checks["bag readable by rosbags"]:
        out.detail = b.log(PLANT)[-2000:]
        return out
    status = final_statuses(b.bag).get("hyst_plant", {})
    rtt = {k: float(status.get(f"rtt_{k}_s", "nan")) for k in ("mean", "p99", "max")}
    out.measures.update({f"round trip {k} [ms]": v * 1e3 for k, v in rtt.items()})
    out.checks["round trip measured, >= the link's two delays"] = \
        rtt["mean"] >= 2 * delay_ms * 1e-3
    out.lost = _lost(b.bag)
    out.checks["no message lost"] = out.lost == 0
    return out
