"""Lossless lockstep, and losses that every tool reports.

* a run whose recorder is stopped (SIGSTOP) mid-run without flow control and
  with shallow histories loses messages on purpose: the runner says
  ``incomplete`` (exit 5), ``hyst_bag_info`` prints ``Complete: no`` with the
  counts (exit 5), ``hyst_analyze`` refuses metrics unless
  ``--allow-incomplete``; with the flow control (the default) the same stop
  loses nothing;
* a recorder stopped for good is continued by the runner, and a killed one's
  bag is repaired; both runs are ``incomplete``;
* the three nodes started by hand, in any order, lose nothing and all exit;
* a wall-clock run that misses too many commands ends ``missed_commands`` (6).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from hyst_recorder.bag import read_metadata
from hyst_recorder.bag.completeness import bag_completeness
from hyst_common import topics

pytestmark = pytest.mark.ros

SCENARIO = "reluctance_force_tracking"
CONFIG = Path(__file__).resolve().parents[2] / "src/hyst_bringup/config" / f"{SCENARIO}.yaml"
#: No flow control and histories of 10: a stopped recorder must lose messages.
LOSSY = ["hyst_plant.bench.recorder_window=0", "hyst_plant.bench.qos_depth=10",
         "hyst_controller.qos_depth=10", "hyst_recorder.qos_depth=10"]


def _experiment(tmp_path: Path, sets: list[str], run: str = "run") -> subprocess.Popen:
    return subprocess.Popen(
        ["hyst_experiment", SCENARIO, "--bags-dir", str(tmp_path), "--run-name", run, "--json"]
        + [a for s in sets for a in ("--set", s)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _child(proc: subprocess.Popen, executable: str, timeout_s: float = 30) -> int:
    """The pid of ``proc``'s child process running ``lib/<pkg>/<executable>``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
        except OSError:
            children = []
        for pid in children:
            try:
                argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if any(a.decode(errors="replace").endswith(f"/{executable}") for a in argv[:2]):
                return int(pid)
        time.sleep(0.02)
    raise AssertionError(f"no {executable} child of {proc.pid}")


def _wait_for_bytes(bag: Path, size: int, proc: subprocess.Popen, timeout_s: float = 30):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        files = list(bag.glob("*.mcap"))
        if files and files[0].stat().st_size >= size:
            return
        time.sleep(0.02)
    raise AssertionError(f"no {size} bytes in {bag}: {proc.poll()}")


def _stop_recorder_for(tmp_path: Path, sets: list[str], stop_s: float) -> tuple[int, dict, str]:
    proc = _experiment(tmp_path, sets)
    recorder = _child(proc, "recorder")
    _wait_for_bytes(tmp_path / "run", 40_000, proc)
    os.kill(recorder, signal.SIGSTOP)
    time.sleep(stop_s)
    os.kill(recorder, signal.SIGCONT)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, json.loads(out) if out.strip() else {}, err


def _tool(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=120)


def test_a_loss_on_purpose_is_reported_by_every_tool(tmp_path):
    code, summary, err = _stop_recorder_for(tmp_path, LOSSY + ["hyst_plant.duration_s=3.0"],
                                            1.0)
    assert code == topics.EXIT_INCOMPLETE, err
    assert summary["state"] == "incomplete" and summary["plant_state"] == "finished"
    assert summary["exit_code"] == topics.EXIT_INCOMPLETE
    lost = summary["missing"]
    assert set(lost) >= {topics.SENSORS, topics.TRUTH, topics.CLOCK} and min(lost.values()) > 0
    assert "incomplete" in err
    bag = tmp_path / "run"
    custom = read_metadata(bag)["custom_data"]
    assert custom["hyst.complete"] == "false"
    assert json.loads(custom["hyst.missing_counts"]) == lost
    assert bag_completeness(bag).missing == lost

    info = _tool("hyst_bag_info", str(bag))
    assert info.returncode == topics.EXIT_INCOMPLETE, info.stderr
    line = next(x for x in info.stdout.splitlines() if x.startswith("Complete:"))
    assert "no" in line and f"{topics.SENSORS} {lost[topics.SENSORS]}" in line
    info_json = json.loads(_tool("hyst_bag_info", str(bag), "--json").stdout)
    assert info_json["messages_complete"] is False and info_json["missing_counts"] == lost

    refused = _tool("hyst_analyze", str(bag))
    assert refused.returncode == topics.EXIT_INCOMPLETE
    assert "incomplete" in refused.stderr and not refused.stdout.strip()
    allowed = _tool("hyst_analyze", str(bag), "--allow-incomplete", "--json")
    assert allowed.returncode == 0, allowed.stderr
    assert "warning" in allowed.stderr and "incomplete" in allowed.stderr
    assert json.loads(allowed.stdout)["incomplete"]


