"""Study files: scenarios, a grid and/or seeded random samples, seeds, metrics.

A study file is YAML::

    study: mnn_robustness            # name (default: the file's stem)
    description: one line
    metrics: tracking                # a metric set (metrics.METRIC_SETS) or module:function
    graph: false                     # true: each case through the node graph, with its bag
    parts:                           # or the keys of one part at the top level
      - scenario: reluctance_force_tracking
        set: {hyst_controller.compensation: mnn}      # fixed overrides
        labels: {held_out: false}                      # constant columns of the rows
        grid:                                          # the cross product of the axes
          hyst_controller.feedforward: [ja, nn]
          # parameters that vary together: comma-joined names, one list per point
          hyst_controller.reference.frequency_hz, hyst_plant.duration_s: [[0.5, 8.0], [1.0, 8.0]]
        samples:                                       # seeded random plants
          count: 20
          seed: 1
          seed_parameter: hyst_plant.seed              # optional: gets the sample's index
          ranges:
            hyst_plant.hysteresis.l1: {relative: 0.2}  # the scenario's value +- 20 %
            hyst_plant.backlash.width_a: {low: 0.0, high: 0.06}
        seeds: {parameter: hyst_plant.seed, values: [0, 1, 2]}

Every parameter is ``section.name`` of the scenario (``hyst_plant.``,
``hyst_controller.``, ...). :func:`load_study` checks everything before any
case runs: every key, every grid value and both ends of every sampled range
against the parameter sets' ranges (through
:func:`hyst_experiments.scenarios.load_scenario`, the check every run
does), then every case's complete scenario; a bad study raises
:class:`StudyError`, one line naming the file and the key. Sample ``i`` of
a part draws from ``numpy.random.default_rng([seed, i])``: the same values
wherever and in whatever order the cases run.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from hyst_common.params import ParameterError, shown
from hyst_experiments.scenarios import load_scenario, parse_override

#: Keys of a part.
PART_KEYS = {"scenario", "set", "labels", "grid", "samples", "seeds"}
#: Keys of a study (besides those of a part at the top level).
STUDY_KEYS = {"study", "description", "metrics", "graph", "parts", "plots"}
SAMPLE_KEYS = {"count", "seed", "seed_parameter", "ranges"}
#: Columns every row has besides its parameters, labels and metrics.
CASE_COLUMNS = ("case_id", "case_index", "part", "scenario")


class StudyError(ParameterError):
    """A study file is invalid; the message names the file and the key."""


@dataclass(frozen=True)
class Case:
    """One run of a study.

    Attributes
    ----------
    index : int
        Position in the study (the row order of the table).
    part : int
        Index of the part it comes from.
    scenario : str
        Scenario name or path.
    values : mapping of str to value
        ``section.name`` -> value: the part's fixed ``set``, then the grid
        point, the sample and the seed (later ones win).
    labels : mapping of str to value
        Constant columns of its part.
    """

    index: int
    part: int
    scenario: str
    values: Mapping[str, Any]
    labels: Mapping[str, Any] = field(default_factory=dict)

    @property
    def overrides(self) -> list[str]:
        """The ``section.name=value`` overrides of :func:`load_scenario`."""
        return overrides(self.values)

    @property
    def case_id(self) -> str:
        """A name of the case that depends only on what it runs (resuming keys on it)."""
        text = json.dumps([self.scenario, sorted(self.values.items()),
                           sorted(self.labels.items())], sort_keys=True)
        return hashlib.sha1(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Study:
    """A checked study.

    Attributes
    ----------
    name : str
        Names the default output folder.
    path : Path
        The study file.
    description : str
    metrics : str
        Metric set (:data:`hyst_experiments.study.metrics.METRIC_SETS`) or
        ``module:function``.
    graph : bool
        Run each case through the node graph (with its bag), not the batch path.
    cases : tuple of Case
    parameters : tuple of str
        Every parameter a case sets, in the order first met (the table's columns).
    plots : tuple of mapping
        ``{metric, x[, y]}``: the plots of the report.
    """

    name: str
    path: Path
    description: str
    metrics: str
    graph: bool
    cases: tuple[Case, ...]
    parameters: tuple[str, ...]
    plots: tuple[Mapping[str, Any], ...] = ()


def overrides(values: Mapping[str, Any]) -> list[str]:
    """``section.name=value`` texts that :func:`load_scenario` reads back exactly.

    The values are written by the YAML dumper (a float as ``repr`` with a
    point, so ``1e-05`` stays a float), so a float comes back bit for bit.
    """
    def text(v: Any) -> str:
        return yaml.safe_dump(v, default_flow_style=True).removesuffix("\n...\n").strip()
    return [f"{k}={text(v)}" for k, v in values.items()]


def _fail(path: Path, key: str, why: str) -> StudyError:
    return StudyError(f"{path}: {key}: {why}")


def _mapping(path: Path, key: str, value: Any) -> dict:
    if not isinstance(value, dict):
        raise _fail(path, key, f"expected a mapping, got {shown(value)}")
    return value


def _known_keys(path: Path, key: str, body: Mapping[str, Any], known: set[str]) -> None:
    """Fail on the first key of ``body`` that is not in ``known``."""
    unknown = sorted(set(body) - known)
    if unknown:
        prefix = f"{key}." if key else ""
        raise _fail(path, f"{prefix}{unknown[0]}",
                    f"unknown key (known: {', '.join(sorted(known))})")


def _is_number(value: Any, integer: bool = False) -> bool:
    """An int (``integer``) or an int or float; never a bool (YAML's true/false)."""
    return not isinstance(value, bool) and isinstance(value, int if integer else (int, float))


def _number(path: Path, key: str, value: Any, expected: str, *, integer: bool = False,
            low: float = -math.inf, below: float = math.inf) -> Any:
    """``value`` when it is a number (:func:`_is_number`) with ``low <= value < below``."""
    if not _is_number(value, integer) or not low <= value < below:
        raise _fail(path, key, f"expected {expected}, got {shown(value)}")
    return value


def _parameter_name(path: Path, key: str, name: Any) -> str:
    if not isinstance(name, str) or "." not in name:
        raise _fail(path, key, f"{shown(name)} is not a parameter of the form "
                    "section.name (e.g. hyst_plant.seed)")
    return name


def _check_values(path: Path, key: str, scenario: str, base: Mapping[str, Any],
                  values: Mapping[str, Any]) -> None:
    """Load the scenario with ``values`` on top of ``base``: the scenario's own checks."""
    merged = {**base, **values}
    try:
        load_scenario(scenario, overrides(merged))
    except ParameterError as e:
        raise _fail(path, key, str(e).replace("\n", " ")) from None


def _grid(path: Path, key: str, scenario: str, base: dict, grid: Any) -> list[dict]:
    """The grid's points (the cross product of its axes), each axis value checked."""
    grid = _mapping(path, key, grid)
    if not grid:
        raise _fail(path, key, "the grid is empty (no axis)")
    axes = []
    for axis, points in grid.items():
        names = [_parameter_name(path, f"{key}.{axis}", n.strip())
                 for n in str(axis).split(",")]
        if not isinstance(points, list) or not points:
            raise _fail(path, f"{key}.{axis}", f"expected a non-empty list of values, "
                        f"got {shown(points)}")
        rows = []
        for j, point in enumerate(points):
            if len(names) > 1:
                if not isinstance(point, list) or len(point) != len(names):
                    raise _fail(path, f"{key}.{axis}[{j}]",
                                f"expected a list of {len(names)} values, got {shown(point)}")
                row = dict(zip(names, point))
            else:
                row = {names[0]: point}
            _check_values(path, f"{key}.{axis}[{j}]", scenario, base, row)
            rows.append(row)
        axes.append(rows)
    return [{k: v for row in combo for k, v in row.items()} for combo in itertools.product(*axes)]


def _base_value(path: Path, key: str, scenario: str, base: dict, name: str) -> float:
    section, leaf, _ = parse_override(f"{name}=0")
    try:
        resolved = load_scenario(scenario, overrides(base)).resolved
    except ParameterError as e:
        raise _fail(path, key, str(e)) from None
    value = resolved.get(section, {}).get(leaf)
    if not _is_number(value):
        raise _fail(path, key, f"{name} is not a numeric parameter of {scenario} "
                    f"(value {shown(value)})")
    return float(value)


def _samples(path: Path, key: str, scenario: str, base: dict, spec: Any) -> list[dict]:
    """The seeded random samples of a part, both ends of every range checked."""
    spec = _mapping(path, key, spec)
    _known_keys(path, key, spec, SAMPLE_KEYS)
    count = _number(path, f"{key}.count", spec.get("count"), "a positive integer",
                    integer=True, low=1)
    seed = _number(path, f"{key}.seed", spec.get("seed", 0), "an integer >= 0", integer=True,
                   low=0)
    ranges = _mapping(path, f"{key}.ranges", spec.get("ranges", {}))
    if not ranges:
        raise _fail(path, f"{key}.ranges", "no parameter to sample")
    bounds: dict[str, tuple[float, float]] = {}
    for name, r in ranges.items():
        k = f"{key}.ranges.{name}"
        _parameter_name(path, k, name)
        r = _mapping(path, k, r)
        if set(r) == {"relative"}:
            rel = _number(path, f"{k}.relative", r["relative"], "a fraction in [0, 1)", low=0,
                          below=1)
            v = _base_value(path, k, scenario, base, name)
            low, high = sorted((v * (1 - rel), v * (1 + rel)))
        elif set(r) == {"low", "high"}:
            low, high = r["low"], r["high"]
            if not (_is_number(low) and _is_number(high)) or not low <= high:
                raise _fail(path, k, f"expected numbers low <= high, got {shown(r)}")
        else:
            raise _fail(path, k, f"expected {{relative: F}} or {{low: A, high: B}}, "
                        f"got {shown(r)}")
        for end, b in (("low", low), ("high", high)):
            _check_values(path, f"{k} ({end} end {b!r})", scenario, base, {name: float(b)})
        bounds[name] = (float(low), float(high))
    seed_parameter = spec.get("seed_parameter")
    if seed_parameter is not None:
        _parameter_name(path, f"{key}.seed_parameter", seed_parameter)
        _check_values(path, f"{key}.seed_parameter", scenario, base,
                      {seed_parameter: count - 1})
    out = []
    for i in range(count):
        rng = np.random.default_rng([seed, i])
        row = {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in bounds.items()}
        if seed_parameter is not None:
            row[seed_parameter] = i
        out.append(row)
    return out


def _seeds(path: Path, key: str, scenario: str, base: dict, spec: Any) -> list[dict]:
    spec = _mapping(path, key, spec)
    if set(spec) != {"parameter", "values"}:
        raise _fail(path, key, "expected {parameter: section.name, values: [...]}")
    name = _parameter_name(path, f"{key}.parameter", spec["parameter"])
    values = spec["values"]
    if not isinstance(values, list) or not values:
        raise _fail(path, f"{key}.values", f"expected a non-empty list, got {shown(values)}")
    for j, v in enumerate(values):
        _check_values(path, f"{key}.values[{j}]", scenario, base, {name: v})
    return [{name: v} for v in values]


def _part(path: Path, key: str, body: Any, part: int, start: int) -> list[Case]:
    body = _mapping(path, key, body)
    _known_keys(path, key, body, PART_KEYS)
    scenario = body.get("scenario")
    if not isinstance(scenario, str) or not scenario:
        raise _fail(path, f"{key}.scenario", f"expected a scenario name, got {shown(scenario)}")
    base = _mapping(path, f"{key}.set", body.get("set", {}))
    for name in base:
        _parameter_name(path, f"{key}.set.{name}", name)
    try:
        load_scenario(scenario, overrides(base))
    except (ParameterError, FileNotFoundError) as e:
        where = "scenario" if isinstance(e, FileNotFoundError) else "set"
        raise _fail(path, f"{key}.{where}", str(e)) from None
    labels = _mapping(path, f"{key}.labels", body.get("labels", {}))
    for name, v in labels.items():
        if "." in str(name) or not isinstance(v, (str, int, float, bool)):
            raise _fail(path, f"{key}.labels.{name}", "a label is a plain name (no dot) "
                        "with a number, text or true/false")
    factors = []
    if "grid" in body:
        factors.append(_grid(path, f"{key}.grid", scenario, base, body["grid"]))
    if "samples" in body:
        factors.append(_samples(path, f"{key}.samples", scenario, base, body["samples"]))
    if "seeds" in body:
        factors.append(_seeds(path, f"{key}.seeds", scenario, base, body["seeds"]))
    cases = []
    for combo in itertools.product(*factors):
        values = dict(base)
        for row in combo:
            values.update(row)
        cases.append(Case(start + len(cases), part, scenario, values, dict(labels)))
    return cases


def parse_study(doc: Any, path: Path) -> Study:
    """Check a study's YAML document and make its cases (see the module docstring)."""
    from hyst_experiments.study.metrics import resolve_metrics
    doc = _mapping(path, "study file", doc)
    _known_keys(path, "", doc, STUDY_KEYS | PART_KEYS)
    if "parts" in doc:
        if set(doc) & PART_KEYS:
            raise _fail(path, sorted(set(doc) & PART_KEYS)[0],
                        "either 'parts' or the keys of one part, not both")
        parts = doc["parts"]
        if not isinstance(parts, list) or not parts:
            raise _fail(path, "parts", "expected a non-empty list of parts")
    else:
        parts = [{k: v for k, v in doc.items() if k in PART_KEYS}]
    metrics = doc.get("metrics", "tracking")
    try:
        resolve_metrics(metrics)
    except (ParameterError, ImportError, AttributeError) as e:
        raise _fail(path, "metrics", str(e)) from None
    graph = doc.get("graph", False)
    if not isinstance(graph, bool):
        raise _fail(path, "graph", f"expected true or false, got {shown(graph)}")
    cases: list[Case] = []
    for i, body in enumerate(parts):
        cases += _part(path, f"parts[{i}]" if "parts" in doc else "study", body, i, len(cases))
    ids = [c.case_id for c in cases]
    if len(set(ids)) != len(ids):
        dup = next(c for c in cases if ids.count(c.case_id) > 1)
        raise _fail(path, f"parts[{dup.part}]", f"case {dict(dup.values)} comes twice")
    for c in cases:  # the cross-parameter rules of each complete case
        try:
            load_scenario(c.scenario, c.overrides)
        except ParameterError as e:
            raise _fail(path, f"parts[{c.part}]", f"case {dict(c.values)}: {e}") from None
    parameters = list(dict.fromkeys(k for c in cases for k in c.values))
    plots = doc.get("plots", [])
    if not isinstance(plots, list):
        raise _fail(path, "plots", "expected a list of {metric, x[, y]}")
    for j, p in enumerate(plots):
        if not isinstance(p, dict) or not {"metric", "x"} <= set(p) <= {"metric", "x", "y"}:
            raise _fail(path, f"plots[{j}]", f"expected {{metric, x[, y]}}, got {shown(p)}")
        for axis in ("x", "y"):
            if axis in p and p[axis] not in parameters and not any(
                    p[axis] in c.labels for c in cases):
                raise _fail(path, f"plots[{j}].{axis}", f"{p[axis]!r} is no parameter or "
                            "label of the study")
    name = doc.get("study", path.stem)
    return Study(name=str(name), path=path, description=str(doc.get("description", "")),
                 metrics=metrics, graph=graph, cases=tuple(cases),
                 parameters=tuple(parameters), plots=tuple(plots))


def studies_dir() -> Path:
    """The installed ``share/hyst_bringup/config/studies`` folder (the shipped studies)."""
    from hyst_experiments.scenarios import config_dir
    return config_dir() / "studies"


def study_path(name_or_path: str | Path) -> Path:
    """A study file's path: a path to a YAML file, or the name of a shipped study."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    candidate = studies_dir() / f"{name_or_path}.yaml"
    if candidate.exists():
        return candidate
    known = sorted(f.stem for f in studies_dir().glob("*.yaml"))
    raise StudyError(f"no study '{name_or_path}'; shipped: {', '.join(known)}")


def read_study_document(name_or_path: str | Path) -> tuple[Any, Path]:
    """The YAML document of a study file (or shipped study) and its path."""
    path = study_path(name_or_path)
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8")), path
    except OSError as e:
        raise StudyError(f"{path}: cannot be read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise StudyError(f"{path}: not UTF-8 text ({e.reason})") from None
    except yaml.YAMLError as e:
        raise StudyError(f"{path}: not valid YAML: {' '.join(str(e).split())}") from None


def load_study(name_or_path: str | Path) -> Study:
    """Read and check a study file or shipped study (raises :class:`StudyError`, one line)."""
    return parse_study(*read_study_document(name_or_path))


__all__ = ["CASE_COLUMNS", "Case", "Study", "StudyError", "load_study", "overrides", "parse_study",
           "read_study_document", "studies_dir", "study_path"]
