"""The packages are standard ament_python packages; the launch file names real things."""

from __future__ import annotations

import ast
import functools
import re
import sys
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


# --- layering (docs/ARCHITECTURE.md) ------------------------------------------------------

#: The packages from the bottom up: a package imports only packages of lower layers.
LAYERS = [("hyst_common",), ("hyst_plant_node", "hyst_controller_node"), ("hyst_recorder",),
          ("hyst_experiments",), ("hyst_identification",), ("hyst_results",),
          ("hyst_benchmarks", "hyst_reliability")]
LAYER = {pkg: i for i, layer in enumerate(LAYERS) for pkg in layer}
MAY_IMPORT = {pkg: {p for p in LAYER if LAYER[p] < LAYER[pkg]} for pkg in LAYER}
#: hyst_bringup has no Python package; its launch file may import up to hyst_experiments.
MAY_IMPORT["hyst_bringup"] = {p for p in LAYER if LAYER[p] <= LAYER["hyst_experiments"]}

#: Import name -> the exec_depend (rosdep key) that provides it; a workspace package is
#: its own key. lz4 and zstandard come with mcap (its requirements), mcap with
#: mcap-ros2-support.
DEPENDENCY_KEYS = {
    **{n: n for n in ("rclpy", "rcl_interfaces", "sensor_msgs", "diagnostic_msgs",
                      "rosgraph_msgs", "ament_index_python", "launch", "launch_ros")},
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib", "torch": "python3-torch",
    "rosbags": "python3-rosbags-pip", "mcap": "mcap-ros2-support",
    "mcap_ros2": "mcap-ros2-support", "lz4": "mcap-ros2-support",
    "zstandard": "mcap-ros2-support", "numba": "python3-numba-pip", "tqdm": "python3-tqdm",
    "distributed": "python3-distributed", "pyarrow": "python3-pyarrow",
    "dask": "python3-distributed", "psutil": "python3-psutil",
}
#: Run-time dependencies no import shows: ``ros2 launch`` runs hyst_bringup's launch file.
EXTRA_DEPENDS = {"hyst_bringup": {"ros2launch"}}


def _modules(pkg: str) -> dict[str, Path]:
    """Dotted module name -> file, for the package's Python code and launch files."""
    d = ROOT / "src" / pkg
    out = {}
    for f in sorted((d / pkg).rglob("*.py")):
        parts = list(f.relative_to(d).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    for f in sorted((d / "launch").glob("*.py")):
        out[f"{pkg}.launch.{f.name.removesuffix('.py').replace('.', '_')}"] = f
    return out


MODULES = {pkg: _modules(pkg) for pkg in PACKAGES}


@functools.cache
def _imports(module: str, path: Path) -> tuple[tuple[str, int, bool], ...]:
    """(imported name, line, inside a function) of every import statement of a module.

    ``from a import b`` gives ``a.b`` (``b`` may be a module); relative imports are
    made absolute.
    """
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                found.extend((a.name, child.lineno, in_function) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    head = package.split(".")[:len(package.split(".")) - child.level + 1]
                    base = ".".join(head + ([base] if base else []))
                found.extend((f"{base}.{a.name}", child.lineno, in_function)
                             for a in child.names)
            visit(child, in_function or isinstance(
                child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))

    visit(ast.parse(path.read_text(), str(path)), False)
    return tuple(found)


def _launch_node_packages(path: Path) -> set[str]:
    """The ``package=`` of every ``Node(...)`` of a launch file."""
    return {k.value.value for call in ast.walk(ast.parse(path.read_text()))
            if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "Node"
            for k in call.keywords if k.arg == "package" and isinstance(k.value, ast.Constant)}


def test_every_package_has_a_layer():
    assert set(PACKAGES) - {"hyst_bringup"} == set(LAYER)


@pytest.mark.parametrize("pkg", PACKAGES)
def test_no_package_imports_a_package_above_it(pkg):
    """Module- and function-level imports alike: lower packages never import higher ones."""
    bad = [f"{path.relative_to(ROOT)}:{line}: {name}"
           for module, path in MODULES[pkg].items()
           for name, line, _ in _imports(module, path)
           if name.split(".")[0] in LAYER and name.split(".")[0] != pkg
           and name.split(".")[0] not in MAY_IMPORT[pkg]]
    assert not bad, f"{pkg} may import only {sorted(MAY_IMPORT[pkg])}:\n" + "\n".join(bad)


def _import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return cycles


def test_cycle_finder_finds_a_cycle():
    assert _import_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _import_cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.parametrize("pkg", PACKAGES)
def test_no_import_cycle_within_a_package(pkg):
    """Between the modules of a package, module-level imports form no cycle."""
    modules = MODULES[pkg]

    def target(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph = {m: {t for name, _, in_function in _imports(m, path) if not in_function
                 for t in [target(name)] if t and t != m}
             for m, path in modules.items()}
    cycles = _import_cycles(graph)
    assert not cycles, f"module-level import cycles in {pkg}: {cycles}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_exec_depends_are_the_imported_packages(pkg):
    """package.xml's exec_depends: what the package imports (at any level), and no more."""
    imported: dict[str, str] = {}
    for module, path in MODULES[pkg].items():
        for name, line, _ in _imports(module, path):
            top = name.split(".")[0]
            if top != pkg and top not in sys.stdlib_module_names:
                imported.setdefault(top, f"{path.relative_to(ROOT)}:{line}")
    unknown = {n: w for n, w in imported.items() if n not in DEPENDENCY_KEYS and n not in LAYER}
    assert not unknown, f"imports without a rosdep key in DEPENDENCY_KEYS: {unknown}"
    needed = {DEPENDENCY_KEYS.get(n, n) for n in imported} | EXTRA_DEPENDS.get(pkg, set())
    for launch in (ROOT / "src" / pkg / "launch").glob("*.py"):
        needed |= _launch_node_packages(launch)
    manifest = ET.parse(ROOT / "src" / pkg / "package.xml").getroot()
    declared = {e.text for e in manifest.findall("exec_depend")}
    missing, unused = sorted(needed - declared), sorted(declared - needed)
    assert not missing and not unused, \
        f"src/{pkg}/package.xml: exec_depends missing {missing}, not imported {unused}"
