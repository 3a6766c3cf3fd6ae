"""Controller-in-the-loop replay: does a fresh controller reproduce a recorded run?

:func:`check_controller` starts a fresh
:class:`~hyst_controller_node.controller_node.ControllerNode` with the
parameters the bag recorded (the ``hyst_controller`` section of its
``params.yaml``, plus overrides), feeds it the recorded ``/bench/sensors``
one sample at a time, waits for its answer, and compares the
``/bench/command`` it publishes with the recorded one bit for bit (stamps,
channel names, and every value's IEEE-754 bits); ``/controller/internals``
too on request. Controller and feeder are two nodes on one executor in this
process, in a private rclpy context, on private topic names (the
controller's topics are remapped), so a bench running on the same domain is
not disturbed. Only a lockstep run can be checked: there every sample has
its command, computed from that sample alone, so the check is exact. A
wall-clock run is refused (:class:`NotLockstepError`, ``hyst_replay`` exit
code 2): its commands answered samples as they came in real time, and a
missed or late answer is not a difference of the controller.
"""

from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterable

import numpy as np

from hyst_recorder.bag.reader import bag_parameters, final_statuses, iter_raw_messages
from hyst_recorder.bag.stream import BagError
from hyst_common import topics
from hyst_common.params import ParameterError
from hyst_common.topics import QosSpec

NODE = "hyst_controller"
PLANT = "hyst_plant"
_NS_PER_S = 1_000_000_000


class NotLockstepError(ValueError):
    """The bag is not of a lockstep run, so no controller can match it bit for bit."""


def bag_clock_mode(bag: Path) -> str:
    """The run's clock mode: the plant's ``bench.clock_mode`` in the bag's ``params.yaml``.

    Falls back to the ``clock_mode`` of the plant's last ``/diagnostics``
    status; "" when neither recorded it.
    """
    try:
        mode = bag_parameters(bag).get(PLANT, {}).get("bench", {}).get("clock_mode")
        if isinstance(mode, str):
            return mode
    except (BagError, AttributeError):  # unreadable, or bench not a mapping
        pass
    return final_statuses(bag).get(PLANT, {}).get("clock_mode", "")


@dataclass(frozen=True)
class Mismatch:
    """The first difference between the recorded and the produced output.

    Attributes
    ----------
    topic : str
        Recorded topic that differs.
    sample : int
        Index of the sensor sample answered.
    t_s : float
        Its sample time [s].
    channel : str
        Channel that differs ("" when the message as a whole does: missing,
        other channel names).
    recorded, produced : str
        The values (``repr`` of the floats, so all 17 digits), or what is
        missing.
    """

    topic: str
    sample: int
    t_s: float
    channel: str
    recorded: str
    produced: str


@dataclass(frozen=True)
class CheckResult:
    """Outcome of :func:`check_controller`.

    Attributes
    ----------
    bag : str
        The bag.
    samples : int
        Sensor samples fed.
    compared : int
        Recorded commands compared.
    overrides : dict
        Controller parameters overridden.
    mismatch : Mismatch or None
        The first difference, None when everything matched.
    wall_s : float
        Wall time of the check [s].
    """

    bag: str
    samples: int
    compared: int
    overrides: dict
    mismatch: Mismatch | None
    wall_s: float

    @property
    def match(self) -> bool:
        """True when the produced output equals the recorded one bit for bit."""
        return self.mismatch is None

    def as_dict(self) -> dict:
        """Plain mapping for ``--json``."""
        return dict(asdict(self), match=self.match)

    def text(self) -> str:
        """Human-readable lines."""
        head = (f"controller check of {self.bag}: {self.samples} sensor samples fed, "
                f"{self.compared} recorded commands compared in {self.wall_s:.2f} s")
        if self.overrides:
            head += "\noverrides: " + ", ".join(f"{k}={v}" for k, v in self.overrides.items())
        if self.match:
            return head + "\nMATCH: every command equals the recorded one bit for bit"
        m = self.mismatch
        where = f" channel {m.channel}" if m.channel else ""
        return (head + f"\nMISMATCH on {m.topic} at sample {m.sample} (t = {m.t_s:.6f} s)"
                f"{where}: recorded {m.recorded}, produced {m.produced}")


