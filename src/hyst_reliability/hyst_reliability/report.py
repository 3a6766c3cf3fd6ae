"""``hyst_reliability``: inject every fault and bad input N times, count, write the report.

Two kinds of trials, the faults repeated ``--fault-repeat`` times, the
suites ``--repeat`` times:

* the process-level fault scenarios of :mod:`hyst_reliability.faults`
  (and the two-host run of :mod:`hyst_reliability.netns` where
  network namespaces are permitted), each with its checks, its measured
  figures and the messages its bag lost;
* the bad-input test suites (parameters, scenarios, messages, signals to the
  runner, a killed bag writer, the property-based tests of the cores), run
  with pytest; every test case counts as one trial.

It writes ``docs/RELIABILITY.md`` (``--out``) and exits 0 when every trial
survived as specified, 1 otherwise. The logs of a failed trial (its nodes'
output, or the suite's pytest output) are kept in ``--logs`` (default
``bags/reliability_logs``) and named in the progress lines. Run it from the
repository root (it needs ``tests/``), after ``source ros2_ws/env.sh``.
"""

from __future__ import annotations

import argparse
import os
import platform
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from rclpy.utilities import get_rmw_implementation_identifier

from hyst_experiments.progress import ProgressBar
from hyst_reliability.faults import FAULTS, STRESS_FAULTS, FaultOutcome
from hyst_experiments.scenarios import bags_root
from hyst_common import topics
from hyst_common.console import console_main
from hyst_common.domains import bench_dds_environment, reserve_domain
from hyst_reliability.netns import (netem_unavailable, netns_unavailable, relay_unavailable,
                                    split_run)

#: The bad-input suites: pytest arguments (node ids relative to the repository, maybe a
#: ``-k`` selection) and what they try.
SUITES: tuple[tuple[str, str], ...] = (
    ("tests/graph/test_bad_input.py",
     "commands with NaN, infinity, out-of-range value, wrong channel list; stale commands; "
     "silent controller; parameters out of range at start and at runtime, wrong type"),
    ("tests/reliability/test_messages.py",
     "future command stamps; NaN, infinite or incomplete sensor samples; stale sensor "
     "stamps; sensor watchdog; seeded drop injection; reliability parameter ranges"),
    ("tests/integration/test_bad_input_cli.py",
     "malformed, non-UTF-8 or folder scenarios, unknown keys or sections, values out of "
     "range, of the wrong type, 400-digit or invalid YAML in a scenario, an override or on "
     "a node's command line; a controller sample time other than the plant's; run names "
     "with '/', '..' or 300 characters; read-only, missing or full bags folders (one line, "
     "exit 2, nothing written; a full disk: exit 1, no half-written file)"),
    ("tests/core/test_controller_latm.py -k model_file",
     "missing, unreadable or mismatched model files (format, version, keys, values), also "
     "at the controller's start"),
    ("tests/integration/test_runner_signals.py",
     "SIGINT and SIGTERM to the runner: every node exits, the bag is finished, exit 130/143"),
    ("tests/bag/test_bag_stream.py::test_bag_info_and_repair_of_a_killed_writer",
     "a bag writer killed mid-chunk: readable to the last complete chunk, repaired"),
    ("tests/integration/test_bag_tools.py -k 'hostile or fifo or repair'",
     "hostile bags (files under 8 bytes, empty, random, random body after the magic, "
     "flipped bytes, bad or wrong-typed metadata.yaml and params.yaml, paths and links out "
     "of the bag, an empty folder, a FIFO) through hyst_bag_info, hyst_analyze, "
     "hyst_replay: one line, exit 2; --repair writes only inside the bag, keeps every "
     "original"),
    ("tests/integration/test_bag_fuzz.py -m 'not slow'",
     "hypothesis: mutated copies of a real bag (truncation, bit flips, metadata.yaml and "
     "params.yaml values of other types, file names out of the bag, a FIFO, a folder or a "
     "link in place of a file) through every bag tool under a time limit: documented exit "
     "code, no exception, nothing written outside the bag"),
    ("tests/core/test_properties_plant.py",
     "hypothesis: Lambert-W, play (backlash), Jiles-Atherton, amplifier, sensors, whole "
     "plant models"),
    ("tests/core/test_properties_controller.py",
     "hypothesis: PID, setpoint (whole parameter ranges), force split, current law, MNN, "
     "open-loop signal"),
    ("tests/core/test_properties_hysteresis.py",
     "hypothesis: Prandtl-Ishlinskii, backlash sum, Bouc-Wen: bands, monotonicity, wiping "
     "out of minor loops at their reversal points, saturation, bounded z"),
    ("tests/core/test_properties_registry.py",
     "hypothesis: every plant model and variant under random valid commands; every "
     "scenario's loop with disturbed and spiked sensor samples; every controller fed "
     "random finite samples"),
)


