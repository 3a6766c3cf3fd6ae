"""``python -m hyst_benchmarks.mcap_writer``: what writing the bag costs the composed loop.

The recorder writes its bags with the ``mcap`` package's
:class:`mcap.writer.Writer` (through :class:`~hyst_recorder.bag.writer.BagWriter`).
Issue 18's rule: keep a project copy of a library's job only if it buys more
than 10 % of the composed loop rate. This benchmark writes the messages of
``steps`` bench samples, one step's five messages each (``/clock`` and the
stage bench's sensor, command, truth and internals vectors, with the channel
counts of the reluctance bench, serialised by
:class:`~hyst_common.joint_state_cdr.VectorCodec`), with the recorder's chunk
size and zstd compression, and reports the cost per bench step of

* ``mcap.writer.Writer`` alone, into memory (the library's job: what a
  project copy could replace), and
* :meth:`BagWriter.write <hyst_recorder.bag.writer.BagWriter.write>` into a
  bag folder in a temporary directory (the recorder's whole write path:
  the library writer, the bag's counts and its unbuffered file),

as CPU time of this process (a shared machine's waiting for a core left
out), median of ``repeats``, the two alternating.

:func:`own_writer_bound` relates the library writer's cost to a composed
loop's measured step time ``T`` (recorded with it): a project writer that
cost nothing would make the step ``T - w`` instead of ``T``, so no project
copy can raise the loop rate by more than ``w / (T - w)``. Below
:data:`KEEP_THRESHOLD` no copy can earn its place; above it the decision
rests on a copy measured (issue 18's was, at about half the library's cost:
docs/PERFORMANCE.md). :mod:`hyst_benchmarks.report` does this with the
fastest composed lockstep run of the same ``make bench`` run.
"""

from __future__ import annotations

import argparse
import io
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from hyst_common.console import console_main
from hyst_common.joint_state_cdr import VectorCodec
from hyst_recorder.bag.writer import DEFAULT_CHUNK_SIZE, BagWriter, TopicInfo

#: Issue 18's threshold: a project copy of a library's job stays only above this gain of
#: the composed loop rate.
KEEP_THRESHOLD = 0.10

#: The per-sample topics, their types and channel counts (reluctance bench; /clock is
#: 12 bytes).
STEP_TOPICS = (("/clock", "rosgraph_msgs/msg/Clock", 0),
               ("/bench/sensors", "sensor_msgs/msg/JointState", 4),
               ("/bench/command", "sensor_msgs/msg/JointState", 2),
               ("/bench/truth", "sensor_msgs/msg/JointState", 16),
               ("/controller/internals", "sensor_msgs/msg/JointState", 13))

_SAMPLE_NS = 500_000


def _step_messages(k: int, codecs: list[VectorCodec | None]) -> list[bytes]:
    """The five serialised messages of sample ``k``."""
    t_ns = k * _SAMPLE_NS
    out = []
    for codec in codecs:
        if codec is None:
            out.append(b"\x00\x01\x00\x00" + t_ns.to_bytes(8, "little"))
        else:
            out.append(codec.encode(t_ns, [1e-3 * (k % 977) + i for i in range(len(codec.names))]))
    return out


def _write_mcap(messages: list[list[bytes]]) -> float:
    """CPU seconds for ``mcap.writer.Writer`` to write ``messages`` into memory."""
    # the library's writer, alone: what a project copy would replace
    from mcap.writer import CompressionType, Writer

    writer = Writer(io.BytesIO(), chunk_size=DEFAULT_CHUNK_SIZE,
                    compression=CompressionType.ZSTD)
    writer.start(profile="ros2", library="hyst_benchmarks")
    schema = writer.register_schema(name="sensor_msgs/msg/JointState", encoding="ros2msg",
                                    data=b"")
    channels = [writer.register_channel(topic=t, message_encoding="cdr", schema_id=schema,
                                        metadata={}) for t, _, _ in STEP_TOPICS]
    t0 = time.process_time()
    for k, step in enumerate(messages):
        t_ns = k * _SAMPLE_NS
        for ch, data in zip(channels, step):
            writer.add_message(ch, t_ns, data, t_ns, 0)
    writer.finish()
    return time.process_time() - t0


