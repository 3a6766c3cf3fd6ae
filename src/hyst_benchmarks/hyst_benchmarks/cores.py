"""``hyst_benchmark_cores``: core step cost without ROS, every plant model with every controller.

For every plant model of :data:`hyst_plant_node.core.registry.PLANT_MODELS`
and every controller of :data:`hyst_controller_node.core.registry.CONTROLLERS`
(so models added later are measured without touching this file), the
scenarios of ``config/*.yaml`` that run that pair are measured; a controller
with a ``compensation`` choice parameter is measured once per choice
(``none``, ``mnn``, ...). Per scenario and variant, after one untimed closed
loop run that records the sensor readings and commands:

``plant_us``
    ``measure()``, ``truth()`` and ``advance(u)`` of a fresh plant
    simulator, replaying the recorded commands, microseconds per step;
``controller_us``
    ``step(t, y)`` of a fresh controller, replaying the recorded readings;
``pair_us``
    ``plant_us + controller_us``, compared with :data:`TARGET_US`;
``loop_us``, ``loop_steps_per_s``
    the batch path, :func:`hyst_experiments.batch.run_batch` (what sweeps and
    the results use: the pair plus the loop's bookkeeping).

Each figure is the median over ``repeats`` of the mean over ``steps``
samples (the first ``steps`` of the scenario, fewer if it is shorter). A
plant model that no scenario runs is measured alone, with its default
parameters and zero commands; a controller that no scenario runs is listed
without figures.

``python -m hyst_benchmarks.cores [--json FILE] [--steps N] [--repeats R]
[--clock wall|cpu] [--only PLANT[:CONTROLLER]]`` (console script
``hyst_benchmark_cores``) prints the table; :func:`measure` returns the rows for
the report generator.

Before/after on a shared machine: ``--baseline SRC [--rounds N]`` measures
the packages of the source tree ``SRC`` (laid out like ``src/``, e.g. an
export of an older commit: ``git archive HEAD src | tar -x -C /tmp/base``,
then ``--baseline /tmp/base/src``) and this tree in alternating rounds, each
in a fresh interpreter, and prints both tables (median over the rounds of
each figure) and the ratios this tree / baseline. Alternating rounds put
both variants under the same load, so the ratios hold when the absolute
figures drift with the machine's load.
A scenario that cannot be built or run gives a row without figures whose
``error`` says why (``error`` is ``None`` in a measured row).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.scenarios import CONTROLLER, PLANT, config_dir, load_scenario
from hyst_controller_node.core.registry import CONTROLLERS, controller_variants
from hyst_common.console import console_main
from hyst_common.params import describe
from hyst_common.stamps import ns_to_s
from hyst_plant_node.core.registry import PLANT_MODELS

#: Issue 18's target for one step of plant plus controller, microseconds (issue 7 had 20).
TARGET_US = 3.0


#: Clocks a figure can be taken with: elapsed time, or the CPU time of this process
#: (which leaves out the time spent waiting for a core on a shared machine).
CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}


def _median_us(make: Callable[[], Any], run: Callable[[Any], int], repeats: int,
               clock: str = "wall") -> float:
    """Median over ``repeats`` of the time per step of ``run(make())``, us.

    ``make()`` builds fresh cores outside the timed part; ``run`` steps them
    and returns the number of steps.
    """
    now = CLOCKS[clock]
    costs = []
    for _ in range(repeats):
        cores = make()
        gc.collect()
        t0 = now()
        n = run(cores)
        costs.append((now() - t0) / n * 1e6)
    return statistics.median(costs)



def scenario_pairs() -> dict[tuple[str, str], list[str]]:
    """Scenario names of ``config/*.yaml`` per ``(plant model, controller)`` pair."""
    pairs: dict[tuple[str, str], list[str]] = {}
    for path in sorted(config_dir().glob("*.yaml")):
        sc = load_scenario(str(path))
        key = (sc.resolved[PLANT].get("plant", "reluctance"),
               sc.resolved[CONTROLLER]["controller"])
        pairs.setdefault(key, []).append(path.stem)
    return pairs


def measure_scenario(scenario: str, variant: str = "", steps: int = 2000,
                     repeats: int = 5, clock: str = "wall") -> dict[str, Any]:
    """Step costs of one scenario (with an optional ``name=value`` controller override).

    Parameters
    ----------
    scenario : str
        Scenario name (``config/<name>.yaml``) or path.
    variant : str
        ``name=value`` override of the controller section, or ``""``.
    steps : int
        Samples per repeat (at most the scenario's).
    repeats : int
        Repeats; the median is kept.
    clock : str
        ``"wall"`` (elapsed time) or ``"cpu"`` (this process's CPU time).

    Returns
    -------
    dict
        One row (see the module docstring), plain JSON types.
    """
    overrides = [f"{CONTROLLER}.{variant}"] if variant else []
    sc = load_scenario(scenario, overrides)

    def fresh() -> tuple[Any, Any, int]:
        return scenario_cores(sc)

    sim, ctl, n_samples = fresh()
    n = min(steps, n_samples)
    rec = run_batch(sim, ctl, n)  # untimed: records the inputs of the replays, warms up
    n = len(rec.t_ns)
    commands = list(rec.commands)
    index = [rec.sensor_channels.index(c) for c in ctl.sensor_channels]
    times = [ns_to_s(int(t)) for t in rec.t_ns]
    readings = list(rec.sensors[:, index])

    def plant_run(cores: tuple[Any, Any, int]) -> int:
        s = cores[0]
        for u in commands:
            s.measure()
            s.truth()
            s.advance(u)
        return n

    def controller_run(cores: tuple[Any, Any, int]) -> int:
        step = cores[1].step
        for t, y in zip(times, readings):
            step(t, y)
        return n

    def loop_run(cores: tuple[Any, Any, int]) -> int:
        return len(run_batch(cores[0], cores[1], n).t_ns)

    plant_us = _median_us(fresh, plant_run, repeats, clock)
    controller_us = _median_us(fresh, controller_run, repeats, clock)
    loop_us = _median_us(fresh, loop_run, repeats, clock)
    pair_us = plant_us + controller_us
    return {
        "plant": sc.resolved[PLANT].get("plant", "reluctance"),
        "controller": sc.resolved[CONTROLLER]["controller"],
        "scenario": sc.name, "variant": variant, "steps": n, "repeats": repeats, "clock": clock,
        "plant_us": plant_us, "controller_us": controller_us, "pair_us": pair_us,
        "loop_us": loop_us, "loop_steps_per_s": 1e6 / loop_us,
        "target_us": TARGET_US, "target_met": bool(pair_us <= TARGET_US), "error": None,
    }


def measure_plant_alone(model: str, steps: int = 2000, repeats: int = 5,
                        clock: str = "wall") -> dict[str, Any]:
    """Step cost of a plant model with default parameters and zero commands (no scenario)."""
    entry = PLANT_MODELS[model]
    params = entry.params()
    probe = entry.simulator(params)
    n = min(steps, probe.n_samples)
    zero = np.zeros(len(probe.command_channels))

    def make() -> Any:
        return entry.simulator(params)

    def plant_run(s: Any) -> int:
        for _ in range(n):
            s.measure()
            s.truth()
            s.advance(zero)
        return n

    plant_run(make())
    return {"plant": model, "controller": None, "scenario": None, "variant": "",
            "steps": n, "repeats": repeats, "clock": clock,
            "plant_us": _median_us(make, plant_run, repeats, clock),
            "controller_us": None, "pair_us": None, "loop_us": None,
            "loop_steps_per_s": None, "target_us": TARGET_US, "target_met": None,
            "error": None}


def measure(steps: int = 2000, repeats: int = 5,
            only: Callable[[str, str], bool] | None = None,
            clock: str = "wall") -> list[dict[str, Any]]:
    """Rows for every plant model x controller x scenario x variant (see the module doc).

    Parameters
    ----------
    steps : int
        Samples per repeat (at most each scenario's).
    repeats : int
        Repeats per figure; the median is kept.
    only : callable, optional
        ``only(plant, controller)`` selects pairs (default: all).
    clock : str
        ``"wall"`` (default) or ``"cpu"``: see :data:`CLOCKS`.

    Returns
    -------
    list of dict
        One row per measurement, plain JSON types (``None`` where a figure
        does not apply).
    """
    pairs = scenario_pairs()
    rows: list[dict[str, Any]] = []
    for model in PLANT_MODELS:
        used = False
        for controller in CONTROLLERS:
            if only is not None and not only(model, controller):
                continue
            for scenario in pairs.get((model, controller), []):
                used = True
                for variant in controller_variants(controller):
                    try:
                        rows.append(measure_scenario(scenario, variant, steps, repeats,
                                                     clock))
                    except Exception as e:  # one broken scenario must not hide the others
                        rows.append(_empty_row(model, controller, scenario, variant, repeats,
                                               clock, f"{type(e).__name__}: {e}"))
        if not used and (only is None or only(model, "")):
            rows.append(measure_plant_alone(model, steps, repeats, clock))
    scenario_controllers = {c for _, c in pairs}
    for controller in CONTROLLERS:
        if controller not in scenario_controllers and only is None:
            rows.append(_empty_row(None, controller, None, "", repeats, clock,
                                   "no scenario in config/ runs this controller"))
    return rows


def _empty_row(plant: str | None, controller: str | None, scenario: str | None, variant: str,
               repeats: int, clock: str, error: str) -> dict[str, Any]:
    """A row without figures, saying why."""
    return {"plant": plant, "controller": controller, "scenario": scenario,
            "variant": variant, "steps": 0, "repeats": repeats, "clock": clock, "plant_us": None,
            "controller_us": None, "pair_us": None, "loop_us": None,
            "loop_steps_per_s": None, "target_us": TARGET_US, "target_met": None,
            "error": error}


def _fmt(value: Any, spec: str) -> str:
    """``value`` formatted, or a right-aligned ``-`` for a figure that does not apply."""
    width = int(spec.split(".")[0]) if spec[0].isdigit() else 0
    return "-".rjust(width) if value is None else format(value, spec)


def table(rows: list[dict[str, Any]]) -> str:
    """The rows as a fixed-width text table (us per step; ``met``: pair <= target)."""
    text = [[r["plant"] or "-", r["controller"] or "-", r["scenario"] or "-",
             r["variant"] or "-"] for r in rows]
    names = ("plant", "controller", "scenario", "variant")
    widths = [max([len(n)] + [len(t[i]) for t in text]) for i, n in enumerate(names)]
    figures = ("steps", "plant us", "ctrl us", "pair us", "target", "met", "loop us",
               "loop/s")
    lines = ["  ".join(n.ljust(w) for n, w in zip(names, widths)) + "  "
             + " ".join(f"{f:>8}" for f in figures)]
    for t, r in zip(text, rows):
        met = "-" if r["target_met"] is None else ("yes" if r["target_met"] else "no")
        cells = (f"{r['steps']:>8}", _fmt(r["plant_us"], "8.1f"), _fmt(r["controller_us"], "8.1f"),
                 _fmt(r["pair_us"], "8.1f"), f"{r['target_us']:8.1f}", f"{met:>8}",
                 _fmt(r["loop_us"], "8.1f"), _fmt(r["loop_steps_per_s"], "8.0f"))
        lines.append("  ".join(c.ljust(w) for c, w in zip(t, widths)) + "  " + " ".join(cells))
        if r.get("error"):
            lines.append(f"    not measured: {r['error']}")
    return "\n".join(lines)


def only_filter(spec: str | None) -> Callable[[str, str], bool] | None:
    """``only(plant, controller)`` of a ``PLANT[:CONTROLLER]`` spec (``None``: all)."""
    if not spec:
        return None
    plant, _, controller = spec.partition(":")
    return lambda p, c: p == plant and (not controller or c == controller)


#: Runs :func:`measure` in a fresh interpreter and prints its rows as JSON
#: (only the signature of :func:`measure` is assumed of the measured tree).
_DRIVER = """
import json, sys
from hyst_benchmarks.cores import measure
steps, repeats, clock, spec = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
plant, _, controller = spec.partition(":")
only = (lambda p, c: p == plant and (not controller or c == controller)) if spec else None
json.dump(measure(steps, repeats, only=only, clock=clock), sys.stdout)
"""


def _package_paths(src: str) -> list[str]:
    """The folders of ``src`` that hold a Python package of their own name (``src/<p>/<p>``)."""
    root = Path(src)
    if not root.is_dir():
        raise FileNotFoundError(f"baseline source tree {src!r} is not a folder")
    paths = [str(d) for d in sorted(root.iterdir()) if (d / d.name / "__init__.py").is_file()]
    if not paths:
        raise FileNotFoundError(f"no package folders <p>/<p>/__init__.py under {src!r}")
    return paths


def _measure_in(src: str | None, steps: int, repeats: int, clock: str,
                spec: str) -> list[dict[str, Any]]:
    """:func:`measure` of the tree ``src`` (``None``: this one) in a fresh interpreter."""
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = os.pathsep.join(_package_paths(src) + [env.get("PYTHONPATH", "")])
    out = subprocess.run([sys.executable, "-c", _DRIVER, str(steps), str(repeats), clock,
                          spec or ""], env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def _key(row: dict[str, Any]) -> tuple:
    return row["plant"], row["controller"], row["scenario"], row["variant"]


def median_rows(rounds: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Rows of several rounds merged: the median over the rounds of every figure."""
    merged = []
    for row in rounds[0]:
        same = [r for rs in rounds for r in rs if _key(r) == _key(row)]
        m = dict(row)
        for f in ("plant_us", "controller_us", "loop_us"):
            values = [r[f] for r in same if r[f] is not None]
            m[f] = statistics.median(values) if values else None
        if m["plant_us"] is not None and m["controller_us"] is not None:
            m["pair_us"] = m["plant_us"] + m["controller_us"]
            m["target_met"] = bool(m["pair_us"] <= m["target_us"])
        if m["loop_us"] is not None:
            m["loop_steps_per_s"] = 1e6 / m["loop_us"]
        merged.append(m)
    return merged


def ratio_table(base: list[dict[str, Any]], new: list[dict[str, Any]]) -> str:
    """Ratios new / baseline of the step costs, row by row (rows matched by name)."""
    by_key = {_key(r): r for r in base}
    names = ("plant", "controller", "scenario", "variant")
    text = [[r["plant"] or "-", r["controller"] or "-", r["scenario"] or "-",
             r["variant"] or "-"] for r in new]
    widths = [max([len(n)] + [len(t[i]) for t in text]) for i, n in enumerate(names)]
    figures = ("plant_us", "controller_us", "pair_us", "loop_us")
    lines = ["  ".join(n.ljust(w) for n, w in zip(names, widths)) + "  "
             + " ".join(f"{f.replace('_us', ''):>10}" for f in figures)]
    for t, r in zip(text, new):
        b = by_key.get(_key(r))
        cells = []
        for f in figures:
            ok = b is not None and b[f] and r[f] is not None
            cells.append(f"{r[f] / b[f]:10.2f}" if ok else f"{'-':>10}")
        lines.append("  ".join(c.ljust(w) for c, w in zip(t, widths)) + "  " + " ".join(cells))
    return "\n".join(lines)


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_benchmark_cores``."""
    p = argparse.ArgumentParser(prog="hyst_benchmark_cores", description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=2000,
                   help="samples per repeat (at most each scenario's; default 2000)")
    p.add_argument("--repeats", type=int, default=5, help="repeats; the median is printed")
    p.add_argument("--clock", choices=tuple(CLOCKS), default="wall",
                   help="wall: elapsed time (default); cpu: this process's CPU time, which "
                   "leaves out waiting for a core on a shared machine")
    p.add_argument("--only", metavar="PLANT[:CONTROLLER]",
                   help="measure one plant model (and controller) only, e.g. reluctance:stage")
    p.add_argument("--baseline", metavar="SRC",
                   help="also measure the packages of the source tree SRC (laid out like src/) "
                   "in alternating rounds with this tree; print both and the ratios")
    p.add_argument("--rounds", type=int, default=3,
                   help="rounds per tree with --baseline (medians are printed; default 3)")
    p.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    args = p.parse_args(argv)
    head = (f"Core step cost, no ROS ({args.clock} clock): median of {args.repeats} repeats, "
            f"us per step; pair = plant + controller, target {TARGET_US:g} us; "
            f"loop = batch path (run_batch)")
    if args.baseline is None:
        rows = measure(args.steps, args.repeats, only=only_filter(args.only), clock=args.clock)
        print(head)
        print(table(rows))
        result: Any = rows
    else:
        base_rounds, new_rounds = [], []
        for _ in range(args.rounds):
            base_rounds.append(_measure_in(args.baseline, args.steps, args.repeats, args.clock,
                                           args.only or ""))
            new_rounds.append(_measure_in(None, args.steps, args.repeats, args.clock,
                                          args.only or ""))
        base, new = median_rows(base_rounds), median_rows(new_rounds)
        print(f"{head}; {args.rounds} alternating rounds per tree, medians over the rounds")
        print(f"\nbaseline: {args.baseline}")
        print(table(base))
        print("\nthis tree:")
        print(table(new))
        print("\nratio this tree / baseline (< 1: faster):")
        print(ratio_table(base, new))
        result = {"baseline": base, "new": new, "baseline_rounds": base_rounds,
                  "new_rounds": new_rounds}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
