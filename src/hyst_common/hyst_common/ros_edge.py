"""The rclpy edge shared by the bench nodes: parameters, QoS, messages.

Only this module of the package imports rclpy; the nodes call it to declare
their parameter dataclass, to make the QoS profile and to convert between
channel vectors and ``JointState`` messages.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence
import signal

import numpy as np
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,
                                ParameterDescriptor, SetParametersResult)
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,
                       ReliabilityPolicy)
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from rclpy.clock import Clock, ClockType
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.task import Future
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock as ClockMsg
import rclpy

from hyst_common.console import ROS_ARGS_HELP
from hyst_common.domains import bench_dds_environment
from hyst_common.joint_state_cdr import VectorCodec, write_stamp  # noqa: F401  (the nodes' codec)
from hyst_common.params import ParameterError, ParamInfo, build, describe
from hyst_common.publishers import Endpoint, PublisherCheck, max_publishers
from hyst_common.stamps import join_ns, split_ns
from hyst_common.topics import QosSpec

_BIG = 1e300


def _descriptor(info: ParamInfo) -> ParameterDescriptor:
    unit = f" [{info.unit}]" if info.unit else ""
    d = ParameterDescriptor(description=f"{info.doc}{unit}",
                            additional_constraints=f"range {info.range_text()}",
                            read_only=info.read_only)
    numeric = isinstance(info.default, (int, float)) and not isinstance(info.default, bool)
    if numeric and (info.low is not None or info.high is not None):
        lo = -_BIG if info.low is None else info.low
        hi = _BIG if info.high is None else info.high
        if isinstance(info.default, int):
            d.integer_range = [IntegerRange(from_value=int(max(lo, -2**62)),
                                            to_value=int(min(hi, 2**62)), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    return d


def _default(info: ParamInfo) -> Any:
    return list(info.default) if isinstance(info.default, tuple) else info.default


def declare_parameter_set(node: Node, cls: type, prefix: str = "") -> Any:
    """Declare every leaf of a parameter dataclass on ``node`` and build it.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; overrides (``--params-file``, ``-p``) apply as usual.
    cls : type
        The frozen parameter dataclass (see :mod:`hyst_common.params`).
    prefix : str, optional
        Prefix of the ROS parameter names.

    Returns
    -------
    object
        The frozen instance built from the declared values.

    Raises
    ------
    ParameterError
        When a value is out of range or of the wrong type; the message names
        the parameter and its range.
    """
    infos = describe(cls, prefix)
    values: dict[str, Any] = {}
    for info in infos:
        try:
            p = node.declare_parameter(info.name, _default(info), _descriptor(info))
        except InvalidParameterValueException as e:
            raise ParameterError(
                f"parameter '{info.name}' is outside its range {info.range_text()}: {e}"
            ) from None
        except Exception as e:  # wrong type of an override, from rclpy
            raise ParameterError(
                f"parameter '{info.name}' ({info.range_text()}): {e}") from None
        values[info.name] = p.value
    return build(cls, values, prefix)


def watch_parameter_set(node: Node, cls: type, apply: Callable[[Any], None],
                        prefix: str = "") -> None:
    """Accept runtime parameter changes that keep the set valid.

    rclpy already rejects a value outside its descriptor's range; this
    callback also rejects choices and cross-parameter constraints, with the
    reason, and hands the rebuilt frozen set to ``apply``.
    """
    names = {i.name for i in describe(cls, prefix)}

    def on_set(params: Sequence) -> SetParametersResult:
        ours = [p for p in params if p.name in names]
        if not ours:
            return SetParametersResult(successful=True)
        values = {n: node.get_parameter(n).value for n in names}
        values.update({p.name: p.value for p in ours})
        try:
            new = build(cls, values, prefix)
        except ParameterError as e:
            node.get_logger().warning(f"rejected parameter change: {e}")
            return SetParametersResult(successful=False, reason=str(e))
        apply(new)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def qos_profile(spec: QosSpec) -> QoSProfile:
    """The rclpy QoS profile of the bench topics."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=spec.depth,
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE)


def make_vector(t_ns: int, names: Sequence[str], values: Sequence[float],
                frame_id: str = "") -> JointState:
    """A ``JointState`` channel vector stamped with the sample time ``t_ns``."""
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = split_ns(t_ns)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(v) for v in values]
    return msg