def _write_bag(messages: list[list[bytes]], folder: Path) -> float:
    """CPU seconds for :class:`BagWriter` to write ``messages`` into a bag in ``folder``."""
    with BagWriter(folder / "bag") as bag:
        for topic, type_name, _ in STEP_TOPICS:
            bag.add_topic(TopicInfo(topic, type_name))
        names = [t for t, _, _ in STEP_TOPICS]
        t0 = time.process_time()
        for k, step in enumerate(messages):
            t_ns = k * _SAMPLE_NS
            for topic, data in zip(names, step):
                bag.write(topic, data, t_ns, t_ns)
        bag.finish()
        return time.process_time() - t0


def measure(steps: int = 20000, repeats: int = 5) -> dict[str, Any]:
    """Cost per bench step (five messages) of the library's writer and the bag writer, us.

    Parameters
    ----------
    steps : int
        Bench samples written per repeat.
    repeats : int
        Alternating repeats per writer; the median is kept.

    Returns
    -------
    dict
        ``mcap_us_per_step`` (``mcap.writer.Writer``), ``bag_writer_us_per_step``
        (``BagWriter.write``, the recorder's write path), ``messages_per_step``,
        ``steps``, ``repeats`` (plain JSON types).
    """
    codecs = [None if n == 0 else VectorCodec(tuple(f"{t}_{i}" for i in range(n)))
              for t, _, n in STEP_TOPICS]
    messages = [_step_messages(k, codecs) for k in range(steps)]
    lib, bag = [], []
    with tempfile.TemporaryDirectory(prefix="hyst_benchmark_mcap_") as tmp:
        _write_mcap(messages[:100])
        _write_bag(messages[:100], Path(tmp) / "warm-up")
        for i in range(repeats):
            lib.append(_write_mcap(messages) / steps * 1e6)
            bag.append(_write_bag(messages, Path(tmp) / f"repeat_{i}") / steps * 1e6)
    return {"mcap_us_per_step": statistics.median(lib),
            "bag_writer_us_per_step": statistics.median(bag),
            "messages_per_step": len(STEP_TOPICS), "steps": steps, "repeats": repeats}


def own_writer_bound(writer: dict[str, Any], composed_steps_per_s: float) -> float:
    """The most a project copy of the writer could raise the composed loop rate.

    ``w / (T - w)``: ``T = 1 / rate`` is the composed step (recorded with the
    library's writer), ``w`` the library writer's cost per step; a copy that
    cost nothing would make the step ``T - w``. nan when ``w >= T`` (the
    measures do not fit together).

    Parameters
    ----------
    writer : dict
        A :func:`measure` result.
    composed_steps_per_s : float
        A composed lockstep run's steps per second.
    """
    share = writer["mcap_us_per_step"] * 1e-6 * composed_steps_per_s
    return share / (1.0 - share) if share < 1.0 else float("nan")


@console_main
def main(argv: list[str] | None = None) -> int:
    """Command line: print the writers' costs per step (``--json`` for machines)."""
    p = argparse.ArgumentParser(prog="python -m hyst_benchmarks.mcap_writer",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=20000, help="bench samples (default 20000)")
    p.add_argument("--repeats", type=int, default=5, help="alternating repeats (default 5)")
    p.add_argument("--composed-steps-per-s", type=float,
                   help="a composed loop's rate: also print the most a project copy of the "
                        "writer could raise it by")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = p.parse_args(argv)
    if args.steps < 1 or args.repeats < 1:
        print("hyst_benchmarks.mcap_writer: --steps and --repeats must be at least 1",
              file=sys.stderr)
        return 2
    r = measure(args.steps, args.repeats)
    if args.composed_steps_per_s:
        r["own_writer_bound"] = own_writer_bound(r, args.composed_steps_per_s)
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"MCAP writing, {r['messages_per_step']} messages per bench step, {r['steps']} steps, "
          f"median of {r['repeats']}: mcap.writer.Writer {r['mcap_us_per_step']:.2f} us, "
          f"BagWriter.write {r['bag_writer_us_per_step']:.2f} us per step")
    if "own_writer_bound" in r:
        print(f"at {args.composed_steps_per_s:.0f} composed steps/s a project copy of the "
              f"writer that cost nothing would raise the loop rate by at most "
              f"{100 * r['own_writer_bound']:.1f} % (issue 18 keeps a copy that buys more than "
              f"{100 * KEEP_THRESHOLD:.0f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
