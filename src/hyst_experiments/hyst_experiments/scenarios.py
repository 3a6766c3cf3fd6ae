"""Scenario files: ROS params files with one section per bench node.

A scenario is a YAML file in ``hyst_bringup/config`` (or any path) in the
standard ROS 2 params-file format, so the same file feeds ``--params-file``,
the launch file and this runner::

    hyst_experiment: {ros__parameters: {...}}   # how to run it (ExperimentParams)
    hyst_plant:      {ros__parameters: {...}}   # the plant's parameters
    hyst_controller: {ros__parameters: {...}}   # the controller's parameters
    hyst_recorder:   {ros__parameters: {...}}   # optional

:func:`load_scenario` checks every key of every section against the
parameter sets of the node it belongs to before anything starts, so a
misspelt or out-of-range value fails at once with its name and range.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

from hyst_experiments.analysis.registry import ANALYSES
from hyst_recorder.bag.reader import yaml_error_text
from hyst_controller_node.core.registry import CONTROLLERS
from hyst_controller_node.node_params import ControllerNodeParams
from hyst_common.params import (ParameterError, as_tree, build, describe, dotted, flatten,
                                nested, param, parameter_set, shown)
from hyst_plant_node.core.registry import PLANT_MODELS
from hyst_plant_node.node_params import BenchParams, PlantSelection

PLANT, CONTROLLER, RECORDER, EXPERIMENT = ("hyst_plant", "hyst_controller",
                                           "hyst_recorder", "hyst_experiment")
#: ROS parameters every node has.
_ROS_BUILTIN = {"use_sim_time"}


@parameter_set
class ExperimentParams:
    """How the runner runs a scenario (section ``hyst_experiment``)."""

    description: str = param("", "one-line description of the experiment")
    analysis: str = param("", "experiment type, names the analysis of its bags "
                          "(hyst_experiments.analysis.registry; empty: none)")
    clock_mode: str = param("lockstep", "simulated lockstep or wall-clock real time",
                            choices=("lockstep", "wallclock"))
    launch_mode: str = param("process", "one process per node, or all composed in one "
                             "process on one executor", choices=("process", "composed"))
    executor: str = param("single_threaded", "executor of the composed mode",
                          choices=("single_threaded", "events"))
    tracking_reference: str = param("/controller/internals:ref_position",
                                    "topic:channel of the reference in the summary")
    tracking_output: str = param("/bench/truth:true_position",
                                 "topic:channel of the tracked output in the summary")
    tracking_unit: str = param("m", "unit of the tracked quantity", choices=("m", "N", "rad"))
    timeout_s: float = param(600.0, "wall time after which the runner stops the run", "s",
                             1.0, 86400.0)

    def validate(self) -> None:
        """Cross-parameter rules: ``analysis`` names a registered experiment type (or none)."""
        if self.analysis and self.analysis not in ANALYSES:
            raise ParameterError(
                f"parameter 'analysis' = {self.analysis!r} is not one of "
                f"{{{', '.join(sorted(ANALYSES))}}} (or empty)")


@dataclass(frozen=True)
class Scenario:
    """A loaded, checked scenario.

    Attributes
    ----------
    name : str
        File stem, e.g. ``reluctance_stage_move``.
    path : Path
        The params file.
    experiment : ExperimentParams
        The runner's section.
    sections : mapping of str to dict
        Each node's ``ros__parameters`` as written, after the overrides, as
        dotted names.
    sets : mapping of str to tuple of (str, parameter set)
        Each node's parameter sets, built once, with their name prefix
        (e.g. ``("bench", BenchParams(...))``).
    """

    name: str
    path: Path
    experiment: ExperimentParams
    sections: Mapping[str, Mapping[str, Any]]
    sets: Mapping[str, tuple[tuple[str, Any], ...]]

    @functools.cached_property
    def resolved(self) -> dict[str, dict[str, Any]]:
        """Each node's complete, typed values by dotted name (defaults filled in), read
        from :attr:`sets`: what the params file holds."""
        out: dict[str, dict[str, Any]] = {}
        for section, sets in self.sets.items():
            out[section] = {}
            for prefix, built in sets:
                out[section].update(flatten(built, prefix))
            if "use_sim_time" in self.sections[section]:
                out[section]["use_sim_time"] = bool(self.sections[section]["use_sim_time"])
        return out

    def parameter_set(self, section: str, cls: type) -> Any:
        """The parameter set of class ``cls`` that section ``section`` was built into."""
        for _, built in self.sets.get(section, ()):
            if type(built) is cls:
                return built
        raise KeyError(f"section '{section}' has no {cls.__name__}")


def config_dir() -> Path:
    """The installed ``share/hyst_bringup/config`` folder (needs the colcon install)."""
    try:
        return Path(get_package_share_directory("hyst_bringup")) / "config"
    except (PackageNotFoundError, OSError) as e:
        raise FileNotFoundError(
            "hyst_bringup is not installed in the ament index; run ros2_ws/setup.sh and "
            f"source ros2_ws/env.sh ({e})") from None


def scenario_path(name_or_path: str) -> Path:
    """Resolve a scenario name (``config/<name>.yaml``) or a path to a YAML file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") and p.exists():
        if not p.is_file():
            raise ParameterError(f"scenario {p} is not a file")
        return p
    candidate = config_dir() / f"{name_or_path}.yaml"
    if candidate.exists():
        return candidate
    known = sorted(f.stem for f in config_dir().glob("*.yaml"))
    raise FileNotFoundError(f"no scenario '{name_or_path}'; known: {', '.join(known)}")


