"""``hyst_reliability``: inject every fault and bad input N times, count, write the report.

Two kinds of trials, each repeated ``--repeat`` times:

* the process-level fault scenarios of :mod:`hyst_bringup.reliability.faults`
  (and the two-host run of :mod:`hyst_bringup.reliability.netns` where
  network namespaces are permitted), each with its checks, its measured
  figures and the messages its bag lost;
* the bad-input test suites (parameters, scenarios, messages, signals to the
  runner, a killed bag writer, the property-based tests of the cores), run
  with pytest; every test case counts as one trial.

It writes ``docs/RELIABILITY.md`` (``--out``) and exits 0 when every trial
survived as specified, 1 otherwise. Run it from the repository root (it
needs ``tests/``), after ``source ros2_ws/env.sh``.
"""

from __future__ import annotations

import argparse
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from hyst_bringup.reliability.faults import FAULTS, FaultOutcome
from hyst_interfaces.domains import reserve_domain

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
     "malformed YAML, unknown keys or sections, values out of range or of the wrong type in "
     "a scenario or on a node's command line (exit 2, nothing written)"),
    ("tests/core/test_controller_latm.py -k model_file",
     "missing, unreadable or mismatched model files (format, version, keys, values), also "
     "at the controller's start"),
    ("tests/integration/test_runner_signals.py",
     "SIGINT and SIGTERM to the runner: every node exits, the bag is finished, exit 130/143"),
    ("tests/bag/test_bag_stream.py::test_bag_info_and_repair_of_a_killed_writer",
     "a bag writer killed mid-chunk: readable to the last complete chunk, repaired"),
    ("tests/core/test_properties_plant.py",
     "hypothesis: Lambert-W, play (backlash), Jiles-Atherton, amplifier, sensors, whole "
     "plant models"),
    ("tests/core/test_properties_controller.py",
     "hypothesis: PID, setpoint, force split, current law, MNN, open-loop signal"),
)


