"""``hyst_characterise``: the LATM characterisation at every dispersion, one bag each.

Runs the scenario ``latm_characterise`` (open-loop stepped-amplitude sine)
through the node graph once per backlash width (default 0, 5, ..., 50 mA:
the paper's 11 data sets), in composed mode on the events executor (the
fastest graph mode, bit-identical to process mode), writing the bags
``<bags-dir>/<name>/d<width in mA>mA``. The runs are tasks on the Dask engine
(:mod:`hyst_experiments.study.engine`: a local cluster of ``--workers``
processes, default one per core, or ``--scheduler``), each the graph run
of the studies (:func:`hyst_experiments.study.cases.run_graph_command`:
discovery off, on a ROS domain it reserves for itself,
:mod:`hyst_common.domains`). The plant's ``duration_s`` is set to the
signal's length unless ``--set hyst_plant.duration_s=...`` is given. Then it exports the data set
(:mod:`hyst_identification.dataset`) to
``<bags-dir>/<name>/dataset.npz`` and, with ``--report DIR``, writes
``DIR/<name>.md`` and its figure (loops at 0, 25 and 50 mA as in the
paper's figure 2); the run summaries and the runs' wall time go to
``runs.json`` in the bags' folder. ``--report-only`` redoes the export and
the report from existing bags. Exit code 0 when every run finished, else the
first failing run's code.

Amplitude levels. Each run plays the scenario's number of amplitudes (the
paper's five, five periods each), the last one the maximum current. By
default (``--amplitudes staggered``) the levels below the maximum are
spread geometrically over ``--stagger-range`` (0.03-0.4 A) and shifted per
dispersion by a golden-ratio offset (:func:`staggered_amplitudes`), so the
11 data sets together hold 44 different reversal amplitudes instead of the
same four: the NN inverse learns its reversal curves (``theta_inv``) from
these, and the closed-loop tests reverse at 4-16 deg, where the fixed
levels 0.1-0.4 A (7.9-19.3 deg at 0 mA) leave the 4 deg loop outside the
data and the others between its loops. ``--amplitudes scenario`` (or a
``--set hyst_controller.amplitudes_a=[...]``) plays the scenario's levels
at every dispersion.

``--frequencies-hz`` adds runs at other sine frequencies (the identification
excitation; bags ``d<width>mA_f<f>Hz``, 1 Hz keeps the paper's name).
``--batch`` runs the same scenarios through the batch path
(:func:`hyst_experiments.batch.run_batch`: the graph's cores, the same samples
bit for bit, as ``tests/integration/test_latm_characterise.py`` checks), a
task each on the same engine, and writes only the data set, no bags (no report).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

from hyst_experiments.scenarios import CONTROLLER, bags_root, load_scenario
from hyst_experiments.study.cases import graph_command, run_graph_command
from hyst_experiments.study.engine import add_scheduler_argument, run_tasks
from hyst_controller_node.core.latm_open_loop import OpenLoopSineParams
from hyst_common.console import console_main
from hyst_common.params import ParameterError, build, describe
from hyst_experiments.analysis.latm import metrics, plot_loops
from hyst_experiments.analysis.latm_characterisation import run_from_record
from hyst_experiments.batch import run_batch as run_cores
from hyst_experiments.batch import scenario_cores
from hyst_identification.dataset import export_dataset, export_runs

SCENARIO = "latm_characterise"
#: The paper's dispersions: 0 to 50 mA in 5 mA steps.
DEFAULT_DISPERSIONS_MA = tuple(range(0, 55, 5))
#: Default ``--stagger-range``: range of the staggered levels below the maximum, A.
DEFAULT_STAGGER_RANGE_A = (0.03, 0.4)
#: Dispersions shown in the loop figure (the paper's figure 2).
FIGURE_DISPERSIONS_MA = (0, 25, 50)
#: Run summaries and the wall time of the runs, in the bags' folder.
RUNS_FILE = "runs.json"


def run_name(dispersion_ma: float, frequency_hz: float = 1.0) -> str:
    """Bag folder name of one dispersion, e.g. ``d05mA`` (1 Hz) or ``d05mA_f2p5Hz``."""
    if dispersion_ma == int(dispersion_ma):
        name = f"d{int(dispersion_ma):02d}mA"
    else:
        name = f"d{dispersion_ma:g}mA".replace(".", "p")
    if frequency_hz != 1.0:
        name += f"_f{frequency_hz:g}Hz".replace(".", "p")
    return name


#: Golden-ratio conjugate: the offsets ``frac((j + 1) g)`` of consecutive runs are far apart.
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def staggered_amplitudes(index: int, levels: int, top_a: float, low_a: float,
                         high_a: float) -> list[float]:
    """Amplitude levels of run ``index``: ``levels - 1`` staggered ones, then ``top_a``.

    Level ``i`` (0-based, below the top) is ``low_a (high_a / low_a) ** ((i +
    o) / (levels - 1))`` with the run's offset ``o = frac((index + 1) g)``,
    ``g`` the golden-ratio conjugate: every run spans the same geometric
    range, and the runs' levels interleave.

    Parameters
    ----------
    index : int
        Run number (0, 1, ...).
    levels : int
        Levels per run, the top one included (at least 2).
    top_a : float
        Last level (the maximum current), A.
    low_a, high_a : float
        Range of the staggered levels, A (``0 < low_a < high_a <= top_a``).

    Returns
    -------
    list of float
        Ascending amplitudes, A (rounded to 1 uA).
    """
    if levels < 2 or not 0.0 < low_a < high_a <= top_a:
        raise ValueError(f"staggered amplitudes need levels >= 2 and 0 < low ({low_a:g} A) "
                         f"< high ({high_a:g} A) <= top ({top_a:g} A)")
    offset = ((index + 1) * GOLDEN) % 1.0
    n = levels - 1
    return [round(low_a * (high_a / low_a) ** ((i + offset) / n), 6)
            for i in range(n)] + [top_a]


def staggered_levels(dispersions_ma: list[float], overrides: list[str] = (),
                     low_a: float = DEFAULT_STAGGER_RANGE_A[0],
                     high_a: float = DEFAULT_STAGGER_RANGE_A[1]) -> dict[float, list[float]]:
    """The staggered amplitude levels of each dispersion's run, A.

    As many levels as the scenario's ``amplitudes_a`` (with ``overrides``),
    its largest on top, run ``j`` of ``dispersions_ma`` staggered by
    :func:`staggered_amplitudes`.
    """
    amplitudes = load_scenario(SCENARIO, list(overrides)).resolved[CONTROLLER]["amplitudes_a"]
    top = max(float(a) for a in amplitudes)
    return {d: staggered_amplitudes(j, len(amplitudes), top, low_a, high_a)
            for j, d in enumerate(dispersions_ma)}


def amplitude_overrides(dispersions_ma: list[float], overrides: list[str], mode: str,
                        low_a: float, high_a: float) -> dict[float, list[str]]:
    """The amplitude override of each dispersion's run (none: the scenario's levels)."""
    if mode == "scenario" or any(o.startswith("hyst_controller.amplitudes_a=")
                                 for o in overrides):
        return {d: [] for d in dispersions_ma}
    return {d: [f"hyst_controller.amplitudes_a={levels!r}"]
            for d, levels in staggered_levels(dispersions_ma, overrides, low_a, high_a).items()}


def run_overrides(dispersion_ma: float, frequency_hz: float, overrides: list[str]) -> list[str]:
    """Scenario overrides of one run (the plant's duration follows the signal)."""
    sets = [f"hyst_plant.backlash.width_a={dispersion_ma * 1e-3!r}"]
    if frequency_hz != 1.0:
        sets.append(f"hyst_controller.frequency_hz={frequency_hz!r}")
    sets += [o for o in overrides if not o.startswith("hyst_plant.duration_s=")]
    given = [o for o in overrides if o.startswith("hyst_plant.duration_s=")]
    return sets + (given or [f"hyst_plant.duration_s={signal_duration_s(sets)!r}"])


def batch_characterisation_run(job: tuple[float, float, list[str]]):
    """One characterisation run ``(dispersion mA, frequency Hz, overrides)`` on the batch path.

    Raises
    ------
    RuntimeError
        When the run faulted or ended short.
    """
    dispersion_ma, frequency_hz, overrides = job
    scenario = load_scenario(SCENARIO, run_overrides(dispersion_ma, frequency_hz, overrides))
    sim, controller, n = scenario_cores(scenario)
    rec = run_cores(sim, controller, n)
    if rec.fault or len(rec.t_ns) != n:
        raise RuntimeError(f"{run_name(dispersion_ma, frequency_hz)}: {len(rec.t_ns)} of {n} "
                           f"samples, fault {rec.fault}")
    return run_from_record(run_name(dispersion_ma, frequency_hz), dispersion_ma * 1e-3,
                           frequency_hz, sim.params.sample_time_s, rec)


def run_batch(folder: Path, dispersions_ma: list[float], frequencies_hz: list[float],
              overrides: list[str], per_run: dict[float, list[str]] | None = None, *,
              scheduler: str | None = None, workers: int | None = None) -> Path:
    """Every (dispersion, frequency) through the batch path, a task each; writes ``dataset.npz``.

    ``per_run`` adds overrides to each dispersion's runs (the staggered
    amplitudes); ``scheduler`` and ``workers`` choose the Dask cluster
    (:func:`hyst_experiments.study.engine.dask_client`).
    """
    per_run = per_run or {}
    work = [(d, f, list(overrides) + per_run.get(d, [])) for d in dispersions_ma
            for f in frequencies_hz]
    runs = run_tasks(batch_characterisation_run, work, label="hyst_characterise", unit="run",
                     scheduler=scheduler, workers=workers, note=lambda j, run: run.name)
    return export_runs(runs, folder / "dataset.npz")


def signal_duration_s(overrides: list[str]) -> float:
    """Length of the open-loop signal of the scenario with ``overrides``, s."""
    values = load_scenario(SCENARIO, overrides).resolved[CONTROLLER]
    names = {i.name for i in describe(OpenLoopSineParams)}
    p = build(OpenLoopSineParams, {k: v for k, v in values.items() if k in names})
    return p.start_s + p.signal_duration_s


def check_run(summary: dict, n_samples: int) -> str:
    """Why a finished run's bag is not a clean characterisation ("" when it is).

    A run on a ROS domain that another graph also uses receives foreign
    commands (counted as stale) or samples; its bag must not be used.
    """
    if summary.get("exit_code", 1) != 0:
        return f"exit code {summary.get('exit_code')}, state {summary.get('state')}"
    stale = summary.get("counters", {}).get("stale_commands", 0)
    if stale or summary.get("steps") != n_samples or summary.get("commands") != n_samples:
        return (f"{summary.get('steps')} samples and {summary.get('commands')} commands "
                f"recorded for {n_samples}, {stale} stale commands: another graph on the "
                f"same ROS domain?")
    return ""


def stderr_log(bags: Path, dispersion_ma: float) -> Path:
    """Where a graph run's stderr goes: ``<bags>/<run name>.stderr.log``, beside its bag."""
    return bags / f"{run_name(dispersion_ma)}.stderr.log"


def _run_command(job: tuple[list[str], str]) -> tuple[int, dict | None]:
    """One graph run (a task): :func:`hyst_experiments.study.cases.run_graph_command`."""
    cmd, log = job
    return run_graph_command(cmd, Path(log))


def run_all(bags: Path, dispersions_ma: list[float], overrides: list[str],
            per_run: dict[float, list[str]] | None = None, *, scheduler: str | None = None,
            workers: int | None = None) -> dict[float, dict]:
    """Run every dispersion, a task each; returns each run's JSON summary (or its exit code).

    ``per_run`` adds overrides to each dispersion's run (the staggered amplitudes).
    Each run's stderr goes to :func:`stderr_log`; the file is kept, and named
    with its last lines, when the run did not finish cleanly
    (:func:`check_run`), and removed otherwise. ``scheduler`` and
    ``workers`` choose the Dask cluster (its workers need ``bags`` on shared
    storage).
    """
    per_run = per_run or {}
    results: dict[float, dict] = {}
    n_samples = round(signal_duration_s(overrides) / load_scenario(
        SCENARIO, overrides).resolved["hyst_plant"]["sample_time_s"])
    jobs = [(graph_command(SCENARIO, [f"hyst_plant.backlash.width_a={d * 1e-3!r}", *overrides,
                                      *per_run.get(d, [])], bags, run_name(d)),
             str(stderr_log(bags, d)))
            for d in dispersions_ma]

    def finished(j: int, outcome: tuple[int, dict | None]) -> None:
        d = dispersions_ma[j]
        code, summary = outcome
        results[d] = summary if summary is not None else {"exit_code": code,
                                                          "state": "no summary"}
        log = stderr_log(bags, d)
        why = check_run(results[d], n_samples)
        if why:
            tail = log.read_text(errors="replace").splitlines()[-5:]
            message = (f"hyst_characterise: {run_name(d)} failed ({why}); its stderr: {log}"
                       + "".join(f"\n  {line}" for line in tail))
        else:
            log.unlink()
            message = f"hyst_characterise: {run_name(d)} {results[d].get('state')} (exit {code})"
        print(message, file=sys.stderr)

    run_tasks(_run_command, jobs, label="hyst_characterise", unit="run", scheduler=scheduler,
              workers=workers, on_result=finished,
              note=lambda j, _: run_name(dispersions_ma[j]))
    return results


def _truth_of(bag: Path) -> str:
    """The LATM core hysteresis a bag's run had (its ``params.yaml``)."""
    from hyst_experiments.analysis.registry import bag_parameters
    from hyst_plant_node.core.latm import LatmHysteresisParams

    plant = bag_parameters(bag).get("hyst_plant", {})
    model = plant.get("hysteresis", {}).get("model") if isinstance(
        plant.get("hysteresis"), dict) else plant.get("hysteresis.model")
    return model or LatmHysteresisParams().model


def write_report(folder: Path, report_dir: Path, name: str, command: str) -> Path:
    """Write ``report_dir/<name>.md`` and the loop figure from every bag in ``folder``."""
    found = [p for p in folder.iterdir() if (p / "metadata.yaml").exists()]
    rows = sorted(((metrics(p), p) for p in found), key=lambda r: r[0]["dispersion_a"])
    by_ma = {round(1e3 * m["dispersion_a"]): p for m, p in rows}
    shown = [by_ma[d] for d in FIGURE_DISPERSIONS_MA if d in by_ma]
    report_dir.mkdir(parents=True, exist_ok=True)
    fig = plot_loops(shown, report_dir / f"{name}_loops.png",
                     "LATM loops with emulated dispersion (cf. ja_nn paper, fig. 2)")
    first = rows[0][0]
    runs = json.loads((folder / RUNS_FILE).read_text()) if (folder / RUNS_FILE).exists() else {}
    loop_wall = [runs.get("summaries", {}).get(p.name, {}).get("loop_wall_s", math.nan)
                 for _, p in rows]
    commands = runs.get("commands", [])
    levels = len(first["loops"])
    lines = [
        f"# LATM characterisation ({name})", "",
        f"Generated by `{command}`; do not edit by hand. The numbers come from",
        "the bags (encoder angle, clamp current, played command) through",
        "`hyst_experiments.analysis.latm`.", "",
        f"- plant truth (`hyst_plant.hysteresis.model`): {_truth_of(rows[0][1])}",
        f"- {len(rows)} bags, {first['samples']} samples each at "
        f"{first['sample_time_s'] * 1e3:g} ms, {levels} amplitude levels each (listed per "
        f"bag below)",
        f"- loop wall time per run (composed graph, events executor): "
        f"{min(loop_wall):.0f} to {max(loop_wall):.0f} s; wall time of the run "
        f"command(s): " + ", ".join(f"{c['wall_s']:.0f} s for {len(c['runs'])} runs "
                                    + (f"with {c['jobs']} at once" if "jobs" in c else
                                     f"on the Dask engine ({c.get('scheduler', 'local')}, "
                                     f"{c.get('workers', 'a worker per core')} workers)")
                                    for c in commands), "",
        f"![loops at {', '.join(map(str, FIGURE_DISPERSIONS_MA))} mA]({fig.name})", "",
        "Loop of the last period at each amplitude level: height = peak-to-peak encoder",
        "angle, width = clamp current between the rising and the falling branch at 0 rad.", "",
        "| dispersion [mA] | amplitudes [A] | "
        + " | ".join(f"height {j + 1} [deg]" for j in range(levels))
        + " | " + " | ".join(f"width {j + 1} [mA]" for j in range(levels))
        + " | samples / amplitude |",
        "| --- | --- |" + " --- |" * (2 * levels + 1),
    ]
    for m, _ in rows:
        heights = " | ".join(f"{math.degrees(lp['height_rad']):.2f}" for lp in m["loops"])
        widths = " | ".join(f"{1e3 * lp['width_a']:.1f}" for lp in m["loops"])
        counts = sorted({lp["samples"] for lp in m["loops"]})
        amplitudes = ", ".join(f"{lp['amplitude_a']:g}" for lp in m["loops"])
        lines.append(f"| {1e3 * m['dispersion_a']:g} | {amplitudes} | {heights} | {widths} | "
                     f"{', '.join(map(str, counts))} |")
    path = report_dir / f"{name}.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_characterise", description=__doc__.split("\n\n")[0])
    p.add_argument("--name", default="latm_characterisation",
                   help="folder of the bags under --bags-dir (default %(default)s)")
    p.add_argument("--bags-dir", type=Path, help="folder of the bags (default: bags/)")
    p.add_argument("--dispersions-ma", type=float, nargs="+",
                   default=list(DEFAULT_DISPERSIONS_MA),
                   help="backlash widths in mA (default 0 5 ... 50)")
    p.add_argument("--frequencies-hz", type=float, nargs="+", default=[1.0],
                   help="sine frequencies, one run each per dispersion (default 1: the "
                   "paper's)")
    p.add_argument("--amplitudes", choices=("staggered", "scenario"), default="staggered",
                   help="amplitude levels: staggered per dispersion over --stagger-range "
                   "(default), or the scenario's at every dispersion (also when "
                   "--set hyst_controller.amplitudes_a=... is given)")
    p.add_argument("--stagger-range", type=float, nargs=2, metavar=("LOW_A", "HIGH_A"),
                   default=list(DEFAULT_STAGGER_RANGE_A),
                   help="range of the staggered levels below the maximum, A (default "
                   f"{DEFAULT_STAGGER_RANGE_A[0]:g} {DEFAULT_STAGGER_RANGE_A[1]:g})")
    p.add_argument("--batch", action="store_true",
                   help="run through the batch path (no bags): write the data set only")
    add_scheduler_argument(p)
    p.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                   help="override a scenario parameter (repeatable)")
    p.add_argument("--report", type=Path, metavar="DIR",
                   help="write DIR/<name>.md and its figures")
    p.add_argument("--report-only", action="store_true",
                   help="no runs: export and report the bags already in the folder")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_characterise``."""
    args = build_parser().parse_args(argv)
    t0 = time.monotonic()
    overrides = list(args.set)
    try:
        if not any(o.startswith("hyst_plant.duration_s=") for o in overrides):
            overrides.append(f"hyst_plant.duration_s={signal_duration_s(overrides)!r}")
        load_scenario(SCENARIO, overrides)
        per_run = amplitude_overrides(args.dispersions_ma, overrides, args.amplitudes,
                                      *args.stagger_range)
    except (ParameterError, FileNotFoundError, ValueError) as e:
        print(f"hyst_characterise: {e}", file=sys.stderr)
        return 2
    folder = (args.bags_dir or bags_root()).resolve() / args.name
    if args.batch:
        if args.report or args.report_only:
            print("hyst_characterise: --batch writes no bags, so no report", file=sys.stderr)
            return 2
        folder.mkdir(parents=True, exist_ok=True)
        dataset = run_batch(folder, args.dispersions_ma, args.frequencies_hz, list(args.set),
                            per_run, scheduler=args.scheduler, workers=args.workers)
        print(f"hyst_characterise: data set {dataset} ({time.monotonic() - t0:.1f} s)",
              file=sys.stderr)
        return 0
    if args.frequencies_hz != [1.0]:
        print("hyst_characterise: --frequencies-hz other than 1 needs --batch (the graph "
              "runs use the scenario's frequency; pass --set hyst_controller.frequency_hz=F "
              "and another --name instead)", file=sys.stderr)
        return 2
    bags = [folder / run_name(d) for d in args.dispersions_ma]
    if not args.report_only:
        existing = [b.name for b in bags if b.exists()]
        if existing:
            print(f"hyst_characterise: {folder} already holds {', '.join(existing)}",
                  file=sys.stderr)
            return 2
        folder.mkdir(parents=True, exist_ok=True)
        results = run_all(folder, args.dispersions_ma, overrides, per_run,
                          scheduler=args.scheduler, workers=args.workers)
        n_samples = round(signal_duration_s(overrides) / load_scenario(
            SCENARIO, overrides).resolved["hyst_plant"]["sample_time_s"])
        problems = {d: check_run(results[d], n_samples) for d in args.dispersions_ma}
        runs_file = folder / RUNS_FILE
        record = json.loads(runs_file.read_text()) if runs_file.exists() else {"commands": []}
        record["commands"].append({"wall_s": time.monotonic() - t0,
                                   "scheduler": args.scheduler or "local",
                                   "workers": args.workers or os.cpu_count(),
                                   "runs": [run_name(d) for d in args.dispersions_ma]})
        record.setdefault("summaries", {}).update(
            {run_name(d): results[d] for d in args.dispersions_ma})
        runs_file.write_text(json.dumps(record, indent=2))
        bad = {d: why for d, why in problems.items() if why}
        for d, why in bad.items():
            print(f"hyst_characterise: {run_name(d)} is not usable: {why} (stderr: "
                  f"{stderr_log(folder, d)})", file=sys.stderr)
        if bad:
            return 1
    dataset = export_dataset(bags, folder / "dataset.npz")
    print(f"hyst_characterise: data set {dataset}", file=sys.stderr)
    if args.report:
        command = "hyst_characterise " + " ".join(argv if argv is not None else sys.argv[1:])
        report = write_report(folder, args.report.resolve(), args.name, command)
        print(f"hyst_characterise: report {report}", file=sys.stderr)
    print(f"hyst_characterise: {len(bags)} bags, {time.monotonic() - t0:.1f} s",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