class ClockCodec:
    """Serialised ``rosgraph_msgs/Clock`` messages without rclpy's conversion."""

    def __init__(self) -> None:
        self._buf = bytearray(serialize_message(ClockMsg()))

    def encode(self, t_ns: int) -> bytes:
        """Serialised clock message for the time ``t_ns``."""
        write_stamp(self._buf, t_ns)
        return bytes(self._buf)


class TappedPublisher:
    """A publisher whose messages also go to the local sinks of a :class:`LocalTap`.

    ``publish`` publishes through the middleware as usual, then hands the
    serialised message, its wall-clock publish time [ns] and a per-topic
    sequence number (from 1, as DDS numbers a writer's samples) to every sink
    of its topic, synchronously, in publishing order. A local sink counts as a
    matched subscription in :meth:`get_subscription_count`; every other
    attribute is the wrapped publisher's.
    """

    def __init__(self, publisher, sinks: list) -> None:
        self._pub = publisher
        self._sinks = sinks        # the tap's live list for this topic
        self._seq = 0

    def publish(self, msg) -> None:
        """Publish ``msg`` (a message or its serialised bytes) to DDS and to the local sinks."""
        self._pub.publish(msg)
        if self._sinks:
            data = msg if isinstance(msg, bytes) else serialize_message(msg)
            self._seq += 1
            t_ns = time.time_ns()
            for sink in self._sinks:
                sink(data, t_ns, self._seq)

    def get_subscription_count(self) -> int:
        """Matched DDS subscriptions plus the local sinks."""
        return self._pub.get_subscription_count() + len(self._sinks)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._pub, name)


class LocalTap:
    """In-process delivery of a composed graph's messages to a recorder in the same process.

    rclpy has no intra-process communication: in one process every message
    still goes through the middleware to each subscription, with a delivery
    and an executor callback each. The bench's recorder takes every message
    of every node, so in a composed graph (one process) the nodes publish
    through :meth:`wrap` and the recorder registers sinks with
    :meth:`subscribe` instead of subscribing through DDS: a message reaches
    it as a function call with the bytes the middleware carries, lossless
    and in publishing order. The nodes' messages to each other (samples,
    commands, ``/diagnostics``) still travel through DDS.
    """

    def __init__(self) -> None:
        self._sinks: dict[str, list[Callable[[bytes, int, int], None]]] = {}

    def subscribe(self, topic: str, sink: Callable[[bytes, int, int], None]) -> None:
        """Call ``sink(data, publish_time_ns, sequence)`` for every message on ``topic``."""
        self._sinks.setdefault(topic, []).append(sink)

    def wrap(self, publisher) -> TappedPublisher:
        """``publisher`` (an rclpy publisher) feeding this tap's sinks of its topic."""
        return TappedPublisher(publisher, self._sinks.setdefault(publisher.topic_name, []))


def tapped(tap: LocalTap | None, publisher):
    """``publisher`` wrapped by ``tap``, or unchanged without a tap."""
    return publisher if tap is None else tap.wrap(publisher)


def vector_stamp_ns(msg: JointState) -> int:
    """Sample time of a channel vector, integer nanoseconds."""
    return join_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)


def make_executor(name: str = "single_threaded", context=None):
    """The executor named ``single_threaded`` or ``events``.

    ``rclpy.experimental.EventsExecutor`` calls ``faulthandler.enable()``,
    which needs a real file behind ``sys.stderr``; under a captured stderr
    (pytest, a notebook) it is given the process's original stderr.
    """
    if name == "single_threaded":
        return SingleThreadedExecutor(context=context)
    if name != "events":
        raise ValueError(f"unknown executor {name!r}; known: single_threaded, events")
    captured = sys.stderr
    try:
        captured.fileno()
    except (AttributeError, OSError, ValueError):
        sys.stderr = sys.__stderr__
    try:
        return EventsExecutor(context=context)
    finally:
        sys.stderr = captured


