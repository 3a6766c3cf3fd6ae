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
#: Recorder -> plant: how far the recorder has recorded (lockstep flow control; not
#: recorded). ``diagnostic_msgs/KeyValue``: ``key`` the recorder's node name, ``value``
#: the samples it holds on every per-sample topic (see :func:`recorded_samples`).
RECORDER_PROGRESS = "/bench/recorder_progress"
#: History depth of the progress topic (a newer progress supersedes an older one).
RECORDER_PROGRESS_DEPTH = 10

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
#: Wall clock: the run ended with more missed commands than ``bench.max_missed_fraction``.
STATE_MISSED_COMMANDS = "missed_commands"
#: Lockstep: the recorder did not record the window behind the plant within
#: ``bench.recorder_timeout_s``.
STATE_RECORDER_TIMEOUT = "recorder_timeout"
#: A publisher the run did not start sends on a topic the node depends on
#: (:mod:`hyst_common.publishers`).
STATE_FOREIGN = "foreign_publisher"
#: Not a plant state: a run (or bag) that lacks messages the plant announced.
STATE_INCOMPLETE = "incomplete"
#: The name of the plant's status in /diagnostics.
PLANT_STATUS = "hyst_plant"
#: The plant's states that end a run.
FINAL_STATES = frozenset({STATE_FINISHED, STATE_SAFE_STOP, STATE_TIMEOUT,
                          STATE_MISSED_COMMANDS, STATE_RECORDER_TIMEOUT, STATE_FOREIGN})

#: Exit codes of a run (the nodes, the runner and the bag tools use them): 0 finished,
#: 1 failure, 2 invalid scenario or parameter, 3 safe stop, 4 command timeout,
#: 5 incomplete (the bag lacks messages; also a ``recorder_timeout`` run, which lacks
#: the rest of its samples), 6 too many missed commands (wall clock), 7 a foreign
#: publisher on the run's topics; 129/130/143 SIGHUP/SIGINT/SIGTERM.
EXIT_FINISHED, EXIT_FAILURE, EXIT_INVALID = 0, 1, 2
EXIT_SAFE_STOP, EXIT_TIMEOUT, EXIT_INCOMPLETE, EXIT_MISSED_COMMANDS = 3, 4, 5, 6
EXIT_FOREIGN = 7
#: The exit code of each final plant state (any other: :data:`EXIT_FAILURE`).
STATE_EXIT_CODES = {STATE_FINISHED: EXIT_FINISHED, STATE_SAFE_STOP: EXIT_SAFE_STOP,
                    STATE_TIMEOUT: EXIT_TIMEOUT, STATE_MISSED_COMMANDS: EXIT_MISSED_COMMANDS,
                    STATE_RECORDER_TIMEOUT: EXIT_INCOMPLETE, STATE_INCOMPLETE: EXIT_INCOMPLETE,
                    STATE_FOREIGN: EXIT_FOREIGN}
#: The codes an incomplete bag overrides (the run ended so, but its record lacks data);
#: 1 (failure), 2 (invalid parameter) and 7 (foreign publisher) say more and stay.
INCOMPLETE_OVERRIDES = (EXIT_FINISHED, EXIT_SAFE_STOP, EXIT_TIMEOUT, EXIT_MISSED_COMMANDS)


def run_exit_code(code: int, incomplete: bool) -> int:
    """The exit code of a run, a recorder or a bag tool, given whether its bag is incomplete.

    ``incomplete`` (5) overrides ``code`` when ``code`` is one of
    :data:`INCOMPLETE_OVERRIDES` (0, 3, 4, 6), and leaves 1, 2 and 7 as they are.
    """
    return EXIT_INCOMPLETE if incomplete and code in INCOMPLETE_OVERRIDES else code

#: The per-sample topics: one message per sample (``/clock`` in lockstep only) or per
#: answered sample (the controller's).
PER_SAMPLE_TOPICS = (CLOCK, SENSORS, TRUTH, COMMAND, INTERNALS)


def expected_counts(values: dict[str, str]) -> dict[str, int]:
    """Messages per topic that the plant's final status announces.

    ``/bench/sensors`` and ``/bench/truth``: ``samples``; ``/clock``:
    ``clock_messages`` (0 in wall clock), or ``samples`` when absent;
    ``/bench/command`` and ``/controller/internals``: ``commands``. A count
    that is missing or not an integer is left out.
    """
    def integer(key: str) -> int | None:
        try:
            return int(values[key])
        except (KeyError, ValueError):
            return None

    samples, clock, commands = (integer(k) for k in ("samples", "clock_messages", "commands"))
    out: dict[str, int] = {}
    if samples is not None:
        out[SENSORS] = out[TRUTH] = samples
        out[CLOCK] = samples if clock is None else clock
    if commands is not None:
        out[COMMAND] = out[INTERNALS] = commands
    return out


def recorded_samples(counts: dict[str, int], clock: bool) -> int:
    """Samples a recorder holds on every per-sample topic: its progress.

    Parameters
    ----------
    counts : dict of str to int
        Messages recorded per topic.
    clock : bool
        Count ``/clock`` too (lockstep; in wall clock it is not published).
    """
    return min(counts.get(t, 0) for t in PER_SAMPLE_TOPICS if clock or t != CLOCK)


#: The name of the controller's status in /diagnostics, and its state once the plant
#: has ended the run (its last status of a run).
CONTROLLER_STATUS = "hyst_controller"
STATE_PLANT_ENDED = "plant_ended"
