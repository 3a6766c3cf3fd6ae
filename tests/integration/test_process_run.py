"""``hyst_experiment`` in process mode: three processes, a real rosbag2 MCAP bag.

The bag is read back with two readers this project did not write (the
``rosbags`` library and the ``mcap`` reader) and compared with the batch
path, which computes the same samples the nodes published.
"""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message, Schema
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.scenarios import load_scenario
from hyst_common import topics

pytestmark = pytest.mark.ros

SCENARIO = "reluctance_stage_move"


@pytest.fixture(scope="module")
def process_run(tmp_path_factory):
    """One default-scenario run through ``hyst_experiment`` as separate processes."""
    bags = tmp_path_factory.mktemp("bags")
    proc = subprocess.run(
        ["hyst_experiment", SCENARIO, "--launch", "process", "--bags-dir", str(bags),
         "--run-name", "run", "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc, bags


@pytest.fixture(scope="module")
def run(process_run):
    """The run's summary, bag, the batch path's record of the same samples, samples."""
    proc, bags = process_run
    sim, controller, n = scenario_cores(load_scenario(SCENARIO))
    return json.loads(proc.stdout), bags / "run", run_batch(sim, controller, n), n


def test_summary(run):
    summary, _, direct, n = run
    assert summary["state"] == "finished" and summary["exit_code"] == 0
    assert summary["steps"] == summary["commands"] == n
    assert summary["launch_mode"] == "process" and summary["clock_mode"] == "lockstep"
    true_error = direct.internals[:, direct.internal_channels.index("ref_position")] \
        - direct.truth[:, direct.truth_channels.index("true_position")]
    assert summary["max_abs_error"] == pytest.approx(np.abs(true_error).max(), rel=1e-12)


def test_controller_stops_quietly_when_the_plant_ends_the_run(process_run):
    log = process_run[0].stderr
    assert "the plant ended the run (finished)" in log
    assert "no sensor sample" not in log  # the watchdog did not mistake the end for a fault


def test_every_subscriber_acknowledged_before_the_plant_ended(process_run):
    # the bench's Fast DDS profile (20 ms heartbeat): with Fast DDS's 3 s heartbeat the
    # plant's 2 s final wait ended with acknowledgements outstanding in every run
    log = process_run[0].stderr
    assert "every subscriber acknowledged in" in log
    assert "not every subscriber acknowledged" not in log


def test_rosbags_reads_every_topic_with_published_values(run):
    _, bag, direct, n = run
    store = get_typestore(Stores.ROS2_JAZZY)
    expected = {topics.SENSORS: (direct.sensors, direct.sensor_channels),
                topics.TRUTH: (direct.truth, direct.truth_channels),
                topics.COMMAND: (direct.commands, direct.command_channels),
                topics.INTERNALS: (direct.internals, direct.internal_channels)}
    got: dict[str, list] = {t: [] for t in topics.BENCH_TOPICS}
    with Reader(bag) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == topics.BENCH_TOPICS
        counts = {c.topic: c.msgcount for c in reader.connections}
        for conn, _, raw in reader.messages():
            got[conn.topic].append(store.deserialize_cdr(raw, conn.msgtype))
    for t in (topics.SENSORS, topics.TRUTH, topics.COMMAND, topics.INTERNALS, topics.CLOCK):
        assert counts[t] == len(got[t]) == n, t
    for t, (values, names) in expected.items():
        assert all(tuple(m.name) == names for m in got[t]), t
        decoded = np.array([m.position for m in got[t]])
        np.testing.assert_array_equal(decoded, values, err_msg=t)
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in got[t]]
        np.testing.assert_array_equal(stamps, direct.t_ns, err_msg=t)
    clock = [m.clock.sec * 10**9 + m.clock.nanosec for m in got[topics.CLOCK]]
    np.testing.assert_array_equal(clock, direct.t_ns)
    # the plant's last status ends the run (statuses of the controller, which answers it
    # with plant_ended, may still arrive while the recorder finishes)
    statuses = [m.status[0] for m in got[topics.DIAGNOSTICS]]
    final = [st for st in statuses if st.name == topics.PLANT_STATUS][-1]
    assert {kv.key: kv.value for kv in final.values}["state"] == "finished"
    after = statuses[statuses.index(final) + 1:]
    assert all(st.name == "hyst_controller" for st in after)


def test_mcap_stream_reader_sees_ros2_profile_and_schemas(run):
    _, bag, direct, n = run
    (mcap_file,) = bag.glob("*.mcap")
    schemas, channels, counts, decoded = {}, {}, {}, []
    decoder_for = DecoderFactory().decoder_for
    with open(mcap_file, "rb") as f:
        for record in StreamReader(f, skip_magic=False).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                ch = channels[record.channel_id]
                counts[ch.topic] = counts.get(ch.topic, 0) + 1
                if ch.topic == topics.SENSORS:
                    schema = schemas[ch.schema_id]
                    decode = decoder_for(ch.message_encoding, schema)
                    decoded.append(list(decode(record.data).position))
    assert {c.topic for c in channels.values()} == set(topics.BENCH_TOPICS)
    for ch in channels.values():
        schema = schemas[ch.schema_id]
        assert ch.message_encoding == "cdr" and schema.encoding == "ros2msg"
        assert schema.name == topics.BENCH_TOPICS[ch.topic]
        assert "offered_qos_profiles" in ch.metadata
    joint_state = next(s for s in schemas.values() if s.name == topics.JOINT_STATE)
    assert b"MSG: std_msgs/Header" in joint_state.data
    assert b"MSG: builtin_interfaces/Time" in joint_state.data
    assert counts[topics.SENSORS] == n
    np.testing.assert_array_equal(np.array(decoded), direct.sensors)


def test_the_wait_set_ping_pong_baseline_runs_in_two_processes():
    from hyst_benchmarks.pingpong import WAIT_SET, measure

    r = measure(2, WAIT_SET, True, n=200)
    assert r.error == "" and r.round_trips_per_s > 0