def spin_some(executor, timeout_sec: float) -> None:
    """Run ``executor``'s callbacks for a while: the bench's spin loop step.

    The ``SingleThreadedExecutor`` runs one ready callback (``spin_once``,
    waiting at most ``timeout_sec``). rclpy's ``EventsExecutor`` runs every
    event that comes within ``timeout_sec`` of wall time in one call
    (``spin_until_future_complete`` on a future that never completes, so the
    whole interval is spent in its C++ event loop); its ``spin_once`` returns
    to Python after each callback and calls ``Context.ok`` each time. The
    caller checks its stop condition between calls, so it reacts within
    ``timeout_sec``. (This rclpy's ``EventsExecutor.spin()``, without a
    timeout, never delivers a message from another process; with a timeout it
    does.)
    """
    if isinstance(executor, Executor):
        executor.spin_once(timeout_sec=timeout_sec)
        return

    executor.spin_until_future_complete(Future(), timeout_sec=timeout_sec)  # never completed


@contextlib.contextmanager
def ros_session(args: list[str] | None = None, **init_kwargs) -> Iterator[None]:
    """``rclpy.init`` ... ``rclpy.try_shutdown`` as a context manager.

    The ``with rclpy.init(args=args):`` form of newer rclpy releases; Jazzy's
    rclpy (7.1) returns None from ``init``, so the bench uses this instead.
    Keyword arguments go to ``rclpy.init`` (``context``, ``domain_id``,
    ``signal_handler_options``). The bench's Fast DDS defaults
    (:func:`hyst_common.domains.bench_dds_environment`) are set first
    where the environment does not set them.
    """
    bench_dds_environment()
    rclpy.init(args=args, **init_kwargs)
    try:
        yield
    finally:
        rclpy.try_shutdown(context=init_kwargs.get("context"))


#: The bench executors, by their ``--executor`` name.
EXECUTORS = ("single_threaded", "events")


def parse_node_arguments(prog: str, description: str,
                         args: list[str] | None = None) -> argparse.Namespace:
    """The node's own command line, parsed after the ROS arguments are taken out.

    ``rclpy.utilities.remove_ros_args`` drops ``--ros-args ... [--]``; the
    rest is parsed with argparse, so ``--help`` prints the usage (the node's
    topics and how to pass parameters) and exits 0 before ``rclpy.init``, and
    an unknown argument exits 2 with the usage.

    Parameters
    ----------
    prog, description : str
        Executable name and the text of :func:`node_description`.
    args : list of str, optional
        The arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    argparse.Namespace
        ``executor``: the ``--executor`` name, None when not given.
    """
    argv = list(sys.argv[1:] if args is None else args)
    parser = argparse.ArgumentParser(prog=prog, description=description, epilog=ROS_ARGS_HELP,
                                     usage="%(prog)s [-h] [--executor NAME] [--ros-args ...]",
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--executor", choices=EXECUTORS, default=None,
                        help="rclpy executor to spin the node with (default single_threaded)")
    return parser.parse_args(remove_ros_args(args=[prog, *argv])[1:])


