"""Experiment types and where their analysis lives.

A scenario names its type in ``hyst_experiment.analysis``; the runner copies
the run's parameters into the bag (``params.yaml``), so every tool finds the
type of a bag there. Each entry names the module that analyses that type;
the module provides

``metrics(bag: Path) -> dict``
    The experiment's figures, computed from the bag alone (SI units, plain
    JSON-serialisable values).
``plots(bag: Path, out_dir: Path) -> list[Path]``
    The experiment's figures as PNG files.

Modules are imported on use, so a type's dependencies load only when a bag
of that type is analysed.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType

import yaml

#: Experiment type -> module that analyses it.
ANALYSES: dict[str, str] = {
    "force_tracking": "hyst_bringup.analysis.reluctance",
    "stage_move": "hyst_bringup.analysis.reluctance",
    "characterisation": "hyst_bringup.analysis.latm",
    "latm_sine": "hyst_bringup.analysis.latm_control",
    "latm_steps": "hyst_bringup.analysis.latm_control",
}


def analysis_module(kind: str) -> ModuleType:
    """The module that analyses experiments of type ``kind``."""
    try:
        return importlib.import_module(ANALYSES[kind])
    except KeyError:
        raise KeyError(f"no analysis for experiment type {kind!r}; known: "
                       f"{', '.join(sorted(ANALYSES)) or 'none'}") from None


def bag_parameters(bag: Path) -> dict:
    """The parameters of the run recorded in ``bag`` (its ``params.yaml``), by node."""
    path = Path(bag) / "params.yaml"
    if not path.exists():
        return {}
    # libyaml's safe loader when the wheel has it: a tenth of the pure-Python time
    doc = yaml.load(path.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader)) or {}
    return {node: body.get("ros__parameters", {}) for node, body in doc.items()}


def experiment_type(bag: Path) -> str:
    """The experiment type of a bag (``hyst_experiment.analysis``), "" when unknown."""
    return bag_parameters(bag).get("hyst_experiment", {}).get("analysis", "")
