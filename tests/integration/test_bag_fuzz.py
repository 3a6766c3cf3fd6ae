"""Fuzz: every bag tool on mutated copies of a real bag, under a time limit.

Hypothesis draws mutations of a short real run's bag (the MCAP file cut
short, bytes flipped, ``metadata.yaml`` and ``params.yaml`` values replaced
by values of other types, file-name fields that lead outside the bag, a FIFO
or a folder in place of a file) and runs ``hyst_bag_info``, ``hyst_bag_info
--repair``, ``hyst_analyze`` and ``hyst_replay`` on each copy through their
``main(argv)``. Every run must end within :data:`TOOL_TIMEOUT_S` with an exit
code of its documented set and without an exception, and nothing outside the
bag folder may change (the folder around it, with a victim ``.mcap`` the
mutated paths point at, is compared before and after).

The default run tries :data:`DEFAULT_EXAMPLES` cases (``HYST_BAG_FUZZ_EXAMPLES``
overrides it); the ``slow`` test tries :data:`SLOW_EXAMPLES`. Each records its
case count as the junit test-suite property ``fuzz_cases``, which
``hyst_reliability`` reports in docs/RELIABILITY.md.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from hyst_experiments.tools import analyze
from hyst_recorder.tools import bag_info, replay

pytestmark = pytest.mark.ros

DEFAULT_EXAMPLES = int(os.environ.get("HYST_BAG_FUZZ_EXAMPLES", "30"))
SLOW_EXAMPLES = 300
#: Wall time one tool run may take on a mutated bag [s].
TOOL_TIMEOUT_S = 30.0
#: Exit codes the bag tools document (0 ok, 1 cut short / problems, 2 unreadable,
#: 5 incomplete: it lacks messages).
EXIT_CODES = {0, 1, 2, 5}
#: Derandomised in the default suite, random when the reliability harness repeats it.
DERANDOMIZE = os.environ.get("HYST_HYPOTHESIS_RANDOM") != "1"
#: No shrinking: a failing case is reported as drawn (each case runs four tools).
PHASES = (Phase.explicit, Phase.reuse, Phase.generate)


@pytest.fixture(scope="module")
def real_bag(tmp_path_factory) -> Path:
    """A short lockstep run's bag (40 samples), made once for the module."""
    bags = tmp_path_factory.mktemp("fuzz_bags")
    proc = subprocess.run(["hyst_experiment", "reluctance_stage_move", "--bags-dir", str(bags),
                           "--run-name", "run", "--set", "hyst_plant.duration_s=0.02"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return bags / "run"


# -- mutations --------------------------------------------------------------------
#: Values of every YAML type, for metadata and parameter fields.
ODD_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(), st.integers(min_value=10**300, max_value=10**400),
    st.floats(allow_nan=True), st.text(max_size=20), st.lists(st.integers(), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3))
#: File names a hostile metadata.yaml may give (outside the bag, absolute, odd types).
HOSTILE_PATHS = st.sampled_from(["../victim.mcap", "../../victim.mcap", "/etc/hostname",
                                 "sub/../../victim.mcap", "", ".", "..", "run_0.mcap/x",
                                 "link.mcap", "fifo.mcap", "folder.mcap"])

truncate = st.tuples(st.just("truncate"), st.floats(0.0, 1.0))
flip = st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0.0, 1.0),
                                                      st.integers(1, 255)),
                                            min_size=1, max_size=8))
metadata_value = st.tuples(st.just("metadata_value"), st.sampled_from([
    "version", "storage_identifier", "duration", "starting_time", "message_count",
    "topics_with_message_count", "compression_format", "relative_file_paths", "files",
    "custom_data", "ros_distro", "rosbag2_bagfile_information"]), ODD_VALUES)
metadata_bytes = st.tuples(st.just("metadata_bytes"), st.binary(max_size=64))
params_value = st.tuples(st.just("params_value"), st.sampled_from([
    "hyst_experiment", "hyst_experiment.analysis", "hyst_experiment.tracking_reference",
    "hyst_experiment.tracking_unit", "hyst_controller", "hyst_plant.sample_time_s"]),
    ODD_VALUES)
path_field = st.tuples(st.just("path_field"), st.lists(HOSTILE_PATHS, min_size=1, max_size=2))
replace_file = st.tuples(st.just("replace_file"), st.sampled_from(
    ["run_0.mcap", "metadata.yaml", "params.yaml"]),
    st.sampled_from(["fifo", "folder", "symlink_out", "empty", "missing"]))
MUTATIONS = st.lists(st.one_of(truncate, flip, metadata_value, metadata_bytes, params_value,
                               path_field, replace_file), min_size=1, max_size=3)


def _set(doc: dict, dotted: str, value) -> None:
    *groups, leaf = dotted.split(".")
    node = doc
    for g in groups:
        node = node.setdefault(g, {}) if isinstance(node, dict) else {}
    if isinstance(node, dict):
        node[leaf] = value


def _load(path: Path):
    try:
        return yaml.safe_load(path.read_bytes())
    except (OSError, yaml.YAMLError, ValueError):
        return None


