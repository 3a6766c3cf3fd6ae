"""The compiled kernels' cache: in the workspace, for the tests, env.sh and children, one
folder per source of the kernels (an edit to a callee's file reaches its cached callers)."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numba

from hyst_common import jit
from hyst_common.jit import (CACHE_SUBDIR, KERNEL_PACKAGES, kernel_source_digest,
                             numba_cache_environment, prune_kernel_caches)

ROOT = Path(__file__).resolve().parents[1]
FOLDER = f"kernels-{kernel_source_digest()}"


def test_the_session_and_numba_use_the_digest_folder_of_the_workspace_cache():
    assert Path(os.environ["NUMBA_CACHE_DIR"]) == ROOT / CACHE_SUBDIR / FOLDER
    assert Path(numba.config.CACHE_DIR) == ROOT / CACHE_SUBDIR / FOLDER


def test_a_preset_cache_dir_is_the_base_and_setting_it_twice_changes_nothing():
    env = {"NUMBA_CACHE_DIR": "/elsewhere"}
    assert numba_cache_environment(env) == f"/elsewhere/{FOLDER}"
    assert numba_cache_environment(env) == f"/elsewhere/{FOLDER}"
    assert numba_cache_environment({}) == str(ROOT / CACHE_SUBDIR / FOLDER)
    inherited = {"NUMBA_CACHE_DIR": "/elsewhere/kernels-0123456789abcdef"}  # an older source's
    assert numba_cache_environment(inherited) == f"/elsewhere/{FOLDER}"


def test_a_child_process_inherits_it():
    out = subprocess.run([sys.executable, "-c", "import os; print(os.environ['NUMBA_CACHE_DIR'])"],
                         capture_output=True, text=True, check=True).stdout.strip()
    assert out == str(ROOT / CACHE_SUBDIR / FOLDER)


def test_env_sh_exports_the_base_unless_set():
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
    probe = ROOT / CACHE_SUBDIR / FOLDER / "probe.nbi"
    result = subprocess.run(["git", "-C", str(ROOT), "check-ignore", "-q", str(probe)])
    assert result.returncode == 0


def test_every_module_that_defines_kernels_is_in_the_digest():
    uses_kernel = re.compile(r"^from hyst_common\.jit import .*\bkernel\b", re.MULTILINE)
    users = {path.relative_to(ROOT / "src").parts[0] for path in (ROOT / "src").rglob("*.py")
             if uses_kernel.search(path.read_text())}
    assert users and users <= set(KERNEL_PACKAGES)
    digested = {name for name, _ in jit.kernel_source_files()}
    assert "hyst_plant_node/core/hysteresis/preisach.py" in digested
    assert "hyst_common/rk4.py" in digested


def test_prune_removes_only_the_other_digest_folders(tmp_path):
    env = {"NUMBA_CACHE_DIR": str(tmp_path)}
    current = Path(numba_cache_environment(env))
    for name in (current.name, "kernels-0123456789abcdef", "kernels-fedcba9876543210", "mine"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "x.nbi").write_text("")
    removed = prune_kernel_caches(env)
    assert [p.name for p in removed] == ["kernels-0123456789abcdef", "kernels-fedcba9876543210"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([current.name, "mine"])


CALLEE = '''from hyst_common.jit import kernel


@kernel
def gain(x):
    return x + {offset}


@kernel(inline=True)
def gain_inlined(x):
    return x + {offset}
'''

CALLER = '''from hyst_common.jit import kernel
from hyst_common.probe_callee import gain, gain_inlined


@kernel
def doubled(x):
    return 2.0 * gain(x)


@kernel
def doubled_inlined(x):
    return 2.0 * gain_inlined(x)
'''

RUN = ("from hyst_common.probe_caller import doubled, doubled_inlined; "
       "print(doubled(1.0), doubled_inlined(1.0), "
       "sum(doubled.stats.cache_hits.values()) + sum(doubled_inlined.stats.cache_hits.values()))")


def test_editing_a_callee_file_changes_its_cached_callers_result_in_a_new_process(tmp_path):
    # A copy of hyst_common with a caller module and a callee module, first on the path of
    # the child processes; each run is a new process loading the cache of the one before.
    package = tmp_path / "path" / "hyst_common"
    shutil.copytree(ROOT / "src" / "hyst_common" / "hyst_common", package,
                    ignore=shutil.ignore_patterns("__pycache__"))
    (package / "probe_caller.py").write_text(CALLER)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(tmp_path / "path"), os.environ.get("PYTHONPATH", "")]))

    def run(offset: str) -> list[float]:
        (package / "probe_callee.py").write_text(CALLEE.format(offset=offset))
        out = subprocess.run([sys.executable, "-c", RUN], env=env, capture_output=True,
                             text=True, check=True).stdout.split()
        return [float(v) for v in out]

    assert run("1.0") == [4.0, 4.0, 0]      # compiled and cached
    assert run("1.0") == [4.0, 4.0, 2]      # loaded from the cache
    assert run("20.0") == [42.0, 42.0, 0]   # the edited callee, in both callers
    assert run("20.0") == [42.0, 42.0, 2]
    assert len(list((tmp_path / "cache").iterdir())) == 2  # one folder per source


def test_a_cache_dir_that_cannot_be_written_warns_and_uses_the_user_cache(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(blocker / "cache"), XDG_CACHE_HOME=str(tmp_path))
    probe = ("import numba; from hyst_common.jit import kernel; print(numba.config.CACHE_DIR)")
    result = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == str(tmp_path / "hyst_bench" / "numba" / FOLDER)
    assert result.stderr.strip().splitlines() == [
        f"warning: the kernel cache folder {blocker / 'cache' / FOLDER} cannot be written; "
        f"using {tmp_path / 'hyst_bench' / 'numba' / FOLDER}"]
