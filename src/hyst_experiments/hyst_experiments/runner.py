"""``hyst_experiment``: run a scenario through the node graph and summarise it.

The runner loads and checks a scenario (see :mod:`hyst_experiments.scenarios`),
writes the complete parameters of every node to one params file, and runs
the plant, the controller and the recorder

* ``--launch process``: as three processes started like ``ros2 run`` would
  (``lib/<pkg>/<executable> --ros-args --params-file ...``), or
* ``--launch composed``: as three nodes in this process on one executor;
  the recorder takes the plant's and the controller's messages from a
  :class:`~hyst_common.ros_edge.LocalTap` (function calls, lossless, in
  publishing order), the plant and the controller talk through DDS.

``--executor`` (or the scenario's ``executor``) chooses the rclpy executor:
the one executor of the composed mode, or the executor of the plant and
controller processes (the recorder process keeps the SingleThreadedExecutor:
under rclpy 7.1's EventsExecutor a recorder in its own process loses
messages of a bench run).

Unless ``ROS_DOMAIN_ID`` is set, the run reserves a ROS domain id that no
other bench run on this machine holds (:mod:`hyst_common.domains`), with
localhost-only discovery, so concurrent runs never see each other's topics;
a preset ``ROS_DOMAIN_ID`` is reserved the same way, and refused when a
live run holds it. The node processes inherit the reservation (the id stays
reserved until the last of them is gone) and die with the runner (SIGTERM
when it dies, even by SIGKILL: ``PR_SET_PDEATHSIG``). It waits for the
plant to end the run and the recorder to finish the bag, stops the
controller, and prints a summary read back from the bag (``--json`` for
machines). A recorder that did not finish its bag (stopped or killed) is
continued and stopped, and its bag repaired (:mod:`hyst_recorder.bag.repair`);
a bag that lacks messages gives the state ``incomplete``. Exit codes
(:data:`hyst_common.topics.STATE_EXIT_CODES`): 0 finished, 1 failure
(also a plant killed by a signal, named in a line, and a bag that cannot be
read, e.g. a ``metadata.yaml`` that does not parse: it fails a run that
ended 0, 3, 4, 5 or 6, while 2, 7 and the signals stand), 2 invalid scenario or
parameter, 3 the plant ended in its safe state, 4 a command timed out (also
a controller killed by a signal: the plant's timeout ends the run), 5
incomplete (the bag lacks messages; this overrides 0, 3, 4 and 6:
:func:`hyst_common.topics.run_exit_code`), 6 wall
clock: more missed commands than ``bench.max_missed_fraction``, 7 a foreign
publisher on the run's topics, 129, 130 or 143 stopped by SIGHUP, SIGINT or
SIGTERM (the
bag is finished).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from ament_index_python.packages import get_package_prefix
import rclpy

from hyst_recorder.bag.repair import needs_repair, repair_bag
from hyst_recorder.bag.stream import BagError
from hyst_recorder.bag.writer import bag_name_problem
from hyst_experiments.scenarios import (CONTROLLER, PLANT, RECORDER,
                                    Scenario, bags_root, load_scenario,
                                    write_params_file)
from hyst_experiments.summary import summarize
from hyst_recorder.bag.reader import final_statuses, status_history
from hyst_controller_node.core.current_compensation import COMPENSATION_KINDS
from hyst_common import topics
from hyst_common.console import console_main
from hyst_common.domains import DomainBusy, DomainReservation, isolate_run
from hyst_common.params import ParameterError, shown
from hyst_common.ros_edge import LocalTap, make_executor, ros_session, spin_some
from hyst_controller_node.controller_node import ControllerNode
from hyst_plant_node.plant_node import PlantNode
from hyst_recorder.bag import read_metadata
from hyst_recorder.recorder_node import RecorderNode

EXIT_FAILURE, EXIT_INVALID, EXIT_INCOMPLETE, EXIT_FOREIGN = (
    topics.EXIT_FAILURE, topics.EXIT_INVALID, topics.EXIT_INCOMPLETE, topics.EXIT_FOREIGN)
#: Wall time the recorder process gets after the plant process ended [s].
RECORDER_GRACE_S = 30.0
#: ... when it had been stopped (SIGSTOP) and the runner continued it: it has missed the
#: plant's end, most likely, and is stopped (it finishes the bag) after this long [s].
CONTINUED_GRACE_S = 5.0

#: Timing keys of the plant's (wall clock) and the controller's final /diagnostics status.
PLANT_TIMING = ("ticks", "period_mean_s", "period_min_s", "period_max_s", "jitter_p50_s",
                "jitter_p99_s", "jitter_max_s", "exec_min_s", "exec_mean_s", "exec_p99_s",
                "exec_max_s")
CONTROLLER_TIMING = ("exec_min_s", "exec_mean_s", "exec_max_s", "sample_interval_max_s")


def run_timing(bag: Path, history: list[tuple[str, dict[str, str]]] | None = None
               ) -> dict[str, dict[str, float]]:
    """The loop timing the nodes published on ``/diagnostics``, from their final statuses.

    ``plant``: wall-clock mode only (achieved period, jitter, tick execution
    time [s], ``ticks``); ``controller``: execution time of a step and the
    longest gap between samples [s]. ``history``: the bag's
    :func:`~hyst_recorder.bag.reader.status_history`, when the caller has
    read it (``/diagnostics`` is then not read again).
    """
    st = final_statuses(bag, history)
    out = {}
    for name, keys, who in (("hyst_plant", PLANT_TIMING, "plant"),
                            ("hyst_controller", CONTROLLER_TIMING, "controller")):
        values = {k: float(st.get(name, {})[k]) for k in keys if k in st.get(name, {})}
        if values:
            out[who] = values
    return out


def timing_lines(timing: dict[str, dict[str, float]]) -> list[str]:
    """Human-readable lines of :func:`run_timing` (us)."""
    lines = []
    p = timing.get("plant")
    if p:
        us = {k: v * 1e6 for k, v in p.items() if k.endswith("_s")}
        lines.append(f"loop period       mean {us['period_mean_s']:.1f} us (min "
                     f"{us['period_min_s']:.1f}, max {us['period_max_s']:.1f}), "
                     f"{int(p['ticks'])} ticks")
        if "jitter_p50_s" in us:
            lines.append(f"loop jitter       p50 {us['jitter_p50_s']:.1f} us, p99 "
                         f"{us['jitter_p99_s']:.1f} us, max {us['jitter_max_s']:.1f} us")
        lines.append(f"plant tick        min {us['exec_min_s']:.1f} us, mean "
                     f"{us['exec_mean_s']:.1f} us, max {us['exec_max_s']:.1f} us")
    c = timing.get("controller")
    if c and "exec_mean_s" in c:
        lines.append(f"controller step   min {c['exec_min_s'] * 1e6:.1f} us, mean "
                     f"{c['exec_mean_s'] * 1e6:.1f} us, max {c['exec_max_s'] * 1e6:.1f} us")
    return lines

#: (package, executable, node name) of the bench processes, in start order.
PROCESSES = (("hyst_recorder", "recorder", RECORDER),
             ("hyst_controller_node", "controller_node", CONTROLLER),
             ("hyst_plant_node", "plant_node", PLANT))


@dataclass(frozen=True)
class RunRequest:
    """One run to make.

    Attributes
    ----------
    scenario : Scenario
        The checked scenario.
    run_name : str
        Bag folder name under ``bags_dir``.
    bags_dir : Path
        Where the bag goes.
    clock_mode, launch_mode, executor : str
        As in :class:`~hyst_experiments.scenarios.ExperimentParams`, after the
        command-line choices.
    """

    scenario: Scenario
    run_name: str
    bags_dir: Path
    clock_mode: str
    launch_mode: str
    executor: str

    @property
    def bag(self) -> Path:
        """The bag folder of this run."""
        return self.bags_dir / self.run_name


def runtime_values(clock_mode: str, launch_mode: str, bags_dir: Path | str,
                   run_name: str) -> dict[str, dict]:
    """The parameters a run sets on each node over its scenario's, by node name.

    The runner (:func:`main`) and ``launch/bench.launch.py`` both apply them.

    Parameters
    ----------
    clock_mode : {"lockstep", "wallclock"}
    launch_mode : {"process", "composed"}
    bags_dir : path
        Folder of the bags.
    run_name : str
        The bag's folder name (empty: timestamped).
    """
    lockstep = clock_mode == "lockstep"
    # the hot path off the executor: in a process of their own the plant and the
    # controller take their input in a thread of their own (a wait set of one
    # subscription; the executor's wait set and dispatch cost more than the step),
    # the controller in wall-clock runs too; a composed graph stays on its executor
    own_thread = launch_mode == "process"
    recorder = {"use_sim_time": lockstep, "output_dir": str(bags_dir), "run_name": run_name}
    # composed: the recorder takes every message from the nodes' LocalTap (with its
    # publish time), through no executor, so neither MessageInfo nor draining matters
    # Only the recorder reads simulated time (the log time of its messages). The plant
    # is the source of /clock and the controller works from the sample stamps and a
    # steady-clock watchdog; under use_sim_time each would take every /clock message
    # (a delivery and a Python callback per sample) for nothing.
    plant = {"use_sim_time": False, "bench.clock_mode": clock_mode,
             "bench.lockstep_thread": lockstep and own_thread}
    if not own_thread:
        # composed: the recorder takes every message by function call (LocalTap) before
        # the publish returns; no flow control through DDS is needed
        plant["bench.recorder_window"] = 0
    return {
        PLANT: plant,
        # the recorder runs in every experiment: the first commands wait for its readers
        # wall clock: the controller answers each sample from a real-time thread, best
        # effort; lockstep: reliable (the plant waits for every answer)
        CONTROLLER: {"use_sim_time": False, "wait_for_recorder": True,
                     "realtime_thread": not lockstep or own_thread,
                     "realtime_best_effort": not lockstep},
        RECORDER: recorder,
    }


def _executable(package: str, name: str) -> str:
    path = Path(get_package_prefix(package)) / "lib" / package / name
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing; rebuild with ros2_ws/setup.sh")
    return str(path)


#: Signals that stop a run (the bag is finished); SIGHUP: the terminal was closed.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: ``prctl`` option: the signal a process gets when its parent dies.
_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent_pid: int):
    """``preexec_fn`` of a node process: it gets SIGTERM when the runner dies, even by SIGKILL.

    ``PR_SET_PDEATHSIG`` fires when the thread that started the child ends, so
    the runner starts its children from its main thread. A runner that died
    before the call leaves a child with another parent: it exits at once.
    """
    libc = ctypes.CDLL(None, use_errno=True)

    def preexec() -> None:
        if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0 \
                or os.getppid() != parent_pid:
            os._exit(EXIT_FAILURE)

    return preexec


def _signal_name(returncode: int) -> str:
    try:
        return signal.Signals(-returncode).name
    except ValueError:
        return f"signal {-returncode}"


class _Stop:
    """SIGINT/SIGTERM/SIGHUP latch of the runner; remembers the first signal."""

    def __init__(self) -> None:
        self.requested = False
        self.signum = signal.SIGINT

    def __call__(self, signum, frame) -> None:
        if not self.requested:
            self.signum = signum
        self.requested = True

    @property
    def exit_code(self) -> int:
        """128 + the signal, as a shell reports it."""
        return 128 + int(self.signum)


def _stopped(proc: subprocess.Popen) -> bool:
    """True when ``proc`` runs but is stopped (SIGSTOP; state ``T`` in ``/proc``)."""
    try:
        stat = Path(f"/proc/{proc.pid}/stat").read_text()
    except OSError:
        return False
    return proc.poll() is None and stat.rsplit(")", 1)[-1].split()[0] in ("T", "t")


def _with_recorder(plant_code: int, recorder_code: int | None) -> int:
    """The run's code given the recorder's: a bag that could not be written fails it.

    A plant that finished (0) and a recorder that failed (1) or could not start
    (2) give 1; a bag that lacks messages or names a stranger is told by the
    summary (5, 7), so any other recorder code leaves the plant's.
    """
    if plant_code == 0 and recorder_code in (EXIT_FAILURE, EXIT_INVALID):
        return EXIT_FAILURE
    return plant_code


def _unreadable_bag(code: int) -> int:
    """The run's code when its bag cannot be read: a failure (1), over 0, 3, 4, 5 and 6.

    2 (invalid), 7 (a foreign publisher, which overrides every code but 2 and
    the signals) and 128 + a signal stand, as the module docstring says.
    """
    return code if code in (EXIT_INVALID, EXIT_FOREIGN) or code > 128 else EXIT_FAILURE


def run_processes(req: RunRequest, params_file: Path, stop: _Stop,
                  domain: DomainReservation | None = None) -> int:
    """Run the three nodes as processes; return the run's exit code.

    The children inherit ``domain``'s lock (the id stays reserved while any of
    them lives) and get SIGTERM when the runner dies. A controller killed by
    a signal leaves the run to the plant, which ends it when the commands
    stop (``command_timeout``, 4); a plant killed by a signal announces no
    end, so the recorder is stopped at once and the run fails (1) with the
    signal named.
    """
    procs: dict[str, subprocess.Popen] = {}
    deadline = time.monotonic() + req.scenario.experiment.timeout_s
    env = domain.child_env(os.environ) if domain else dict(os.environ)
    pass_fds = domain.pass_fds() if domain else ()
    reported: set[str] = set()
    try:
        for package, exe, node in PROCESSES:
            # the recorder keeps the SingleThreadedExecutor: under this rclpy's
            # EventsExecutor a recorder in its own process loses messages
            executor = "single_threaded" if node == RECORDER else req.executor
            cmd = [_executable(package, exe), "--executor", executor,
                   "--ros-args", "--params-file", str(params_file)]
            # own session: the runner decides the stop order; node output to stderr
            procs[node] = subprocess.Popen(cmd, stdout=sys.stderr, start_new_session=True,
                                           env=env, pass_fds=pass_fds,
                                           preexec_fn=_die_with_parent(os.getpid()))
        plant, recorder = procs[PLANT], procs[RECORDER]
        plant_ended = None
        grace = RECORDER_GRACE_S
        while plant.poll() is None or recorder.poll() is None:
            if plant.poll() is not None and plant_ended is None:
                plant_ended = time.monotonic()
                if _stopped(recorder):
                    # a recorder stopped by SIGSTOP would never finish the bag
                    print("hyst_experiment: the recorder is stopped (SIGSTOP); continuing it "
                          "so it finishes the bag", file=sys.stderr)
                    recorder.send_signal(signal.SIGCONT)
                    grace = CONTINUED_GRACE_S
            if plant.returncode is not None and plant.returncode < 0:
                break  # killed: no final status will come; the recorder finishes the bag
            if plant_ended is not None and time.monotonic() > plant_ended + grace:
                # the recorder never saw the plant's final status (lost in flight):
                # stop it, it finishes the bag and names what it lacks
                print(f"hyst_experiment: the recorder did not finish within "
                      f"{grace:g} s of the plant's end; stopping it", file=sys.stderr)
                break
            controller = procs[CONTROLLER].poll()
            if controller is not None and controller < 0 and CONTROLLER not in reported:
                reported.add(CONTROLLER)
                print(f"hyst_experiment: the controller was killed by "
                      f"{_signal_name(controller)}; the plant ends the run when the "
                      f"commands stop", file=sys.stderr)
            # a killed controller is the plant's to handle (its command timeout)
            early = [n for n, p in procs.items() if p.poll() not in (None, 0)
                     and not (n == PLANT and recorder.poll() is None)
                     and not (n == CONTROLLER and p.returncode < 0)]
            if stop.requested or time.monotonic() > deadline or early:
                if early:
                    print(f"hyst_experiment: {', '.join(early)} exited with "
                          f"{[procs[n].returncode for n in early]}", file=sys.stderr)
                elif not stop.requested:
                    print("hyst_experiment: run timed out after "
                          f"{req.scenario.experiment.timeout_s:g} s", file=sys.stderr)
                break
            time.sleep(0.02)
        code = plant.returncode
    finally:
        for p in procs.values():
            if p.poll() is None:
                # a stopped (SIGSTOP) node would keep the SIGINT pending: continue it first
                p.send_signal(signal.SIGCONT)
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    if stop.requested:
        return stop.exit_code
    if code is not None and code < 0:
        print(f"hyst_experiment: the plant was killed by {_signal_name(code)}; the run "
              f"failed (the bag ends where the plant stopped)", file=sys.stderr)
        return EXIT_FAILURE
    recorder_code = procs[RECORDER].returncode
    if recorder_code is not None and recorder_code < 0:
        return EXIT_INCOMPLETE  # killed: its bag is repaired and lacks the rest of the run
    if code is None:
        return EXIT_FAILURE
    code = _with_recorder(code, recorder_code)
    if code != EXIT_INVALID and code not in topics.STATE_EXIT_CODES.values():
        print(f"hyst_experiment: the plant exited with {code}", file=sys.stderr)
        return EXIT_FAILURE
    return code


def run_composed(req: RunRequest, params_file: Path, stop: _Stop) -> int:
    """Run the three nodes in this process on one executor; return the plant's code.

    The recorder takes the other nodes' messages from their shared
    :class:`~hyst_common.ros_edge.LocalTap`, not through DDS; the executor
    is spun with :func:`~hyst_common.ros_edge.spin_some`.
    """
    deadline = time.monotonic() + req.scenario.experiment.timeout_s
    nodes = []
    # the recorder takes the messages of the nodes of this process from the tap
    # (function calls), not through DDS: no delivery and callback per message
    tap = LocalTap()
    with ros_session(["--ros-args", "--params-file", str(params_file)],
                     signal_handler_options=rclpy.signals.SignalHandlerOptions.NO):
        try:
            recorder = RecorderNode(tap=tap)
            nodes.append(recorder)
            nodes.append(ControllerNode(tap=tap))
            plant = PlantNode(tap=tap)
            nodes.append(plant)
            executor = make_executor(req.executor)
            for n in nodes:
                executor.add_node(n)
            while not recorder.done and not stop.requested and time.monotonic() < deadline:
                spin_some(executor, 0.05)
            if stop.requested:
                return stop.exit_code
            if not recorder.done:
                return EXIT_FAILURE
            return _with_recorder(plant.exit_code, recorder.exit_code)
        finally:
            for n in reversed(nodes):
                if hasattr(n, "finish"):
                    n.finish()
                n.destroy_node()


def foreign_publishers(bag: Path) -> list[str]:
    """The foreign publishers the recorder named in the bag (``hyst.foreign_publishers``)."""
    try:
        custom = read_metadata(bag).get("custom_data") or {}
        return list(json.loads(custom.get("hyst.foreign_publishers") or "[]"))
    except (OSError, ValueError, TypeError, AttributeError, BagError):
        return []


def _unique_run_name(bags_dir: Path, base: str) -> str:
    name, i = base, 1
    while (bags_dir / name).exists():
        i += 1
        name = f"{base}_{i}"
    return name


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_experiment", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", help="scenario name (config/<name>.yaml) or path to a YAML file")
    p.add_argument("--launch", choices=("process", "composed"),
                   help="override the scenario's launch_mode")
    p.add_argument("--clock", choices=("lockstep", "wallclock"),
                   help="override the scenario's clock_mode")
    p.add_argument("--executor", choices=("single_threaded", "events"),
                   help="executor of every node (composed: the one executor; process: each "
                        "process's)")
    p.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                   help="override a parameter, e.g. hyst_plant.seed=3 (repeatable)")
    p.add_argument("--compensation", choices=COMPENSATION_KINDS,
                   help="current compensator; short for --set hyst_controller.compensation=...")
    p.add_argument("--run-name", help="bag folder name (default: <scenario>_<time>)")
    p.add_argument("--bags-dir", type=Path, help="folder of the bags (default: bags/)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_experiment``."""
    args = build_parser().parse_args(argv)
    try:
        overrides = list(args.set)
        if args.compensation:
            overrides.append(f"{CONTROLLER}.compensation={args.compensation}")
        scenario = load_scenario(args.scenario, overrides)
    except (ParameterError, FileNotFoundError) as e:
        print(f"hyst_experiment: {e}", file=sys.stderr)
        return EXIT_INVALID
    exp = scenario.experiment
    bags_dir = (args.bags_dir or bags_root()).resolve()
    try:  # a folder the recorder can write into, or exit 2 before anything starts
        bags_dir.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=bags_dir):
            pass
    except OSError as e:
        print(f"hyst_experiment: bags folder {bags_dir} cannot be written: "
              f"{e.strerror or e}", file=sys.stderr)
        return EXIT_INVALID
    run_name = args.run_name or _unique_run_name(
        bags_dir, f"{scenario.name}_{time.strftime('%Y%m%d_%H%M%S')}")
    problem = bag_name_problem(run_name)
    if problem:
        print(f"hyst_experiment: run name {shown(run_name)} {problem}", file=sys.stderr)
        return EXIT_INVALID
    if (bags_dir / run_name).exists():
        print(f"hyst_experiment: bag {bags_dir / run_name} exists already", file=sys.stderr)
        return EXIT_INVALID
    req = RunRequest(scenario=scenario, run_name=run_name, bags_dir=bags_dir,
                     clock_mode=args.clock or exp.clock_mode,
                     launch_mode=args.launch or exp.launch_mode,
                     executor=args.executor or exp.executor)
    # a domain of its own (or the chosen ROS_DOMAIN_ID's reservation): runs never meet
    try:
        domain = isolate_run()
    except DomainBusy as e:
        print(f"hyst_experiment: {e}", file=sys.stderr)
        return EXIT_FAILURE
    stop = _Stop()
    old = {s: signal.signal(s, stop) for s in STOP_SIGNALS}
    t0 = time.monotonic()
    with domain, tempfile.TemporaryDirectory(prefix=f"hyst_run_{run_name}_") as tmp:
        params_file = write_params_file(scenario, Path(tmp) / "params.yaml",
                                        runtime_values(req.clock_mode, req.launch_mode,
                                                       req.bags_dir, req.run_name))
        try:
            if req.launch_mode == "process":
                code = run_processes(req, params_file, stop, domain)
            else:
                code = run_composed(req, params_file, stop)
        except Exception as e:  # a node or the middleware failed: report, keep the bag
            print(f"hyst_experiment: run failed: {type(e).__name__}: {e}", file=sys.stderr)
            code = EXIT_FAILURE
        finally:
            for s, h in old.items():
                signal.signal(s, h)
        if req.bag.is_dir():
            try:
                shutil.copy(params_file, req.bag / "params.yaml")
            except OSError as e:  # a full disk: no half-written params.yaml in the bag
                (req.bag / "params.yaml").unlink(missing_ok=True)
                print(f"hyst_experiment: cannot write {req.bag / 'params.yaml'}: "
                      f"{e.strerror or e}", file=sys.stderr)
                code = code or EXIT_FAILURE
    wall = time.monotonic() - t0
    try:
        cut_short = req.bag.is_dir() and bool(list(req.bag.glob("*.mcap"))) \
            and needs_repair(req.bag)
    except BagError as e:  # e.g. a metadata.yaml that does not parse: the bag is kept
        print(f"hyst_experiment: the bag cannot be read: {e}", file=sys.stderr)
        return _unreadable_bag(code)
    if cut_short:
        # the recorder did not finish its bag (stopped or killed): what it wrote is kept
        try:
            report = repair_bag(req.bag)
            print(f"hyst_experiment: the recorder did not finish the bag; repaired "
                  f"{req.bag} ({report.messages} messages, original kept as "
                  f"{report.original.name}); the run is incomplete", file=sys.stderr)
        except (OSError, ValueError, BagError) as e:
            print(f"hyst_experiment: the recorder did not finish the bag {req.bag} and it "
                  f"could not be repaired: {e}", file=sys.stderr)
    if not (req.bag / "metadata.yaml").exists():
        print(f"hyst_experiment: the bag at {req.bag} is cut short (no metadata.yaml; "
              "hyst_bag_info --repair recovers its chunks)" if any(req.bag.glob("*.mcap"))
              else f"hyst_experiment: no bag was written at {req.bag}", file=sys.stderr)
        return code or EXIT_FAILURE
    strangers = foreign_publishers(req.bag)
    try:
        history = status_history(req.bag)  # /diagnostics decoded once, for all below
        unreadable = None
    except BagError as e:  # reported once the foreign publishers are named
        history, unreadable = [], e
    if code == EXIT_FOREIGN and not strangers:  # the plant saw it before the recorder did
        strangers = [final_statuses(req.bag, history).get("hyst_plant", {}).get("fault")
                     or "named in the plant's log"]
    if strangers and not stop.requested and code != EXIT_INVALID:
        print(f"hyst_experiment: foreign publisher(s) on the run's topics (state "
              f"foreign_publisher): {'; '.join(strangers)}", file=sys.stderr)
        code = EXIT_FOREIGN
    try:
        if unreadable is not None:
            raise unreadable
        summary = summarize(req.bag, exp.tracking_reference, exp.tracking_output,
                            exp.tracking_unit, history)
        timing = run_timing(req.bag, history)
    except BagError as e:  # the bag is kept; it is what it is
        print(f"hyst_experiment: the bag cannot be summarised: {e}", file=sys.stderr)
        return _unreadable_bag(code)
    except KeyError as e:  # e.g. stopped before the first sample: the bag is kept
        print(f"hyst_experiment: the bag {req.bag} has no tracking samples to summarise "
              f"({e.args[0]})", file=sys.stderr)
        return code or EXIT_FAILURE
    if summary.state == topics.STATE_INCOMPLETE and not stop.requested \
            and topics.run_exit_code(code, incomplete=True) != code:
        print(f"hyst_experiment: the bag is incomplete: {summary.incomplete_reason}"
              + (f" ({', '.join(f'{t} {n}' for t, n in summary.missing.items())})"
                 if summary.missing else ""), file=sys.stderr)
        code = topics.run_exit_code(code, incomplete=True)
    if args.json:
        out = {"scenario": scenario.name, "launch_mode": req.launch_mode,
               "ros_domain_id": int(os.environ["ROS_DOMAIN_ID"]),
               "clock_mode": req.clock_mode, "executor": req.executor,
               "wall_total_s": wall, "exit_code": code, **summary.as_dict(),
               "timing": timing}
        print(json.dumps(out, indent=2))
    else:
        print(f"scenario          {scenario.name} ({req.launch_mode}, {req.clock_mode}, "
              f"ROS domain {os.environ['ROS_DOMAIN_ID']})")
        print(summary.table())
        for line in timing_lines(timing):
            print(line)
        print(f"total wall time   {wall:.2f} s (start-up and shut-down included)")
    return code


if __name__ == "__main__":
    sys.exit(main())
