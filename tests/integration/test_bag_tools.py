"""The bag tools on a real (short) run: hyst_analyze, hyst_bag_info, hyst_replay."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
import types

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from hyst_experiments.analysis import registry
from hyst_recorder.bag import iter_raw_messages, read_channel_vectors
from hyst_experiments.tools import analyze
from hyst_recorder.tools import bag_info, replay
from hyst_recorder.tools.controller_check import check_controller
from hyst_recorder.tools.replay import ReplayOptions, clock_stamp_ns, timed
from hyst_common import topics

pytestmark = pytest.mark.ros

SHORT = ["--set", "hyst_plant.duration_s=0.1"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory, run_experiment):
    """Two short lockstep runs (process mode) that differ in the controller's kp."""
    bags = tmp_path_factory.mktemp("bags")
    a = run_experiment(bags, "reluctance_stage_move", "a", *SHORT, timeout=120)
    b = run_experiment(bags, "reluctance_stage_move", "b", *SHORT,
                       "--set", "hyst_controller.pid.kp=400000.0", timeout=120)
    return bags, a, b


def _tool(*args):
    return subprocess.run(list(args), capture_output=True, text=True, timeout=120)


def test_analyze_table_json_and_unregistered_type(runs, tmp_path):
    bags, a, _ = runs
    proc = _tool("hyst_analyze", str(a), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["run"]["steps"] == 200 and out["run"]["state"] == "finished"
    truth = read_channel_vectors(a, topics.TRUTH)
    ref = read_channel_vectors(a, topics.INTERNALS).column("ref_position")
    assert out["run"]["max_abs_error"] == np.abs(ref - truth.column("true_position")).max()
    # a type nobody registered: said clearly, the generic part still there
    odd = tmp_path / "odd"
    shutil.copytree(a, odd)
    params = yaml.safe_load((odd / "params.yaml").read_text())
    params["hyst_experiment"]["ros__parameters"]["analysis"] = "no_such_type"
    (odd / "params.yaml").write_text(yaml.safe_dump(params))
    proc = _tool("hyst_analyze", str(odd))
    assert proc.returncode == 0, proc.stderr
    assert "no analysis for type 'no_such_type'" in proc.stdout
    assert "run.max_abs_error" in proc.stdout
    # folder of bags: one column per bag
    proc = _tool("hyst_analyze", str(bags), "--json")
    assert [r["bag"] for r in json.loads(proc.stdout)] == [str(a), str(bags / "b")]


def test_analyze_dispatches_to_the_registered_module(runs, tmp_path, monkeypatch):
    _, a, _ = runs
    calls = []
    fake = types.ModuleType("fake_analysis")
    fake.metrics = lambda bag: calls.append(bag) or {"overshoot_m": 1.5e-6}

    def plots(bag, out_dir):
        path = out_dir / "fake.png"
        path.write_bytes(b"png")
        return [path]

    fake.plots = plots
    monkeypatch.setitem(sys.modules, "fake_analysis", fake)
    monkeypatch.setitem(registry.ANALYSES, "fake_type", "fake_analysis")
    bag = tmp_path / "fake"
    shutil.copytree(a, bag)
    params = yaml.safe_load((bag / "params.yaml").read_text())
    params["hyst_experiment"]["ros__parameters"]["analysis"] = "fake_type"
    (bag / "params.yaml").write_text(yaml.safe_dump(params))
    out = analyze.analyze_bag(bag)
    assert out["analysis"] == {"overshoot_m": 1.5e-6} and calls == [bag]
    assert analyze.experiment_plots(bag, tmp_path / "p") == [tmp_path / "p" / "fake.png"]


def test_plots_compare_and_export(runs, tmp_path, capsys):
    _, a, b = runs
    assert analyze.main(["--compare", str(a), str(b), "--plots", str(tmp_path / "p"),
                         "--internals", "ref_position", "position_error"]) == 0
    for name in ("reference_output", "tracking_error", "hysteresis_loop", "internals"):
        assert (tmp_path / "p" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    stdout = capsys.readouterr().out
    rows = {line.split()[0]: line.split()[1:] for line in stdout.splitlines() if line}
    ma, mb = (float(x) for x in rows["run.max_abs_error"])
    assert ma != mb  # the kp change shows in the side-by-side metrics

    proc = _tool("hyst_analyze", str(a), "--export", "csv", "--topics", topics.SENSORS,
                 "--fields", "encoder_position", "accelerometer", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    csv = tmp_path / "a_bench_sensors.csv"
    assert csv.read_text().splitlines()[0] == "t_s,encoder_position,accelerometer"
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    sensors = read_channel_vectors(a, topics.SENSORS)
    np.testing.assert_array_equal(table[:, 1], sensors.column("encoder_position"))
    assert table[0, 0] == 0.0 and table[1, 0] == pytest.approx(5e-4, abs=1e-15)
    assert analyze.main([str(a), "--export", "npz", "--topics", topics.TRUTH, topics.COMMAND,
                         "--out", str(tmp_path)]) == 0
    with np.load(tmp_path / "a.npz") as z:
        np.testing.assert_array_equal(z["/bench/command:amp1_voltage"],
                                      read_channel_vectors(a, topics.COMMAND).column(
                                          "amp1_voltage"))
        assert z["/bench/truth:t_s"][0] == 0.0 and len(z["/bench/truth:true_position"]) == 200


def test_bag_info_of_a_run(runs):
    _, a, _ = runs
    proc = _tool("hyst_bag_info", str(a), "--json")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    info = json.loads(proc.stdout)
    assert info["complete"] and info["problems"] == []
    counts = {t["name"]: t["count"] for t in info["topics"]}
    with Reader(a) as r:
        assert counts == {c.topic: c.msgcount for c in r.connections}
        assert r.duration == info["duration_ns"] + 1  # rosbags counts the end inclusively
    sensors = next(t for t in info["topics"] if t["name"] == topics.SENSORS)
    assert sensors["rate_hz"] == pytest.approx(2000.0, rel=0.01)
    assert sensors["qos"][0]["reliability"] == "reliable"


def test_controller_check_matches_and_detects_a_changed_gain(runs):
    _, a, _ = runs
    ok = check_controller(a, compare_internals=True)
    assert ok.match and ok.samples == ok.compared == 200
    bad = check_controller(a, {"pid.kp": "4.6e5"}, compare_internals=True)
    assert not bad.match
    m = bad.mismatch
    assert m.topic == topics.COMMAND and m.channel in ("amp1_voltage", "amp2_voltage")
    assert m.recorded != m.produced and 0.0 <= m.t_s < 0.1
    proc = _tool("hyst_replay", str(a), "--controller-check", "--set", "pid.kp=4.6e5")
    assert proc.returncode == 1 and "MISMATCH on /bench/command at sample" in proc.stdout


def test_schedule_of_the_timings(runs):
    _, a, _ = runs
    msgs = list(iter_raw_messages(a))
    log = [d for d, _ in timed(msgs, "log", 2.0)]
    assert log[0] == 0.0
    assert log == [max(0.0, (m.log_time_ns - msgs[0].log_time_ns) / 2e9) for m in msgs]
    clock = list(timed(msgs, "clock", 1.0))
    ticks = [clock_stamp_ns(m.data) for m in msgs if m.topic == topics.CLOCK]
    assert ticks[:3] == [0, 500_000, 1_000_000]
    last = 0.0
    for due, m in clock:  # every message leaves with the latest recorded tick before it
        if m.topic == topics.CLOCK:
            last = clock_stamp_ns(m.data) / 1e9
        assert due == last
    assert all(d == 0.0 for d, _ in timed(msgs, "asap", 1.0))
    with pytest.raises(ValueError, match="timing"):
        ReplayOptions(timing="bogus")


def test_replay_publishes_selected_remapped_topics(runs):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from hyst_common.ros_edge import qos_profile
    from hyst_common.topics import QosSpec

    _, a, _ = runs
    got: dict[str, list[bytes]] = {"/replayed/sensors": [], topics.COMMAND: [],
                                   topics.TRUTH: []}
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("replay_listener", context=context)
        for name in got:
            node.create_subscription(JointState, name, got[name].append,
                                     qos_profile(QosSpec()), raw=True)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        stop = threading.Event()
        spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.05)
                                                   for _ in iter(stop.is_set, True)])
        spinner.start()
        try:
            proc = _tool("hyst_replay", str(a), "--topics", topics.SENSORS, topics.COMMAND,
                         "--remap", f"{topics.SENSORS}:=/replayed/sensors", "--rate", "4",
                         "--loop", "2", "--wait-for-subscribers", "1", "--json")
            deadline = time.monotonic() + 10
            while (len(got["/replayed/sensors"]) < 400 or len(got[topics.COMMAND]) < 400) \
                    and time.monotonic() < deadline:
                time.sleep(0.05)
        finally:
            stop.set()
            spinner.join()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["published"] == {"/replayed/sensors": 400, topics.COMMAND: 400}
    assert report["passes"] == 2
    recorded = [m.data for m in iter_raw_messages(a, [topics.SENSORS])]
    assert got["/replayed/sensors"] == recorded * 2  # the recorded bytes, in order
    assert len(got[topics.COMMAND]) == 400 and got[topics.TRUTH] == []