#: The fault scenarios that run in lockstep (every message must reach the bag).
LOCKSTEP_FAULTS = frozenset({"nominal_lockstep", "controller_killed_lockstep",
                             "recorder_sigkill", "two_hosts", "two_hosts_netem",
                             "two_hosts_relay", *STRESS_FAULTS})


#: How to read the messages-lost column: the two ways a bag has been seen to lose messages.
READING_LOSSES = """## Reading the messages-lost column

The notes name every topic that lost messages and in how many trials. Two
patterns have been seen on this bench:

- *the plant's topics stop part-way*: the recorder gets `/clock` and
  `/bench/sensors` (and `/bench/truth`) up to some sample and no more, while
  the plant and the controller carry on. Seen with Fast DDS 2.14's
  shared-memory transport (eProsima/Fast-DDS issues 5053, 5469, 5759), the
  reason the bench runs Fast DDS on UDP only (`FASTDDS_BUILTIN_TRANSPORTS=UDPv4`,
  `hyst_common.domains.BENCH_TRANSPORTS`, shown in the machine line; try
  `FASTDDS_BUILTIN_TRANSPORTS=DEFAULT hyst_reliability --out /tmp/shm.md` to
  compare). On UDP it came from a datagram lost at the recorder's 208 KiB
  socket while the recorder was not scheduled, whose repair waited for Fast
  DDS's 3 s heartbeat, longer than the plant's final wait for
  acknowledgements (2 s): the bench's Fast DDS profile,
  `hyst_common/fastdds_bench.xml`, gives 4 MiB sockets and a 20 ms
  heartbeat (`hyst_lockstep_loss` compares with and without it).
- *the controller's topics are missing from the start*: on UDP, in some runs
  the recorder recorded none (or only the later part) of the controller's
  `/bench/command` and `/controller/internals`, while it recorded the
  controller's `/diagnostics`, every plant topic, and the plant got every
  command. The plant starts when the controller and the recorder subscribe to
  its samples; it cannot see whether the recorder's readers and the
  controller's writers have matched, which DDS discovers pair by pair and
  late on a loaded machine. The recorder therefore subscribes to
  `/bench/sensors` only once its command and internals readers each have a
  matched publisher (`recorder_node.SENSORS_GATE_TIMEOUT_S`); what this
  leaves is the writer side: the controller's writer may match the recorder's
  reader a few samples after the reader matched it. The controller therefore
  sends its first answer only once its writers have matched the recorder's
  readers (`wait_for_recorder`, default true), and the plant starts only once
  every recorder has said it is ready (its first progress message).
- *gaps in the middle of the run on every topic, under load*: with keep-last
  histories of 1000 the plant and the controller ran ahead of a recorder that
  was not scheduled for a while, and the oldest samples were overwritten
  before the recorder took them. The plant's flow control
  (`bench.recorder_window`: it publishes sample k only once the recorder holds
  sample k - window) makes that impossible; the stress trials above (a CPU
  hog on every core; the recorder stopped for 2 s) count it per topic.
"""


