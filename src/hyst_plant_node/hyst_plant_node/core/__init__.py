"""Pure plant cores of the benches (no rclpy).

Modules: :mod:`.amplifier` (voltage to current), :mod:`.backlash`
(play operator), :mod:`.reluctance` (force law, stage and end stops),
:mod:`.sensors` (readings with explicit noise), :mod:`.plant` (the
reluctance bench as a discrete-time system and its parameters),
:mod:`.latm` (the limited-angle torque motor bench), :mod:`.hysteresis`
(every hysteresis model: Prandtl-Ishlinskii, Bouc-Wen, backlash sum, Preisach,
Lambert-W, Jiles-Atherton), :mod:`.hysteretic_stage`
(the SISO hysteretic stage: piezo preset, backlash-sum example), :mod:`.simulator` (the
stateful drivers shared by the ROS node and the batch loop),
:mod:`.registry` (the plant models by name).
"""

from .latm import LatmPlantParams, LatmSimulator
from .plant import ReluctancePlantParams
from .simulator import PlantSimulator

__all__ = ["LatmPlantParams", "LatmSimulator", "PlantSimulator", "ReluctancePlantParams"]