def run_node(make_node: Callable[[], Node], args: list[str] | None = None,
             executor_name: str | None = None, *, prog: str = "",
             description: str = "") -> int:
    """Standard ``main`` body of a bench node; returns the process exit code.

    Parses the node's own arguments first (:func:`parse_node_arguments`:
    ``--help`` exits 0 there, before ``rclpy.init``, and a bad argument
    exits 2), then initialises rclpy (``with ros_session(args)``), builds the node, and
    spins it until it reports ``done`` (when it has that attribute) or a stop
    signal arrives (SIGINT, SIGTERM, SIGHUP: latched, so the node stops between
    callbacks, never inside one; the exit code is 128 + the signal). A :class:`ParameterError` while
    building the node prints the parameter, its value and range and returns
    2. The node's ``on_shutdown()``, when present, runs before it is
    destroyed (a recorder finishes its bag there), and its ``exit_code``
    attribute, when present, is returned.

    Parameters
    ----------
    make_node : callable
        Builds the node (called after ``rclpy.init``).
    args : list of str, optional
        Command-line arguments without the program name (default
        ``sys.argv[1:]``): ``[--executor NAME] --ros-args ...``.
    executor_name : {"single_threaded", "events"}, optional
        The executor to spin with; default: the ``--executor NAME`` argument
        on the command line, else ``single_threaded``.
        Both are spun with :func:`spin_some` (the EventsExecutor with a
        timeout: this rclpy's ``EventsExecutor.spin()`` never delivers a
        message from another process).
    prog, description : str, optional
        Executable name and ``--help`` text (:func:`node_description`).
    """
    own = parse_node_arguments(prog or Path(sys.argv[0]).name, description, args)
    if executor_name is None:
        executor_name = own.executor or "single_threaded"
    code = 0
    node = None
    stopped_by: list[int] = []
    # SIGINT, SIGTERM and SIGHUP (the terminal closed) are latched and end the loop below
    # between callbacks. Python's SIGINT handler would raise KeyboardInterrupt at any
    # bytecode, e.g. inside a recorder's mcap write between a record's placeholder
    # length and its body: the bag finished in `finally` held a record of length 0 (an
    # unreadable chunk). The latch is set before rclpy.init, whose SIGINT handler shuts
    # the context and then calls it.
    previous = {s: signal.signal(s, lambda signum, frame: stopped_by.append(signum))
                for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        with ros_session(args, signal_handler_options=rclpy.signals.SignalHandlerOptions.SIGINT):
            try:
                # the executor before the node: a SIGINT once the node is up (a recorder logs
                # "recording" while it is built) shuts the context, and an executor made on a
                # shut context fails (RCLError) instead of ending as an interrupt
                executor = make_executor(executor_name)
                try:
                    node = make_node()
                except (ParameterError, FileExistsError) as e:
                    print(f"invalid parameter: {e}", file=sys.stderr)
                    return 2
                except OSError as e:  # e.g. a recorder's bag folder that cannot be written
                    print(f"cannot start: {e}", file=sys.stderr)
                    return 2
                executor.add_node(node)
                while rclpy.ok() and not stopped_by and not getattr(node, "done", False):
                    spin_some(executor, 0.05)
                if getattr(node, "done", False):
                    # let the final messages leave before the context closes
                    spin_some(executor, 0.1)
                    code = int(getattr(node, "exit_code", 0))
                else:
                    code = 128 + (stopped_by[0] if stopped_by else signal.SIGINT)
            except (KeyboardInterrupt, ExternalShutdownException):
                code = 128 + signal.SIGINT
            except _rclpy.RCLError:
                if rclpy.ok():
                    raise
                code = 128 + signal.SIGINT  # the context was shut by SIGINT mid-call
            finally:
                if node is not None:
                    if hasattr(node, "on_shutdown"):
                        node.on_shutdown()
                    node.destroy_node()
    finally:
        # only now: a second signal (the runner's death sends two SIGTERMs) must not
        # kill a recorder that is finishing its bag
        for s, handler in previous.items():
            signal.signal(s, handler)
    return code


class RealtimeInput:
    """A subscription served by a real-time thread of the caller's, never by an executor.

    An executor takes the messages of every subscription of the nodes added
    to it (rclpy's ``EventsExecutor`` ignores callback groups), each through
    its own machinery: the ``SingleThreadedExecutor`` rebuilds its wait set in
    Python for every callback (docs/PERFORMANCE.md, section 1, measures the
    executors against a wait set of one subscription), and both run
    in the executor's thread, which the real-time thread then waits for (the
    GIL). So this subscription lives on a node of its own, ``<node>_io`` (no
    parameter services, no rosout), that no executor spins: the real-time
    thread calls :meth:`wait`, which blocks in ``rcl_wait`` with the GIL
    released and hands each message to ``handler`` the moment it is taken.
    Publishers that peers match with this subscription by node (the plant's
    sensor samples with its command subscription) are made on :attr:`node`.

    Parameters
    ----------
    node : rclpy.node.Node
        The node this input belongs to (its context, name and namespace).
    msg_type : type
        Message type of the topic.
    topic : str
        Topic name.
    qos : rclpy.qos.QoSProfile
        QoS of the subscription.
    handler : callable
        Called with each message (its serialised bytes with ``raw``).
    raw : bool, optional
        Hand over serialised messages (default) instead of deserialised ones.

    Attributes
    ----------
    node : rclpy.node.Node
        The input's own node.
    """

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile,
                 handler: Callable[[Any], None], raw: bool = True) -> None:
        self.node = Node(f"{node.get_name()}_io", namespace=node.get_namespace(),
                         context=node.context, start_parameter_services=False,
                         enable_rosout=False)
        # the owner's name resolution (its remappings and namespace), not the input node's
        self._sub = self.node.create_subscription(msg_type, node.resolve_topic_name(topic),
                                                  handler, qos, raw=raw)
        self._handle = self._sub.handle
        self._msg_type = msg_type
        self._raw = raw
        self._handler = handler
        # the wait set rclpy's executors and wait_for_message use, made once
        self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)

    def get_publisher_count(self) -> int:
        """Publishers matched with the subscription."""
        return self._sub.get_publisher_count()

    def wait(self, timeout_s: float) -> int:
        """Wait at most ``timeout_s`` [s] for messages; handle every one queued.

        Returns the number of messages handled (0 after a timeout;
        ``timeout_s <= 0`` only takes what is queued).
        """
        ws, handle = self._wait_set, self._handle
        if timeout_s > 0:
            ws.clear_entities()
            ws.add_subscription(handle)
            ws.wait(int(timeout_s * 1e9))
        n = 0
        while True:
            taken = handle.take_message(self._msg_type, self._raw)
            if taken is None:
                return n
            self._handler(taken[0])
            n += 1

    def serve(self, stop: Callable[[], bool], poll_s: float = 0.05) -> None:
        """Handle messages as they come until ``stop()`` is true (checked every ``poll_s`` [s])."""
        while not stop():
            self.wait(poll_s)

    def wait_until(self, deadline_s: float) -> int:
        """Handle messages as they come until the monotonic clock reaches ``deadline_s`` [s]."""
        n = 0
        while True:
            left = deadline_s - time.monotonic()
            if left <= 0:
                return n
            n += self.wait(left)

    def destroy(self) -> None:
        """Destroy the input's node (after its thread has stopped)."""
        self.node.destroy_node()


