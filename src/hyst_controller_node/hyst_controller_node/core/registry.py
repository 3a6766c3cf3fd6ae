"""The controller cores the controller node can run, by name (``controller``).

Each entry pairs a frozen parameter set with the driver that runs it. A
driver offers ``sensor_channels``, ``command_channels``,
``internal_channels``, ``step(t, y) -> (u, internals)``, ``reset()`` and
``set_params(params)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from .force_controller import ForceController, ForceControllerParams
from .open_loop import OpenLoopSine, OpenLoopSineParams
from .pi_feedforward import LatmPiController, LatmPiParams
from .stage_controller import StageController, StageControllerParams


@dataclass(frozen=True)
class ControllerModel:
    """One controller core.

    Attributes
    ----------
    params : type
        Its parameter set.
    driver : callable
        Makes the driver from a parameter set.
    description : str
        One line for the documentation.
    """

    params: type
    driver: Callable[[Any], Any]
    description: str


CONTROLLERS: dict[str, ControllerModel] = {
    "stage": ControllerModel(
        StageControllerParams, StageController,
        "stage position loop: jerk-limited setpoint, PID with acceleration feedforward, "
        "bias force split, nonlinear current compensator"),
    "force": ControllerModel(
        ForceControllerParams, ForceController,
        "fixed-target force loop: reference profile, nonlinear current compensator"),
    "open_loop_sine": ControllerModel(
        OpenLoopSineParams, OpenLoopSine,
        "open-loop stepped-amplitude sine of a current command (LATM characterisation)"),
    "latm_pi": ControllerModel(
        LatmPiParams, LatmPiController,
        "LATM angle loop: PI with anti-windup plus an inverse-hysteresis feedforward "
        "(none, Jiles-Atherton or neural network)"),
}
