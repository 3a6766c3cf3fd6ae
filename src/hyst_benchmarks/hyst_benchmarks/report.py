"""``hyst_benchmark``: every benchmark of the bench side by side in one run -> docs/PERFORMANCE.md.

One run measures, on this machine and in this order:

1. the raw rclpy ping-pong (:mod:`.pingpong`): cross-process and composed,
   SingleThreadedExecutor and EventsExecutor, reliable and best effort;
2. the bench's lockstep loop through the node graph (:mod:`.loop`; plant,
   controller, recorder, real physics and control) for the reluctance bench
   (0.5 ms sampling) and the LATM bench (0.1 ms), cross-process and
   composed, with each executor, and its ratio to the ping-pong of the same
   configuration measured in this run;
3. the core step costs without ROS (:func:`hyst_benchmarks.cores.measure`);
4. the recorder's throughput (:mod:`.recorder_rate`);
5. wall-clock mode at 2 kHz (reluctance) and 10 kHz (LATM) (:mod:`.loop`);
6. the LATM sweep's wall time and the NN training time and peak memory, read
   from the latest results (``bags/latm_sweep/results.json`` of
   ``hyst_sweep``, the training figures recorded in the model file by
   ``hyst_identify``), not re-run;
7. the study engine's overhead (:mod:`.study_engine`);
8. ``hyst_identify``'s PSO JA fit, run now (:mod:`.pso_fit`).

and writes a Markdown report whose header names the command, the date and
the machine (cores, CPU model, load average at the start and at the end).
``--quick`` makes every measurement short (a smoke run, figures noisy).

Exit codes: 0 the report written; 1 the report written without the study
engine's overhead, a case of the matrix having failed (section 7 and a
line on stderr name it).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shlex
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any
import numpy as np
import timeit

from hyst_benchmarks.latm import SWEEP_TARGET_S, TRAINING_TARGET_S
from hyst_benchmarks.loop import baseline_key
from hyst_benchmarks.cores import TARGET_US as CORE_TARGET_US
from hyst_common.console import console_main
from hyst_experiments.scenarios import bags_root
from hyst_identification.identify import NN_FILE, default_models_dir

#: Issue 7's targets; the lockstep ratios are issue 18's (process and composed alike: of the
#: ping-pong of the same hot path, and a composed run faster than real time).
TARGET_PROCESS_RATIO = 0.90
TARGET_COMPOSED_RATIO = 0.90
TARGET_RECORDER_MSG_PER_S = 20_000.0
TARGET_OVERRUN_FRACTION = 0.001
TARGET_SWEEP_S = SWEEP_TARGET_S
TARGET_TRAIN_S = TRAINING_TARGET_S
TARGET_TRAIN_SAMPLES = 2_750_000


def machine() -> dict[str, Any]:
    """Cores, CPU model, load average, Python and rclpy/RMW of this machine."""
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"nproc": os.cpu_count(), "cpu": cpu, "load": os.getloadavg(),
            "python": platform.python_version(), "kernel": platform.release(),
            "rmw": os.environ.get("RMW_IMPLEMENTATION") or "rmw_fastrtps_cpp (default)"}


def _f(x: Any, spec: str = ".0f") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return format(x, spec)


def _us(x: Any) -> str:
    return "-" if x is None else f"{1e6 * float(x):.1f}"


def _met(ok: bool | None) -> str:
    return "-" if ok is None else ("met" if ok else "**missed**")


def edge_costs(n: int = 20000) -> dict[str, float]:
    """Cost of one 13-channel vector at the message edge, codec against rclpy [us].

    ``encode``: :class:`~hyst_common.ros_edge.VectorCodec` serialising a
    sample; ``rclpy_serialize``: building the ``JointState`` with
    ``make_vector`` and serialising it (what ``publish`` of a message object
    does before the middleware); ``decode`` and ``rclpy_deserialize``: the
    way back.
    """
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    from hyst_common.ros_edge import VectorCodec, make_vector

    names = tuple(f"channel_{i}" for i in range(13))
    codec = VectorCodec(names)
    v = np.linspace(-1.0, 1.0, len(names))
    data = codec.encode(123_456_789, v)
    deserialize_message(serialize_message(make_vector(0, names, v)), JointState)  # warm-up
    m = max(1, n // 10)
    return {
        "channels": len(names), "bytes": codec.size,
        "encode_us": 1e6 * timeit.timeit(lambda: codec.encode(123_456_789, v), number=n) / n,
        "rclpy_serialize_us": 1e6 * timeit.timeit(
            lambda: serialize_message(make_vector(123_456_789, names, v)), number=m) / m,
        "decode_us": 1e6 * timeit.timeit(lambda: codec.decode(data), number=n) / n,
        "rclpy_deserialize_us": 1e6 * timeit.timeit(
            lambda: deserialize_message(data, JointState), number=m) / m,
    }


def run_all(quick: bool, log=print) -> dict[str, Any]:
    """Run every benchmark; returns the raw figures (plain JSON types)."""
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    from hyst_benchmarks import loop, pingpong, recorder_rate

    out: dict[str, Any] = {}
    log("message edge ...")
    out["edge"] = edge_costs(2000 if quick else 20000)
    n_rt = 1000 if quick else 5000
    log("ping-pong ...")
    out["pingpong"] = [asdict(pingpong.measure(p, ex, rel, n_rt))
                       for p, ex in pingpong.CONFIGURATIONS for rel in (True, False)]
    steps = 1000 if quick else 4000
    out["loop"] = []
    for scenario, dt in (loop.RELUCTANCE, loop.LATM):
        for launch in ("process", "composed"):
            for ex in ("single_threaded", "events"):
                log(f"lockstep {scenario} {launch} {ex} ...")
                out["loop"].append(asdict(loop.lockstep(scenario, dt, launch, ex, steps)))
    out["flow_control"] = loop.flow_control_cost(*loop.RELUCTANCE, steps=steps,
                                                 rounds=1 if quick else 3, log=log)
    log("MCAP writers ...")
    from hyst_benchmarks import mcap_writer
    out["mcap_writer"] = mcap_writer.measure(5000 if quick else 20000, 3)
    log("core step costs ...")
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    from hyst_benchmarks import cores
    out["cores"] = cores.measure(steps=500 if quick else 2000, repeats=1 if quick else 3,
                                 clock="wall")
    out["cores_table"] = cores.table(out["cores"])
    log("recorder ...")
    rates = (5000, 20000) if quick else (5000, 10000, 20000, 40000)
    out["recorder"] = [asdict(recorder_rate.measure(r, 1.0 if quick else 3.0)) for r in rates]
    log("wall clock ...")
    out["wallclock"] = [
        asdict(loop.wallclock(loop.RELUCTANCE[0], loop.RELUCTANCE[1], 3.0 if quick else 60.0)),
        asdict(loop.wallclock(loop.LATM[0], loop.LATM[1], 2.0 if quick else 20.0)),
    ] + [asdict(loop.wallclock(scenario, dt, 3.0 if quick else 60.0, launch="composed",
                               executor="events"))
         for scenario, dt in (loop.RELUCTANCE, loop.LATM)]
    log("study engine overhead (the LATM matrix, direct and on Dask) ...")
    from hyst_benchmarks import study_engine
    try:
        out["study_engine"] = study_engine.measure(quick)
    except study_engine.CaseFailed as exc:  # the other figures are kept, the section says why
        log(f"study engine overhead not measured: {exc}")
        out["study_engine_failed"] = str(exc)
    log("PSO JA fit ...")
    from hyst_benchmarks import pso_fit
    out["pso_fit"] = pso_fit.measure(quick)
    out["latest"] = latest_results()
    return out


def _shown(path: Path) -> str:
    """``path`` relative to the folder the benchmark runs in (the repository), if inside it.

    The document is committed: it names the workspace's files, not the machine's folders.
    """
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def latest_results() -> dict[str, Any]:
    """The last LATM sweep's and the NN training's figures, with where they come from."""
    res: dict[str, Any] = {}
    sweep = bags_root() / "latm_sweep" / "results.json"
    if sweep.exists():
        r = json.loads(sweep.read_text())
        res["sweep"] = {"file": _shown(sweep), **{k: r.get(k) for k in (
            "command", "wall_s", "samples", "jobs", "us_per_sample_per_job")}}
    else:
        res["sweep"] = {"file": _shown(sweep), "error": "no sweep results (run hyst_sweep)"}

    nn = default_models_dir() / NN_FILE
    if nn.exists():
        with np.load(nn) as f:
            res["nn"] = {"file": _shown(nn),
                         **{k: float(f[k]) for k in ("train_time_s", "seconds_per_epoch",
                                                     "samples", "train_peak_rss_mib")
                            if k in f.files},
                         "epochs": int(f["train_loss"].size) if "train_loss" in f.files else None}
    else:
        res["nn"] = {"file": _shown(nn), "error": "no model file (run hyst_identify)"}
    return res


def _training_target(n: dict[str, Any]) -> str:
    """The NN training target's verdict: on 2.75 M samples, or scaled from fewer."""
    samples, t = n.get("samples", 0.0), n.get("train_time_s", math.inf)
    head = f"target < {TARGET_TRAIN_S / 60:g} min on {TARGET_TRAIN_SAMPLES / 1e6:g} M samples: "
    if samples >= TARGET_TRAIN_SAMPLES:
        return head + _met(t < TARGET_TRAIN_S)
    scaled = t * TARGET_TRAIN_SAMPLES / samples if samples else math.inf
    return (head + f"not measured at that size (this training used {int(samples):,}; "
            f"scaled linearly, {scaled:.0f} s: {'within' if scaled < TARGET_TRAIN_S else 'over'} "
            f"the target)")


