"""Topic names, message types, QoS and channel names of the bench.

Channel map
-----------
Sensor, command, truth and controller-internal vectors travel as
``sensor_msgs/msg/JointState`` used as a stamped, named channel vector:
``name[i]`` is the channel, ``position[i]`` its value in SI units,
``velocity`` and ``effort`` stay empty. ``header.stamp`` is the sample time;
a command carries the stamp of the sensor sample it answers.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Simulated time, published by the plant in lockstep mode.
CLOCK = "/clock"
#: Plant -> controller: what the bench's sensors read at the sample time.
SENSORS = "/bench/sensors"
#: Controller -> plant: amplifier command voltages answering one sample.
COMMAND = "/bench/command"
#: Plant: the emulator's true state (for analysis only; no controller reads it).
TRUTH = "/bench/truth"
#: Controller: its internals (reference, force demand, currents, ...).
INTERNALS = "/controller/internals"
#: Both nodes: status, counters and run state as diagnostic_msgs.
DIAGNOSTICS = "/diagnostics"

JOINT_STATE = "sensor_msgs/msg/JointState"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"

#: Every bench topic with its type, as the recorder subscribes to them.
BENCH_TOPICS: dict[str, str] = {
    CLOCK: CLOCK_TYPE,
    SENSORS: JOINT_STATE,
    COMMAND: JOINT_STATE,
    TRUTH: JOINT_STATE,
    INTERNALS: JOINT_STATE,
    DIAGNOSTICS: DIAGNOSTIC_ARRAY,
}


@dataclass(frozen=True)
class QosSpec:
    """The QoS of the bench topics, in ROS terms.

    Attributes
    ----------
    reliable : bool
        Reliable (True) or best-effort delivery.
    depth : int
        History depth (KEEP_LAST); deep enough that a recorder running a
        little behind the loop loses nothing.
    """

    reliable: bool = True
    depth: int = 1000


# Channel names. Values are SI: m, m/s^2, rad, A, N, V.
ENCODER_POSITION = "encoder_position"        # m, stage position (quantised)
ACCELEROMETER = "accelerometer"              # m/s^2, stage acceleration
COIL1_CURRENT = "coil1_current"              # A, current sense of coil 1
COIL2_CURRENT = "coil2_current"              # A, current sense of coil 2
LOAD_CELL_FORCE = "load_cell_force"          # N, force on the fixed target
AMP1_VOLTAGE = "amp1_voltage"                # V, command of amplifier 1
AMP2_VOLTAGE = "amp2_voltage"                # V, command of amplifier 2
ENCODER_ANGLE = "encoder_angle"              # rad, LATM shaft angle (incremental encoder)
CURRENT_CLAMP = "current_clamp"              # A, LATM coil current (current clamp)
AMP_VOLTAGE = "amp_voltage"                  # V, command of the LATM current amplifier
DISPLACEMENT = "displacement"                # m, output of a hysteretic stage (e.g. capacitive sensor)
DRIVE_VOLTAGE = "drive_voltage"              # V, input of a hysteretic stage (e.g. piezo amplifier)

# Run states published on /diagnostics by the plant (key "state").
STATE_RUNNING = "running"
STATE_FINISHED = "finished"
STATE_SAFE_STOP = "safe_stop"
STATE_TIMEOUT = "command_timeout"
#: A publisher the run did not start sends on a topic the node depends on
#: (:mod:`hyst_interfaces.publishers`).
STATE_FOREIGN = "foreign_publisher"
#: The name of the plant's status in /diagnostics.
PLANT_STATUS = "hyst_plant"
#: The plant's states that end a run.
FINAL_STATES = frozenset({STATE_FINISHED, STATE_SAFE_STOP, STATE_TIMEOUT, STATE_FOREIGN})
#: The name of the controller's status in /diagnostics, and its state once the plant
#: has ended the run (its last status of a run).
CONTROLLER_STATUS = "hyst_controller"
STATE_PLANT_ENDED = "plant_ended"