def mutate(bag: Path, op: tuple) -> None:
    """Apply one drawn mutation to the bag folder ``bag`` (names as the runner's)."""
    mcap, meta, params = bag / "run_0.mcap", bag / "metadata.yaml", bag / "params.yaml"
    kind = op[0]
    if kind in ("truncate", "flip") and mcap.is_file() and not mcap.is_symlink():
        data = bytearray(mcap.read_bytes())
        if kind == "truncate":
            data = data[:int(op[1] * len(data))]
        else:
            for where, mask in op[1]:
                if data:
                    data[min(len(data) - 1, int(where * len(data)))] ^= mask
        mcap.write_bytes(bytes(data))
    elif kind == "metadata_value" and meta.is_file():
        doc = _load(meta)
        if isinstance(doc, dict) and isinstance(doc.get("rosbag2_bagfile_information"), dict):
            if op[1] == "rosbag2_bagfile_information":
                doc[op[1]] = op[2]
            else:
                doc["rosbag2_bagfile_information"][op[1]] = op[2]
            meta.write_text(yaml.safe_dump(doc))
    elif kind == "metadata_bytes" and meta.is_file():
        meta.write_bytes(op[1])
    elif kind == "params_value" and params.is_file():
        doc = _load(params)
        if isinstance(doc, dict):
            section, _, rest = op[1].partition(".")
            if rest:
                body = doc.setdefault(section, {})
                if isinstance(body, dict) and isinstance(body.get("ros__parameters"), dict):
                    _set(body["ros__parameters"], rest, op[2])
            else:
                doc[section] = op[2]
            params.write_text(yaml.safe_dump(doc))
    elif kind == "path_field" and meta.is_file():
        doc = _load(meta)
        if isinstance(doc, dict) and isinstance(doc.get("rosbag2_bagfile_information"), dict):
            doc["rosbag2_bagfile_information"]["relative_file_paths"] = list(op[1])
            meta.write_text(yaml.safe_dump(doc))
    elif kind == "replace_file":
        target, how = bag / op[1], op[2]
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        else:
            target.unlink(missing_ok=True)
        if how == "fifo":
            os.mkfifo(target)
        elif how == "folder":
            target.mkdir()
        elif how == "symlink_out":
            target.symlink_to(bag.parent / "victim.mcap")
        elif how == "empty":
            target.write_bytes(b"")


def _prepare(case: Path, real_bag: Path, ops: list) -> Path:
    """A copy of the bag in ``case/run``, its neighbours, then the mutations."""
    bag = case / "run"
    shutil.copytree(real_bag, bag)
    shutil.copy(real_bag / "run_0.mcap", case / "victim.mcap")
    named = {p for op in ops if op[0] == "path_field" for p in op[1]}
    if "fifo.mcap" in named:  # what the hostile file names name
        os.mkfifo(bag / "fifo.mcap")
    if "folder.mcap" in named:
        (bag / "folder.mcap").mkdir()
    if "link.mcap" in named:
        (bag / "link.mcap").symlink_to(case / "victim.mcap")
    for op in ops:
        mutate(bag, op)
    return bag


def _outside(case: Path, bag: Path) -> dict[str, tuple]:
    """Everything under ``case`` but the bag folder: name -> (kind, size, mtime, bytes)."""
    out = {}
    for p in sorted(case.rglob("*")):
        if p == bag or bag in p.parents:
            continue
        st_ = p.lstat()
        out[str(p)] = (st_.st_mode, st_.st_size, st_.st_mtime_ns,
                       p.read_bytes() if p.is_file() and not p.is_symlink() else b"")
    return out


class _Timeout(Exception):
    pass


@contextlib.contextmanager
def _time_limit(seconds: float):
    def alarm(signum, frame):
        raise _Timeout(f"a bag tool ran longer than {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


TOOLS = (("hyst_bag_info", bag_info.main, []), ("hyst_bag_info --repair", bag_info.main,
                                                ["--repair"]),
         ("hyst_analyze", analyze.main, ["--json"]),
         ("hyst_replay", replay.main, ["--timing", "asap"]))


def run_case(real_bag: Path, ops: list) -> dict[str, int]:
    """Run every bag tool on one mutated copy; assert the rules; return the exit codes."""
    codes = {}
    with tempfile.TemporaryDirectory(prefix="hyst_bag_fuzz_") as tmp:
        case = Path(tmp)
        bag = _prepare(case, real_bag, ops)
        before = _outside(case, bag)
        for name, main, extra in TOOLS:
            err = io.StringIO()
            with _time_limit(TOOL_TIMEOUT_S), contextlib.redirect_stdout(io.StringIO()), \
                    contextlib.redirect_stderr(err):
                code = main([str(bag), *extra])
            assert code in EXIT_CODES, f"{name} {ops}: exit {code}: {err.getvalue()}"
            if code == 2:
                lines = err.getvalue().strip().splitlines()
                assert len(lines) == 1 and lines[0].startswith(name.split()[0] + ":"), \
                    f"{name} {ops}: {err.getvalue()!r}"
            codes[name] = code
        assert _outside(case, bag) == before, f"{ops}: a tool changed files outside the bag"
    return codes


def _fuzz(real_bag: Path, examples: int, record_testsuite_property) -> None:
    cases = []

    @settings(max_examples=examples, deadline=None, derandomize=DERANDOMIZE,
              suppress_health_check=list(HealthCheck), database=None,
              phases=PHASES)
    @given(MUTATIONS)
    def case(ops):
        cases.append(run_case(real_bag, ops))

    case()
    record_testsuite_property("fuzz_cases", len(cases))
    assert len(cases) >= min(examples, 10)
    # the mutations reach every outcome: readable bags, bags with problems, refused bags
    seen = {c for codes in cases for c in codes.values()}
    assert {0, 2} <= seen, seen


def test_bag_tools_survive_mutated_bags(real_bag, record_testsuite_property):
    _fuzz(real_bag, DEFAULT_EXAMPLES, record_testsuite_property)


@pytest.mark.slow
def test_bag_tools_survive_many_mutated_bags(real_bag, record_testsuite_property):
    _fuzz(real_bag, SLOW_EXAMPLES, record_testsuite_property)
