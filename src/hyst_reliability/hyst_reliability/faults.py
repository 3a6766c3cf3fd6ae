"""Process-level fault scenarios: kill a node, lose messages, check the bag.

Each scenario starts the bench's nodes as separate processes
(:class:`~hyst_reliability.processes.BenchProcesses`), injects one fault
and returns a :class:`FaultOutcome`: the checks that say whether the bench
behaved as specified, what was measured, and how many messages the bag lost
(announced by the plant, not recorded). ``tests/reliability`` runs each once;
``hyst_reliability`` runs each N times and writes ``docs/RELIABILITY.md``.

Runs use the fixed-target scenario (one amplifier) with 2 ms sampling in
wall-clock mode (a rate this machine sustains) and are cut short by the
fault, so each takes a few seconds. The two stress cases
(:data:`STRESS_FAULTS`) run the whole 32,000-sample force-tracking run in
lockstep under load (a CPU hog on every core) and with the recorder stopped
(SIGSTOP) for 2 s mid-run: the plant's flow control must lose nothing.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from hyst_recorder.bag import iter_raw_messages, read_channel_vectors, read_messages, read_metadata
from hyst_recorder.bag.completeness import bag_completeness
from hyst_recorder.bag.repair import needs_repair, repair_bag
from hyst_reliability.processes import BenchProcesses
from hyst_experiments.scenarios import CONTROLLER, PLANT, RECORDER
from hyst_experiments.summary import summarize
from hyst_recorder.bag.reader import final_statuses
from hyst_common import topics

SCENARIO = "reluctance_force_tracking"
#: Wall-clock runs: 2 ms sampling for plant and controller.
WALLCLOCK = ["hyst_plant.sample_time_s=0.002", "hyst_controller.sample_time_s=0.002"]
#: Bag bytes that show samples are flowing (the first zstd chunks are on disk).
FLOWING_BYTES = 40_000
#: Samples of the stress cases: the scenario's whole run (16 s at 0.5 ms).
STRESS_SAMPLES = 32_000
#: Sample time of the scenario [s].
SAMPLE_TIME_S = 0.0005
#: Truth sample j shows the voltage applied over [t_(j-1), t_j): the command
#: answering sample k drives truth sample k + delay_samples + 1 (delay 1).
APPLIED_OFFSET = 2


@dataclass
class FaultOutcome:
    """What one fault run did.

    Attributes
    ----------
    name : str
        Scenario name.
    checks : dict of str to bool
        Each specified behaviour and whether it held.
    measures : dict of str to float
        Figures of the run (latencies, counts).
    lost : int
        Messages the plant announced that the bag lacks (recorder's
        ``hyst.missing_counts``); -1 when not known: the bag carries no
        announcement, or its recorder's counts are unreadable (then the check
        :data:`COUNTS_READABLE` fails and ``detail`` says why).
    lost_by_topic : dict of str to int
        The same, per topic (only topics that lost any).
    detail : str
        What went wrong, for a failed check.
    """

    name: str
    checks: dict[str, bool] = field(default_factory=dict)
    measures: dict[str, float] = field(default_factory=dict)
    lost: int = 0
    lost_by_topic: dict[str, int] = field(default_factory=dict)
    detail: str = ""

    @property
    def survived(self) -> bool:
        """True when every check held."""
        return bool(self.checks) and all(self.checks.values())

    def failed(self) -> list[str]:
        """Names of the checks that did not hold."""
        return [k for k, v in self.checks.items() if not v]


def _readable(bag: Path) -> bool:
    """The independent ``rosbags`` reader opens the bag and reads every message."""
    # heavy import: rosbags, only for the cross-check
    from rosbags.rosbag2 import Reader
    try:
        with Reader(bag) as reader:
            return reader.message_count > 0 and \
                sum(1 for _ in reader.messages()) == reader.message_count
    except Exception:
        return False


#: The check a fault run fails when its recorder finished the bag but its counts
#: (``hyst.missing_counts``) are unreadable: what the bag lacks is not known.
COUNTS_READABLE = "recorder's counts readable"


def _lost(bag: Path, controller_killed: bool = False, out: FaultOutcome | None = None) -> int:
    """Messages announced by the plant that the bag lacks; -1 when not known.

    The recorder's counts (``hyst.missing_counts``) as
    :func:`~hyst_recorder.bag.completeness.bag_completeness` reads them; -1
    when the recorder wrote none or they are unreadable. With ``out``, its
    ``lost_by_topic`` is filled in too, and unreadable counts fail its check
    :data:`COUNTS_READABLE` with the reason in its ``detail`` (a corrupt
    bag, not one without an announcement).

    The recorder expects one ``/controller/internals`` message per command;
    a controller killed between publishing a command and its internals never
    sends the last one, so with ``controller_killed`` one missing internals
    message is not a loss.
    """
    completeness = bag_completeness(bag)
    if not completeness.counts_readable:
        if out is not None:
            out.checks[COUNTS_READABLE] = False
            out.detail = "; ".join(filter(None, [out.detail, completeness.reason]))
        return -1
    if not completeness.by_recorder:
        return -1
    missing = dict(completeness.missing)
    if controller_killed and missing.get(topics.INTERNALS) == 1:
        del missing[topics.INTERNALS]
    if out is not None:
        out.lost_by_topic = missing
    return sum(missing.values())


def _dt_ns(bag: Path) -> int:
    t = read_channel_vectors(bag, topics.SENSORS).t_ns
    return int(t[1] - t[0])


def controller_killed_wallclock(workdir: Path) -> FaultOutcome:
    """SIGKILL the controller mid-run in wall-clock mode.

    Specified: the amplifier is at 0 V from the first sample the missing
    command should have driven (``missed_command_policy: safe``), the run
    ends with ``command_timeout`` (exit 4) after
    ``bench.max_missed_commands`` misses, the bag is complete and readable.
    """
    out = FaultOutcome("controller killed (wall clock)")
    with BenchProcesses(SCENARIO, WALLCLOCK + ["hyst_plant.duration_s=4.0",
                                               "hyst_plant.bench.max_missed_commands=100"],
                        workdir, "wallclock") as b:
        flowing = b.wait_for_bag_bytes(FLOWING_BYTES, 30)
        b.signal(CONTROLLER, signal.SIGKILL)
        plant = b.wait(PLANT, 15)
        recorder = b.wait(RECORDER, 15)
    out.checks["samples flowed before the kill"] = flowing
    out.checks["plant exit code 4 (command_timeout)"] = plant == 4
    # exit 5 (incomplete) when the controller died between a command and its internals
    # (see _lost); 1 would be a bag it could not write
    out.checks["recorder finished the bag"] = recorder in (0, topics.EXIT_INCOMPLETE)
    out.checks["bag readable by rosbags"] = _readable(b.bag)
    if not out.checks["bag readable by rosbags"]:
        return out
    status = final_statuses(b.bag).get("hyst_plant", {})
    out.checks["final state command_timeout"] = status.get("state") == topics.STATE_TIMEOUT
    dt = _dt_ns(b.bag)
    commands = read_channel_vectors(b.bag, topics.COMMAND).t_ns
    out.checks["commands flowed before the kill"] = commands.size > 0
    if not commands.size:
        return out
    k_last = int(commands[-1] // dt)
    truth = read_channel_vectors(b.bag, topics.TRUTH)
    applied = truth.column("amp1_applied_voltage")
    first_safe = k_last + 1 + APPLIED_OFFSET  # the sample the first missing command drives
    after = applied[first_safe:]
    out.checks["0 V from the first unanswered sample on"] = after.size > 0 and bool(
        np.all(after == 0.0))
    out.measures["samples at 0 V before the end"] = float(after.size)
    out.measures["missed commands"] = float(status.get("missed_commands", "nan"))
    out.lost = _lost(b.bag, controller_killed=True, out=out)
    out.checks["no message lost"] = out.lost == 0
    return out


def controller_killed_lockstep(workdir: Path) -> FaultOutcome:
    """SIGKILL the controller mid-run in lockstep.

    Specified: the plant ends with ``command_timeout`` (exit 4) after
    ``bench.command_timeout_s``, its fault names that parameter, and the bag
    holds every sample up to the unanswered one.
    """
    out = FaultOutcome("controller killed (lockstep)")
    timeout = 0.5
    with BenchProcesses(SCENARIO, ["hyst_plant.duration_s=3.0",
                                   f"hyst_plant.bench.command_timeout_s={timeout}"],
                        workdir, "lockstep") as b:
        flowing = b.wait_for_bag_bytes(FLOWING_BYTES, 30)
        t_kill = b.signal(CONTROLLER, signal.SIGKILL)
        plant = b.wait(PLANT, 15)
        t_end = time.monotonic()
        recorder = b.wait(RECORDER, 15)
    out.checks["samples flowed before the kill"] = flowing
    out.checks["plant exit code 4 (command_timeout)"] = plant == 4
    # see controller_killed_wallclock
    out.checks["recorder finished the bag"] = recorder in (0, topics.EXIT_INCOMPLETE)
    out.checks["bag readable by rosbags"] = _readable(b.bag)
    if not out.checks["bag readable by rosbags"]:
        return out
    status = final_statuses(b.bag).get("hyst_plant", {})
    out.checks["fault names bench.command_timeout_s"] = \
        "bench.command_timeout_s" in status.get("fault", "")
    # the bag's completeness against these counts is the "no message lost" check
    out.checks["every sample answered but the last"] = \
        int(status.get("samples", -1)) == int(status.get("commands", -1)) + 1
    out.measures["kill to plant exit [s]"] = t_end - t_kill
    out.lost = _lost(b.bag, controller_killed=True, out=out)
    out.checks["no message lost"] = out.lost == 0
    return out


def plant_killed(workdir: Path) -> FaultOutcome:
    """SIGKILL the plant mid-run (wall clock); the controller's watchdog must see it.

    Specified: within ``sensor_timeout_s`` (plus one watchdog period) of the
    last sensor sample the controller reports ``sensor_timeout`` on
    ``/diagnostics`` and publishes no further command; it keeps running.
    """
    out = FaultOutcome("plant killed")
    timeout = 0.2
    period = min(0.05, timeout / 4)
    with BenchProcesses(SCENARIO, WALLCLOCK + ["hyst_plant.duration_s=4.0",
                                               f"hyst_controller.sensor_timeout_s={timeout}"],
                        workdir, "wallclock") as b:
        flowing = b.wait_for_bag_bytes(FLOWING_BYTES, 30)
        b.signal(PLANT, signal.SIGKILL)
        deadline = time.monotonic() + timeout + 5.0  # generous: the machine may be loaded
        while "output stopped" not in b.log(CONTROLLER) and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(1.0)  # the status reaches the recorder (generous: a loaded machine)
        controller_alive = b.procs[CONTROLLER].poll() is None
        b.signal(RECORDER, signal.SIGINT)  # no final plant status will come: finish now
        b.wait(RECORDER, 15)
    out.checks["samples flowed before the kill"] = flowing
    out.checks["controller still running"] = controller_alive
    out.checks["bag readable by rosbags"] = _readable(b.bag)
    if not out.checks["bag readable by rosbags"]:
        return out
    sensors = [m.publish_time_ns for m in read_messages(b.bag, [topics.SENSORS])]
    commands = [m.publish_time_ns for m in read_messages(b.bag, [topics.COMMAND])]
    out.checks["samples and commands in the bag"] = bool(sensors) and bool(commands)
    if not out.checks["samples and commands in the bag"]:
        return out
    last_sensor, last_command = max(sensors), max(commands)
    reports = [m.publish_time_ns for m in read_messages(b.bag, [topics.DIAGNOSTICS])
               for st in m.message.status if st.name == "hyst_controller"
               and {kv.key: kv.value for kv in st.values}.get("state") == "sensor_timeout"]
    out.checks["controller reported sensor_timeout"] = bool(reports)
    if reports:
        latency = (reports[0] - last_sensor) * 1e-9
        out.measures["detection after the last sample [s]"] = latency
        out.checks[f"detected within sensor_timeout_s + {period:g} s"] = \
            timeout <= latency <= timeout + period + 0.05
    out.checks["no command after the last sample"] = last_command - last_sensor < 0.05e9
    out.lost = -1  # the plant never announced its counts
    return out


def recorder_sigkill(workdir: Path) -> FaultOutcome:
    """SIGKILL the recorder mid-run (lockstep); the bag is read and repaired.

    Specified: the cut bag reads up to its last complete chunk, ``repair``
    makes it a complete bag with the same messages, and they are an unbroken
    prefix of the run (sensor samples 0, 1, ..., n-1).
    """
    out = FaultOutcome("recorder killed (SIGKILL)")
    with BenchProcesses(SCENARIO, ["hyst_plant.duration_s=3.0"], workdir, "lockstep") as b:
        flowing = b.wait_for_bag_bytes(2 * FLOWING_BYTES, 30)
        b.signal(RECORDER, signal.SIGKILL)
        b.wait(RECORDER, 15)
    out.checks["samples flowed before the kill"] = flowing
    out.checks["the cut bag needs repair"] = needs_repair(b.bag)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        readable = sum(1 for _ in iter_raw_messages(b.bag))
    report = repair_bag(b.bag)
    out.checks["repair made it complete"] = bool(report.repaired) and not needs_repair(b.bag)
    out.checks["bag readable by rosbags"] = _readable(b.bag)
    meta = read_metadata(b.bag)
    out.checks["repaired bag keeps every readable message"] = meta["message_count"] == readable
    t = read_channel_vectors(b.bag, topics.SENSORS).t_ns
    out.checks["sensor samples an unbroken prefix"] = t.size > 0 and bool(
        np.all(t == np.arange(t.size) * (t[1] - t[0])))
    out.measures["messages kept"] = float(readable)
    out.lost = -1  # the recorder died: nothing announced
    return out


def message_loss(workdir: Path, drop_probability: float = 0.05) -> FaultOutcome:
    """Best-effort QoS with commands dropped by fault injection, wall clock.

    Specified: the plant holds the last command over every sample it missed
    (``missed_command_policy: hold``), counts the misses, finishes the run,
    and the counts appear in the bag and in the summary.
    """
    out = FaultOutcome(f"message loss (best effort, {drop_probability:.0%} dropped)")
    sets = WALLCLOCK + [
        "hyst_plant.duration_s=0.5", "hyst_plant.bench.missed_command_policy=hold",
        # the drops and a loaded machine's misses are counted, not limited, here
        "hyst_plant.bench.max_missed_fraction=1.0",
        "hyst_plant.bench.qos_reliable=false", "hyst_controller.qos_reliable=false",
        "hyst_recorder.qos_reliable=false",
        f"hyst_controller.fault_injection.drop_probability={drop_probability}",
        "hyst_controller.fault_injection.seed=1"]
    with BenchProcesses(SCENARIO, sets, workdir, "wallclock") as b:
        plant = b.wait(PLANT, 30)
        recorder = b.wait(RECORDER, 15)
    out.checks["plant finished (exit 0)"] = plant == 0
    out.checks["recorder finished the bag"] = recorder is not None
    out.checks["bag readable by rosbags"] = _readable(b.bag)
    if not out.checks["bag readable by rosbags"]:
        return out
    summary = summarize(b.bag, "/controller/internals:ref_force",
                        "/bench/truth:actuator1_force", "N")
    missed = summary.counters.get("missed_commands", -1)
    dropped = summary.counters.get("controller_dropped_commands", -1)
    out.checks["misses and drops in the summary"] = missed >= 0 and dropped >= 0
    out.checks["every drop counted as a miss"] = 0 < dropped <= missed
    dt = _dt_ns(b.bag)
    cmd = read_channel_vectors(b.bag, topics.COMMAND)
    commanded = dict(zip((cmd.t_ns // dt).tolist(), cmd.column("amp1_voltage").tolist()))
    applied = read_channel_vectors(b.bag, topics.TRUTH).column("amp1_applied_voltage").tolist()
    held = violations = 0
    for j in range(APPLIED_OFFSET + 1, len(applied)):
        u = commanded.get(j - APPLIED_OFFSET)
        if u is not None and applied[j] == u:
            continue
        if applied[j] == applied[j - 1]:
            held += 1
        else:
            violations += 1
    out.checks["missed samples hold the last command"] = violations == 0 and held > 0
    out.measures.update({"missed commands": float(missed), "dropped commands": float(dropped),
                         "held samples": float(held), "overruns": float(
                             summary.counters.get("overruns", -1))})
    out.lost = _lost(b.bag, out=out)
    return out


def nominal_lockstep(workdir: Path) -> FaultOutcome:
    """No fault: the baseline lockstep run, for the messages-lost count.

    Specified: the run finishes (exit 0), the bag holds every message the
    plant announced, and the summary reports the round-trip latency.
    """
    out = FaultOutcome("no fault (lockstep baseline)")
    with BenchProcesses(SCENARIO, ["hyst_plant.duration_s=0.25"], workdir, "lockstep") as b:
        plant = b.wait(PLANT, 60)
        recorder = b.wait(RECORDER, 15)
    out.checks["plant finished (exit 0)"] = plant == 0
    # exit 5: finished with messages missing (counted by "no message lost")
    out.checks["recorder finished the bag"] = recorder in (0, topics.EXIT_INCOMPLETE)
    out.checks["bag readable by rosbags"] = _readable(b.bag)
    if out.checks["bag readable by rosbags"]:
        out.lost = _lost(b.bag, out=out)
        out.checks["no message lost"] = out.lost == 0
        try:
            rtt = summarize(b.bag, "/controller/internals:ref_force",
                            "/bench/truth:actuator1_force", "N").round_trip_s
        except KeyError as e:  # the bag lacks a topic the summary needs (counted as lost)
            out.detail = f"summary failed: {e}"
            rtt = {}
        out.checks["summary reports the round trip"] = set(rtt) == {"mean", "p99", "max"} \
            and 0 < rtt["mean"] <= rtt["max"] and 0 < rtt["p99"] <= rtt["max"]
        # (the mean may exceed the p99: one stall of a loaded machine weighs on the mean only)
        out.measures.update({f"round trip {k} [ms]": v * 1e3 for k, v in rtt.items()})
    return out


@contextlib.contextmanager
def cpu_hogs(n: int | None = None):
    """``n`` busy-looping processes (default: one per core) for the ``with`` block."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(n or os.cpu_count() or 1)]
    try:
        yield hogs
    finally:
        for h in hogs:
            h.kill()
            h.wait()


