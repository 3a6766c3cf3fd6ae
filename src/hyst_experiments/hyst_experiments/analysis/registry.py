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

from hyst_recorder.bag.reader import bag_parameters
from hyst_recorder.bag.stream import BagError
from hyst_common.params import shown

#: Experiment type -> module that analyses it.
ANALYSES: dict[str, str] = {
    "force_tracking": "hyst_experiments.analysis.reluctance",
    "stage_move": "hyst_experiments.analysis.reluctance",
    "characterisation": "hyst_experiments.analysis.latm",
    "latm_sine": "hyst_experiments.analysis.latm_control",
    "latm_steps": "hyst_experiments.analysis.latm_control",
}


def analysis_module(kind: str) -> ModuleType:
    """The module that analyses experiments of type ``kind``."""
    try:
        return importlib.import_module(ANALYSES[kind])
    except KeyError:
        raise KeyError(f"no analysis for experiment type {kind!r}; known: "
                       f"{', '.join(sorted(ANALYSES)) or 'none'}") from None



def experiment_parameter(bag: Path, name: str) -> str:
    """A text parameter of the bag's ``hyst_experiment`` section, "" when absent.

    Raises
    ------
    BagError
        When the value is not text.
    """
    value = bag_parameters(bag).get("hyst_experiment", {}).get(name, "")
    if not isinstance(value, str):
        raise BagError(f"{Path(bag) / 'params.yaml'}: hyst_experiment.{name} = {shown(value)} "
                       "is not text")
    return value


def experiment_type(bag: Path) -> str:
    """The experiment type of a bag (``hyst_experiment.analysis``), "" when unknown."""
    return experiment_parameter(bag, "analysis")
