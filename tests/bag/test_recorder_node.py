"""The recorder node in-process: records the bench topics, ends on the plant's final state."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from datetime import datetime

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hyst_recorder.bag import read_channel_vectors, read_messages, read_metadata
from hyst_recorder.recorder_node import RecorderNode, RecorderParams, default_run_name
from hyst_common import topics
from hyst_common.params import ParameterError
from hyst_common.ros_edge import make_vector, qos_profile
from hyst_common.topics import QosSpec

CHANNELS = ("encoder_position", "load_cell_force")
DT_NS = 1_000_000


def status(state: str, samples: int, commands: int) -> DiagnosticArray:
    values = {"state": state, "samples": samples, "clock_messages": samples,
              "commands": commands}
    st = DiagnosticStatus(name="hyst_plant", message=state,
                          values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
    return DiagnosticArray(status=[st])


def spin_until(executor, predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.02)
    return True


def run_fake_plant(tmp_path, monkeypatch, n: int, announced: int, end_timeout_s: float):
    """Publish ``n`` samples and commands, then a final status announcing ``announced``.

    Returns the recorder, the wall time it took to finish after the final status,
    and the progress values it published (flow control).
    """
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    executor = SingleThreadedExecutor(context=ctx)
    nodes = []
    try:
        recorder = RecorderNode(context=ctx, parameter_overrides=[
            Parameter("output_dir", value=str(tmp_path)), Parameter("run_name", value="run"),
            Parameter("end_timeout_s", value=end_timeout_s),
            # one fake node publishes the plant's and the controller's topics
            Parameter("publisher_check", value=False)])
        plant = Node("fake_plant", context=ctx)
        nodes += [recorder, plant]
        qos = qos_profile(QosSpec())
        progress: list[tuple[str, int]] = []
        plant.create_subscription(KeyValue, topics.RECORDER_PROGRESS,
                                  lambda m: progress.append((m.key, int(m.value))),
                                  qos_profile(QosSpec(True, topics.RECORDER_PROGRESS_DEPTH)))
        pubs = {t: plant.create_publisher(
            {topics.CLOCK_TYPE: Clock, topics.JOINT_STATE: JointState,
             topics.DIAGNOSTIC_ARRAY: DiagnosticArray}[ty], t, qos)
            for t, ty in topics.BENCH_TOPICS.items()}
        for node in nodes:
            executor.add_node(node)
        assert spin_until(executor, lambda: all(p.get_subscription_count() >= 1
                                                for p in pubs.values()), 5.0), "no discovery"
        # the first progress message: every reader of the recorder is matched (ready)
        assert spin_until(executor, lambda: progress, 15.0), "the recorder never got ready"
        assert progress[0] == ("/hyst_recorder", 0)
        for k in range(n):
            c = Clock()
            c.clock.nanosec = k * DT_NS
            pubs[topics.CLOCK].publish(c)
            pubs[topics.SENSORS].publish(make_vector(k * DT_NS, CHANNELS, [k * 1e-6, -0.5 * k]))
            pubs[topics.TRUTH].publish(make_vector(k * DT_NS, CHANNELS, [k * 2e-6, 0.0]))
            pubs[topics.COMMAND].publish(make_vector(k * DT_NS, ("amp1_voltage",), [0.1 * k]))
            pubs[topics.INTERNALS].publish(make_vector(k * DT_NS, ("reference",), [1.0]))
        # the progress grows to every sample held on every per-sample topic
        assert spin_until(executor, lambda: progress[-1][1] == n, 5.0), progress
        pubs[topics.DIAGNOSTICS].publish(status("running", n // 2, n // 2))
        pubs[topics.DIAGNOSTICS].publish(status(topics.STATE_FINISHED, announced, n))
        t0 = time.monotonic()
        assert spin_until(executor, lambda: recorder.done, end_timeout_s + 5.0)
        return recorder, time.monotonic() - t0, [v for _, v in progress]
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=ctx)


pytestmark = pytest.mark.ros


def test_recorder_records_every_topic_until_the_final_state(tmp_path, monkeypatch):
    n = 30
    recorder, _, progress = run_fake_plant(tmp_path, monkeypatch, n, announced=n,
                                           end_timeout_s=5.0)
    assert recorder.end_state == topics.STATE_FINISHED and recorder.missing == {}
    assert recorder.exit_code == 0
    # progress: the samples held on every per-sample topic (no /clock without sim time)
    assert progress == sorted(progress) and progress[-1] == n
    assert recorder.counts == {topics.CLOCK: n, topics.SENSORS: n, topics.COMMAND: n,
                               topics.TRUTH: n, topics.INTERNALS: n, topics.DIAGNOSTICS: 2}
    bag = tmp_path / "run"
    info = read_metadata(bag)
    assert info["message_count"] == 5 * n + 2
    assert info["custom_data"]["hyst.run_name"] == "run"
    assert info["custom_data"]["hyst.end_state"] == topics.STATE_FINISHED
    assert info["custom_data"]["hyst.recorder.output_dir"] == str(tmp_path)
    assert info["custom_data"]["hyst.missing_counts"] == "{}"
    assert info["custom_data"]["hyst.complete"] == "true"

    sensors = read_channel_vectors(bag, topics.SENSORS)
    assert sensors.names == CHANNELS
    assert sorted(sensors.t_ns.tolist()) == [k * DT_NS for k in range(n)]
    by_t = dict(zip(sensors.t_ns.tolist(), sensors.column("load_cell_force").tolist()))
    assert by_t[7 * DT_NS] == -3.5
    msgs = list(read_messages(bag, [topics.SENSORS]))
    now_ns = time.time_ns()
    for m in msgs:
        # log time: the recorder's (wall) clock; publish time: the DDS source timestamp
        assert m.publish_time_ns <= m.log_time_ns <= now_ns
        assert now_ns - m.publish_time_ns < 60 * 10**9
    assert any(m.publish_time_ns != m.log_time_ns for m in msgs)


def test_recorder_gives_up_after_end_timeout_and_reports_missing(tmp_path, monkeypatch):
    n = 10
    recorder, waited, _ = run_fake_plant(tmp_path, monkeypatch, n, announced=n + 3,
                                         end_timeout_s=0.4)
    assert recorder.exit_code == topics.EXIT_INCOMPLETE
    assert waited >= 0.35
    assert recorder.missing == {topics.SENSORS: 3, topics.TRUTH: 3, topics.CLOCK: 3}
    info = read_metadata(tmp_path / "run")
    assert info["custom_data"]["hyst.missing_counts"] == (
        '{"/bench/sensors": 3, "/bench/truth": 3, "/clock": 3}')
    assert info["custom_data"]["hyst.complete"] == "false"
    assert info["message_count"] == 5 * n + 2


def test_recorder_params_check_the_run_name():
    assert RecorderParams().output_dir == "bags"
    with pytest.raises(ParameterError, match="run_name"):
        RecorderParams(run_name="a/b")
    with pytest.raises(ParameterError, match="output_dir"):
        RecorderParams(output_dir="")
    with pytest.raises(ParameterError, match="end_timeout_s"):
        RecorderParams(end_timeout_s=-1.0)
    assert default_run_name(datetime(2025, 3, 4, 5, 6, 7)) == "hyst_2025_03_04-05_06_07"


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_main_finishes_the_bag_on_sigint_and_sigterm(tmp_path, signum):
    proc = subprocess.Popen(
        [sys.executable, "-m", "hyst_recorder.recorder_node", "--ros-args",
         "-p", f"output_dir:={tmp_path}", "-p", "run_name:=sig"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        # wait until it records (its start-up log line), then stop it
        seen = b""
        for line in proc.stdout:
            seen += line
            if b"recording" in line:
                break
        assert b"recording" in seen, seen.decode()
        proc.send_signal(signum)
        rest, _ = proc.communicate(timeout=10)
        # on a wrong exit code, show what the recorder printed after it started
        assert proc.returncode == 128 + signum, (seen + rest).decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    info = read_metadata(tmp_path / "sig")
    assert info["custom_data"]["hyst.end_state"] == "interrupted"
    assert len(info["topics_with_message_count"]) == len(topics.BENCH_TOPICS)
