"""Two emulated hosts on one machine: network namespaces joined by a veth pair.

:class:`TwoHosts` makes two network namespaces (the standard way to emulate
two machines on one: each has its own interfaces, addresses and routes),
joins them with a virtual Ethernet pair on a private /24, and adds latency
and loss to both ends with ``tc netem``. Where the kernel has no
``sch_netem``, the ``relay`` shaper joins the two hosts through a third, router
namespace instead, whose forwarded packets pass a userspace delay-and-drop
relay on a TUN device (:mod:`hyst_reliability.relay`); multicast is
not routed, so DDS discovers the other host by unicast
(``ROS_STATIC_PEERS``, Fast DDS initial peers). :func:`split_run` runs the
plant in one namespace and the controller and recorder in the other, so DDS
discovery and every bench message cross the link, and reports the loop's
round-trip latency as the plant measured it.

Needs root (``CAP_NET_ADMIN``) and iproute2; :func:`netns_unavailable` says
why it cannot run here. Fast DDS is told to use UDP only
(``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``): its shared-memory transport would
otherwise carry the messages between processes of one machine past the
emulated link.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import uuid
from pathlib import Path

from hyst_reliability.processes import BenchProcesses
from hyst_reliability.faults import SCENARIO, FaultOutcome, _lost, _readable
from hyst_reliability.relay import tun_unavailable
from hyst_common import topics
from hyst_experiments.scenarios import CONTROLLER, PLANT, RECORDER
from hyst_recorder.bag.reader import final_statuses


#: Fast DDS profile for lossy links: reliable writers announce what they sent
#: (heartbeat) every 20 ms instead of every 3 s, so a lost sample is asked
#: for again and resent within tens of milliseconds; in lockstep the loop
#: waits for it. Used through ``FASTRTPS_DEFAULT_PROFILES_FILE``.
LOSSY_LINK_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <publisher profile_name="hyst_lossy_link_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
    </times>
  </publisher>
</profiles>
"""


#: The controller's sensor watchdog on a lossy link [s] (the scenario's 0.5 s is
#: shorter than a lost discovery or data packet may take to be resent).
LOSSY_SENSOR_TIMEOUT_S = 5.0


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


def relay_unavailable() -> str | None:
    """Why the userspace ``relay`` shaper cannot run here, or None when it can."""
    if shutil.which("sysctl") is None:  # the router namespace forwards with it
        return "'sysctl' (procps) is not on PATH"
    return netns_unavailable() or tun_unavailable()