#: How the two-host trials add latency and loss, and why not with netem here.
NETWORK_EMULATION = """## Latency and loss between the hosts

`tc netem` is the usual way to add latency and loss to a link; where the
kernel lacks `sch_netem` (`tc qdisc add ... netem` fails with "Specified qdisc
kind is unknown"), the netem trial is skipped with that reason. The relay
trial adds them another real way: the two hosts sit on two subnets behind a
third, router namespace; policy routing (`ip rule iif <link> lookup 100`,
table 100: default route into a TUN device) hands every packet the router
forwards to `python -m hyst_reliability.relay`, which drops it with
the set probability (seeded) or writes it back into the TUN device after the
set delay, from where the kernel routes it on to the other host. Each
direction gets the delay and the loss once, as with netem on both ends of a
link; the relay counts the packets it received and dropped (columns above).
Multicast is not routed, so the hosts discover each other by unicast
(`ROS_STATIC_PEERS`), as on two machines in different subnets.
"""


#: Who may publish on a run's topics: DDS Security is not available here; what the
#: publisher check does instead.
SECURITY = """## Strangers on the domain: DDS Security and the publisher check

DDS Security (SROS2) cannot be used with this bench's ROS wheels: their Fast
DDS (`ros2_ws/.venv/lib/libfastrtps.so.2.14.5`) is built without it. `strings
ros2_ws/.venv/lib/libfastrtps.so.2.14.5 | grep -c PKI-DH` prints 0 (no
`DDS:Auth:PKI-DH` authentication plugin), its messages about security tokens
say "Received PID_IDENTITY_TOKEN but security is disabled", and the
`sros2` package (`ros2 security`) is not installed. Any process that joins a
run's domain can therefore publish on its topics.

On a full ROS 2 Jazzy install (Fast DDS built with `-DSECURITY=ON`, as the
binary packages are), SROS2 authenticates every participant and can encrypt
and access-control every topic:

1. Make a keystore and one enclave per process: `ros2 security
   create_keystore ~/hyst_keystore`, then `ros2 security create_enclave
   ~/hyst_keystore /hyst/plant` (and `/hyst/controller`, `/hyst/recorder`).
   For access control, write a policy naming which enclave may publish and
   subscribe to which topic (the plant publishes `/clock`, `/bench/sensors`,
   `/bench/truth`, `/diagnostics`; the controller `/bench/command`,
   `/controller/internals`, `/diagnostics`; the recorder only subscribes) and
   generate the permissions with `ros2 security create_permission` (or
   `generate_artifacts -p policy.xml`).
2. In every shell that starts a node: `export ROS_SECURITY_KEYSTORE=~/hyst_keystore
   ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce`, and start each
   node in its enclave: `plant_node --ros-args --enclave /hyst/plant
   --params-file ...` (likewise the controller and the recorder). With
   `Enforce`, a node without valid security files does not start, and a
   participant without a certificate of the keystore's CA is not matched.
3. Keep the keystore's private keys (`private/`) on the bench machines only.

What the bench's publisher check does instead (`hyst_common/publishers.py`,
on by default: `bench.publisher_check`, `publisher_check`): every node lists
the publishers of the topics it depends on (`get_publishers_info_by_topic`:
node name, namespace, endpoint GID) every 0.1 s. A publisher whose node is not
the topic's bench node (`hyst_plant`, its `hyst_plant_io` input node,
`hyst_controller`), or that comes from a second DDS participant under a node
name already pinned to a first (the GID's first 12 bytes name the participant,
one per process or composed graph), is foreign. This rclpy gives no publisher
GID per message, so before acting on a message it cannot take back (a
command, a run's end, a `/clock`) a node also compares its subscription's
matched publishers with the topic's roles (a DDS reader takes samples only
from matched writers). A foreign publisher ends the run in the plant's safe
state (`foreign_publisher`, exit code 7), the controller answers with 0 V, the
recorder acts on no final status or clock of uncertain origin, records every
message and names the strangers in the bag (`hyst.foreign_publishers`,
reported by `hyst_bag_info`). The bench's tools also reserve a preset
`ROS_DOMAIN_ID` on their machine and refuse one that a live run holds.

It protects against careless and ordinary hostile publishers on the domain: a
`hyst_replay` of an old bag, a second run forced onto the domain, a script
that publishes a status, a clock or a command under any node name. It does
not protect against a stranger that starts before the run under a bench node
name (it is pinned first; the run's own node is then the second participant,
so the run still ends as `foreign_publisher`), against a publisher that
appears, publishes and leaves between two polls while it is the only
publisher matched on its topic, against readers (anyone on the domain can
subscribe and read every topic), or against anyone who writes RTPS packets
directly (GUIDs and node names are not authenticated without DDS Security).
Localhost-only discovery (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`, the
runner's default) keeps other machines out; only SROS2 keeps local users out.
"""


