"""The plant models the emulator can run, by name (the node's ``plant`` parameter).

Each entry pairs a frozen parameter set with the simulator that runs it. A
simulator offers the driver interface the node and the batch path use:
``sensor_channels``, ``command_channels``, ``truth_channels``, ``k``,
``t_ns``, ``dt_ns``, ``n_samples``, ``measure()``, ``truth()``,
``advance(u)``, ``safe_state``, ``fault``, ``bad_commands`` and
``enter_safe_state(reason)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from .hysteretic_stage import HystereticStageParams, HystereticStageSimulator
from .latm import LatmPlantParams, LatmSimulator
from .plant import ReluctancePlantParams
from .simulator import PlantSimulator


@dataclass(frozen=True)
class PlantModel:
    """One plant model.

    Attributes
    ----------
    params : type
        Its parameter set (a :func:`~hyst_common.params.parameter_set`).
    simulator : callable
        Makes the simulator from a parameter set.
    description : str
        One line for the documentation.
    """

    params: type
    simulator: Callable[[Any], Any]
    description: str


PLANT_MODELS: dict[str, PlantModel] = {
    "reluctance": PlantModel(
        ReluctancePlantParams, PlantSimulator,
        "EI reluctance actuators with Lambert-W hysteresis: a moving stage or a fixed "
        "target with a load cell (Liu et al. 2014)"),
    "latm": PlantModel(
        LatmPlantParams, LatmSimulator,
        "limited-angle torque motor: current amplifier, backlash dispersion, Jiles-Atherton "
        "hysteresis, rotor, incremental encoder (ja_nn paper)"),
    "hysteretic_stage": PlantModel(
        HystereticStageParams, HystereticStageSimulator,
        "SISO hysteretic stage: drive amplifier, Prandtl-Ishlinskii / Bouc-Wen / backlash-sum "
        "hysteresis, second-order resonance, displacement sensor (piezo stage of the LS-SVM "
        "paper, example plant of the hysteretic-operator paper)"),
}