def _choice(values: Mapping[str, Any], name: str, default: str, known: Mapping[str, Any],
            section: str) -> str:
    kind = values.get(name, default)
    if kind not in known:
        raise ParameterError(f"parameter '{section}.{name}' = {kind!r} is not one of "
                             f"{{{', '.join(known)}}}")
    return kind


def _node_classes(section: str, values: Mapping[str, Any]) -> list[tuple[type, str]]:
    if section == PLANT:
        kind = _choice(values, "plant", PlantSelection().plant, PLANT_MODELS, section)
        return [(BenchParams, "bench"), (PlantSelection, ""), (PLANT_MODELS[kind].params, "")]
    if section == CONTROLLER:
        kind = _choice(values, "controller", ControllerNodeParams().controller, CONTROLLERS,
                       section)
        return [(ControllerNodeParams, ""), (CONTROLLERS[kind].params, "")]
    if section == RECORDER:
        # heavy import: rclpy and the ROS messages, only when used (imports without them)
        from hyst_recorder.recorder_node import RecorderParams
        return [(RecorderParams, "")]
    if section == EXPERIMENT:
        return [(ExperimentParams, "")]
    raise ParameterError(f"unknown section '{section}' (known: {PLANT}, {CONTROLLER}, "
                         f"{RECORDER}, {EXPERIMENT})")