#: How to split the bench over two real machines (the two-host trial emulates it).
TWO_MACHINES = """## Plant and controller on two machines

The two-host trials above run the plant in one network namespace and the
controller and recorder in another (the standard way to emulate two hosts on
one machine: own interfaces, addresses and routes). On two real machines:

1. On both, `source ros2_ws/env.sh` (it also sets the bench's Fast DDS
   transport, `FASTDDS_BUILTIN_TRANSPORTS=UDPv4`: shared memory only works
   within one machine anyway) and the same domain: `export ROS_DOMAIN_ID=215`
   (an id that no other ROS graph on the network uses, outside 1-101, the ids
   the bench reserves for its own runs on each machine, which nodes started
   by hand do not reserve; 215-232 are also clear of Linux's ephemeral
   ports). Discovery: `export
   ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET` (never `LOCALHOST`, which keeps
   discovery inside one machine). Where multicast does not reach the other
   machine (another subnet, a router, a switch that filters multicast), name
   it: `export ROS_STATIC_PEERS=<its address>` (semicolon-separated for
   several; rmw_fastrtps makes them Fast DDS initial peers and discovers by
   unicast, as the relay trial above does). Let UDP through the firewalls:
   ports 7400 + 250 * ROS_DOMAIN_ID and the following 250 (discovery and data).
2. Controller machine: start the recorder first, `recorder --ros-args
   --params-file <scenario>.yaml -p use_sim_time:=true -p output_dir:=bags`,
   then `controller_node --ros-args --params-file <scenario>.yaml -p
   use_sim_time:=true` (in any order: the plant starts only once the
   recorder says all its readers are matched, and the controller answers
   only once its writers have matched the recorder).
3. Plant machine: `plant_node --ros-args --params-file <scenario>.yaml -p
   use_sim_time:=true`. It waits for the two sensor subscribers, a command
   publisher and the recorder's progress, runs, and every node exits when the
   plant announces the end (the recorder once the bag is finished). `hyst_bag_info
   bags/<run>` lists the messages, and the summary's `round trip` line (from
   the plant's `/diagnostics`) gives the loop's latency over the network.

Clock: lockstep runs need no clock synchronisation (simulated time travels in
`/clock`, and the bag contents are those of a one-machine run). For
wall-clock runs add `-p bench.clock_mode:=wallclock` and `-p
use_sim_time:=false` on every node; the plant measures the round trip on its
own monotonic clock, but the publish times in the bag come from each
sender's clock, so synchronise the clocks (chrony, or PTP for sub-millisecond
agreement) before comparing them across machines.

Lossy networks: a reliable writer resends a lost sample only after its next
heartbeat and the reader's acknack (Fast DDS default heartbeat: 3 s). In
lockstep the loop waits for it, so with the default heartbeat one lost packet
can hold the loop for seconds, past the plant's `bench.command_timeout_s`. Point
`FASTRTPS_DEFAULT_PROFILES_FILE` on both machines at a profile with a short
heartbeat (the relay trial writes one with 20 ms:
`hyst_reliability.netns.LOSSY_LINK_PROFILE`), and raise the
controller's `sensor_timeout_s` above the worst resend time (the relay trial
uses 5 s).
"""


