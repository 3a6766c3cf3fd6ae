"""The compiled kernels' cache lives in the workspace, for the tests, env.sh and children."""

import os
import subprocess
import sys
from pathlib import Path

import numba

from hyst_common.jit import CACHE_SUBDIR, numba_cache_environment

ROOT = Path(__file__).resolve().parents[1]


def test_the_session_and_numba_use_the_workspace_cache():
    assert Path(os.environ["NUMBA_CACHE_DIR"]) == ROOT / CACHE_SUBDIR
    assert Path(numba.config.CACHE_DIR) == ROOT / CACHE_SUBDIR


def test_a_preset_cache_dir_is_kept():
    env = {"NUMBA_CACHE_DIR": "/elsewhere"}
    assert numba_cache_environment(env) == "/elsewhere"
    assert numba_cache_environment({}) == str(ROOT / CACHE_SUBDIR)


def test_a_child_process_inherits_it():
    out = subprocess.run([sys.executable, "-c", "import os; print(os.environ['NUMBA_CACHE_DIR'])"],
                         capture_output=True, text=True, check=True).stdout.strip()
    assert out == str(ROOT / CACHE_SUBDIR)


def test_env_sh_exports_it_unless_set():
    script = ROOT / "ros2_ws" / "env.sh"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    got = subprocess.run(["bash", "-c", f"source {script} && echo $NUMBA_CACHE_DIR"], env=env,
                         capture_output=True, text=True, check=True).stdout.strip()
    assert got == str(ROOT / CACHE_SUBDIR)
    env["NUMBA_CACHE_DIR"] = "/tmp/mine"
    got = subprocess.run(["bash", "-c", f"source {script} && echo $NUMBA_CACHE_DIR"], env=env,
                         capture_output=True, text=True, check=True).stdout.strip()
    assert got == "/tmp/mine"


def test_git_ignores_the_cache():
    probe = ROOT / CACHE_SUBDIR / "probe.nbi"
    result = subprocess.run(["git", "-C", str(ROOT), "check-ignore", "-q", str(probe)])
    assert result.returncode == 0
