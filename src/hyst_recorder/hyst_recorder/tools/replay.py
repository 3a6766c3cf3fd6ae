"""``hyst_replay``: publish a bag's messages on their topics, or check a controller against it.

Replay: every recorded message is published, unchanged (serialized bytes),
on its topic (or the topic ``--remap`` maps it to), with the QoS the bag
recorded as offered, at the time the chosen ``--timing`` gives it:

* ``log`` (default): the recorded receive times, played at ``--rate`` times
  their speed on the wall clock (in a lockstep bag these are simulated times);
* ``clock``: driven by the bag's ``/clock``: each message is due when the
  wall clock reaches the latest ``/clock`` value recorded before it (scaled
  by ``--rate``), so everything recorded between two clock ticks leaves
  together, right after the tick;
* ``asap``: as fast as the publishers take them, in file order.

``--topics`` selects topics, ``--loop`` repeats the bag (``--loop N``: N
times, ``--loop``: until stopped). ``--controller-check`` instead feeds the
bag's ``/bench/sensors`` into a fresh controller node and compares its
commands with the recorded ones (see :mod:`.controller_check`).

Exit codes: see :data:`EXIT_CODES`.
"""

from __future__ import annotations

import argparse
import importlib
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator
import json

from hyst_recorder.bag.reader import RawMessage, iter_raw_messages
from hyst_recorder.bag.stream import BagError
from hyst_common import topics as bench_topics
from hyst_common.console import console_main
from hyst_common.domains import DomainBusy, isolate_run, join_domain
from hyst_recorder.bag.info import scan_bag
from hyst_recorder.tools.controller_check import check_controller, parse_overrides

TIMINGS = ("log", "clock", "asap")
#: The exit codes, as ``--help`` prints them.
EXIT_CODES = """exit codes:
  0    done (--controller-check: the commands match bit for bit)
  1    --controller-check: a mismatch
  2    bad arguments, a bag that cannot be read (one line on stderr says why), or
       (--controller-check) a bag that is not of a lockstep run
  130  stopped by SIGINT"""
_NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class ReplayOptions:
    """What to replay and how.

    Attributes
    ----------
    topics : tuple of str or None
        Topics to publish; None: all.
    remap : dict of str to str
        Recorded topic -> topic published on.
    timing : {"log", "clock", "asap"}
        Time base (see the module docstring).
    rate : float
        Playback speed factor (2: twice as fast).
    loops : int
        Passes over the bag; 0: until stopped.
    """

    topics: tuple[str, ...] | None = None
    remap: dict[str, str] = field(default_factory=dict)
    timing: str = "log"
    rate: float = 1.0
    loops: int = 1

    def __post_init__(self) -> None:
        if self.timing not in TIMINGS:
            raise ValueError(f"timing {self.timing!r} is not one of {', '.join(TIMINGS)}")
        if not self.rate > 0:
            raise ValueError(f"rate {self.rate} must be > 0")
        if self.loops < 0:
            raise ValueError(f"loops {self.loops} must be >= 0")

    def target(self, topic: str) -> str:
        """The topic a recorded topic is published on."""
        return self.remap.get(topic, topic)


def clock_stamp_ns(data: bytes) -> int:
    """Time of a serialized ``rosgraph_msgs/msg/Clock`` (little-endian CDR), ns."""
    sec, nanosec = struct.unpack_from("<iI", data, 4)
    return sec * _NS_PER_S + nanosec


def timed(messages: Iterable[RawMessage], timing: str, rate: float
          ) -> Iterator[tuple[float, RawMessage]]:
    """Pair each message with its due time, s after the start of the pass.

    Parameters
    ----------
    messages : iterable of RawMessage
        In file order, ``/clock`` included when ``timing`` is ``clock``.
    timing : {"log", "clock", "asap"}
        See the module docstring.
    rate : float
        Speed factor: due times are recorded intervals divided by ``rate``.

    Yields
    ------
    (float, RawMessage)
        Due time [s] (non-decreasing for ``clock`` and ``asap``; for
        ``log`` the receive time offset, which follows file order) and the
        message.
    """
    t0: int | None = None
    now = 0
    for m in messages:
        if timing == "asap":
            yield 0.0, m
            continue
        if timing == "log":
            now = m.log_time_ns
        elif m.topic == bench_topics.CLOCK:
            now = clock_stamp_ns(m.data)
        elif t0 is None:  # before the first tick
            yield 0.0, m
            continue
        if t0 is None:
            t0 = now
        yield max(0.0, (now - t0) / _NS_PER_S / rate), m


def qos_from_offered(profiles: list[dict[str, Any]]) -> Any:
    """The rclpy QoS a replay offers: the first recorded offer (bench depth when none)."""
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    q = profiles[0] if profiles else {}
    reliable = q.get("reliability", "reliable") != "best_effort"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=max(1, int(q.get("depth", 1000))),
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if q.get("durability") == "transient_local"
                    else DurabilityPolicy.VOLATILE))


def _message_class(type_name: str) -> type:
    """The installed rclpy message class of ``pkg/msg/Type``; BagError when there is none."""
    package, sep, name = type_name.partition("/msg/")
    try:
        if sep and package.isidentifier() and name.isidentifier():
            return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError):
        pass
    raise BagError(f"the bag's type {type_name!r} is not an installed message type")


@dataclass
class ReplayReport:
    """What a replay published.

    Attributes
    ----------
    published : dict of str to int
        Messages per published topic.
    passes : int
        Passes over the bag completed.
    max_late_s : float
        Largest delay of a publication behind its due time [s].
    """

    published: dict[str, int] = field(default_factory=dict)
    passes: int = 0
    max_late_s: float = 0.0