@dataclass
class Tally:
    """Trials of one fault scenario or one test suite."""

    what: str
    tried: int = 0
    survived: int = 0
    lost: list[int] = field(default_factory=list)
    measures: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    failures: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    skipped: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    #: per topic: messages lost, trials that lost any
    lost_topics: dict[str, list[int]] = field(default_factory=dict)

    def add(self, outcome: FaultOutcome) -> None:
        """Count one fault run."""
        self.tried += 1
        self.survived += outcome.survived
        if outcome.lost >= 0:
            self.lost.append(outcome.lost)
        for k, v in outcome.measures.items():
            self.measures[k].append(v)
        for name in outcome.failed():
            self.failures[name] += 1
        for topic, n in outcome.lost_by_topic.items():
            tally = self.lost_topics.setdefault(topic, [0, 0])
            tally[0] += n
            tally[1] += 1


def fault_scenarios(only: frozenset[str] | None = None
                    ) -> tuple[dict, dict[str, tuple[str, str]]]:
    """The fault scenarios this machine can run, and the skipped ones with why.

    ``only``: just these fault scenarios (by name). Returns ``({name:
    run(workdir)}, {name: (what, why skipped)})``.
    """
    scenarios = dict(FAULTS)
    skipped: dict[str, str] = {}
    if netns_unavailable() is None:
        scenarios["two_hosts"] = lambda d: split_run(d, 0.0, 0.0)
        why = netem_unavailable()
        if why is None:
            scenarios["two_hosts_netem"] = lambda d: split_run(d, 1.0, 1.0)
        else:
            skipped["two_hosts_netem"] = ("two hosts over veth (1 ms, 1% loss each way)", why)
        why_relay = relay_unavailable()
        if why_relay is None:
            scenarios["two_hosts_relay"] = lambda d: split_run(d, 1.0, 1.0, shaper="relay")
        else:
            skipped["two_hosts_relay"] = ("two hosts behind a relay (1 ms, 1% loss each way)",
                                          why_relay)
    else:
        skipped["two_hosts"] = ("two hosts over veth", netns_unavailable())
    if only is not None:
        scenarios = {k: v for k, v in scenarios.items() if k in only}
        skipped = {k: v for k, v in skipped.items() if k in only}
    return scenarios, skipped


def trial_count(name: str, repeat: int, stress_repeat: int) -> int:
    """How many trials of fault scenario ``name``: the stress cases run ``stress_repeat`` times."""
    return stress_repeat if name in STRESS_FAULTS else repeat


def _keep_logs(trial: Path, keep: Path | None) -> str:
    """Copy the ``*.log`` files (the nodes' stdout and stderr) of a failed trial to ``keep``.

    Returns ``"; logs in <folder>"``, or "" without ``keep`` or logs.
    """
    logs = sorted(trial.rglob("*.log")) if trial.is_dir() else []
    if keep is None or not logs:
        return ""
    dest = keep / trial.name
    dest.mkdir(parents=True, exist_ok=True)
    for log in logs:
        shutil.copy2(log, dest / "_".join(log.relative_to(trial).parts))
    return f"; logs in {dest}"


def run_faults(repeat: int, workdir: Path, log=print, keep: Path | None = None,
               plan: tuple[dict, dict] | None = None,
               stress_repeat: int | None = None) -> dict[str, Tally]:
    """Every fault scenario ``repeat`` times (plus the two-host run when possible).

    The stress cases (:data:`~hyst_reliability.faults.STRESS_FAULTS`)
    run ``stress_repeat`` times (default ``repeat``); 0 leaves them out.
    ``log`` is called once per trial, after it; the node logs of a failed
    trial are copied to ``keep/<scenario>_<i>/`` (:func:`_keep_logs`).
    ``plan``: the result of :func:`fault_scenarios`, when the caller has it.
    """
    stress_repeat = repeat if stress_repeat is None else stress_repeat
    scenarios, skipped = plan or fault_scenarios()
    tallies: dict[str, Tally] = {}
    for name, run in scenarios.items():
        for i in range(trial_count(name, repeat, stress_repeat)):
            trial = workdir / f"{name}_{i}"
            try:
                outcome = run(trial)
            except Exception as e:  # a trial that crashed failed; the others still run
                outcome = FaultOutcome(name, checks={
                    f"ran without an exception ({type(e).__name__}: {e})"[:160]: False})
            tally = tallies.setdefault(name, Tally(outcome.name))
            tally.add(outcome)
            log(f"{name} #{i + 1}: {'survived' if outcome.survived else 'FAILED'}"
                f"{'' if outcome.survived else ' ' + str(outcome.failed())}"
                f"{'' if outcome.survived else _keep_logs(trial, keep)}")
    for name, (what, why) in skipped.items():
        tallies[name] = Tally(what, skipped={why: repeat})
    return tallies