#: How to split the bench over two real machines (the two-host trial emulates it).
TWO_MACHINES = """## Plant and controller on two machines

The two-host trial above runs the plant in one network namespace and the
controller and recorder in another. On two real machines (same subnet):

1. On both, `source ros2_ws/env.sh`, the same `ROS_DOMAIN_ID` (for example
   `export ROS_DOMAIN_ID=42`) and `export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`
   (never `LOCALHOST`). Where multicast is blocked, name the other machine:
   `export ROS_STATIC_PEERS=<its address>`. Open UDP ports
   7400 + 250 * ROS_DOMAIN_ID and the following 250 (DDS discovery and data).
2. Controller machine: `recorder --ros-args --params-file <scenario>.yaml
   -p use_sim_time:=true -p output_dir:=bags`, then `controller_node --ros-args
   --params-file <scenario>.yaml -p use_sim_time:=true`.
3. Plant machine: `plant_node --ros-args --params-file <scenario>.yaml
   -p use_sim_time:=true`. It waits for the two sensor subscribers, runs,
   and the recorder finishes the bag when the plant announces the end;
   stop the controller with Ctrl-C. `hyst_bag_info bags/<run>` and the
   summary's `round trip` line (from the plant's `/diagnostics`) give the
   loop's latency over the network.

Lockstep runs give the same bag contents as on one machine (simulated time
travels in `/clock`; no clock synchronisation is needed). For wall-clock runs
add `-p bench.clock_mode:=wallclock` and `-p use_sim_time:=false` on every
node; the plant measures the round trip on its own monotonic clock, but the
publish times in the bag come from each sender's clock, so synchronise the
clocks (chrony, PTP) before comparing them across machines.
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


def run_faults(repeat: int, workdir: Path, log=print) -> dict[str, Tally]:
    """Every fault scenario ``repeat`` times (plus the two-host run when possible)."""
    from hyst_bringup.reliability.netns import netem_unavailable, netns_unavailable, split_run

    scenarios = dict(FAULTS)
    skipped: dict[str, str] = {}
    if netns_unavailable() is None:
        scenarios["two_hosts"] = lambda d: split_run(d, 0.0, 0.0)
        why = netem_unavailable()
        if why is None:
            scenarios["two_hosts_netem"] = lambda d: split_run(d, 1.0, 1.0)
        else:
            skipped["two_hosts_netem"] = ("two hosts over veth (1 ms, 1% loss each way)", why)
    else:
        skipped["two_hosts"] = ("two hosts over veth", netns_unavailable())
    tallies: dict[str, Tally] = {}
    for name, run in scenarios.items():
        for i in range(repeat):
            outcome = run(workdir / f"{name}_{i}")
            tally = tallies.setdefault(name, Tally(outcome.name))
            tally.add(outcome)
            log(f"{name} #{i + 1}: {'survived' if outcome.survived else 'FAILED'}"
                f"{'' if outcome.survived else ' ' + str(outcome.failed())}")
    for name, (what, why) in skipped.items():
        tallies[name] = Tally(what, skipped={why: repeat})
    return tallies


def run_suites(repeat: int, repo: Path, workdir: Path, log=print) -> dict[str, Tally]:
    """Every bad-input suite ``repeat`` times with pytest; one trial per test case."""
    tallies = {node: Tally(what) for node, what in SUITES}
    for i in range(repeat):
        for j, (node, _) in enumerate(SUITES):
            xml = workdir / f"suite_{i}_{j}.xml"
            subprocess.run([sys.executable, "-m", "pytest", *shlex.split(node), "-q", "-p",
                            "no:cacheprovider", f"--junitxml={xml}"],
                           cwd=repo, capture_output=True, text=True,
                           env={**os.environ, "HYST_HYPOTHESIS_RANDOM": "1"})
            tally = tallies[node]
            if not xml.exists():
                tally.tried += 1
                tally.failures["pytest did not run"] += 1
                continue
            for case in ET.parse(xml).getroot().iter("testcase"):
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
            log(f"{node} #{i + 1}: {tally.survived}/{tally.tried} so far")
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
    notes += [f"skipped {n}x: {why}" for why, n in t.skipped.items()]
    return "; ".join(notes)


def render(faults: dict[str, Tally], suites: dict[str, Tally], repeat: int,
           wall_s: float) -> str:
    """The markdown report."""
    from rclpy.utilities import get_rmw_implementation_identifier

    from hyst_bringup.reliability.netns import split_run

    lines = [
        "# Reliability report",
        "",
        f"Generated by `hyst_reliability --repeat {repeat}` (about {wall_s / 60:.0f} min); "
        "do not edit by hand. Every fault and bad input below was tried the number of times "
        "shown; *survived* counts the trials in which the bench behaved as specified (every "
        "check of the trial held). *Messages lost* are messages the plant announced in its "
        "final status that the bag lacks (`hyst.missing_counts`), summed over the trials "
        "(n/a where no final status can exist: a killed plant or recorder).",
        "",
        f"Machine: {platform.node()}, {os.cpu_count()} CPUs, Linux {platform.release()}, "
        f"Python {platform.python_version()}, {get_rmw_implementation_identifier()}.",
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
    for name, t in faults.items():
        spec = specs.get(name, "")
        lost = str(sum(t.lost)) if t.lost else "n/a"
        lines.append(f"| {t.what} | {spec} | {t.tried} | {t.survived} | {lost} | "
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
    lockstep_lost = sum(sum(t.lost) for name, t in faults.items()
                        if "lockstep" in name or name.startswith("two_hosts"))
    lines += [
        "",
        "## Totals",
        "",
        f"- trials: {tried}, survived as specified: {survived}",
        f"- messages lost in lockstep runs: {lockstep_lost} (target 0)",
        "",
        TWO_MACHINES,
    ]
    return "\n".join(lines)


def _progress(text: str) -> None:
    print(f"hyst_reliability: {text}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_reliability``."""
    p = argparse.ArgumentParser(prog="hyst_reliability", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=3, help="trials of each fault and suite")
    p.add_argument("--out", type=Path, default=Path("docs/RELIABILITY.md"))
    p.add_argument("--repo", type=Path, default=Path.cwd(),
                   help="repository root (holds tests/)")
    args = p.parse_args(argv)
    if args.repeat < 1:
        p.error("--repeat must be >= 1")
    if not (args.repo / "tests").is_dir():
        p.error(f"{args.repo} has no tests/ folder; run from the repository root or --repo")
    t0 = time.monotonic()
    with reserve_domain() as domain, tempfile.TemporaryDirectory(prefix="hyst_rel_") as tmp:
        os.environ["ROS_DOMAIN_ID"] = str(domain.domain_id)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        faults = run_faults(args.repeat, Path(tmp), _progress)
        suites = run_suites(args.repeat, args.repo.resolve(), Path(tmp), _progress)
    text = render(faults, suites, args.repeat, time.monotonic() - t0)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp_out = args.out.with_suffix(".md.tmp")
    tmp_out.write_text(text)
    tmp_out.replace(args.out)  # never a half-written report
    print(text)
    all_ok = all(t.survived == t.tried for t in (*faults.values(), *suites.values()))
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
