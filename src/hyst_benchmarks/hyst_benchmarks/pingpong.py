"""Raw rclpy ping-pong: the round-trip rate of this stack, the bench's baseline.

Two nodes exchange one stamped ``sensor_msgs/JointState`` each way per
round trip, shaped like the bench's sensor (4 channels) and command
(2 channels) messages, with the bench's QoS. Configurations: the two nodes in
two processes, or composed in one process, each with the
``SingleThreadedExecutor`` or the ``EventsExecutor``, QoS reliable or best
effort; and, in two processes, ``wait_set``: each side takes its messages
from a wait set of its one subscription
(:class:`hyst_common.ros_edge.RealtimeInput`), no executor, the hot path
of the bench's nodes in process launches. ``python -m
hyst_benchmarks.pingpong`` prints round trips per second for each;
:func:`measure` returns them for ``make bench``.

Both sides spin as the bench nodes do, with
:func:`hyst_common.ros_edge.spin_some` (the SingleThreadedExecutor one
callback per call, the EventsExecutor every event of an interval in one call
with a timeout). With rclpy 7.1.6 a pong that calls ``EventsExecutor.spin()``
(no timeout) in its own process never answers the first ping (and does not
react to SIGTERM).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from dataclasses import asdict, dataclass

from rclpy.node import Node
from sensor_msgs.msg import JointState

from hyst_common.ros_edge import (RealtimeInput, make_executor, make_vector, qos_profile,
                                      ros_session, spin_some)
from hyst_common.topics import QosSpec

PING, PONG = "/benchmark_pingpong/ping", "/benchmark_pingpong/pong"
SENSOR_NAMES = ("encoder_position", "accelerometer", "coil1_current", "coil2_current")
COMMAND_NAMES = ("amp1_voltage", "amp2_voltage")
#: The configuration without an executor (two processes only).
WAIT_SET = "wait_set"
#: (processes, executor) of every configuration measured.
CONFIGURATIONS = ((2, "single_threaded"), (2, "events"), (2, WAIT_SET),
                  (1, "single_threaded"), (1, "events"))


@dataclass(frozen=True)
class PingPongResult:
    """One configuration's measurement.

    Attributes
    ----------
    processes : int
        1 (composed) or 2 (cross-process).
    executor : str
        ``single_threaded``, ``events`` or ``wait_set``.
    reliable : bool
        QoS reliability.
    round_trips : int
        Round trips timed (after a warm-up).
    round_trips_per_s : float
        The rate (NaN when the configuration stalled).
    error : str
        Why it stalled, empty when it ran.
    """

    processes: int
    executor: str
    reliable: bool
    round_trips: int
    round_trips_per_s: float
    error: str = ""


class Pong(Node):
    """Answers every ping with a command-shaped message carrying its stamp."""

    def __init__(self, qos: QosSpec, wait_set: bool = False) -> None:
        super().__init__("benchmark_pong")
        q = qos_profile(qos)
        self._pub = self.create_publisher(JointState, PONG, q)
        #: the input served by :meth:`RealtimeInput.wait` (``wait_set``), else None
        self.io = RealtimeInput(self, JointState, PING, q, self._on_ping, raw=False) \
            if wait_set else None
        if self.io is None:
            self.create_subscription(JointState, PING, self._on_ping, q)

    def _on_ping(self, msg: JointState) -> None:
        t_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        self._pub.publish(make_vector(t_ns, COMMAND_NAMES, (0.0, 0.0)))


class Ping(Node):
    """Sends a sensor-shaped message, and the next one when the answer comes."""

    def __init__(self, qos: QosSpec, n: int, wait_set: bool = False) -> None:
        super().__init__("benchmark_ping")
        q = qos_profile(qos)
        self._pub = self.create_publisher(JointState, PING, q)
        #: the input served by :meth:`RealtimeInput.wait` (``wait_set``), else None
        self.io = RealtimeInput(self, JointState, PONG, q, self._on_pong, raw=False) \
            if wait_set else None
        if self.io is None:
            self.create_subscription(JointState, PONG, self._on_pong, q)
        self.n, self.k = n, 0
        self.t_first = self.t_last = 0.0
        self.warmup = max(10, n // 20)

    def ready(self) -> bool:
        """Both directions are matched."""
        return (self._pub.get_subscription_count() > 0
                and self.count_publishers(PONG) > 0)

    def send(self) -> None:
        """Send ping number ``k``."""
        self._pub.publish(make_vector(self.k * 500_000, SENSOR_NAMES, (0.0, 0.0, 0.0, 0.0)))

    def _on_pong(self, msg: JointState) -> None:
        self.k += 1
        if self.k == self.warmup:
            self.t_first = time.perf_counter()
        if self.k >= self.warmup + self.n:
            self.t_last = time.perf_counter()
            return
        self.send()

    @property
    def done(self) -> bool:
        """All timed round trips are back."""
        return self.t_last > 0.0


def _run_ping(executor_name: str, qos: QosSpec, n: int, with_pong: bool,
              timeout_s: float = 120.0) -> float:
    wait_set = executor_name == WAIT_SET
    if wait_set and with_pong:
        raise ValueError("the wait_set ping-pong runs in two processes only")
    with ros_session():
        executor = None if wait_set else make_executor(executor_name)
        ping = Ping(qos, n, wait_set)
        pong = None
        if executor is not None:
            executor.add_node(ping)
            if with_pong:
                pong = Pong(qos)
                executor.add_node(pong)

        def serve(timeout_s: float) -> None:
            if executor is None:
                ping.io.wait(timeout_s)
            else:
                spin_some(executor, timeout_s)

        deadline = time.monotonic() + timeout_s
        while not ping.ready():
            serve(0.01)
            if time.monotonic() > deadline:
                raise TimeoutError("ping and pong did not discover each other")
        time.sleep(0.2)  # let discovery settle in both directions
        ping.send()
        while not ping.done:
            serve(0.05)
            if time.monotonic() > deadline:
                raise TimeoutError(f"stalled at round trip {ping.k}")
        rate = n / (ping.t_last - ping.t_first)
        if ping.io is not None:
            ping.io.destroy()
        for node in (ping, pong):
            if node is not None:
                node.destroy_node()
        if executor is not None:
            executor.shutdown()
    return rate


def measure(processes: int, executor: str, reliable: bool, n: int = 5000,
            timeout_s: float = 30.0) -> PingPongResult:
    """Round trips per second of one configuration.

    Parameters
    ----------
    processes : {1, 2}
        Composed in this process, or the pong in a child process.
    executor : {"single_threaded", "events", "wait_set"}
        The executor of both sides (``wait_set``: none, two processes only).
    reliable : bool
        QoS reliability of both topics.
    n : int
        Round trips to time.
    timeout_s : float
        Wall time after which the configuration counts as stalled.
    """
    qos = QosSpec(reliable=reliable, depth=1000 if reliable else 1)
    pong = None
    try:
        if processes == 1:
            rate = _run_ping(executor, qos, n, with_pong=True, timeout_s=timeout_s)
        else:
            pong = subprocess.Popen(
                [sys.executable, "-m", "hyst_benchmarks.pingpong", "--pong-only",
                 "--executor", executor] + ([] if reliable else ["--best-effort"]))
            rate = _run_ping(executor, qos, n, with_pong=False, timeout_s=timeout_s)
    except TimeoutError as e:
        return PingPongResult(processes, executor, reliable, n, float("nan"), str(e))
    finally:
        if pong is not None:
            pong.terminate()
            try:
                pong.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pong.kill()
                pong.wait()
    return PingPongResult(processes, executor, reliable, n, rate)


def _serve_pong(executor_name: str, qos: QosSpec) -> None:
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    import rclpy

    with ros_session():
        wait_set = executor_name == WAIT_SET
        executor = None if wait_set else make_executor(executor_name)
        node = Pong(qos, wait_set)
        if executor is not None:
            executor.add_node(node)
        try:
            # not spin(): this rclpy's EventsExecutor.spin() never delivers a message
            # from another process (and ignores SIGTERM while it blocks)
            if executor is None:
                node.io.serve(lambda: not rclpy.ok())
            while executor is not None and rclpy.ok():
                spin_some(executor, 0.05)
        except Exception:  # terminated: the context is shut down under us
            pass


def main(argv: list[str] | None = None) -> int:
    """Print the ping-pong rates of every configuration (or serve as the pong)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("-n", type=int, default=5000, help="round trips per configuration")
    p.add_argument("--json", action="store_true")
    p.add_argument("--pong-only", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--executor", default="single_threaded", help=argparse.SUPPRESS)
    p.add_argument("--best-effort", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.pong_only:
        _serve_pong(a.executor, QosSpec(reliable=not a.best_effort,
                                        depth=1 if a.best_effort else 1000))
        return 0
    results = [measure(procs, ex, rel, a.n) for procs, ex in CONFIGURATIONS
               for rel in (True, False)]
    if a.json:
        print(json.dumps([asdict(r) for r in results], indent=2))
    else:
        print(f"{'processes':>9} {'executor':>16} {'QoS':>12} {'round trips/s':>14}")
        for r in results:
            qos = "reliable" if r.reliable else "best effort"
            print(f"{r.processes:>9} {r.executor:>16} {qos:>12} {r.round_trips_per_s:>14.0f}"
                  + (f"  ({r.error})" if r.error else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