def _stress_checks(out: FaultOutcome, b: BenchProcesses, samples: int, plant: int | None,
                   recorder: int | None, controller: int | None) -> None:
    """The lossless-lockstep checks of a stress case (counted per topic from the bag)."""
    out.checks["plant finished (exit 0)"] = plant == 0
    out.checks["recorder finished the bag (exit 0)"] = recorder == 0
    out.checks["controller exited by itself (exit 0)"] = controller == 0
    out.checks["bag readable by rosbags"] = _readable(b.bag)
    if not out.checks["bag readable by rosbags"]:
        return
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in read_metadata(b.bag)["topics_with_message_count"]}
    short = {t: samples - counts.get(t, 0) for t in topics.PER_SAMPLE_TOPICS
             if counts.get(t, 0) != samples}
    out.checks[f"{samples} messages on every per-sample topic"] = not short
    out.lost = _lost(b.bag, out=out)
    for t, n in short.items():  # counted from the bag, whatever the recorder announced
        out.lost_by_topic[t] = max(out.lost_by_topic.get(t, 0), n)
    out.lost = max(out.lost, sum(out.lost_by_topic.values()))
    out.checks["no message lost"] = out.lost == 0
    status = final_statuses(b.bag).get("hyst_plant", {})
    out.measures["loop wall [s]"] = float(status.get("loop_wall_s", "nan"))
    out.measures["samples held for the recorder"] = float(status.get("held_samples", "nan"))
    for node, who in ((RECORDER, "recorder"), (PLANT, "plant")):  # bounded memory
        if node in b.max_rss_kib:
            out.measures[f"{who} peak memory [MiB]"] = b.max_rss_kib[node] / 1024