class TwoHosts:
    """Two network namespaces joined by a veth link (netem) or a router (relay); a context manager.

    Parameters
    ----------
    delay_ms : float
        One-way delay added at each end of the link [ms].
    loss_percent : float
        Packet loss added at each end [%]. With both 0 and the ``netem``
        shaper no qdisc is added (a plain link).
    shaper : {"netem", "relay"}
        How the delay and loss are made: ``tc netem`` on both ends of one
        veth link, or a router namespace between two veth links whose
        forwarded packets pass :mod:`hyst_reliability.relay`
        (delay and loss once per direction, as with netem).
    seed : int
        Seed of the relay's drop decisions.

    Attributes
    ----------
    names : tuple of str
        The two namespaces (plant side, controller side).
    addresses : tuple of str
        Their addresses on the link.
    """

    def __init__(self, delay_ms: float, loss_percent: float, shaper: str = "netem",
                 seed: int = 1) -> None:
        if shaper not in ("netem", "relay"):
            raise ValueError(f"shaper must be 'netem' or 'relay', not {shaper!r}")
        tag = uuid.uuid4().hex[:6]
        self.names = (f"hyst_p_{tag}", f"hyst_c_{tag}")
        self._links = (f"hp{tag}", f"hc{tag}")
        self.addresses = ("10.231.77.1", "10.231.77.2")
        self.delay_ms = delay_ms
        self.loss_percent = loss_percent
        self.shaper = shaper
        self.seed = seed
        self.router = f"hyst_r_{tag}"
        self._tun = f"ht{tag}"
        self._relay: subprocess.Popen | None = None
        #: The relay's counts (received, dropped, forwarded) after :meth:`close`.
        self.relay_counts: dict[str, int] = {}
        if shaper == "relay":
            self.addresses = ("10.231.77.1", "10.231.78.1")

    def exec_prefix(self, side: int) -> list[str]:
        """Command prefix that runs a program in namespace ``side`` (0 or 1)."""
        return ["ip", "netns", "exec", self.names[side]]

    def __enter__(self) -> "TwoHosts":
        if self.shaper == "relay":
            try:
                self._routed()
            except BaseException:
                self.close()
                raise
            return self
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

    def _routed(self) -> None:
        """Plant host - router - controller host; the router's forwarding passes the relay."""
        r, tun = self.router, self._tun
        _ip("netns", "add", r)
        _ip("-n", r, "link", "set", "lo", "up")
        sysctl = ["ip", "netns", "exec", r, "sysctl", "-qw", "net.ipv4.ip_forward=1",
                  "net.ipv4.conf.all.rp_filter=0", "net.ipv4.conf.default.rp_filter=0"]
        subprocess.run(sysctl, capture_output=True, text=True, check=True)
        for ns, link, addr in zip(self.names, self._links, self.addresses):
            gateway = addr.rsplit(".", 1)[0] + ".254"
            peer = f"{link}r"
            _ip("netns", "add", ns)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("link", "add", link, "type", "veth", "peer", "name", peer)
            _ip("link", "set", link, "netns", ns)
            _ip("link", "set", peer, "netns", r)
            _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", link)
            _ip("-n", ns, "link", "set", link, "up")
            _ip("-n", ns, "route", "add", "default", "via", gateway)
            _ip("-n", r, "addr", "add", f"{gateway}/24", "dev", peer)
            _ip("-n", r, "link", "set", peer, "up")
            # what arrives from a host is routed into the TUN device (the relay)...
            _ip("-n", r, "rule", "add", "iif", peer, "lookup", "100")
        _ip("-n", r, "tuntap", "add", "dev", tun, "mode", "tun")
        _ip("-n", r, "link", "set", tun, "up")
        # ... and what the relay writes back is routed by the main table to the other host
        _ip("-n", r, "route", "add", "default", "dev", tun, "table", "100")
        subprocess.run(["ip", "netns", "exec", r, "sysctl", "-qw",
                        f"net.ipv4.conf.{tun}.rp_filter=0"],
                       capture_output=True, text=True, check=True)
        self._relay = subprocess.Popen(
            ["ip", "netns", "exec", r, sys.executable, "-m", "hyst_reliability.relay",
             "--dev", tun, "--delay-ms", f"{self.delay_ms}", "--loss-percent",
             f"{self.loss_percent}", "--seed", str(self.seed)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        line = self._relay.stdout.readline().strip()
        if line != "ready":
            raise RuntimeError(f"the packet relay did not start: {line}")

    def close(self) -> None:
        """Stop the relay, delete the namespaces (the veth pairs go with them); idempotent."""
        if self._relay is not None:
            self._relay.terminate()
            try:
                out, _ = self._relay.communicate(timeout=10)
                lines = [ln for ln in out.splitlines() if ln.startswith("{")]
                if lines:
                    self.relay_counts = json.loads(lines[-1])
            except subprocess.TimeoutExpired:
                self._relay.kill()
                self._relay.wait()
            self._relay = None
        for ns in (*self.names, self.router):
            _ip("netns", "del", ns, check=False)

    def __exit__(self, *exc) -> None:
        self.close()


def split_run(workdir: Path, delay_ms: float = 1.0, loss_percent: float = 1.0,
              duration_s: float = 0.05, shaper: str = "netem") -> FaultOutcome:
    """Plant in one namespace, controller and recorder in the other, lockstep.

    With ``delay_ms = loss_percent = 0`` and the ``netem`` shaper the link is
    plain (no netem). With the ``relay`` shaper the hosts sit on two subnets
    behind a router namespace and find each other by unicast discovery
    (``ROS_STATIC_PEERS``); the relay's packet counts are reported.

    Specified: discovery works across the link, the run finishes with every
    message in the bag (reliable QoS retransmits what the link loses), and
    the plant measures the round trip (at least the link's two added delays).
    """
    shaped = f"{delay_ms:g} ms, {loss_percent:g}% loss each way" if delay_ms or loss_percent \
        else "no netem"
    if shaper == "relay":
        shaped += ", userspace relay in a router namespace"
    out = FaultOutcome(f"two hosts over veth ({shaped})")
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
           "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
    hosts = TwoHosts(delay_ms, loss_percent, shaper=shaper)
    if shaper == "relay":
        env["ROS_STATIC_PEERS"] = ";".join(hosts.addresses)
    if loss_percent > 0:
        profile = Path(workdir) / "fastdds_lossy_link.xml"
        profile.parent.mkdir(parents=True, exist_ok=True)
        profile.write_text(LOSSY_LINK_PROFILE)
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
    with hosts:
        wrappers = {PLANT: hosts.exec_prefix(0), CONTROLLER: hosts.exec_prefix(1),
                    RECORDER: hosts.exec_prefix(1)}
        sets = [f"hyst_plant.duration_s={duration_s}"]
        if loss_percent > 0:
            # a lost packet is resent after a heartbeat and an acknack, which may be lost
            # too: the controller's watchdog (and its wait for the command subscriber to
            # be matched before the first answer) must outlast that
            sets.append(f"hyst_controller.sensor_timeout_s={LOSSY_SENSOR_TIMEOUT_S}")
        with BenchProcesses(SCENARIO, sets, workdir, "lockstep", wrappers=wrappers,
                            env=env) as b:
            plant = b.wait(PLANT, 120)
            recorder = b.wait(RECORDER, 30)
    if shaper == "relay":
        counts = hosts.relay_counts
        out.checks["the relay forwarded the traffic"] = counts.get("forwarded", 0) > 0
        out.measures["packets relayed"] = float(counts.get("received", 0))
        out.measures["packets dropped by the relay"] = float(counts.get("dropped", 0))
    out.checks["plant finished (exit 0)"] = plant == 0
    # exit 5 (incomplete): finished with messages missing (counted by "no message lost");
    # 1 would be a bag it could not write
    out.checks["recorder finished the bag"] = recorder in (0, topics.EXIT_INCOMPLETE)
    if not out.checks["recorder finished the bag"]:
        out.detail = f"recorder exit code {recorder}: {b.log(RECORDER)[-2000:]}"
    out.checks["bag readable by rosbags"] = (b.bag / "metadata.yaml").exists() and _readable(b.bag)
    if not out.checks["bag readable by rosbags"]:
        out.detail = b.log(PLANT)[-2000:]
        return out
    status = final_statuses(b.bag).get("hyst_plant", {})
    rtt = {k: float(status.get(f"rtt_{k}_s", "nan")) for k in ("mean", "p99", "max")}
    out.measures.update({f"round trip {k} [ms]": v * 1e3 for k, v in rtt.items()})
    out.checks["round trip measured, >= the link's two delays"] = \
        rtt["mean"] >= 2 * delay_ms * 1e-3
    out.lost = _lost(b.bag, out=out)
    out.checks["no message lost"] = out.lost == 0
    return out