def parse_overrides(items: Iterable[str]) -> dict[str, str]:
    """``["pid.kp=4.6e5", ...]`` -> ``{"pid.kp": "4.6e5"}`` (values parsed by ROS as YAML)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ValueError(f"override {item!r} is not PARAM=VALUE")
        out[name.strip()] = value.strip()
    return out


def _stamp_ns(data: bytes) -> int:
    sec, nanosec = np.frombuffer(data, "<i4", 1, 4)[0], np.frombuffer(data, "<u4", 1, 8)[0]
    return int(sec) * _NS_PER_S + int(nanosec)


def _compare(topic: str, recorded: list[bytes], produced: dict[int, bytes],
             index_of: dict[int, int]) -> Mismatch | None:
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    for data in recorded:
        t_ns = _stamp_ns(data)
        k = index_of.get(t_ns, -1)
        rec = deserialize_message(data, JointState)
        got = produced.get(t_ns)
        if got is None:
            return Mismatch(topic, k, t_ns / 1e9, "", "a message", "none")
        new = deserialize_message(got, JointState)
        if list(rec.name) != list(new.name):
            return Mismatch(topic, k, t_ns / 1e9, "", f"channels {list(rec.name)}",
                            f"channels {list(new.name)}")
        a = np.asarray(rec.position, dtype=np.float64)
        b = np.asarray(new.position, dtype=np.float64)
        diff = np.flatnonzero(a.view(np.int64) != b.view(np.int64))
        if diff.size:
            i = int(diff[0])
            return Mismatch(topic, k, t_ns / 1e9, rec.name[i], repr(float(a[i])),
                            repr(float(b[i])))
    return None


def check_controller(bag: Path | str, overrides: dict[str, str] | None = None, *,
                     compare_internals: bool = False, timeout_s: float = 5.0) -> CheckResult:
    """Feed a recorded run's sensors into a fresh controller node and compare its commands.

    Parameters
    ----------
    bag : pathlib.Path or str
        A bench bag with its ``params.yaml``.
    overrides : dict of str to str, optional
        Controller parameters to change (``{"pid.kp": "4.6e5"}``).
    compare_internals : bool, optional
        Compare ``/controller/internals`` too.
    timeout_s : float, optional
        Wall time to wait for the controller's answer to one sample [s].

    Raises
    ------
    FileNotFoundError
        When the bag has no ``params.yaml``.
    NotLockstepError
        When the bag is of a wall-clock run (or does not say its clock mode).
    ValueError
        When the bag holds no ``/bench/sensors``, or a parameter is invalid.
    """
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from hyst_controller_node.controller_node import ControllerNode
    from hyst_common.ros_edge import qos_profile

    bag = Path(bag)
    params = bag / "params.yaml"
    if not params.exists():
        raise FileNotFoundError(f"bag {bag} has no params.yaml (the run's parameters)")
    bag_parameters(bag)  # a params file rcl can read, or a BagError
    mode = bag_clock_mode(bag)
    if mode != "lockstep":
        raise NotLockstepError(
            f"bag {bag} is of a {mode or 'clock mode not recorded'} run: only lockstep bags "
            f"can match (record the run with --clock lockstep)")
    overrides = dict(overrides or {})
    sensors = [m.data for m in iter_raw_messages(bag, [topics.SENSORS])]
    if not sensors:
        raise ValueError(f"bag {bag} holds no {topics.SENSORS} messages")
    wanted = [topics.COMMAND] + ([topics.INTERNALS] if compare_internals else [])
    recorded: dict[str, list[bytes]] = {t: [] for t in wanted}
    for m in iter_raw_messages(bag, wanted):
        recorded[m.topic].append(m.data)
    index_of = {_stamp_ns(d): k for k, d in enumerate(sensors)}

    private = f"/hyst_controller_check_{os.getpid()}_{time.monotonic_ns()}"
    names = {t: private + t for t in (topics.SENSORS, topics.COMMAND, topics.INTERNALS)}
    # the samples go through this process's executor, one at a time, as the loop below
    # spins it
    # the feeder plays the plant (its node is this tool's): no publisher check
    cli = ["--ros-args", "--params-file", str(params), "-p", "use_sim_time:=false",
           "-p", "realtime_thread:=false", "-p", "publisher_check:=false"]
    for t, private_name in names.items():
        cli += ["-r", f"{t}:={private_name}"]
    for name, value in overrides.items():
        cli += ["-p", f"{name}:={value}"]
    produced: dict[str, dict[int, bytes]] = {t: {} for t in names}
    t0 = time.monotonic()
    context = Context()
    rclpy.init(context=context)
    nodes = []
    try:
        try:
            controller = ControllerNode(context=context, cli_args=cli)
        except ParameterError as e:
            raise ValueError(f"controller parameters: {e}") from None
        nodes.append(controller)
        feeder = rclpy.create_node("hyst_controller_check", context=context)
        nodes.append(feeder)
        qos = qos_profile(QosSpec(controller.node_params.qos_reliable,
                                  controller.node_params.qos_depth))
        # heavy import: rclpy and the ROS messages, only when used (imports without them)
        from sensor_msgs.msg import JointState
        pub = feeder.create_publisher(JointState, names[topics.SENSORS], qos)
        for t in (topics.COMMAND, topics.INTERNALS):
            feeder.create_subscription(
                JointState, names[t],
                lambda data, t=t: produced[t].__setitem__(_stamp_ns(data), data), qos, raw=True)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(controller)
        executor.add_node(feeder)
        deadline = time.monotonic() + 10.0
        while (feeder.count_subscribers(names[topics.SENSORS]) < 1
               or feeder.count_publishers(names[topics.COMMAND]) < 1
               or feeder.count_publishers(names[topics.INTERNALS]) < 1):
            if time.monotonic() > deadline:
                raise RuntimeError("the controller node and the feeder did not discover "
                                   "each other within 10 s")
            executor.spin_once(timeout_sec=0.01)
        for _ in range(20):  # let the endpoints match before the first sample
            executor.spin_once(timeout_sec=0.005)
        for k, data in enumerate(sensors):
            t_ns = _stamp_ns(data)
            pub.publish(data)
            answer_by = time.monotonic() + timeout_s
            while (t_ns not in produced[topics.COMMAND] or t_ns not in produced[topics.INTERNALS]):
                if time.monotonic() > answer_by:
                    break  # no answer: reported as missing below
                executor.spin_once(timeout_sec=0.05)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)
    mismatch = None
    for t in wanted:
        mismatch = _compare(t, recorded[t], produced[t], index_of)
        if mismatch is not None:
            break
    return CheckResult(str(bag), len(sensors), len(recorded[topics.COMMAND]), overrides,
                       mismatch, time.monotonic() - t0)
