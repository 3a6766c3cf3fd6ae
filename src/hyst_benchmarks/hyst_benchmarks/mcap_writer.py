"""``python -m hyst_benchmarks.mcap_writer``: what the recorder's own MCAP writer buys.

The recorder writes its bags with the project's
:class:`~hyst_recorder.bag.mcap_file.McapFileWriter` instead of the ``mcap``
package's :class:`mcap.writer.Writer` (the same file layout; see that
module). Issue 18's rule: keep the project's own copy of a library's job only
if it buys more than 10 % of the composed loop rate. This benchmark writes the
messages of ``steps`` bench samples, one step's five messages each (``/clock``
and the stage bench's sensor, command, truth and internals vectors, with the
channel counts of the reluctance bench, serialised by
:class:`~hyst_common.joint_state_cdr.VectorCodec`), through both writers with
the recorder's chunk size and zstd compression, into memory, and reports the
cost per bench step of each: CPU time of this process (a shared machine's
waiting for a core left out), median of ``repeats``, the writers alternating.

:func:`loop_share` relates the difference to a composed loop's measured step
time: with the library's writer a composed step would take ``T + delta``
instead of ``T``, so the own writer raises the loop rate by ``delta / T``
(:mod:`hyst_benchmarks.report` does this with the fastest composed lockstep
run of the same ``make bench`` run).
"""

from __future__ import annotations

import argparse
import io
import json
import statistics
import sys
import time
from typing import Any

from hyst_common.console import console_main
from hyst_common.joint_state_cdr import VectorCodec
from hyst_recorder.bag.writer import DEFAULT_CHUNK_SIZE

#: Issue 18's threshold: the own writer stays only above this gain of the composed loop rate.
KEEP_THRESHOLD = 0.10

#: The per-sample topics and their channel counts (reluctance bench; /clock is 12 bytes).
STEP_TOPICS = (("/clock", 0), ("/bench/sensors", 4), ("/bench/command", 2),
               ("/bench/truth", 16), ("/controller/internals", 13))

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


def _write(writer_kind: str, messages: list[list[bytes]]) -> float:
    """CPU seconds to write ``messages`` (per step, one per topic) with one writer, into memory."""
    stream = io.BytesIO()
    if writer_kind == "own":
        from hyst_recorder.bag.mcap_file import McapFileWriter
        writer: Any = McapFileWriter(stream, chunk_size=DEFAULT_CHUNK_SIZE, compression="zstd")
    else:
        from mcap.writer import CompressionType, Writer
        writer = Writer(stream, chunk_size=DEFAULT_CHUNK_SIZE, compression=CompressionType.ZSTD)
    writer.start(profile="ros2", library="hyst_benchmarks")
    schema = writer.register_schema(name="sensor_msgs/msg/JointState", encoding="ros2msg",
                                    data=b"")
    channels = [writer.register_channel(topic=t, message_encoding="cdr", schema_id=schema,
                                        metadata={}) for t, _ in STEP_TOPICS]
    t0 = time.process_time()
    for k, step in enumerate(messages):
        t_ns = k * _SAMPLE_NS
        for ch, data in zip(channels, step):
            writer.add_message(ch, t_ns, data, t_ns, 0)
    writer.finish()
    return time.process_time() - t0


def measure(steps: int = 20000, repeats: int = 5) -> dict[str, Any]:
    """Cost per bench step (five messages) of the own and the library's MCAP writer, us.

    Parameters
    ----------
    steps : int
        Bench samples written per repeat.
    repeats : int
        Alternating repeats per writer; the median is kept.

    Returns
    -------
    dict
        ``own_us_per_step``, ``mcap_us_per_step``, ``delta_us_per_step``,
        ``messages_per_step``, ``steps``, ``repeats`` (plain JSON types).
    """
    codecs = [None if n == 0 else VectorCodec(tuple(f"{t}_{i}" for i in range(n)))
              for t, n in STEP_TOPICS]
    messages = [_step_messages(k, codecs) for k in range(steps)]
    _write("own", messages[:100])
    _write("mcap", messages[:100])
    own, lib = [], []
    for _ in range(repeats):
        own.append(_write("own", messages) / steps * 1e6)
        lib.append(_write("mcap", messages) / steps * 1e6)
    own_us, lib_us = statistics.median(own), statistics.median(lib)
    return {"own_us_per_step": own_us, "mcap_us_per_step": lib_us,
            "delta_us_per_step": lib_us - own_us, "messages_per_step": len(STEP_TOPICS),
            "steps": steps, "repeats": repeats}


def loop_share(writer: dict[str, Any], composed_steps_per_s: float) -> float:
    """Gain of the composed loop rate the own writer buys: ``delta / T`` (T = 1 / rate).

    Parameters
    ----------
    writer : dict
        A :func:`measure` result.
    composed_steps_per_s : float
        A composed lockstep run's steps per second (recorded with the own writer).
    """
    return writer["delta_us_per_step"] * 1e-6 * composed_steps_per_s


@console_main
def main(argv: list[str] | None = None) -> int:
    """Command line: print the two writers' costs per step (``--json`` for machines)."""
    p = argparse.ArgumentParser(prog="python -m hyst_benchmarks.mcap_writer",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=20000, help="bench samples (default 20000)")
    p.add_argument("--repeats", type=int, default=5, help="alternating repeats (default 5)")
    p.add_argument("--composed-steps-per-s", type=float,
                   help="a composed loop's rate: also print the share of it the writer buys")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = p.parse_args(argv)
    r = measure(args.steps, args.repeats)
    if args.composed_steps_per_s:
        r["loop_share"] = loop_share(r, args.composed_steps_per_s)
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"MCAP writer, {r['messages_per_step']} messages per bench step, {r['steps']} steps, "
          f"median of {r['repeats']}: own {r['own_us_per_step']:.2f} us, mcap.writer.Writer "
          f"{r['mcap_us_per_step']:.2f} us per step (difference {r['delta_us_per_step']:.2f} us)")
    if "loop_share" in r:
        print(f"share of a composed loop at {args.composed_steps_per_s:.0f} steps/s: "
              f"{100 * r['loop_share']:.1f} % (keep the own writer above "
              f"{100 * KEEP_THRESHOLD:.0f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