def run_suites(repeat: int, repo: Path, workdir: Path, log=print,
               keep: Path | None = None) -> dict[str, Tally]:
    """Every bad-input suite ``repeat`` times with pytest; one trial per test case.

    ``log`` is called once per suite run, after it; the pytest output of a
    run with a failure goes to ``keep/suite_<i>_<j>.log``.
    """
    tallies = {node: Tally(what) for node, what in SUITES}
    for i in range(repeat):
        for j, (node, _) in enumerate(SUITES):
            xml = workdir / f"suite_{i}_{j}.xml"
            proc = subprocess.run([sys.executable, "-m", "pytest", *shlex.split(node), "-q",
                                   "-p", "no:cacheprovider", f"--junitxml={xml}"],
                                  cwd=repo, capture_output=True, text=True,
                                  env={**os.environ, "HYST_HYPOTHESIS_RANDOM": "1"})
            tally = tallies[node]
            kept = ""
            if proc.returncode != 0 and keep is not None:
                keep.mkdir(parents=True, exist_ok=True)
                path = keep / f"suite_{i}_{j}.log"
                path.write_text(f"$ pytest {node}\n{proc.stdout}\n--- stderr ---\n{proc.stderr}")
                kept = f"; pytest output in {path}"
            if not xml.exists():
                tally.tried += 1
                tally.failures["pytest did not run"] += 1
                log(f"{node} #{i + 1}: pytest did not run (exit {proc.returncode}){kept}")
                continue
            root = ET.parse(xml).getroot()
            for prop in root.iter("property"):  # e.g. fuzz_cases of a fuzz test
                try:
                    tally.measures[prop.get("name", "?")].append(float(prop.get("value")))
                except (TypeError, ValueError):
                    pass
            for case in root.iter("testcase"):
                name = case.get("name", "?")
                skip = case.find("skipped")
                if skip is not None:
                    tally.skipped[skip.get("message", "skipped")] += 1
                    continue
                tally.tried += 1
                if case.find("failure") is None and case.find("error") is None:
                    tally.survived += 1
                else:
                    tally.failures[name] += 1
            log(f"{node} #{i + 1}: {tally.survived}/{tally.tried} so far{kept}")
    return tallies


def _specified(doc: str | None) -> str:
    """The ``Specified: ...`` paragraph of a scenario's docstring, on one line."""
    for para in (doc or "").split("\n\n"):
        text = " ".join(para.split())
        if text.startswith("Specified:"):
            return text[len("Specified:"):].strip()
    return " ".join((doc or "").split("\n\n")[0].split())


def _measures(t: Tally) -> str:
    parts = []
    for k, v in t.measures.items():
        if len(v) == 1:
            parts.append(f"{k} {v[0]:.4g}")
        else:
            parts.append(f"{k} {statistics.mean(v):.4g} (max {max(v):.4g})")
    return "; ".join(parts)