def lockstep_cpu_hogs(workdir: Path, samples: int = STRESS_SAMPLES) -> FaultOutcome:
    """The force-tracking run in lockstep (process mode) with a CPU hog on every core.

    Specified: the run finishes (exit 0) and the bag holds every message of
    every per-sample topic (``/clock``, sensors, truth, command, internals:
    one per sample), counted from the bag; the controller exits by itself.
    """
    out = FaultOutcome(f"lockstep, {samples} samples, a CPU hog on every core")
    with cpu_hogs(), BenchProcesses(
            SCENARIO, [f"hyst_plant.duration_s={samples * SAMPLE_TIME_S:g}"], workdir,
            "lockstep") as b:
        plant = b.wait(PLANT, 30 + samples * 0.01)
        recorder = b.wait(RECORDER, 30)
        controller = b.wait(CONTROLLER, 15)
    _stress_checks(out, b, samples, plant, recorder, controller)
    return out


def lockstep_recorder_stopped(workdir: Path, samples: int = STRESS_SAMPLES,
                              stop_s: float = 2.0) -> FaultOutcome:
    """The force-tracking run in lockstep with the recorder stopped (SIGSTOP) for 2 s mid-run.

    Specified: the plant waits for the stopped recorder (flow control), the
    run finishes (exit 0) once it is continued (SIGCONT), and the bag holds
    every message of every per-sample topic, counted from the bag; the
    controller exits by itself.
    """
    out = FaultOutcome(f"lockstep, {samples} samples, recorder stopped {stop_s:g} s mid-run")
    with BenchProcesses(SCENARIO, [f"hyst_plant.duration_s={samples * SAMPLE_TIME_S:g}"],
                        workdir, "lockstep") as b:
        flowing = b.wait_for_bag_bytes(FLOWING_BYTES, 30)
        b.signal(RECORDER, signal.SIGSTOP)
        time.sleep(stop_s)
        b.signal(RECORDER, signal.SIGCONT)
        plant = b.wait(PLANT, 30 + samples * 0.01)
        recorder = b.wait(RECORDER, 30)
        controller = b.wait(CONTROLLER, 15)
    out.checks["samples flowed before the stop"] = flowing
    _stress_checks(out, b, samples, plant, recorder, controller)
    if out.checks.get("bag readable by rosbags"):
        out.checks[f"the plant waited for the stopped recorder (loop wall >= {stop_s:g} s)"] = \
            out.measures["loop wall [s]"] >= stop_s
    return out


#: The stress cases (``hyst_reliability --stress-repeat``; short runs in the test suite).
STRESS_FAULTS = ("lockstep_cpu_hogs", "lockstep_recorder_stopped")

#: Every fault scenario, by the name the report uses.
FAULTS: dict[str, Callable[[Path], FaultOutcome]] = {
    "nominal_lockstep": nominal_lockstep,
    "controller_killed_wallclock": controller_killed_wallclock,
    "controller_killed_lockstep": controller_killed_lockstep,
    "plant_killed": plant_killed,
    "recorder_sigkill": recorder_sigkill,
    "message_loss": message_loss,
    "lockstep_cpu_hogs": lockstep_cpu_hogs,
    "lockstep_recorder_stopped": lockstep_recorder_stopped,
}
