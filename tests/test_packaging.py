"""The packages are standard ament_python packages; the launch file names real things."""

from __future__ import annotations

import ast
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["hyst_common", "hyst_plant_node", "hyst_controller_node", "hyst_recorder",
            "hyst_experiments", "hyst_identification", "hyst_results", "hyst_benchmarks",
            "hyst_reliability", "hyst_bringup"]


def _console_scripts(pkg: str) -> set[str]:
    text = (ROOT / "src" / pkg / "setup.py").read_text()
    return set(re.findall(r"'(\w+) = [\w.]+:main'", text))


@pytest.mark.parametrize("pkg", PACKAGES)
def test_ament_python_package_layout(pkg):
    d = ROOT / "src" / pkg
    manifest = ET.parse(d / "package.xml").getroot()
    assert manifest.get("format") == "3"
    assert manifest.findtext("name") == pkg
    assert manifest.find("export").findtext("build_type") == "ament_python"
    assert (d / "resource" / pkg).is_file()
    cfg = (d / "setup.cfg").read_text()
    assert f"script_dir=$base/lib/{pkg}" in cfg and f"install_scripts=$base/lib/{pkg}" in cfg
    setup = (d / "setup.py").read_text()
    assert "share/ament_index/resource_index/packages" in setup and "package.xml" in setup


def test_controller_never_imports_plant_code():
    for f in (ROOT / "src" / "hyst_controller_node").rglob("*.py"):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n.startswith("hyst_plant_node") for n in names), f


def test_launch_file_starts_the_three_bench_executables():
    tree = ast.parse((ROOT / "src/hyst_bringup/launch/bench.launch.py").read_text())
    nodes = []
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "Node":
            kw = {k.arg: k.value.value for k in call.keywords
                  if isinstance(k.value, ast.Constant)}
            nodes.append((kw["package"], kw["executable"], kw["name"]))
    assert {n[2] for n in nodes} == {"hyst_plant", "hyst_controller", "hyst_recorder"}
    for pkg, exe, _ in nodes:
        assert exe in _console_scripts(pkg), (pkg, exe)