def replay(bag: Path, options: ReplayOptions, node: Any, wait_for_subscribers: int = 0,
           wait_timeout_s: float = 10.0) -> ReplayReport:
    """Publish the bag's messages from ``node`` (an rclpy node) as ``options`` say.

    Publishers are made on the first message of each topic, with the QoS
    recorded in the bag. With ``wait_for_subscribers`` > 0 the replay first
    waits (up to ``wait_timeout_s``) until every selected topic has that many
    subscribers. Stops after ``options.loops`` passes (never for 0).
    """
    stats = scan_bag(bag)
    selected = [t for t in stats.topics.values()
                if options.topics is None or t.name in options.topics]
    unknown = set(options.topics or ()) - {t.name for t in selected}
    if unknown:
        raise ValueError(f"bag {bag} has no topic {', '.join(sorted(unknown))}; "
                         f"topics: {', '.join(stats.topics)}")
    pubs = {t.name: node.create_publisher(_message_class(t.type), options.target(t.name),
                                          qos_from_offered(t.qos)) for t in selected}
    deadline = time.monotonic() + wait_timeout_s
    while wait_for_subscribers and time.monotonic() < deadline and any(
            p.get_subscription_count() < wait_for_subscribers for p in pubs.values()):
        time.sleep(0.02)
    report = ReplayReport({options.target(t): 0 for t in pubs})
    names = set(pubs)
    if options.timing == "clock":
        names.add(bench_topics.CLOCK)  # the time base, published only when selected
    while options.loops == 0 or report.passes < options.loops:
        start = time.monotonic()
        for due, m in timed(iter_raw_messages(bag, names), options.timing, options.rate):
            pub = pubs.get(m.topic)
            if pub is None:
                continue
            wait = start + due - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            else:
                report.max_late_s = max(report.max_late_s, -wait)
            pub.publish(m.data)
            report.published[options.target(m.topic)] += 1
        report.passes += 1
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    from rclpy.duration import Duration
    for pub in pubs.values():  # reliable subscribers get the tail before the node goes
        pub.wait_for_all_acked(Duration(seconds=2.0))
    return report


def _remap(text: str) -> tuple[str, str]:
    src, sep, dst = text.partition(":=")
    if not sep or not src.startswith("/") or not dst.startswith("/"):
        raise argparse.ArgumentTypeError(f"remap {text!r} is not /from:=/to")
    return src, dst


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_replay", description=__doc__.split("\n\n")[0],
                                epilog=EXIT_CODES,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag", type=Path, help="bag folder")
    p.add_argument("--timing", choices=TIMINGS, default="log", help="time base (default log)")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    p.add_argument("--remap", type=_remap, action="append", default=[], metavar="/A:=/B",
                   help="publish recorded topic /A on /B (repeatable)")
    p.add_argument("--loop", type=int, nargs="?", const=0, default=1, metavar="N",
                   help="play N times; without N until stopped")
    p.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                   help="first wait until every topic has N subscribers")
    p.add_argument("--controller-check", action="store_true",
                   help="feed the recorded /bench/sensors to a fresh controller node and "
                        "compare its /bench/command with the recorded one, bit for bit "
                        "(lockstep bags only)")
    p.add_argument("--set", metavar="PARAM=VALUE", action="append", default=[],
                   help="with --controller-check: override a controller parameter "
                        "(e.g. pid.kp=4.6e5)")
    p.add_argument("--internals", action="store_true",
                   help="with --controller-check: compare /controller/internals too")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_replay``."""
    args = build_parser().parse_args(argv)
    if not args.bag.exists():
        print(f"hyst_replay: no bag at {args.bag}", file=sys.stderr)
        return 2
    try:
        # the controller check runs on a domain of its own; a replay goes where the user
        # points it (ROS_DOMAIN_ID, reserved, never a live run's; unset: the ROS default)
        domain = isolate_run() if args.controller_check else join_domain()
    except DomainBusy as e:
        print(f"hyst_replay: {e}", file=sys.stderr)
        return 1
    try:
        return _run(args)
    finally:
        if domain is not None:
            domain.release()


def _run(args: argparse.Namespace) -> int:
    if args.controller_check:
        try:
            result = check_controller(args.bag, parse_overrides(args.set),
                                      compare_internals=args.internals)
        except (BagError, ValueError, FileNotFoundError) as e:
            print(f"hyst_replay: {e}", file=sys.stderr)
            return 2
        print(json.dumps(result.as_dict(), indent=2) if args.json else result.text())
        return 0 if result.match else 1
    try:
        options = ReplayOptions(tuple(args.topics) if args.topics else None,
                                dict(args.remap), args.timing, args.rate, args.loop)
    except ValueError as e:
        print(f"hyst_replay: {e}", file=sys.stderr)
        return 2
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    import rclpy
    from hyst_common.ros_edge import ros_session
    with ros_session(None, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO):
        node = rclpy.create_node("hyst_replay")
        try:
            report = replay(args.bag, options, node, args.wait_for_subscribers)
        except KeyboardInterrupt:
            return 130
        except (BagError, ValueError) as e:
            print(f"hyst_replay: {e}", file=sys.stderr)
            return 2
        finally:
            node.destroy_node()
    if args.json:
        print(json.dumps(report.__dict__, indent=2))
    else:
        print(f"published {sum(report.published.values())} messages in {report.passes} "
              f"pass(es), at most {report.max_late_s * 1e3:.3f} ms late: "
              + ", ".join(f"{t} {n}" for t, n in report.published.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
