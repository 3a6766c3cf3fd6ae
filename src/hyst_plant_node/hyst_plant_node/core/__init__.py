"""Pure plant core of the reluctance-actuator bench (no rclpy).

Modules: :mod:`.amplifier` (voltage to current), :mod:`.lambert_w` (hysteresis
operator), :mod:`.reluctance` (force law, stage and end stops),
:mod:`.sensors` (readings with explicit noise), :mod:`.plant` (the
discrete-time system and its parameters), :mod:`.simulator` (the stateful
driver shared by the ROS node and the batch loop).
"""

from .plant import ReluctancePlantParams
from .simulator import PlantSimulator

__all__ = ["PlantSimulator", "ReluctancePlantParams"]