def _notes(t: Tally) -> str:
    notes = [f"failed: {k} ({n}x)" for k, n in t.failures.items()]
    if t.measures.get("fuzz_cases"):
        cases = t.measures["fuzz_cases"]
        notes.append(f"{sum(cases):.0f} fuzz cases over {len(cases)} fuzz runs")
    if t.lost:  # per topic, zeros included, over the trials with a final status
        per_topic = {topic: t.lost_topics.get(topic, [0, 0])
                     for topic in topics.PER_SAMPLE_TOPICS}
        per_topic.update(t.lost_topics)
        notes.append("lost per topic: " + ", ".join(
            f"{topic} {n}" + (f" in {trials} trial(s)" if trials else "")
            for topic, (n, trials) in per_topic.items()))
    notes += [f"skipped {n}x: {why}" for why, n in t.skipped.items()]
    return "; ".join(notes)


def _lost_cell(t: Tally) -> str:
    """Messages lost summed over the trials, and in how many trials any was lost."""
    if not t.lost:
        return "n/a"
    hit = sum(1 for n in t.lost if n > 0)
    return f"{sum(t.lost)} ({hit} of {len(t.lost)} trials)"


def render(faults: dict[str, Tally], suites: dict[str, Tally], repeat: int,
           wall_s: float, fault_repeat: int | None = None,
           stress_repeat: int | None = None, only: frozenset[str] | None = None) -> str:
    """The markdown report."""
    fault_repeat = repeat if fault_repeat is None else fault_repeat
    transports = os.environ.get("FASTDDS_BUILTIN_TRANSPORTS", "Fast DDS default")
    profiles = os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") or "none"
    lines = [
        "# Reliability report",
        "",
        f"Generated by `hyst_reliability --repeat {repeat} --fault-repeat {fault_repeat}"
        + (f" --stress-repeat {stress_repeat}" if stress_repeat is not None else "")
        + "".join(f" --only {name}" for name in sorted(only or ())) + "` "
        f"(about {wall_s / 60:.0f} min); "
        "do not edit by hand. Every fault and bad input below was tried the number of times "
        "shown; *survived* counts the trials in which the bench behaved as specified (every "
        "check of the trial held). *Messages lost* are messages the plant announced in its "
        "final status that the bag lacks (`hyst.missing_counts`), summed over the trials "
        "(n/a where no final status can exist: a killed plant or recorder), with the number "
        "of trials that lost any.",
        "",
        f"Machine: {platform.node()}, {os.cpu_count()} CPUs, Linux {platform.release()}, "
        f"Python {platform.python_version()}, {get_rmw_implementation_identifier()}, "
        f"FASTDDS_BUILTIN_TRANSPORTS={transports}, "
        f"FASTRTPS_DEFAULT_PROFILES_FILE={Path(profiles).name}.",
        "",
        "## Faults (separate processes)",
        "",
        "| fault | specified | tried | survived | messages lost | measured (mean, max) | notes |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    specs = {name: _specified(run.__doc__) for name, run in FAULTS.items()}
    specs["two_hosts"] = specs["two_hosts_netem"] = (
        "plant in one network namespace, controller and recorder in another, joined by a "
        "veth pair: " + _specified(split_run.__doc__))
    specs["two_hosts_relay"] = (
        "plant and controller hosts on two subnets behind a router namespace whose "
        "forwarded packets pass a userspace relay on a TUN device (delay and seeded drops, "
        "since this kernel has no netem); unicast discovery (`ROS_STATIC_PEERS`), reliable "
        "writers' heartbeat 20 ms: " + _specified(split_run.__doc__))
    for name, t in faults.items():
        spec = specs.get(name, "")
        lines.append(f"| {t.what} | {spec} | {t.tried} | {t.survived} | {_lost_cell(t)} | "
                     f"{_measures(t)} | {_notes(t)} |")
    lines += [
        "",
        "## Bad input (test suites; one trial per test case and repetition)",
        "",
        "| suite | what it tries | trials | survived | notes |",
        "| --- | --- | --- | --- | --- |",
    ]
    for node, t in suites.items():
        lines.append(f"| `{node}` | {t.what} | {t.tried} | {t.survived} | {_notes(t)} |")
    tried = sum(t.tried for t in (*faults.values(), *suites.values()))
    survived = sum(t.survived for t in (*faults.values(), *suites.values()))
    lockstep = [n for name, t in faults.items() if name in LOCKSTEP_FAULTS for n in t.lost]
    wallclock = [n for name, t in faults.items() if name not in LOCKSTEP_FAULTS
                 for n in t.lost]
    lines += [
        "",
        "## Totals",
        "",
        f"- trials: {tried}, survived as specified: {survived}",
        f"- messages lost in lockstep runs: {sum(lockstep)} (target 0), in "
        f"{sum(1 for n in lockstep if n > 0)} of {len(lockstep)} lockstep runs with a "
        "final status",
        f"- messages lost in wall-clock runs: {sum(wallclock)}, in "
        f"{sum(1 for n in wallclock if n > 0)} of {len(wallclock)} runs with a final status",
        "",
        READING_LOSSES,
        "",
        NETWORK_EMULATION,
        "",
        TWO_MACHINES,
        "",
        SECURITY,
    ]
    return "\n".join(lines)


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_reliability``."""
    p = argparse.ArgumentParser(prog="hyst_reliability", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=3, help="trials of each bad-input suite "
                   "(and of each fault, unless --fault-repeat)")
    p.add_argument("--fault-repeat", type=int, default=None,
                   help="trials of each fault scenario (default: --repeat)")
    p.add_argument("--stress-repeat", type=int, default=20,
                   help="trials of each stress case (the 32,000-sample lockstep run with a "
                        "CPU hog on every core, and with the recorder stopped for 2 s); "
                        "0 leaves them out")
    p.add_argument("--only", action="append", choices=sorted(FAULTS), metavar="FAULT",
                   help="run only this fault scenario (repeatable; no test suites), e.g. "
                        "--only lockstep_cpu_hogs --only lockstep_recorder_stopped "
                        "--out /tmp/stress.md")
    p.add_argument("--out", type=Path, default=Path("docs/RELIABILITY.md"))
    p.add_argument("--repo", type=Path, default=Path.cwd(),
                   help="repository root (holds tests/)")
    p.add_argument("--logs", type=Path, default=None,
                   help="where the logs of failed trials are kept (default "
                        "bags/reliability_logs)")
    args = p.parse_args(argv)
    fault_repeat = args.repeat if args.fault_repeat is None else args.fault_repeat
    if args.repeat < 1 or fault_repeat < 1 or args.stress_repeat < 0:
        p.error("--repeat and --fault-repeat must be >= 1, --stress-repeat >= 0")
    if not (args.repo / "tests").is_dir():
        p.error(f"{args.repo} has no tests/ folder; run from the repository root or --repo")
    t0 = time.monotonic()
    with reserve_domain() as domain, tempfile.TemporaryDirectory(prefix="hyst_rel_") as tmp:
        os.environ["ROS_DOMAIN_ID"] = str(domain.domain_id)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        bench_dds_environment()
        only = frozenset(args.only) if args.only else None
        keep = (args.logs or bags_root() / "reliability_logs").resolve()
        plan = fault_scenarios(only)
        total = (sum(trial_count(name, fault_repeat, args.stress_repeat) for name in plan[0])
                 + (0 if only else args.repeat * len(SUITES)))
        with ProgressBar("hyst_reliability", total, unit="trial") as bar:
            def progress(text: str) -> None:  # called once per trial (see run_faults)
                bar.write(f"hyst_reliability: {text}")
                bar.advance(text.split(":")[0])

            faults = run_faults(fault_repeat, Path(tmp), progress, keep, plan,
                                args.stress_repeat)
            suites = ({} if only else
                      run_suites(args.repeat, args.repo.resolve(), Path(tmp), progress, keep))
    text = render(faults, suites, args.repeat, time.monotonic() - t0, fault_repeat,
                  args.stress_repeat, only)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp_out = args.out.with_suffix(".md.tmp")
    tmp_out.write_text(text)
    tmp_out.replace(args.out)  # never a half-written report
    print(text)
    all_ok = all(t.survived == t.tried for t in (*faults.values(), *suites.values()))
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
