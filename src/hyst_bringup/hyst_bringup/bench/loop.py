"""The bench's own loop through the node graph: lockstep rate and wall-clock timing.

Both measurements run ``hyst_experiment`` (plant, controller, recorder; real
physics and control; recorded to a bag in a temporary folder) in a child
process and read its ``--json`` summary and the bag's final
``/diagnostics`` statuses:

* :func:`lockstep` -- steps per second and real-time factor of a lockstep
  run (``loop_wall_s`` is the plant's wall time from the first sample to the
  end, so start-up is not counted);
* :func:`wallclock` -- a wall-clock run's achieved period, jitter, execution
  time of the plant's tick and of the controller's step, and overruns.

``python -m hyst_bringup.bench.loop`` prints both for the default scenarios.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

#: (scenario, sample time [s]) of the two benches.
RELUCTANCE = ("reluctance_stage_move", 0.0005)
LATM = ("latm_sine", 0.0001)


@dataclass(frozen=True)
class LoopResult:
    """One lockstep run.

    Attributes
    ----------
    scenario : str
    sample_time_s : float
        Sampling period [s].
    launch : str
        ``process`` or ``composed``.
    executor : str
        ``single_threaded`` or ``events``.
    steps : int
        Samples recorded.
    loop_wall_s : float
        Plant's loop wall time [s].
    steps_per_s : float
        ``steps / loop_wall_s`` [1/s].
    real_time_factor : float
        Simulated over wall time.
    state : str
        The plant's final state.
    error : str
        Why it failed, empty when it finished.
    """

    scenario: str
    sample_time_s: float
    launch: str
    executor: str
    steps: int
    loop_wall_s: float
    steps_per_s: float
    real_time_factor: float
    state: str
    error: str = ""


@dataclass(frozen=True)
class WallclockResult:
    """One wall-clock run: the figures a real-time target's user reads.

    Attributes
    ----------
    scenario : str
    rate_hz : float
        Nominal loop rate [Hz].
    duration_s : float
        Run length [s].
    state : str
    ticks : int
        Loop ticks timed.
    plant : dict
        Plant's final timing status: ``period_mean_s``, ``period_min_s``,
        ``period_max_s``, ``jitter_p50_s``, ``jitter_p99_s``,
        ``jitter_max_s``, ``exec_min_s``, ``exec_mean_s``, ``exec_max_s``
        [s], ``overruns``, ``missed_commands``.
    controller : dict
        Controller's step execution time ``exec_min_s``, ``exec_mean_s``,
        ``exec_max_s`` [s].
    overrun_fraction : float
        ``overruns / ticks``.
    error : str
    """

    scenario: str
    rate_hz: float
    duration_s: float
    state: str
    ticks: int
    plant: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    overrun_fraction: float = float("nan")
    error: str = ""


def _run(scenario: str, args: list[str], timeout_s: float) -> tuple[dict, Path, str]:
    tmp = Path(tempfile.mkdtemp(prefix="hyst_bench_loop_"))
    cmd = ["hyst_experiment", scenario, "--bags-dir", str(tmp), "--run-name", "run",
           "--json"] + args
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        stdout, stderr = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        # SIGINT: the runner stops its node processes and finishes the bag
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
        return {}, tmp / "run", f"timed out after {timeout_s:g} s"
    try:
        return json.loads(stdout), tmp / "run", ""
    except json.JSONDecodeError:
        tail = (stderr.strip().splitlines() or ["no output"])[-1]
        return {}, tmp / "run", f"exit {proc.returncode}: {tail}"


def lockstep(scenario: str, sample_time_s: float, launch: str, executor: str,
             steps: int = 4000, timeout_s: float = 120.0) -> LoopResult:
    """Steps per second of one lockstep run of ``steps`` samples."""
    import shutil

    duration = steps * sample_time_s
    summary, bag, err = _run(scenario, ["--launch", launch, "--executor", executor,
                                        "--clock", "lockstep",
                                        "--set", f"hyst_plant.duration_s={duration!r}"],
                             timeout_s)
    shutil.rmtree(bag.parent, ignore_errors=True)
    if not summary:
        return LoopResult(scenario, sample_time_s, launch, executor, 0, float("nan"),
                          float("nan"), float("nan"), "failed", err)
    wall = float(summary["loop_wall_s"])
    n = int(summary["steps"])
    state = summary["state"]
    return LoopResult(scenario, sample_time_s, launch, executor, n, wall,
                      n / wall if wall > 0 else float("nan"),
                      float(summary["real_time_factor"]), state,
                      "" if state == "finished" else summary.get("fault", state))


def wallclock(scenario: str, sample_time_s: float, duration_s: float, launch: str = "process",
              executor: str = "single_threaded") -> WallclockResult:
    """Timing figures of one wall-clock run of ``duration_s``."""
    import shutil

    from hyst_bringup.summary import final_statuses

    summary, bag, err = _run(scenario, ["--launch", launch, "--executor", executor,
                                        "--clock", "wallclock",
                                        "--set", f"hyst_plant.duration_s={duration_s!r}"],
                             timeout_s=duration_s * 3 + 120)
    rate = 1.0 / sample_time_s
    try:
        if not (bag / "metadata.yaml").exists():
            return WallclockResult(scenario, rate, duration_s, "failed", 0, error=err)
        st = final_statuses(bag)
    finally:
        shutil.rmtree(bag.parent, ignore_errors=True)
    plant, ctrl = st.get("hyst_plant", {}), st.get("hyst_controller", {})
    keys = ("period_mean_s", "period_min_s", "period_max_s", "jitter_p50_s", "jitter_p99_s",
            "jitter_max_s", "exec_min_s", "exec_mean_s", "exec_p99_s", "exec_max_s")
    p = {k: float(plant[k]) for k in keys if k in plant}
    for k in ("overruns", "missed_commands", "stale_commands"):
        if k in plant:
            p[k] = int(plant[k])
    c = {k: float(ctrl[k]) for k in ("exec_min_s", "exec_mean_s", "exec_max_s") if k in ctrl}
    ticks = int(plant.get("ticks", 0))
    state = plant.get("state", "unknown")
    return WallclockResult(scenario, rate, duration_s, state, ticks, p, c,
                           p.get("overruns", 0) / ticks if ticks else float("nan"),
                           err if state != "finished" else "")


def main(argv: list[str] | None = None) -> int:
    """Print lockstep rates and wall-clock timing of the default scenarios."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--wallclock-s", type=float, default=10.0)
    a = ap.parse_args(argv)
    out = [asdict(lockstep(s, dt, launch, ex, a.steps)) for s, dt in (RELUCTANCE, LATM)
           for launch in ("process", "composed") for ex in ("single_threaded", "events")]
    out += [asdict(wallclock(s, dt, a.wallclock_s)) for s, dt in (RELUCTANCE, LATM)]
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
