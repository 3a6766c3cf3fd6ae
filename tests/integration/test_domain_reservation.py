"""Bench tools take a preset ``ROS_DOMAIN_ID``'s reservation or refuse it when a live run holds it."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros

HELD = 126  # outside the range the bench hands out, so no other session picks it


@pytest.fixture
def held_domain():
    """Domain :data:`HELD` reserved by another process (not an ancestor of the tools)."""
    holder = subprocess.Popen(
        [sys.executable, "-c", "import time\n"
         "from hyst_common.domains import reserve_domain_id\n"
         f"r = reserve_domain_id({HELD}); print(r.domain_id, flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == str(HELD)
        yield holder.pid
    finally:
        holder.kill()
        holder.wait()


@pytest.mark.parametrize("tool", [
    ["hyst_experiment", "reluctance_stage_move", "--set", "hyst_plant.duration_s=0.01"],
    ["hyst_replay", "{bag}"],
    ["hyst_replay", "{bag}", "--controller-check"],
])
def test_a_tool_refuses_a_domain_a_live_run_holds(tmp_path, held_domain, tool):
    cmd = [a.replace("{bag}", str(tmp_path)) for a in tool] + (
        ["--bags-dir", str(tmp_path)] if tool[0] == "hyst_experiment" else [])
    proc = subprocess.run(cmd, env={**os.environ, "ROS_DOMAIN_ID": str(HELD)},
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1, proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    assert line.startswith(f"{tool[0]}: ROS_DOMAIN_ID={HELD} is held by a live bench run "
                           f"(process {held_domain}")
    assert "Traceback" not in proc.stderr
    assert not any(tmp_path.iterdir())  # nothing was started, no bag written


def test_the_runner_reserves_a_preset_domain_for_its_nodes(tmp_path):
    proc = subprocess.run(
        ["hyst_experiment", "reluctance_stage_move", "--set", "hyst_plant.duration_s=0.01",
         "--bags-dir", str(tmp_path), "--json"],
        env={**os.environ, "ROS_DOMAIN_ID": str(HELD + 1)}, capture_output=True, text=True,
        timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert f'"ros_domain_id": {HELD + 1}' in proc.stdout