def test_rosbags_and_the_fast_reader_agree_on_every_topic(runs):
    _, a, _ = runs
    store = get_typestore(Stores.ROS2_JAZZY)
    decoded: dict[str, list] = {}
    with Reader(a) as r:
        for conn, _, raw in r.messages():
            decoded.setdefault(conn.topic, []).append(store.deserialize_cdr(raw, conn.msgtype))
    assert set(decoded) == set(topics.BENCH_TOPICS)
    for topic in (topics.SENSORS, topics.COMMAND, topics.TRUTH, topics.INTERNALS):
        vec = read_channel_vectors(a, topic)
        np.testing.assert_array_equal(np.array([m.position for m in decoded[topic]]), vec.values)
        assert vec.names == tuple(decoded[topic][0].name)


# -- hostile bags -------------------------------------------------------------------
MAGIC = b"\x89MCAP0\r\n"


def _set_metadata(bag, key, value):
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"][key] = value
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))


def _flip(bag):
    path = bag / "a_0.mcap"
    data = bytearray(path.read_bytes())
    for i in range(200, len(data) - 200, 997):  # inside the chunks
        data[i] ^= 0x5A
    path.write_bytes(bytes(data))


#: name -> (mutation of a copy of run a, words of the one line on stderr)
HOSTILE = {
    "under 8 bytes": (lambda b: (b / "a_0.mcap").write_bytes(MAGIC[:5]), "no magic"),
    "empty": (lambda b: (b / "a_0.mcap").write_bytes(b""), "no magic"),
    "random bytes": (lambda b: (b / "a_0.mcap").write_bytes(
        np.random.default_rng(1).bytes(5000)), "no magic"),
    "random body with the magic": (lambda b: (b / "a_0.mcap").write_bytes(
        MAGIC + np.random.default_rng(2).bytes(5000)), "not a header"),
    "flipped bytes": (_flip, "record at byte"),
    "metadata.yaml not YAML": (lambda b: (b / "metadata.yaml").write_text(
        "rosbag2_bagfile_information: [1, 2\n"), "not valid YAML"),
    "metadata.yaml not UTF-8": (lambda b: (b / "metadata.yaml").write_bytes(b"\xff\xfe"),
                                "not UTF-8"),
    "metadata.yaml a list": (lambda b: (b / "metadata.yaml").write_text("- 1\n"),
                             "not rosbag2 metadata"),
    "relative_file_paths of the wrong type": (
        lambda b: _set_metadata(b, "relative_file_paths", {"a": 1}), "not a list"),
    "relative_file_paths leaving the bag": (
        lambda b: _set_metadata(b, "relative_file_paths", ["../../victim.mcap"]),
        "outside the bag folder"),
    "params.yaml of the wrong type": (lambda b: (b / "params.yaml").write_text(
        "hyst_experiment: {ros__parameters: {analysis: [1]}}\n"), None),
    "the .mcap a symbolic link out": (lambda b: ((b / "a_0.mcap").unlink(), (
        b / "a_0.mcap").symlink_to(b.parent.parent / "victim.mcap")), "outside the bag"),
    "an empty folder": (lambda b: [p.unlink() for p in b.iterdir()],
                        ("no .mcap file", "holds no bag folders")),
}