def check_section(section: str, values: Mapping[str, Any]) -> list[Any]:
    """Build every parameter set of a section; raise on unknown keys or bad values."""
    classes = _node_classes(section, values)
    known = set(_ROS_BUILTIN)
    for cls, prefix in classes:
        known |= {i.name for i in describe(cls, prefix)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ParameterError(f"unknown parameter(s) in '{section}': {', '.join(unknown)}")
    out = []
    for cls, prefix in classes:
        names = {i.name for i in describe(cls, prefix)}
        try:
            out.append(build(cls, {k: v for k, v in values.items() if k in names}, prefix))
        except ParameterError as e:
            raise ParameterError(f"{section}: {e}") from None
    return out


def parse_override(text: str) -> tuple[str, str, Any]:
    """``section.name=value`` (value parsed as YAML) -> (section, name, value)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ParameterError(f"override {text!r} is not of the form node.parameter=value, "
                             f"e.g. hyst_plant.seed=3")
    key, raw = text.split("=", 1)
    section, name = key.split(".", 1)
    try:
        return section, name, yaml.safe_load(raw)
    except (yaml.YAMLError, ValueError) as e:  # ValueError: an integer beyond Python's limit
        raise ParameterError(f"override {key}: value {shown(raw)} is not valid YAML "
                             f"({yaml_error_text(e)})") from None


def load_scenario(name_or_path: str, overrides: list[str] = ()) -> Scenario:
    """Load a scenario, apply ``node.parameter=value`` overrides and check it all."""
    path = scenario_path(name_or_path)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except UnicodeDecodeError as e:
        raise ParameterError(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise ParameterError(f"{path}: cannot be read: {e.strerror or e}") from None
    except (yaml.YAMLError, ValueError) as e:  # ValueError: an integer beyond Python's limit
        raise ParameterError(f"{path}: not valid YAML: {yaml_error_text(e)}") from None
    if not isinstance(doc, dict):
        raise ParameterError(f"{path}: expected a mapping of node sections")
    sections: dict[str, dict[str, Any]] = {}
    for section, body in doc.items():
        if not isinstance(body, dict) or set(body) != {"ros__parameters"} \
                or not isinstance(body["ros__parameters"], dict):
            raise ParameterError(f"{path}: section '{section}' must hold exactly one "
                                 f"'ros__parameters' mapping")
        sections[section] = dotted(body["ros__parameters"])
    for text in overrides:
        section, name, value = parse_override(text)
        sections.setdefault(section, {})[name] = value
    sets = {section: tuple((prefix, built) for (_, prefix), built in
                           zip(_node_classes(section, values), check_section(section, values)))
            for section, values in sections.items()}
    ((_, experiment),) = sets.get(EXPERIMENT, (("", ExperimentParams()),))
    scenario = Scenario(name=path.stem, path=path, experiment=experiment,
                        sections=sections, sets=sets)
    check_across_nodes(scenario.resolved)
    return scenario


#: Sensor subscribers a run starts: the controller and the recorder.
RUN_SENSOR_SUBSCRIBERS = 2


def check_across_nodes(resolved: Mapping[str, Mapping[str, Any]]) -> None:
    """Rules that tie the nodes of a run together.

    The controller's sample time is the plant's (the controller's laws are
    discretised with it; a controller of another sample time would run
    silently wrong), and the plant waits for every sensor subscriber the run
    starts (with fewer it would start before the recorder or the controller
    listens, and the bag would lack the run's start).

    Raises
    ------
    ParameterError
        Naming both parameters and their values.
    """
    plant, controller = resolved.get(PLANT, {}), resolved.get(CONTROLLER, {})
    dt_plant, dt_controller = plant.get("sample_time_s"), controller.get("sample_time_s")
    if dt_plant is not None and dt_controller is not None and dt_plant != dt_controller:
        raise ParameterError(
            f"{CONTROLLER}.sample_time_s = {dt_controller:g} s differs from "
            f"{PLANT}.sample_time_s = {dt_plant:g} s; the controller runs at the plant's "
            "sample time")
    wait = plant.get("bench.wait_for_subscribers", RUN_SENSOR_SUBSCRIBERS)
    if wait < RUN_SENSOR_SUBSCRIBERS:
        raise ParameterError(
            f"{PLANT}.bench.wait_for_subscribers = {wait}: a run starts "
            f"{RUN_SENSOR_SUBSCRIBERS} sensor subscribers (controller, recorder); with fewer "
            "the plant starts before they listen and the bag lacks the run's start")


def write_params_file(scenario: Scenario, path: Path,
                      extra: Mapping[str, Mapping[str, Any]] = {}) -> Path:
    """Write every node's complete, typed parameters as a ROS params file.

    The file holds :attr:`Scenario.sets` (:func:`hyst_common.params.as_tree`,
    nested as a scenario file; the bag keeps it as ``params.yaml``), so the
    values each node declares are the ones :func:`load_scenario` built.

    Parameters
    ----------
    scenario : Scenario
        The checked scenario.
    path : Path
        File to write.
    extra : mapping, optional
        Per-section values by dotted name added on top (e.g. ``use_sim_time``).
    """
    doc = {}
    for section in {**scenario.sets, **extra}:
        tree: dict[str, Any] = {}
        for prefix, built in scenario.sets.get(section, ()):
            tree.update(as_tree(built, prefix))
        if "use_sim_time" in scenario.resolved.get(section, {}):
            tree["use_sim_time"] = scenario.resolved[section]["use_sim_time"]
        doc[section] = {"ros__parameters": nested(extra.get(section, {}), into=tree)}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def bags_root() -> Path:
    """Default folder of the bags: ``$HYST_BENCH_ROOT/bags``, else ``./bags``."""
    root = os.environ.get("HYST_BENCH_ROOT")
    return Path(root) / "bags" if root else Path("bags")
