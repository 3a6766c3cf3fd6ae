"""Parameters of the controller node that are not control laws (no rclpy)."""

from __future__ import annotations

from hyst_controller_node.core.registry import CONTROLLERS
from hyst_interfaces.params import param, parameter_set


@parameter_set
class ControllerNodeParams:
    """Which controller runs and how it talks (top-level parameters)."""

    controller: str = param("stage", "controller core", choices=tuple(CONTROLLERS))
    qos_reliable: bool = param(True, "reliable (true) or best-effort bench topics")
    qos_depth: int = param(1000, "history depth of the bench topics", "", 1, 100000)