def study_engine_lines(rows: list[dict[str, Any]]) -> list[str]:
    """Section 7's body: the rows of :func:`hyst_benchmarks.study_engine.measure`."""
    L: list[str] = []
    w = L.append
    w("`hyst_benchmark_study`: the cases of the LATM matrix called directly (a pool of a "
      "process per core calling `run_case`) and on the engine (`run_study` on a "
      "`LocalCluster` of a worker per core), in slices the two paths take turns on so both "
      "see the same load; start and stop (pool, cluster) included. Each path's CPU time is "
      "this process's and its own processes' (the pool's workers; the cluster's workers), "
      "the other path's idle processes running meanwhile.")
    w("")
    for r in rows:
        of = r.get("matrix_cases", r["cases"])
        w(f"{r['cases']} cases{f' of {of}' if of != r['cases'] else ''}, {r['slices']} slices, "
          f"{r['processes']} processes each way; "
          f"load average {r['load_average'][0]:.1f} -> {r['load_average'][1]:.1f}.")
        w("")
        w("| path | wall [s] | of which start and stop [s] | CPU [s] |")
        w("|---|---:|---:|---:|")
        w(f"| direct | {r['direct_s']:.1f} | {r['direct_start_stop_s']:.1f} "
          f"| {r['direct_cpu_s']:.1f} |")
        w(f"| engine | {r['engine_s']:.1f} | {r['engine_start_stop_s']:.1f} "
          f"| {r['engine_cpu_s']:.1f} |")
        w(f"| overhead | {r['value']:+.1f} % | | {r['cpu_overhead_pct']:+.1f} % |")
        w("")
        w(f"- {r['figure']}: {r['value']:.1f} {r['unit']}; target <= {r['target']:g} %: "
          f"{_met(r['target_met'])}; rows "
          f"{'identical, bit for bit' if r['rows_identical'] else '**DIFFERENT**'}")
        w(f"- per slice (engine / direct - 1): "
          f"{', '.join(f'{v:+.1f}' for v in r['slice_overhead_pct'])} % (standard "
          f"deviation {r['slice_spread_pct']:.1f} %)")
    w("")
    return L


