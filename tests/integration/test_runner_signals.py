"""SIGINT and SIGTERM to ``hyst_experiment``: every node stops, the bag is finished."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest
from rosbags.rosbag2 import Reader

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_stopped_run_leaves_a_finished_readable_bag(tmp_path, signum):
    run = f"signal{int(signum)}_{os.getpid()}"
    proc = subprocess.Popen(
        ["hyst_experiment", "reluctance_force_tracking", "--bags-dir", str(tmp_path),
         "--run-name", run], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    bag = tmp_path / run
    deadline = time.monotonic() + 30
    # wait until samples flow (the 16 s scenario takes longer than this)
    while time.monotonic() < deadline and proc.poll() is None:
        mcap = bag / f"{run}_0.mcap"
        if mcap.exists() and mcap.stat().st_size > 20000:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signum, err
    assert (bag / "metadata.yaml").exists()
    with Reader(bag) as reader:
        assert sum(1 for _ in reader.messages()) == reader.message_count > 0
    # no bench process is left behind (their params file lives in hyst_run_<run>_*)
    left = subprocess.run(["pgrep", "-f", f"hyst_run_{run}_"], capture_output=True, text=True)
    assert left.returncode == 1, left.stdout
