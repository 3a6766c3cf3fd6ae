"""Two bench runs at the same time on one machine do not cross-talk.

Each ``hyst_experiment`` reserves a ROS domain of its own when
``ROS_DOMAIN_ID`` is unset. The control case forces both runs onto one
domain (the test session's, which both join as its descendants) and shows
that the check below does see cross-talk there, and that each run's
publisher check names the other as foreign.
"""

from __future__ import annotations

import json
import os
import subprocess

import pytest

pytestmark = pytest.mark.ros

#: Short runs (yet long enough that two started together overlap: a composed run steps
#: at several thousand samples per second); a run that cross-talk stalls is stopped by
#: the runner after 15 s.
DURATION_S = 3.0
SAMPLES = 6000  # at the scenario's 0.5 ms
SETS = ["--set", f"hyst_plant.duration_s={DURATION_S}", "--set", "hyst_experiment.timeout_s=15"]


def _two_runs(tmp_path, env):
    procs = [subprocess.Popen(
        ["hyst_experiment", "reluctance_stage_move", "--launch", "composed", "--executor",
         "events", "--bags-dir", str(tmp_path), "--run-name", f"run{i}", "--json", *SETS],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in (0, 1)]
    return [(p.wait(timeout=120), *p.communicate()) for p in procs]


def _clean(out: str) -> bool:
    try:
        s = json.loads(out)
    except json.JSONDecodeError:  # no summary: the run failed
        return False
    return (s["exit_code"] == 0 and s["steps"] == s["commands"] == SAMPLES
            and s["counters"]["stale_commands"] == 0)


def test_parallel_runs_reserve_different_domains_and_stay_apart(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    results = _two_runs(tmp_path, env)
    for code, out, err in results:
        assert code == 0, err
        assert _clean(out), out
    assert len({json.loads(out)["ros_domain_id"] for _, out, _ in results}) == 2


def test_control_runs_forced_onto_one_domain_see_each_other_as_foreign_publishers(tmp_path):
    env = dict(os.environ)  # the session's one reserved domain for both runs
    results = _two_runs(tmp_path, env)
    assert not all(code == 0 and _clean(out) for code, out, _ in results), \
        "two graphs on one domain should have seen each other"
    # composed runs too: each sees the other's plant and controller (another participant
    # under the same node names) and ends as foreign_publisher, exit code 7
    for code, out, err in results:
        assert code == 7, err
        assert "foreign publisher(s) on the run's topics" in err
