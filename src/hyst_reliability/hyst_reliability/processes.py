"""The bench's three nodes as separate processes that a fault test can kill.

:class:`BenchProcesses` starts the recorder, the controller and the plant the
way ``hyst_experiment --launch process`` does (same executables, one params
file written from a checked scenario), but leaves the stopping to the
caller: a fault test kills one node with the signal it chooses and watches
how the others end. Every node's output goes to ``<workdir>/<node>.log``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

from hyst_experiments.runner import PROCESSES, RunRequest, _executable, runtime_values
from hyst_experiments.scenarios import load_scenario, write_params_file


class BenchProcesses:
    """Recorder, controller and plant as processes; a context manager.

    Parameters
    ----------
    scenario : str
        Scenario name or path.
    overrides : list of str
        ``node.parameter=value`` overrides, as ``hyst_experiment --set``.
    workdir : Path
        Receives the params file, the logs and the bag ``<workdir>/run``.
    clock_mode : {"lockstep", "wallclock"}
        The run's clock.
    wrappers : dict of str to list of str, optional
        A command prefix per node name, e.g. ``["ip", "netns", "exec", "ns1"]``
        to start that node in a network namespace.
    env : dict of str to str, optional
        Environment of the nodes (default: this process's).

    Attributes
    ----------
    bag : Path
        The run's bag folder.
    procs : dict of str to subprocess.Popen
        The processes by node name (``hyst_plant``, ``hyst_controller``,
        ``hyst_recorder``).
    max_rss_kib : dict of str to int
        Peak resident memory [KiB] of each node that :meth:`wait` saw end.
    """

    def __init__(self, scenario: str, overrides: list[str], workdir: Path,
                 clock_mode: str = "lockstep", wrappers: dict[str, list[str]] | None = None,
                 env: dict[str, str] | None = None) -> None:
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        sc = load_scenario(scenario, overrides)
        req = RunRequest(scenario=sc, run_name="run", bags_dir=self.workdir,
                         clock_mode=clock_mode, launch_mode="process", executor="single_threaded")
        self.bag = req.bag
        self.params_file = write_params_file(sc, self.workdir / "params.yaml",
                                             runtime_values(req.clock_mode, req.launch_mode,
                                                            req.bags_dir, req.run_name))
        self.procs: dict[str, subprocess.Popen] = {}
        self.max_rss_kib: dict[str, int] = {}
        self._wrappers = wrappers or {}
        self._env = env
        self._logs = []

    def start(self) -> "BenchProcesses":
        """Start the three nodes (recorder first, plant last)."""
        for package, exe, node in PROCESSES:
            log = open(self.workdir / f"{node}.log", "w")
            self._logs.append(log)
            cmd = [*self._wrappers.get(node, []), _executable(package, exe),
                   "--ros-args", "--params-file", str(self.params_file)]
            self.procs[node] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                start_new_session=True, env=self._env)
        return self

    def wait_for_bag_bytes(self, size: int, timeout_s: float) -> bool:
        """Wait until the bag's MCAP file holds ``size`` bytes (chunks flow)."""
        mcap = self.bag / "run_0.mcap"
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if mcap.exists() and mcap.stat().st_size >= size:
                return True
            if any(p.poll() is not None for p in self.procs.values()):
                return False
            time.sleep(0.01)
        return False

    def signal(self, node: str, signum: int = signal.SIGKILL) -> float:
        """Send ``signum`` to ``node``; returns the monotonic time it was sent."""
        self.procs[node].send_signal(signum)
        return time.monotonic()

    def wait(self, node: str, timeout_s: float) -> int | None:
        """Exit code of ``node`` once it ends, None if it still runs after ``timeout_s``.

        Reaps the process itself (``os.wait4``) to keep its peak memory in
        :attr:`max_rss_kib`.
        """
        p = self.procs[node]
        deadline = time.monotonic() + timeout_s
        while p.returncode is None:
            try:
                pid, status, usage = os.wait4(p.pid, os.WNOHANG)
            except ChildProcessError:  # reaped already (by a poll)
                break
            if pid:
                p.returncode = os.waitstatus_to_exitcode(status)
                self.max_rss_kib[node] = usage.ru_maxrss
                break
            if time.monotonic() > deadline:
                return None
            time.sleep(0.01)
        try:
            return p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            return None

    def log(self, node: str) -> str:
        """What ``node`` printed so far."""
        return (self.workdir / f"{node}.log").read_text(errors="replace")

    def stop(self) -> None:
        """SIGINT to every node still running, SIGKILL after 10 s."""
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in self.procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for log in self._logs:
            log.close()
        self._logs.clear()

    def __enter__(self) -> "BenchProcesses":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