def render(out: dict[str, Any], command: str, started: str, m0: dict, load_end: tuple,
           wall_s: float) -> str:
    """The Markdown report."""
    L: list[str] = []
    w = L.append
    w("# Performance")
    w("")
    w(f"Generated by `{command}` (`hyst_benchmarks.report`); every figure below comes "
      "from this one run unless its section says where it is read from. Do not edit by hand.")
    w("")
    w(f"- date: {started} (UTC); the run took {wall_s:.0f} s")
    w(f"- machine: {m0['nproc']} cores, {m0['cpu']}; Linux {m0['kernel']}, Python "
      f"{m0['python']}, {m0['rmw']}")
    w(f"- load average (1, 5, 15 min) at the start: {', '.join(f'{x:.2f}' for x in m0['load'])}; "
      f"at the end: {', '.join(f'{x:.2f}' for x in load_end)}"
      + ("  (**loaded machine: the rates and the timing figures are lower and noisier than on "
         "an idle one**)" if m0["load"][0] > 0.5 * (m0["nproc"] or 1) else ""))
    w("")

    # -- ping-pong
    pp = {(r["processes"], r["executor"], r["reliable"]): r for r in out["pingpong"]}
    w("## 1. Raw rclpy ping-pong (the baseline)")
    w("")
    w("Two nodes, one stamped `JointState` each way per round trip (4 and 2 channels, as "
      "sensor and command), `python -m hyst_benchmarks.pingpong`. Executor `wait_set`: "
      "no executor, each side takes its messages from a wait set of its one subscription "
      "(`hyst_common.ros_edge.RealtimeInput`), as the bench's plant and controller do "
      "in process launches.")
    w("")
    w("| processes | executor | QoS | round trips/s | note |")
    w("| --- | --- | --- | ---: | --- |")
    for r in out["pingpong"]:
        w(f"| {r['processes']} | {r['executor']} | {'reliable' if r['reliable'] else 'best effort'}"
          f" | {_f(r['round_trips_per_s'])} | {r['error']} |")
    w("")

    e = out["edge"]
    w(f"Message edge, one {e['channels']}-channel vector ({e['bytes']} bytes), measured in this "
      f"run: `VectorCodec` encode {e['encode_us']:.1f} us, decode {e['decode_us']:.1f} us; "
      f"`make_vector` + rclpy serialisation {e['rclpy_serialize_us']:.1f} us, rclpy "
      f"deserialisation {e['rclpy_deserialize_us']:.1f} us (`edge_costs` of the report module).")
    w("")

    # -- lockstep loop
    w("## 2. The bench's lockstep loop through the node graph")
    w("")
    w("`hyst_experiment <scenario> --launch process|composed --executor ... --clock lockstep` "
      "(plant, controller and recorder, real physics and control, recorded to a bag); "
      "steps/s = samples / the plant's loop wall time (start-up excluded). In process "
      "launches the plant and the controller take their input (command, sample) in a thread "
      "of their own from a wait set of that one subscription, and the executor named serves "
      "the rest (timers, status, parameters); composed, every callback runs on the executor. "
      "Ratio: to the reliable ping-pong of the same hot path in section 1 (process: two "
      "processes, `wait_set`; composed: one process, the same executor). Targets: "
      f"cross-process >= {TARGET_PROCESS_RATIO:.0%} of the ping-pong, composed >= "
      f"{TARGET_COMPOSED_RATIO:.0%} of it and faster than real time (issue 18). In process "
      "mode the recorder process "
      "always uses the SingleThreadedExecutor (see the notes).")
    w("")
    w("| scenario | sampling | launch | executor | steps | steps/s | real-time factor | "
      "ratio to ping-pong | target |")
    w("| --- | ---: | --- | --- | ---: | ---: | ---: | ---: | --- |")
    for r in out["loop"]:
        base = pp.get(baseline_key(r["launch"], r["executor"]), {})
        rate = r["steps_per_s"]
        b = base.get("round_trips_per_s", float("nan"))
        ratio = rate / b if b and not math.isnan(b) and not math.isnan(rate) else float("nan")
        if math.isnan(rate):
            ok = None
        elif r["launch"] == "process":
            ok = None if math.isnan(ratio) else ratio >= TARGET_PROCESS_RATIO
        else:
            ok = None if math.isnan(ratio) else (ratio >= TARGET_COMPOSED_RATIO
                                                 and r["real_time_factor"] >= 1.0)
        w(f"| {r['scenario']} | {r['sample_time_s'] * 1e3:g} ms | {r['launch']} | "
          f"{r['executor']} | {r['steps']} | {_f(rate)} | {_f(r['real_time_factor'], '.2f')} | "
          f"{_f(ratio, '.2f')} | {_met(ok)}{' (' + r['error'] + ')' if r['error'] else ''} |")
    w("")

    mw = out.get("mcap_writer")
    composed = [r["steps_per_s"] for r in out["loop"]
                if r["launch"] == "composed" and not math.isnan(r["steps_per_s"])]
    if mw and composed:
        from hyst_benchmarks.mcap_writer import KEEP_THRESHOLD, own_writer_bound
        fastest = max(composed)
        bound = own_writer_bound(mw, fastest)
        verdict = ("no project copy can reach the threshold" if bound <= KEEP_THRESHOLD
                   else "a copy costs time too: the decision rests on the one measured")
        w("The recorder writes its bags with the `mcap` package's `Writer` (issue 18: the "
          "project's own writer it replaced bought 4.2 % of the composed loop rate at 4353 "
          "steps/s, 6.4 against 16.0 us per step: `python -m hyst_benchmarks.mcap_writer` at "
          "commit bed3409). The "
          f"messages of {mw['steps']:,} bench steps ({mw['messages_per_step']} per step) with "
          "the recorder's chunk size and zstd, CPU time, median of "
          f"{mw['repeats']} alternating repeats (`python -m hyst_benchmarks.mcap_writer`): "
          f"`mcap.writer.Writer` {mw['mcap_us_per_step']:.1f} us per step, the recorder's "
          f"`BagWriter.write` (with its counts and file) {mw['bag_writer_us_per_step']:.1f} us. "
          f"At the fastest composed rate above ({_f(fastest)} steps/s) a project copy of the "
          f"writer that cost nothing would raise the composed loop rate by at most "
          f"{100 * bound:.1f} % (issue 18 keeps a project copy of a library's job above "
          f"{100 * KEEP_THRESHOLD:.0f} %): {verdict}. The bag reader's own scan "
          "(`hyst_recorder.bag.stream.McapScan`) is not in the loop.")
        w("")

    fc = out.get("flow_control")
    if fc:
        w("Cost of the lockstep flow control (the plant holds sample k until the recorder "
          "holds sample k - `bench.recorder_window`; `--set hyst_plant.bench.recorder_window=0` "
          f"turns it off and can lose messages under load): {fc['scenario']}, process launch, "
          f"{fc['executor']}, {fc['steps']} samples, {fc['rounds']} alternating round(s) "
          "(`loop.flow_control_cost`), medians:")
        w("")
        w("| flow control | steps/s per run | median steps/s | samples lost |")
        w("| --- | --- | ---: | --- |")
        for key, label in (("with", "on (default)"), ("without", "off (window 0)")):
            rates = ", ".join(_f(r["steps_per_s"]) for r in fc[key])
            lost = ", ".join(str(r.get("lost", "-")) for r in fc[key])
            w(f"| {label} | {rates} | {_f(fc[key + '_median_steps_per_s'])} | {lost} |")
        w("")
        w(f"Ratio on/off: {_f(fc['ratio'], '.2f')}.")
        w("")

    # -- cores
    w("## 3. Core step cost (no ROS)")
    w("")
    w("`hyst_benchmarks.cores.measure()` (`hyst_benchmark_cores`): us per step, wall clock; "
      f"pair = plant + controller, target {CORE_TARGET_US:g} us (issue 18).")
    w("")
    w("```")
    w(out["cores_table"])
    w("```")
    w("")

    # -- recorder
    w("## 4. Recorder throughput")
    w("")
    w("`python -m hyst_benchmarks.recorder_rate`: a publisher paced by the monotonic clock "
      "sends sensor-shaped vectors to a recorder process (bench QoS: reliable, keep-last 1000), "
      "announces the count, and the bag is read back. Target: no loss at "
      f"{TARGET_RECORDER_MSG_PER_S:,.0f} msg/s.")
    w("")
    w("| requested msg/s | achieved msg/s | published | in the bag | lost | bytes/message | "
      "bag bytes/message (zstd) |")
    w("| ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in out["recorder"]:
        w(f"| {r['rate_hz']:.0f} | {r['publish_rate_hz']:.0f} | {r['published']} | "
          f"{r['recorded']} | {r['lost']} | {r['message_bytes']} | "
          f"{r['bag_bytes_per_message']:.1f} |" + (f" {r['error']}" if r["error"] else ""))
    lossless = [r["publish_rate_hz"] for r in out["recorder"] if r["lost"] == 0 and not r["error"]]
    at_target = [r for r in out["recorder"] if r["rate_hz"] >= TARGET_RECORDER_MSG_PER_S]
    w("")
    target_ok = (at_target[0]["lost"] == 0 and not at_target[0]["error"]) if at_target else None
    w(f"Highest rate sustained without loss in this run: "
      f"{_f(max(lossless) if lossless else None)} msg/s; target {_met(target_ok)}.")
    w("")

    # -- wall clock
    w("## 5. Wall-clock mode")
    w("")
    w("`hyst_experiment <scenario> --clock wallclock` (process: three processes; composed: "
      "the nodes separate in one process on the EventsExecutor, as a component container "
      "runs them); the plant's and the "
      "controller's final `/diagnostics` statuses in the bag (`hyst_plant_node.wallclock.TickTimes`). "
      "Jitter: tick start minus its scheduled time; execution: the plant's tick (apply, "
      "integrate, publish) and the controller's step (control law, publish). Overrun: a tick "
      f"that ends more than one period late. Target: < {TARGET_OVERRUN_FRACTION:.1%} overruns "
      "at 2 kHz over 60 s on an idle machine; composed (issue 18): < "
      f"{TARGET_OVERRUN_FRACTION:.1%} overruns and missed commands at 2 kHz and 10 kHz over "
      "60 s on an idle machine.")
    w("")
    w("| scenario | launch | rate | run | state | ticks | period mean (min, max) [us] | "
      "jitter p50 / p99 / "
      "max [us] | plant tick min / mean / max [us] | controller step min / mean / max [us] | "
      "overruns | missed commands | target |")
    w("| --- | --- | ---: | ---: | --- | ---: | --- | --- | --- | --- | ---: | ---: | --- |")
    for r in out["wallclock"]:
        p, c = r["plant"], r["controller"]
        launch = r.get("launch", "process")
        ok = None
        if r["ticks"] and launch == "composed":
            ok = max(r["overrun_fraction"], r["missed_fraction"]) < TARGET_OVERRUN_FRACTION
        elif r["ticks"] and r["rate_hz"] == 2000:
            ok = r["overrun_fraction"] < TARGET_OVERRUN_FRACTION
        w(f"| {r['scenario']} | {launch} | {r['rate_hz']:.0f} Hz | {r['duration_s']:g} s | {r['state']} | "
          f"{r['ticks']} | {_us(p.get('period_mean_s'))} ({_us(p.get('period_min_s'))}, "
          f"{_us(p.get('period_max_s'))}) | {_us(p.get('jitter_p50_s'))} / "
          f"{_us(p.get('jitter_p99_s'))} / {_us(p.get('jitter_max_s'))} | "
          f"{_us(p.get('exec_min_s'))} / {_us(p.get('exec_mean_s'))} / {_us(p.get('exec_max_s'))}"
          f" | {_us(c.get('exec_min_s'))} / {_us(c.get('exec_mean_s'))} / "
          f"{_us(c.get('exec_max_s'))} | {p.get('overruns', '-')} "
          f"({_f(100 * r['overrun_fraction'], '.2f')} %) | {p.get('missed_commands', '-')} "
          f"({_f(100 * r.get('missed_fraction', float('nan')), '.2f')} %) | "
          f"{_met(ok)}{' (' + r['error'] + ')' if r['error'] else ''} |")
    w("")
    w("Round trip (plant publishes sample k, receives its answer) and scheduling of the "
      "loop threads (`bench.realtime` / `realtime.*`: SCHED_FIFO where permitted):")
    w("")
    for r in out["wallclock"]:
        p = r["plant"]
        w(f"- {r['scenario']} ({r.get('launch', 'process')}) at {r['rate_hz']:.0f} Hz: "
          "round trip mean / p99 / max "
          f"{_us(p.get('rtt_mean_s'))} / {_us(p.get('rtt_p99_s'))} / {_us(p.get('rtt_max_s'))}"
          f" us; {r.get('scheduling') or 'scheduling not reported'}")
    w("")

    # -- latest results
    lt = out["latest"]
    w("## 6. LATM sweep and NN training (read from the latest results, not re-run)")
    w("")
    s = lt["sweep"]
    if "error" in s:
        w(f"- sweep: {s['error']} (looked for `{s['file']}`)")
    else:
        w(f"- sweep (`{s['file']}`, `{s['command']}`): {s['wall_s']:.1f} s wall, "
          f"{s['samples']:,} samples on {s['jobs']} processes, "
          f"{s['us_per_sample_per_job']:.1f} us per sample per process; target < "
          f"{TARGET_SWEEP_S / 60:g} min: {_met(s['wall_s'] < TARGET_SWEEP_S)}")
    n = lt["nn"]
    if "error" in n:
        w(f"- NN training: {n['error']}")
    else:
        w(f"- NN training (recorded in `{n['file']}` by `hyst_identify`): "
          f"{n.get('train_time_s', float('nan')):.1f} s, {n.get('epochs')} epochs, "
          f"{n.get('seconds_per_epoch', float('nan')):.2f} s per epoch, "
          f"{int(n.get('samples', 0)):,} samples, peak memory "
          f"{_f(n.get('train_peak_rss_mib'), '.0f')} MiB; {_training_target(n)}")
    w("")
    if "study_engine" in out or "study_engine_failed" in out:
        w("## 7. The study engine's overhead (Dask distributed against direct calls)")
        w("")
        if "study_engine" in out:
            L.extend(study_engine_lines(out["study_engine"]))
        else:
            w(f"Not measured: {out['study_engine_failed']}.")
            w("")
    if "pso_fit" in out:
        from hyst_benchmarks.pso_fit import pso_fit_line
        w("## 8. PSO JA fit (`hyst_identify`'s, run now)")
        w("")
        w(f"- {pso_fit_line(out['pso_fit'])}")
        w("")
    w("## Notes")
    w("")
    w("- EventsExecutor (rclpy 7.1.6): `EventsExecutor.spin()` in a process of its own never "
      "delivers a message from another process (and ignores SIGTERM while it blocks), while "
      "`spin_once(timeout)` on the same executor works; the bench nodes and the ping-pong spin "
      "with `spin_once`. A recorder process on the EventsExecutor loses messages of a bench run, "
      "so in process mode the recorder keeps the SingleThreadedExecutor; composed runs record "
      "completely on either executor (tested bit for bit against the batch path). In process "
      "mode with the EventsExecutor the plant and controller can outpace the recorder process "
      "on a loaded machine: its keep-last queues (depth 1000) overflow, it can miss the plant's "
      "final status, and the runner stops it 30 s after the plant ended (the bag names what it "
      "lacks; the row above then shows the failure).")
    w("- The message edge: sensor, command, truth, internals and clock messages have a fixed "
      "layout per run, so the nodes serialise them from a template and parse them with "
      "`hyst_common.ros_edge.VectorCodec` instead of building a `JointState` and letting rclpy "
      "convert it (section 1 gives both costs); after a wake-up the recorder process takes "
      "every message already queued; the "
      "plant and the controller run without `use_sim_time`, so only the recorder takes `/clock` "
      "(once: rclpy's time source subscription is removed). Composed runs: the recorder takes "
      "the nodes' messages from a `LocalTap` (function calls, no DDS delivery; rclpy has no "
      "intra-process transport), so per step only the sample and the command are delivered "
      "through DDS, as in the ping-pong. "
      "The EventsExecutor, in the nodes and in the ping-pong alike, is spun with "
      "`hyst_common.ros_edge.spin_some` (every event of 50 ms in one call).")
    return "\n".join(L) + "\n"


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_benchmark``.

    Returns
    -------
    int
        0 the report written; 1 written without the study engine's overhead
        (a case failed; a line on stderr names it).
    """
    p = argparse.ArgumentParser(prog="hyst_benchmark", description=__doc__.split("\n\n")[0],
                                epilog="exit codes: 0 the report written; 1 written without "
                                       "the study engine's overhead (a case failed)")
    p.add_argument("--quick", action="store_true", help="short measurements (a smoke run)")
    p.add_argument("--output", type=Path, default=Path("docs/PERFORMANCE.md"))
    p.add_argument("--json", type=Path, help="also write the raw figures as JSON")
    a = p.parse_args(argv)
    command = "hyst_benchmark" + "".join(f" {shlex.quote(x)}" for x in (argv if argv is not None
                                                                      else sys.argv[1:]))
    if os.environ.get("HYST_BENCHMARK_COMMAND"):
        command = os.environ["HYST_BENCHMARK_COMMAND"].strip()
    started = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())
    m0 = machine()
    t0 = time.monotonic()
    out = run_all(a.quick, log=lambda s: print(f"hyst_benchmark: {s}", file=sys.stderr, flush=True))
    text = render(out, command, started, m0, os.getloadavg(), time.monotonic() - t0)
    a.output.parent.mkdir(parents=True, exist_ok=True)
    a.output.write_text(text)
    if a.json:
        a.json.write_text(json.dumps({"machine": m0, **out}, indent=1, default=str))
    print(text)
    if "study_engine_failed" in out:
        print(f"hyst_benchmark: study engine overhead not measured: "
              f"{out['study_engine_failed']}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
