"""The bench's own loop through the node graph: lockstep rate and wall-clock timing.

Both measurements run ``hyst_experiment`` (plant, controller, recorder; real
physics and control; recorded to a bag in a temporary folder) in a child
process and read its ``--json`` summary and the bag's final
``/diagnostics`` statuses:

* :func:`lockstep` -- steps per second and real-time factor of a lockstep
  run (``loop_wall_s`` is the plant's wall time from the first sample to the
  end, so start-up is not counted);
* :func:`wallclock` -- a wall-clock run's achieved period, jitter, execution
  time of the plant's tick and of the controller's step, and overruns;
* :func:`flow_control_cost` -- lockstep process runs with the plant's flow
  control (``bench.recorder_window``, the default) and without it
  (``bench.recorder_window=0``, which can lose messages under load), in
  alternating rounds: the cost of losslessness to the loop rate.

``python -m hyst_benchmarks.loop`` prints both for the default scenarios,
each lockstep configuration beside the raw ping-pong measured right before it
(:func:`side_by_side`; ``--help`` for the selection).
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
import os
import shutil
import statistics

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
    lost : int
        Messages the bag lacks (the run's ``missing`` counts summed).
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
    lost: int = 0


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
    scheduling : str
        How the plant's loop thread and the controller's sample thread were
        scheduled (``hyst_plant: ...; hyst_controller: ...``, from their statuses).
    missed_fraction : float
        ``missed_commands / ticks``.
    launch : str
        ``process`` or ``composed``.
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
    scheduling: str = ""
    missed_fraction: float = float("nan")
    launch: str = "process"


def _run(scenario: str, args: list[str], timeout_s: float) -> tuple[dict, Path, str]:
    tmp = Path(tempfile.mkdtemp(prefix="hyst_benchmark_loop_"))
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
             steps: int = 4000, timeout_s: float = 120.0,
             sets: tuple[str, ...] = ()) -> LoopResult:
    """Steps per second of one lockstep run of ``steps`` samples (``sets``: more ``--set``)."""
    duration = steps * sample_time_s
    summary, bag, err = _run(scenario, ["--launch", launch, "--executor", executor,
                                        "--clock", "lockstep",
                                        "--set", f"hyst_plant.duration_s={duration!r}"]
                             + [a for s in sets for a in ("--set", s)], timeout_s)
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
                      "" if state == "finished" else summary.get("fault") or state,
                      int(sum(summary.get("missing", {}).values())))


def wallclock(scenario: str, sample_time_s: float, duration_s: float, launch: str = "process",
              executor: str = "single_threaded") -> WallclockResult:
    """Timing figures of one wall-clock run of ``duration_s``."""

    from hyst_recorder.bag.reader import final_statuses

    summary, bag, err = _run(scenario, ["--launch", launch, "--executor", executor,
                                        "--clock", "wallclock",
                                        "--set", f"hyst_plant.duration_s={duration_s!r}"],
                             timeout_s=duration_s * 3 + 120)
    rate = 1.0 / sample_time_s
    try:
        if not (bag / "metadata.yaml").exists():
            return WallclockResult(scenario, rate, duration_s, "failed", 0, error=err,
                                   launch=launch)
        st = final_statuses(bag)
    finally:
        shutil.rmtree(bag.parent, ignore_errors=True)
    plant, ctrl = st.get("hyst_plant", {}), st.get("hyst_controller", {})
    keys = ("period_mean_s", "period_min_s", "period_max_s", "jitter_p50_s", "jitter_p99_s",
            "jitter_max_s", "exec_min_s", "exec_mean_s", "exec_p99_s", "exec_max_s")
    p = {k: float(plant[k]) for k in keys if k in plant}
    for k in ("overruns", "missed_commands", "stale_commands", "commands"):
        if k in plant:
            p[k] = int(plant[k])
    for k in ("rtt_mean_s", "rtt_p99_s", "rtt_max_s"):
        if k in plant:
            p[k] = float(plant[k])
    c = {k: float(ctrl[k]) for k in ("exec_min_s", "exec_mean_s", "exec_max_s") if k in ctrl}
    ticks = int(plant.get("ticks", 0))
    state = plant.get("state", "unknown")
    sched = "; ".join(f"{who}: {st[who]['scheduling']}" for who in ("hyst_plant",
                      "hyst_controller") if st.get(who, {}).get("scheduling"))
    return WallclockResult(scenario, rate, duration_s, state, ticks, p, c,
                           p.get("overruns", 0) / ticks if ticks else float("nan"),
                           err if state != "finished" else "", sched,
                           p.get("missed_commands", 0) / ticks if ticks else float("nan"),
                           launch)


#: The plant without flow control (the baseline of :func:`flow_control_cost`).
NO_FLOW_CONTROL = ("hyst_plant.bench.recorder_window=0",)


def flow_control_cost(scenario: str, sample_time_s: float, steps: int = 4000,
                      rounds: int = 3, executor: str = "single_threaded",
                      log=None) -> dict:
    """Lockstep process runs with and without the plant's flow control, alternating.

    Each round runs ``scenario`` once with ``bench.recorder_window`` at its
    default and once at 0 (no flow control), so both see the same machine load.

    Returns
    -------
    dict
        ``with`` and ``without``: lists of :class:`LoopResult` fields;
        ``with_median_steps_per_s``, ``without_median_steps_per_s`` and
        ``ratio`` (with over without, medians).
    """
    runs: dict[str, list[dict]] = {"with": [], "without": []}
    for i in range(rounds):
        for key, sets in (("with", ()), ("without", NO_FLOW_CONTROL)):
            if log:
                log(f"flow control {key}, round {i + 1} of {rounds} ...")
            runs[key].append(asdict(lockstep(scenario, sample_time_s, "process", executor,
                                             steps, sets=sets)))

    def median(key: str) -> float:  # an incomplete run (lost messages) ran at full speed too
        rates = [r["steps_per_s"] for r in runs[key] if r["state"] in ("finished", "incomplete")]
        return statistics.median(rates) if rates else float("nan")

    w, wo = median("with"), median("without")
    return {"scenario": scenario, "sample_time_s": sample_time_s, "steps": steps,
            "executor": executor, "rounds": rounds, **runs,
            "with_median_steps_per_s": w, "without_median_steps_per_s": wo,
            "ratio": w / wo if wo == wo and wo > 0 else float("nan")}


def wallclock_table(results: list[dict]) -> str:
    """Wall-clock results (``asdict`` of :class:`WallclockResult`) as a real-time target's
    user reads them: period, jitter, execution times, round trip [us], overruns, misses."""
    def us(d: dict, k: str) -> str:
        return f"{d[k] * 1e6:.1f}" if k in d else "-"

    lines = []
    for r in results:
        p, c = r["plant"], r["controller"]
        lines += [
            f"{r['scenario']} ({r.get('launch', 'process')}) at {r['rate_hz']:g} Hz for "
            f"{r['duration_s']:g} s: {r['state']}, "
            f"{r['ticks']} ticks" + (f" ({r['error']})" if r["error"] else ""),
            f"  achieved period   mean {us(p, 'period_mean_s')}  min {us(p, 'period_min_s')}  "
            f"max {us(p, 'period_max_s')} us (nominal {1e6 / r['rate_hz']:.1f})",
            f"  jitter            p50 {us(p, 'jitter_p50_s')}  p99 {us(p, 'jitter_p99_s')}  "
            f"max {us(p, 'jitter_max_s')} us",
            f"  plant tick        min {us(p, 'exec_min_s')}  mean {us(p, 'exec_mean_s')}  "
            f"p99 {us(p, 'exec_p99_s')}  max {us(p, 'exec_max_s')} us",
            f"  controller step   min {us(c, 'exec_min_s')}  mean {us(c, 'exec_mean_s')}  "
            f"max {us(c, 'exec_max_s')} us",
            f"  round trip        mean {us(p, 'rtt_mean_s')}  p99 {us(p, 'rtt_p99_s')}  "
            f"max {us(p, 'rtt_max_s')} us",
            f"  overruns          {p.get('overruns', '-')} ({100 * r['overrun_fraction']:.3f} %)",
            f"  missed commands   {p.get('missed_commands', '-')} "
            f"({100 * r['missed_fraction']:.3f} %), stale {p.get('stale_commands', '-')}",
            f"  scheduling        {r['scheduling'] or '-'}",
        ]
    return "\n".join(lines)


def baseline_key(launch: str, executor: str) -> tuple[int, str, bool]:
    """(processes, executor, reliable) of the ping-pong a lockstep run is compared with.

    In process launches the plant and the controller take their input from a
    wait set of one subscription in a thread of their own (the executor serves
    the rest), so their baseline is the two-process ``wait_set`` ping-pong;
    composed, the nodes run on the executor, as the one-process ping-pong.
    """
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    from hyst_benchmarks.pingpong import WAIT_SET

    return (2, WAIT_SET, True) if launch == "process" else (1, executor, True)


def side_by_side(scenarios, launches=("process", "composed"),
                 executors=("single_threaded", "events"), steps: int = 4000,
                 round_trips: int = 5000, repeat: int = 1, log=None) -> list[dict]:
    """Lockstep runs beside the raw ping-pong of the same configuration, in one run.

    For every launch mode and executor, and ``repeat`` times over, the
    reliable ping-pong of the same hot path
    (:func:`hyst_benchmarks.pingpong.measure` with :func:`baseline_key`) is
    measured right before
    the lockstep runs of every scenario, so each ratio compares figures taken
    seconds apart on the same machine load.

    Returns
    -------
    list of dict
        One row per lockstep run: the :class:`LoopResult` fields plus
        ``pingpong_rt_per_s`` and ``ratio`` (steps/s over round trips/s).
    """
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    from hyst_benchmarks import pingpong

    rows = []
    for _ in range(repeat):
        for launch in launches:
            for ex in executors:
                if log:
                    log(f"ping-pong {launch} {ex} ...")
                procs, pp_ex, reliable = baseline_key(launch, ex)
                pp = pingpong.measure(procs, pp_ex, reliable, round_trips)
                for scenario, dt in scenarios:
                    if log:
                        log(f"lockstep {scenario} {launch} {ex} ...")
                    r = asdict(lockstep(scenario, dt, launch, ex, steps))
                    b = pp.round_trips_per_s
                    r["pingpong_rt_per_s"] = b
                    r["ratio"] = r["steps_per_s"] / b if b == b and b > 0 else float("nan")
                    rows.append(r)
    return rows


def side_by_side_table(rows: list[dict]) -> str:
    """Text table of :func:`side_by_side` rows."""
    head = (f"{'scenario':<22} {'dt ms':>5} {'launch':<8} {'executor':<15} {'steps':>6} "
            f"{'steps/s':>8} {'ping-pong rt/s':>14} {'ratio':>6}  state")
    lines = [head]
    for r in rows:
        lines.append(f"{r['scenario']:<22} {r['sample_time_s'] * 1e3:>5g} {r['launch']:<8} "
                     f"{r['executor']:<15} {r['steps']:>6} {r['steps_per_s']:>8.0f} "
                     f"{r['pingpong_rt_per_s']:>14.0f} {r['ratio']:>6.2f}  {r['state']}"
                     + (f" ({r['error']})" if r["error"] else ""))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print lockstep rates beside the ping-pong, and wall-clock timing, of the benches."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=4000, help="samples per lockstep run")
    ap.add_argument("--wallclock-s", type=float, default=10.0,
                    help="length of each wall-clock run [s]; 0: no wall-clock runs")
    ap.add_argument("--latm-wallclock-s", type=float, default=None,
                    help="length of the 10 kHz (LATM) wall-clock run [s] (default --wallclock-s)")
    ap.add_argument("--wallclock-only", action="store_true",
                    help="only the wall-clock runs (2 kHz reluctance stage, 10 kHz LATM)")
    ap.add_argument("--scenario", choices=("reluctance", "latm"), action="append",
                    help="lockstep bench(es) to run (default both)")
    ap.add_argument("--launch", choices=("process", "composed"), action="append",
                    help="launch mode(s) (default both)")
    ap.add_argument("--executor", choices=("single_threaded", "events"), action="append",
                    help="executor(s) (default both)")
    ap.add_argument("--round-trips", type=int, default=5000,
                    help="ping-pong round trips measured before each configuration's runs")
    ap.add_argument("--repeat", type=int, default=1, help="passes over every configuration")
    ap.add_argument("--json", action="store_true", help="print the raw figures as JSON")
    a = ap.parse_args(argv)
    benches = {"reluctance": RELUCTANCE, "latm": LATM}
    scenarios = [benches[s] for s in (a.scenario or ("reluctance", "latm"))]
    load0 = os.getloadavg()
    rows = [] if a.wallclock_only else side_by_side(
        scenarios, tuple(a.launch or ("process", "composed")),
        tuple(a.executor or ("single_threaded", "events")), a.steps, a.round_trips, a.repeat,
        log=lambda m: print(f"bench.loop: {m}", file=sys.stderr, flush=True))
    wall_s = {RELUCTANCE: a.wallclock_s,
              LATM: a.wallclock_s if a.latm_wallclock_s is None else a.latm_wallclock_s}
    walls = [asdict(wallclock(s, dt, wall_s[(s, dt)], (a.launch or ["process"])[0],
                              (a.executor or ["single_threaded"])[0]))
             for s, dt in scenarios if wall_s[(s, dt)] > 0]
    load1 = os.getloadavg()
    if a.json:
        print(json.dumps({"load_start": load0, "load_end": load1, "lockstep": rows,
                          "wallclock": walls}, indent=2))
        return 0
    print(f"load average (1, 5, 15 min) at the start {', '.join(f'{x:.2f}' for x in load0)}, "
          f"at the end {', '.join(f'{x:.2f}' for x in load1)}")
    if rows:
        print(side_by_side_table(rows))
    if walls:
        print(wallclock_table(walls))
    return 0


if __name__ == "__main__":
    sys.exit(main())