class PublisherWatch:
    """A node's publisher check: polls the graph on a steady timer, off the message path.

    Every ``period_s`` it lists the publishers of the watched topics
    (``get_publishers_info_by_topic``) and hands them to its
    :class:`~hyst_common.publishers.PublisherCheck`; each foreign
    publisher seen for the first time goes to ``on_foreign``. Messages carry
    no publisher GID in this rclpy (its ``MessageInfo`` holds time stamps and
    sequence numbers only), so a node asks :meth:`uncertain` before acting
    on a message it cannot take back (a run's end, a clock, a command): it is
    true while the topic has a foreign publisher or the subscription is
    matched with more publishers than the topic has roles (a reader takes
    samples only from matched writers, so a stranger's first message finds
    the count raised even before the next poll).

    Parameters
    ----------
    node : rclpy.node.Node
        The checking node (its namespace is the bench's).
    watched : iterable of str
        The bench topics it depends on.
    on_foreign : callable
        Called with each new :class:`~hyst_common.publishers.Foreign`.
    period_s : float, optional
        Poll period (steady time) [s].
    """

    def __init__(self, node: Node, watched, on_foreign: Callable[[Any], None],
                 period_s: float = 0.1) -> None:
        self.check = PublisherCheck(watched, node.get_namespace())
        self._node = node
        self._on_foreign = on_foreign
        self._timer = node.create_timer(period_s, self.poll,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def poll(self) -> list:
        """Look at the graph now; returns the foreign publishers new in this look."""
        endpoints = [Endpoint(t, i.node_name, i.node_namespace, bytes(i.endpoint_gid))
                     for t in self.check.watched
                     for i in self._node.get_publishers_info_by_topic(t)]
        new = self.check.check(endpoints)
        for foreign in new:
            self._on_foreign(foreign)
        return new

    def uncertain(self, topic: str, matched_publishers: int) -> bool:
        """True when a message just taken on ``topic`` may be a stranger's."""
        return matched_publishers > max_publishers(topic) or topic in self.check.present

    @property
    def foreign(self) -> list:
        """Every foreign publisher seen so far."""
        return self.check.foreign

    def cancel(self) -> None:
        """Stop polling."""
        self._timer.cancel()