def test_flow_control_loses_nothing_while_the_recorder_is_stopped(tmp_path):
    code, summary, err = _stop_recorder_for(tmp_path, ["hyst_plant.duration_s=3.0"], 1.0)
    assert code == 0, err
    assert summary["state"] == "finished" and summary["missing"] == {}
    assert summary["steps"] == summary["commands"] == 6000
    assert summary["loop_wall_s"] >= 1.0  # the plant waited for the recorder
    assert _tool("hyst_bag_info", str(tmp_path / "run")).returncode == 0


def test_a_recorder_stopped_for_good_is_continued_and_the_run_is_incomplete(tmp_path):
    proc = _experiment(tmp_path, ["hyst_plant.duration_s=3.0",
                                  "hyst_plant.bench.recorder_timeout_s=1.0"])
    recorder = _child(proc, "recorder")
    _wait_for_bytes(tmp_path / "run", 40_000, proc)
    os.kill(recorder, signal.SIGSTOP)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == topics.EXIT_INCOMPLETE, err
    summary = json.loads(out)
    # the plant ended the run for the stopped recorder (recorder_timeout); whether the
    # continued recorder still gets the plant's last messages depends on how fast the
    # plant's writers went away: incomplete either way
    assert summary["state"] == "incomplete"
    assert summary["plant_state"] in (topics.STATE_RECORDER_TIMEOUT, "running")
    assert "recorder_timeout" in err
    assert "continuing it" in err and "no bag was written" not in err
    assert (tmp_path / "run" / "metadata.yaml").is_file()
    assert _tool("hyst_bag_info", str(tmp_path / "run")).returncode == topics.EXIT_INCOMPLETE


def test_a_killed_recorder_bag_is_repaired_and_the_run_is_incomplete(tmp_path):
    proc = _experiment(tmp_path, ["hyst_plant.duration_s=3.0"])
    recorder = _child(proc, "recorder")
    _wait_for_bytes(tmp_path / "run", 80_000, proc)
    os.kill(recorder, signal.SIGKILL)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == topics.EXIT_INCOMPLETE, err
    assert json.loads(out)["state"] == "incomplete"
    assert "repaired" in err
    bag = tmp_path / "run"
    assert "hyst.repaired_from" in read_metadata(bag)["custom_data"]
    info = _tool("hyst_bag_info", str(bag))
    assert info.returncode == topics.EXIT_INCOMPLETE and "Complete:          no" in info.stdout


@pytest.mark.parametrize("order", [("recorder", "controller_node", "plant_node"),
                                   ("plant_node", "controller_node", "recorder")])
def test_three_nodes_started_by_hand_lose_nothing_and_all_exit(tmp_path, order):
    # the README's start: each executable with the scenario file and use_sim_time
    extra = {"recorder": ["-p", f"output_dir:={tmp_path}", "-p", "run_name:=run"],
             "controller_node": [], "plant_node": ["-p", "duration_s:=1.0"]}
    procs = {}
    for exe in order:
        procs[exe] = subprocess.Popen(
            [exe, "--ros-args", "--params-file", str(CONFIG), "-p", "use_sim_time:=true",
             *extra[exe]], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(0.5)
    try:
        codes = {exe: p.wait(timeout=60) for exe, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    assert codes == {"recorder": 0, "controller_node": 0, "plant_node": 0}, codes
    bag = tmp_path / "run"
    assert bag_completeness(bag).complete
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in read_metadata(bag)["topics_with_message_count"]}
    assert all(counts[t] == 2000 for t in topics.PER_SAMPLE_TOPICS), counts


def test_a_wallclock_run_with_too_many_missed_commands_ends_with_its_own_state(tmp_path):
    sets = ["hyst_plant.sample_time_s=0.002", "hyst_controller.sample_time_s=0.002",
            "hyst_plant.duration_s=0.6", "hyst_plant.bench.missed_command_policy=hold",
            "hyst_controller.fault_injection.drop_probability=0.2",
            "hyst_plant.bench.max_missed_fraction=0.05"]
    proc = subprocess.run(
        ["hyst_experiment", SCENARIO, "--clock", "wallclock", "--bags-dir", str(tmp_path),
         "--run-name", "run", "--json"] + [a for s in sets for a in ("--set", s)],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == topics.EXIT_MISSED_COMMANDS, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["state"] == topics.STATE_MISSED_COMMANDS
    assert "bench.max_missed_fraction" in summary["fault"]
    assert summary["counters"]["missed_commands"] > 0.05 * 300


def test_a_window_that_does_not_fit_the_history_is_refused(tmp_path):
    proc = subprocess.run(
        ["hyst_experiment", SCENARIO, "--bags-dir", str(tmp_path), "--set",
         "hyst_plant.bench.recorder_window=1000"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == topics.EXIT_INVALID
    assert "bench.recorder_window" in proc.stderr and "Traceback" not in proc.stderr
    assert not list(tmp_path.iterdir())
