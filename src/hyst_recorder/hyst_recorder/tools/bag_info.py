"""``hyst_bag_info``: what a bag holds, like ``ros2 bag info``, and ``--repair``.

The figures are counted from the MCAP file itself (one streaming pass, see
:func:`hyst_recorder.bag.info.scan_bag`), so a bag cut short is described
too; ``metadata.yaml`` is checked against the rosbag2 Jazzy format and
against those counts. ``--repair`` rewrites a bag cut short (its writer
killed) into a complete one and keeps the originals as ``<file>.orig`` and
``metadata.yaml.orig`` (see :mod:`hyst_recorder.bag.repair`); it takes a bag
folder. Exit codes: see :data:`EXIT_CODES`.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime, timezone
from pathlib import Path

from hyst_recorder.bag.completeness import Completeness, bag_completeness
from hyst_recorder.bag.info import BagStats, metadata_problems, scan_bag
from hyst_recorder.bag.repair import repair_bag
from hyst_recorder.bag.stream import BagError
from hyst_common import topics
from hyst_common.console import console_main
from hyst_common.params import shown

_NS_PER_S = 1_000_000_000
#: The exit codes, as ``--help`` prints them.
EXIT_CODES = """exit codes:
  0  a complete bag with valid metadata (or repaired)
  1  a bag cut short or with metadata problems; --repair could not write its files
  2  bad arguments, or no readable bag at the path (one line on stderr says why)
  5  an incomplete bag: it lacks messages the plant announced, or its recorder did not
     finish it ("Complete: no" with the per-topic counts)"""


def _time(ns: int) -> str:
    stamp = datetime.fromtimestamp(ns // _NS_PER_S, tz=timezone.utc)
    frac = f"{ns % _NS_PER_S:09d}"
    return f"{stamp:%b %d %Y %H:%M:%S}.{frac} ({ns // _NS_PER_S}.{frac})"


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def _qos(profiles: list) -> str:
    if not profiles:
        return "-"
    return "; ".join(f"{q.get('reliability')}, {q.get('durability')}, "
                     f"{q.get('history')} {q.get('depth')}" for q in profiles)


def consistency_problems(stats: BagStats) -> list[str]:
    """``metadata.yaml`` against the MCAP file: format, counts, times, files."""
    if stats.metadata is None:
        return ["no metadata.yaml (the writer did not finish; --repair writes one)"]
    meta = stats.metadata
    problems = metadata_problems(meta)
    if meta.get("message_count") != stats.message_count:
        problems.append(f"metadata.yaml counts {shown(meta.get('message_count'))} messages, "
                        f"the MCAP file holds {stats.message_count}")
    listed = meta.get("topics_with_message_count")
    for t in listed if isinstance(listed, list) else []:
        # wrong types are reported by metadata_problems; here only what can be compared
        topic = t.get("topic_metadata") if isinstance(t, dict) else None
        name = topic.get("name") if isinstance(topic, dict) else None
        if not isinstance(name, str):
            continue
        found = stats.topics.get(name)
        if found is None:
            problems.append(f"metadata.yaml names topic {name}, the MCAP file has no channel")
        elif t.get("message_count") != found.count:
            problems.append(f"{name}: metadata.yaml counts {shown(t.get('message_count'))}, "
                            f"the MCAP file holds {found.count}")
    start = meta.get("starting_time")
    if stats.message_count and (start.get("nanoseconds_since_epoch") if isinstance(
            start, dict) else None) != stats.start_ns:
        problems.append("metadata.yaml starting_time is not the first message's time")
    try:
        strangers = json.loads((meta.get("custom_data") or {}).get("hyst.foreign_publishers")
                               or "[]")
    except (ValueError, TypeError, AttributeError):
        strangers = ["hyst.foreign_publishers is not a JSON list"]
    if strangers:  # the recorder saw publishers the run did not start
        problems.append(f"foreign publishers on the run's topics: {'; '.join(map(str, strangers))}")
    return problems


def _complete_line(stats: BagStats, completeness: Completeness | None) -> str:
    if not stats.complete:
        return (f"no: cut short, {stats.readable_bytes} readable bytes "
                "(hyst_bag_info --repair)")
    if completeness is not None and not completeness.complete:
        counts = completeness.missing_text()
        return f"no: {completeness.reason}" + (f" (missing {counts})" if counts else "")
    return "yes"


def table(stats: BagStats, problems: list[str],
          completeness: Completeness | None = None) -> str:
    """The ``ros2 bag info`` style text (``completeness``: the messages the bag lacks)."""
    meta = stats.metadata or {}
    lines = [
        f"Files:             {', '.join(name for name, _ in stats.files)}",
        f"Bag size:          {_size(stats.size_bytes)}",
        f"Storage id:        {meta.get('storage_identifier', 'mcap')} "
        f"(profile {stats.profile or '-'}, chunks {stats.chunks} "
        f"{'/'.join(c or 'none' for c in stats.compression) or '-'})",
        f"ROS Distro:        {meta.get('ros_distro', '-')}",
        f"Duration:          {(stats.end_ns - stats.start_ns) / 1e9:.9f}s",
        f"Start:             {_time(stats.start_ns)}",
        f"End:               {_time(stats.end_ns)}",
        f"Messages:          {stats.message_count}",
        f"Complete:          {_complete_line(stats, completeness)}",
    ]
    for i, t in enumerate(stats.topics.values()):
        head = "Topic information: " if i == 0 else " " * 19
        rate = f"{t.rate_hz:.1f} Hz" if t.rate_hz == t.rate_hz else "-"
        lines.append(f"{head}Topic: {t.name} | Type: {t.type} | Count: {t.count} | "
                     f"Rate: {rate} | Serialization Format: {t.serialization_format} | "
                     f"QoS: {_qos(t.qos)}")
    lines.append(f"Metadata:          {'rosbag2 v9 ok' if not problems else 'PROBLEMS'}")
    lines += [f"  - {p}" for p in problems]
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_bag_info", description=__doc__.split("\n\n")[0],
                                epilog=EXIT_CODES,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag", type=Path, help="bag folder (or .mcap file, not with --repair)")
    p.add_argument("--json", action="store_true", help="print as JSON")
    p.add_argument("--repair", action="store_true",
                   help="rewrite a bag folder cut short (summary, index, metadata.yaml); "
                        "keeps the originals as <file>.orig and metadata.yaml.orig")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_bag_info``."""
    args = build_parser().parse_args(argv)
    try:
        done = ""
        if args.repair:
            report = repair_bag(args.bag)
            done = (f"repaired {report.bag}: {report.messages} messages, "
                    f"{report.dropped_bytes} bytes after the last complete record dropped, "
                    f"original kept as {report.original.name}" if report.repaired
                    else f"{args.bag} is complete; nothing to repair")
        stats = scan_bag(args.bag)
        if done:  # said once the bag is known to be readable
            print(done, file=sys.stderr)
    except (BagError, FileExistsError) as e:
        print(f"hyst_bag_info: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # the repair could not write (full disk, read-only folder)
        failed = "the repair failed (the bag is as it was): " if args.repair else ""
        print(f"hyst_bag_info: {args.bag}: {failed}{e}", file=sys.stderr)
        return 1
    problems = consistency_problems(stats)
    completeness = None
    if stats.metadata is not None:
        try:
            completeness = bag_completeness(args.bag)
        except (OSError, ValueError, BagError) as e:
            problems.append(f"completeness unknown: {e}")
    if args.json:
        print(json.dumps(dict(stats.as_dict(), problems=problems,
                              messages_complete=None if completeness is None
                              else completeness.complete,
                              missing_counts=None if completeness is None
                              else completeness.missing,
                              incomplete_reason="" if completeness is None
                              else completeness.reason), indent=2))
    else:
        print(table(stats, problems, completeness))
    if not stats.complete or problems:
        return 1
    return topics.run_exit_code(topics.EXIT_FINISHED, incomplete=completeness is not None
                                and not completeness.complete)


if __name__ == "__main__":
    sys.exit(main())
