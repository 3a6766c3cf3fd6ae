"""Signals to ``hyst_experiment``: every node stops, the bag is finished, nothing is orphaned.

SIGINT, SIGTERM and SIGHUP (the terminal closed) stop the run in order; a
SIGKILLed runner leaves no node behind (they get SIGTERM when it dies) and
its domain id stays reserved until the last of them is gone.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import time

import pytest
from rosbags.rosbag2 import Reader

from hyst_common.domains import DomainBusy, reserve_domain_id

pytestmark = pytest.mark.ros


def _start_and_wait_for_samples(tmp_path, run: str, env=None) -> subprocess.Popen:
    """A 16 s run of ``hyst_experiment`` (process launch) once its bag holds samples."""
    proc = subprocess.Popen(
        ["hyst_experiment", "reluctance_force_tracking", "--bags-dir", str(tmp_path),
         "--run-name", run], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=env)
    bag = tmp_path / run
    deadline = time.monotonic() + 30
    # wait until samples flow (the 16 s scenario takes longer than this)
    while time.monotonic() < deadline and proc.poll() is None:
        mcap = bag / f"{run}_0.mcap"
        if mcap.exists() and mcap.stat().st_size > 20000:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    return proc


def _node_pids(run: str) -> list[int]:
    """The bench processes of ``run`` (their params file lives in hyst_run_<run>_*)."""
    left = subprocess.run(["pgrep", "-f", f"hyst_run_{run}_"], capture_output=True, text=True)
    return [int(pid) for pid in left.stdout.split()]


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@pytest.mark.parametrize("signum", STOP_SIGNALS)
def test_stopped_run_leaves_a_finished_readable_bag(tmp_path, signum):
    run = f"signal{int(signum)}_{os.getpid()}"
    proc = _start_and_wait_for_samples(tmp_path, run)
    bag = tmp_path / run
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signum, err
    assert (bag / "metadata.yaml").exists()
    with Reader(bag) as reader:
        assert sum(1 for _ in reader.messages()) == reader.message_count > 0
    # no bench process is left behind (their params file lives in hyst_run_<run>_*)
    left = subprocess.run(["pgrep", "-f", f"hyst_run_{run}_"], capture_output=True, text=True)
    assert left.returncode == 1, left.stdout


@pytest.mark.slow
def test_runs_stopped_at_random_moments_leave_readable_bags(tmp_path):
    # a stop that landed inside the recorder's mcap write left a record of length 0
    # (run_node latches SIGINT now); 20 runs, each stopped by a random stop signal at a
    # random moment after its bag holds samples
    rng = random.Random(0)
    for i in range(20):
        run, signum = f"random{i}_{os.getpid()}", rng.choice(STOP_SIGNALS)
        proc = _start_and_wait_for_samples(tmp_path, run)
        time.sleep(rng.uniform(0.0, 1.0))
        proc.send_signal(signum)
        err = proc.communicate(timeout=60)[1]
        assert proc.returncode == 128 + signum, (i, err)
        with Reader(tmp_path / run) as reader:
            assert sum(1 for _ in reader.messages()) == reader.message_count > 0, i


def test_a_sigkilled_runner_leaves_no_node_and_holds_its_domain_until_they_are_gone(tmp_path):
    run = f"sigkill_{os.getpid()}"
    # a domain of the run's own (not the session's), to see when it is free again
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    proc = _start_and_wait_for_samples(tmp_path, run, env)
    pids = _node_pids(run)
    assert len(pids) == 3, pids
    environ = open(f"/proc/{pids[0]}/environ", "rb").read().split(b"\0")
    domain = int(next(v for v in environ if v.startswith(b"ROS_DOMAIN_ID=")).split(b"=")[1])
    proc.kill()
    t_kill = time.monotonic()
    deadline = t_kill + 10
    while _node_pids(run):
        assert time.monotonic() < deadline, f"orphaned nodes: {_node_pids(run)}"
        with pytest.raises(DomainBusy):  # a node still lives: the id is still reserved
            reserve_domain_id(domain).release()
        time.sleep(0.05)
    deadline = time.monotonic() + 5  # the last one is gone: the id is free
    while True:
        try:
            reserve_domain_id(domain).release()
            break
        except DomainBusy:
            assert time.monotonic() < deadline
            time.sleep(0.05)
    # the recorder finished the bag on its SIGTERM
    err = proc.communicate()[1]
    assert (tmp_path / run / "metadata.yaml").exists(), err
    with Reader(tmp_path / run) as reader:
        assert reader.message_count > 0


def _node_pid(run: str, executable: str) -> int:
    found = subprocess.run(["pgrep", "-f", f"{executable} .*hyst_run_{run}_"],
                           capture_output=True, text=True).stdout.split()
    assert len(found) == 1, found
    return int(found[0])


def test_a_killed_controller_ends_the_run_as_a_command_timeout(tmp_path):
    run = f"ctlkill_{os.getpid()}"
    proc = subprocess.Popen(
        ["hyst_experiment", "reluctance_force_tracking", "--bags-dir", str(tmp_path),
         "--run-name", run, "--set", "hyst_plant.bench.command_timeout_s=1.0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    mcap = tmp_path / run / f"{run}_0.mcap"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not (mcap.exists() and mcap.stat().st_size > 20000):
        time.sleep(0.05)
    os.kill(_node_pid(run, "controller_node"), signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    # documented: a command timed out (4); or incomplete (5) when commands the plant
    # received died with the controller before the recorder had them, named as such
    assert proc.returncode in (4, 5), err
    if proc.returncode == 5:
        missing = err.split("the bag is incomplete: ")[1].splitlines()[0]
        assert "/bench/command" in missing and "/bench/sensors" not in missing, err
    assert "the controller was killed by SIGKILL" in err
    assert "command_timeout" in out


def test_a_sigkilled_plant_fails_the_run_with_its_signal_named(tmp_path):
    run = f"plantkill_{os.getpid()}"
    proc = subprocess.Popen(
        ["hyst_experiment", "reluctance_force_tracking", "--bags-dir", str(tmp_path),
         "--run-name", run], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    mcap = tmp_path / run / f"{run}_0.mcap"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not (mcap.exists() and mcap.stat().st_size > 20000):
        time.sleep(0.05)
    os.kill(_node_pid(run, "plant_node"), signal.SIGKILL)
    t0 = time.monotonic()
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err  # documented: failure, not 247
    assert "the plant was killed by SIGKILL" in err
    assert time.monotonic() - t0 < 15  # the recorder is stopped at once, not after 30 s
    with Reader(tmp_path / run) as reader:
        assert reader.message_count > 0
