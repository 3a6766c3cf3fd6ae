"""The controller cores the controller node can run, by name (``controller``).

Each entry pairs a frozen parameter set with the driver that runs it. A
driver offers ``sensor_channels``, ``command_channels``,
``internal_channels``, ``step(t, y) -> (u, internals)``, ``reset()`` and
``set_params(params)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from hyst_common.params import describe

from .force_controller import ForceController, ForceControllerParams
from .lssvm_loop import LssvmLoop, LssvmLoopParams
from .latm_open_loop import OpenLoopSine, OpenLoopSineParams
from .open_loop_signal import OpenLoopSignal, OpenLoopSignalParams
from .phaser_loop import PhaserLoop, PhaserLoopParams
from .pi_feedforward import LatmPiController, LatmPiParams
from .pseudo_control import PseudoControlParams, PseudoController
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
    "open_loop_signal": ControllerModel(
        OpenLoopSignalParams, OpenLoopSignal,
        "open-loop drive signal (sine, stepped sine, steps, reversals, ...) on configurable "
        "SISO channels (hysteretic stage characterisation)"),
    "lssvm_loop": ControllerModel(
        LssvmLoopParams, LssvmLoop,
        "SISO displacement loop: inverse LS-SVM feedforward with stop-operator memory plus an "
        "RST (pole placement) or incremental PID feedback (LS-SVM paper)"),
    "pseudo_control": ControllerModel(
        PseudoControlParams, PseudoController,
        "SISO pseudo-control with an adaptive neural estimator of the residual on (v, h[v]), "
        "or the paper's PID (hysteretic-operator paper)"),
    "phaser": ControllerModel(
        PhaserLoopParams, PhaserLoop,
        "SISO loop through a constant or amplitude-dependent (variable) phaser lead filter, "
        "with feedforward and incremental PID (Cruz-Hernandez and Hayward)"),
    "latm_pi": ControllerModel(
        LatmPiParams, LatmPiController,
        "LATM angle loop: PI with anti-windup plus an inverse-hysteresis feedforward "
        "(none, Jiles-Atherton or neural network)"),
}


#: The parameter whose choices are a controller's variants (one compiled path each).
VARIANT_PARAMETER = "compensation"

def controller_variants(controller: str) -> list[str]:
    """``compensation=...`` overrides of a controller, or one empty variant."""
    for info in describe(CONTROLLERS[controller].params):
        if info.name == VARIANT_PARAMETER and info.choices:
            return [f"{VARIANT_PARAMETER}={c}" for c in info.choices]
    return [""]