@pytest.fixture
def hostile(runs, tmp_path):
    """A copy of run a in ``tmp_path/case/a`` (a victim .mcap two levels up) to mutate."""
    _, a, _ = runs
    bag = tmp_path / "case" / "a"
    shutil.copytree(a, bag)
    shutil.copy(a / "a_0.mcap", tmp_path / "victim.mcap")
    return bag


def _snapshot(folder, bag):
    return {p: (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(folder.rglob("*"))
            if bag not in p.parents and p != bag}


@pytest.mark.parametrize("case", list(HOSTILE))
def test_bag_tools_on_hostile_bags_one_line_and_exit_2(hostile, tmp_path, capsys, case):
    mutation, words = HOSTILE[case]
    mutation(hostile)
    before = _snapshot(tmp_path, hostile)
    for prog, main, extra in (("hyst_bag_info", bag_info.main, []),
                              ("hyst_analyze", analyze.main, []),
                              ("hyst_replay", replay.main, ["--timing", "asap"])):
        if words is None and prog != "hyst_analyze":
            continue  # params.yaml is the analysis's
        code = main([str(hostile), *extra])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and err[0].startswith(f"{prog}: "), (prog, err)
        assert any(w in err[0] for w in ((words,) if isinstance(words, str) else
                                         words or ("params.yaml",))), err
    assert _snapshot(tmp_path, hostile) == before, "nothing written outside the bag"


def test_a_fifo_in_place_of_the_mcap_is_refused_not_waited_on(hostile):
    (hostile / "a_0.mcap").unlink()
    os.mkfifo(hostile / "a_0.mcap")
    for tool in (["hyst_bag_info"], ["hyst_analyze"], ["hyst_replay", "--timing", "asap"],
                 ["hyst_bag_info", "--repair"]):
        proc = subprocess.run([*tool, str(hostile)], capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
        assert proc.stderr.strip().endswith("a_0.mcap is a FIFO, not a regular file")


def test_repair_never_writes_outside_the_bag(hostile, tmp_path):
    victim = tmp_path / "victim.mcap"
    cut = victim.read_bytes()[:len(victim.read_bytes()) // 2]
    victim.write_bytes(cut)  # a victim that looks cut short: a repair would rewrite it
    _set_metadata(hostile, "relative_file_paths", ["../../victim.mcap"])
    before = _snapshot(tmp_path, hostile)
    assert bag_info.main([str(hostile), "--repair"]) == 2
    assert _snapshot(tmp_path, hostile) == before and victim.read_bytes() == cut


def test_repair_of_an_mcap_path_is_refused_and_touches_nothing(hostile, capsys):
    mcap = hostile / "a_0.mcap"
    (hostile / "metadata.yaml").unlink()  # so the bag would need a repair
    data = mcap.read_bytes()
    assert bag_info.main([str(mcap), "--repair"]) == 2
    assert "takes a bag folder" in capsys.readouterr().err
    assert mcap.read_bytes() == data and sorted(p.name for p in hostile.iterdir()) == [
        "a_0.mcap", "params.yaml"]


def test_repair_keeps_every_original_and_swaps_in_only_complete_files(hostile, tmp_path):
    mcap, meta = hostile / "a_0.mcap", hostile / "metadata.yaml"
    full, metadata = mcap.read_bytes(), meta.read_bytes()
    mcap.write_bytes(full[:len(full) * 2 // 3])  # cut short, metadata.yaml of the whole run
    cut = mcap.read_bytes()
    before = _snapshot(tmp_path, hostile)
    assert bag_info.main([str(hostile), "--repair"]) in (0, 1)
    assert (hostile / "a_0.mcap.orig").read_bytes() == cut
    assert (hostile / "metadata.yaml.orig").read_bytes() == metadata
    assert not (hostile / ".repair").exists()
    assert _snapshot(tmp_path, hostile) == before
    with Reader(hostile) as r:  # the new pair is complete and consistent
        assert r.message_count == yaml.safe_load(meta.read_text())[
            "rosbag2_bagfile_information"]["message_count"]
    # a second repair refuses to overwrite the originals; a failing one changes nothing
    (hostile / "a_0.mcap.orig").rename(hostile / "kept")
    with pytest.raises(FileExistsError, match="metadata.yaml.orig"):
        from hyst_recorder.bag.repair import repair_bag
        repair_bag(hostile, force=True)
    (hostile / "metadata.yaml.orig").unlink()
    _flip(hostile)
    state = {p.name: p.read_bytes() for p in hostile.iterdir() if p.is_file()}
    assert bag_info.main([str(hostile), "--repair"]) == 2
    assert {p.name: p.read_bytes() for p in hostile.iterdir() if p.is_file()} == state
    assert not (hostile / ".repair").exists()
