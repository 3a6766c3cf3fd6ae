"""Command-line conventions of every bench executable: ``--help``, a closed stdout.

The executables are read from the packages' ``setup.py`` entry points, so a
new console script is covered without editing this file.
"""

from __future__ import annotations

import ast
import io
import shutil
import subprocess
import sys
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from hyst_common.console import BROKEN_PIPE_EXIT, console_main

ROOT = Path(__file__).resolve().parents[1]
#: Wall time within which ``--help`` must have returned [s] (generous: a loaded
#: 2-core machine; a node that starts instead of printing its usage waits far longer).
HELP_TIMEOUT_S = 30.0


def _parse(path: Path) -> ast.Module:
    with warnings.catch_warnings():  # a module's own escape sequences are not this test's
        warnings.simplefilter("ignore", SyntaxWarning)
        warnings.simplefilter("ignore", DeprecationWarning)
        return ast.parse(path.read_text())


def entry_points() -> dict[str, tuple[Path, str]]:
    """``{script: (package folder, module)}`` of every console script in ``src/*/setup.py``."""
    scripts = {}
    for setup in sorted(ROOT.glob("src/*/setup.py")):
        tree = _parse(setup)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and " = " in node.value and ":" in node.value:
                name, _, target = node.value.partition(" = ")
                module, _, func = target.partition(":")
                assert func == "main", node.value
                scripts[name.strip()] = (setup.parent, module.strip())
    return scripts


SCRIPTS = entry_points()


def test_the_entry_points_are_all_found():
    # the three nodes and the bring-up tools; guards the parser above, not a count to keep
    assert {"plant_node", "controller_node", "recorder", "hyst_experiment",
            "hyst_identify", "hyst_bag_info"} <= set(SCRIPTS)
    assert len(SCRIPTS) > 20


@pytest.fixture(scope="module")
def help_runs(tmp_path_factory):
    """``<script> --help`` of every script, three at a time, each in an empty folder."""
    def run(name: str):
        cwd = tmp_path_factory.mktemp(f"help_{name}")
        exe = shutil.which(name)
        assert exe, f"{name} is not on PATH (source ros2_ws/env.sh; rebuild after setup.py)"
        t0 = time.monotonic()
        try:
            proc = subprocess.run([exe, "--help"], cwd=cwd, capture_output=True, text=True,
                                  timeout=HELP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            return name, None, HELP_TIMEOUT_S, []
        return name, proc, time.monotonic() - t0, sorted(p.name for p in cwd.iterdir())

    with ThreadPoolExecutor(max_workers=3) as pool:
        return {name: rest for name, *rest in pool.map(run, SCRIPTS)}


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_help_prints_usage_exits_0_and_writes_nothing(help_runs, script):
    proc, wall_s, written = help_runs[script]
    assert proc is not None, f"{script} --help still running after {HELP_TIMEOUT_S} s"
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "usage:" in proc.stdout.lower(), proc.stdout[:500]
    assert written == [], f"{script} --help wrote {written}"


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_every_console_script_has_the_console_edge(script):
    pkg, module = SCRIPTS[script]
    path = pkg / Path(*module.split("."))
    path = path.with_suffix(".py") if path.with_suffix(".py").exists() else path / "__init__.py"
    main = next(n for n in _parse(path).body
                if isinstance(n, ast.FunctionDef) and n.name == "main")
    assert "console_main" in [getattr(d, "id", None) for d in main.decorator_list], path


@pytest.mark.parametrize("node", ["plant_node", "controller_node", "recorder"])
def test_node_help_names_its_topics_and_parameters(help_runs, node):
    out = help_runs[node][0].stdout
    assert "--ros-args" in out and "docs/PARAMETERS.md" in out and "/diagnostics" in out


def test_node_rejects_an_unknown_argument_before_starting(tmp_path):
    proc = subprocess.run(["plant_node", "--no-such-option"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=HELP_TIMEOUT_S)
    assert proc.returncode == 2 and "unrecognized arguments: --no-such-option" in proc.stderr
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- closed stdout

def _with_closed_stdout(cmd: list[str]) -> subprocess.CompletedProcess:
    """Run ``cmd`` with a stdout pipe whose reader is gone before the tool writes."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the only read end: every write of the tool fails with EPIPE
    err = proc.stderr.read().decode()
    proc.stderr.close()
    return subprocess.CompletedProcess(cmd, proc.wait(timeout=120), "", err)


@pytest.fixture(scope="module")
def lockstep_bag(tmp_path_factory):
    bags = tmp_path_factory.mktemp("bags")
    proc = subprocess.run(["hyst_experiment", "reluctance_stage_move", "--bags-dir", str(bags),
                           "--run-name", "short", "--set", "hyst_plant.duration_s=0.05"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return bags / "short"


@pytest.mark.ros
@pytest.mark.parametrize("tool", ["hyst_bag_info", "hyst_analyze"])
def test_bag_tools_end_quietly_when_the_reader_is_gone(lockstep_bag, tool):
    proc = _with_closed_stdout([tool, str(lockstep_bag)])
    assert proc.returncode == BROKEN_PIPE_EXIT, proc.stderr
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr


def test_console_main_keeps_other_broken_pipes_and_the_exit_code(monkeypatch):
    @console_main
    def fails():
        raise BrokenPipeError("a child's pipe, not stdout")

    monkeypatch.setattr(sys, "stdout", io.StringIO())  # stdout itself still fine
    with pytest.raises(BrokenPipeError):
        fails()
    assert console_main(lambda: 3)() == 3 and console_main(lambda: None)() == 0


#: A console script that prints more than a pipe holds (64 KiB), so it writes after
#: its reader has gone.
_LONG_OUTPUT = ("import sys; from hyst_common.console import console_main\n"
                "@console_main\n"
                "def main():\n"
                "    for _ in range(100000): print('line of output')\n"
                "sys.exit(main())\n")


def test_piped_into_head_the_rest_is_dropped_quietly(tmp_path):
    script = tmp_path / "long_output.py"
    script.write_text(_LONG_OUTPUT)
    proc = subprocess.run(f"{sys.executable} {script} | head -1; echo \"status ${{PIPESTATUS[0]}}\"",
                          shell=True, executable="/bin/bash", capture_output=True, text=True,
                          timeout=60)
    assert proc.stdout.splitlines() == ["line of output", f"status {BROKEN_PIPE_EXIT}"]
    assert proc.stderr == ""


# ----------------------------------------------------------------------------- controller check

@pytest.mark.ros
def test_controller_check_refuses_a_wallclock_bag(tmp_path):
    proc = subprocess.run(["hyst_experiment", "reluctance_stage_move", "--clock", "wallclock",
                           "--bags-dir", str(tmp_path), "--run-name", "wall",
                           "--set", "hyst_plant.duration_s=0.05",
                           # a wall-clock bag is all this needs, however many commands a
                           # loaded machine misses
                           "--set", "hyst_plant.bench.max_missed_fraction=1.0"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    proc = subprocess.run(["hyst_replay", str(tmp_path / "wall"), "--controller-check"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stdout == "" and "only lockstep bags can match" in proc.stderr
    assert "wallclock run" in proc.stderr and len(proc.stderr.splitlines()) == 1
