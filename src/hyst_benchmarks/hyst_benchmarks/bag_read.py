"""``hyst_benchmark_bag``: how long reading and analysing a large bench bag takes, and how much memory.

It writes a bench bag of ``--messages`` messages (default one million) with
:class:`~hyst_recorder.bag.writer.BagWriter`: real ``JointState`` and
``Clock`` messages serialized by rclpy, the five per-sample topics of the
stage bench (``/clock``, ``/bench/sensors``, ``/bench/command``,
``/bench/truth``, ``/controller/internals``, with the bench's channel names)
at 2 kHz, synthetic values, a final ``/diagnostics`` status and the
default scenario's ``params.yaml``. Then, in a fresh child process each (so
the memory figure is that of the reading alone), it times

* ``read_channel_vectors`` of every channel-vector topic, and
* ``hyst_analyze``'s :func:`~hyst_experiments.tools.analyze.analyze_bag`,

and prints wall time and peak resident memory (``ru_maxrss``, with the
resident size after the imports for reference). ``--json`` for machines.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hyst_common.console import console_main

_PER_SAMPLE = 5  # /clock and the four channel-vector topics
_SAMPLE_NS = 500_000


def write_benchmark_bag(bag: Path, messages: int) -> dict:
    """Write the synthetic bench bag; returns its sample count and the write time."""
    # inside the measured process: the import is part of what is measured
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from hyst_recorder.bag.writer import BagWriter, TopicInfo
    from hyst_experiments.batch import scenario_cores
    from hyst_experiments.scenarios import load_scenario, write_params_file
    from hyst_common import topics
    from hyst_common.ros_edge import make_vector, qos_profile
    from hyst_common.stamps import split_ns
    from hyst_common.topics import QosSpec

    scenario = load_scenario("reluctance_stage_move")
    sim, controller, _ = scenario_cores(scenario)
    channels = {topics.SENSORS: sim.sensor_channels, topics.COMMAND: controller.command_channels,
                topics.TRUTH: sim.truth_channels, topics.INTERNALS: controller.internal_channels}
    samples = max(1, -(-(messages - 1) // _PER_SAMPLE))  # at least `messages` in all
    qos = qos_profile(QosSpec())
    t0 = time.perf_counter()
    clock = Clock()
    with BagWriter(bag, custom_data={"hyst.benchmark": "synthetic"}) as w:
        for topic, type_name in topics.BENCH_TOPICS.items():
            w.add_topic(TopicInfo(topic, type_name, qos))
        for k in range(samples):
            t_ns = k * _SAMPLE_NS
            clock.clock.sec, clock.clock.nanosec = split_ns(t_ns)
            w.write(topics.CLOCK, serialize_message(clock), t_ns, t_ns)
            phase = 2e-3 * k
            for topic, names in channels.items():
                values = [math.sin(phase + i) for i in range(len(names))]
                w.write(topic, serialize_message(make_vector(t_ns, names, values)), t_ns, t_ns)
        status = DiagnosticStatus(name="hyst_plant", values=[
            KeyValue(key="state", value="finished"), KeyValue(key="samples", value=str(samples)),
            KeyValue(key="commands", value=str(samples)),
            KeyValue(key="sim_time_s", value=repr(samples * _SAMPLE_NS * 1e-9)),
            KeyValue(key="loop_wall_s", value="nan")])
        end = samples * _SAMPLE_NS
        w.write(topics.DIAGNOSTICS, serialize_message(DiagnosticArray(status=[status])), end, end)
    write_params_file(scenario, bag / "params.yaml", {})
    return {"samples": samples, "messages": w.message_count,
            "write_s": time.perf_counter() - t0,
            "size_bytes": sum(p.stat().st_size for p in bag.glob("*.mcap"))}


def _rss_now_kib() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def measure(bag: Path, what: str) -> dict:
    """In this process: import, then time one reading task; wall time and peak RSS."""
    # inside the measured process: the import is part of what is measured
    from hyst_recorder.bag.reader import read_channel_vectors
    from hyst_experiments.tools.analyze import analyze_bag
    from hyst_common import topics

    base = _rss_now_kib()
    t0 = time.perf_counter()
    if what == "channel_vectors":
        n = sum(len(read_channel_vectors(bag, t)) for t in  # one pass per topic
                (topics.SENSORS, topics.COMMAND, topics.TRUTH, topics.INTERNALS))
    else:
        n = analyze_bag(bag)["run"]["steps"]
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"task": what, "rows": n, "wall_s": wall, "peak_rss_mib": peak / 1024,
            "rss_after_imports_mib": base / 1024}


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_benchmark_bag", description=__doc__.split("\n\n")[0])
    p.add_argument("--messages", type=int, default=1_000_000, help="bag size (default 1e6)")
    p.add_argument("--bag", type=Path, help="use (or keep) the bag here instead of a temp folder")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--measure", type=Path, help=argparse.SUPPRESS)
    p.add_argument("--task", default="channel_vectors", help=argparse.SUPPRESS)
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_benchmark_bag``."""
    args = build_parser().parse_args(argv)
    if args.measure:  # the child
        print(json.dumps(measure(args.measure, args.task)))
        return 0
    tmp = None
    if args.bag is None:
        tmp = Path(tempfile.mkdtemp(prefix="hyst_benchmark_bag_"))
        bag = tmp / "bench_bag"
    else:
        bag = args.bag
    try:
        if bag.exists():
            written = {"messages": None, "write_s": None, "note": "existing bag"}
        else:
            written = write_benchmark_bag(bag, args.messages)
        results = {"bag": str(bag), "write": written, "read": []}
        for task in ("channel_vectors", "analyze"):
            proc = subprocess.run([sys.executable, "-m", "hyst_benchmarks.bag_read",
                                   "--measure", str(bag), "--task", task],
                                  capture_output=True, text=True, check=True)
            results["read"].append(json.loads(proc.stdout.strip().splitlines()[-1]))
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    w = results["write"]
    if w["messages"] is not None:
        print(f"bag               {w['messages']} messages ({w['samples']} samples x 5 topics "
              f"+ diagnostics), {w['size_bytes'] / 2**20:.1f} MiB, written in "
              f"{w['write_s']:.1f} s")
    for r in results["read"]:
        label = {"channel_vectors": "read_channel_vectors x4",
                 "analyze": "hyst_analyze metrics"}[r["task"]]
        print(f"{label:<24}  {r['wall_s']:.2f} s, peak RSS {r['peak_rss_mib']:.0f} MiB "
              f"({r['rss_after_imports_mib']:.0f} MiB after imports), {r['rows']} rows")
    return 0


if __name__ == "__main__":
    sys.exit(main())
