"""``hyst_analyze``: metrics, plots and exports of bench bags.

For every bag (a bag folder, or a folder of bags) it prints

* the run's generic figures, read back from the bag by
  :func:`hyst_bringup.summary.summarize` with the tracking reference, output
  and unit the run recorded (``hyst_experiment.tracking_*`` in its
  ``params.yaml``): final state, samples, commands, tracking error, counters;
* the figures of the bag's experiment type, from the module the analysis
  registry (:mod:`hyst_bringup.analysis.registry`) names for it, or the line
  ``no analysis for type X`` when none is registered;

as a table, or as JSON with ``--json``. ``--plots DIR`` writes PNG files:
reference and output, tracking error, a hysteresis loop (``--loop-output``
against ``--loop-input``, ``topic:channel`` each) and the controller
internals over time, plus the experiment module's own plots.
``--compare A B`` overlays two runs in those plots and prints their metrics
side by side. ``--export csv|npz`` writes chosen topics and channels with
time in seconds from the run start (the first ``/bench/sensors`` sample).

A bag that lacks messages (:func:`hyst_bringup.bag.completeness.bag_completeness`)
gives no metrics and no plots: the tool names what it lacks and exits with 5
(incomplete), unless ``--allow-incomplete``, which computes them and prints a
warning per such bag (``"incomplete"`` in the JSON). Exports are written
either way, with the warning.
Exit codes: see :data:`EXIT_CODES`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from hyst_bringup.analysis.registry import analysis_module, bag_parameters, experiment_parameter, experiment_type
from hyst_bringup.bag.completeness import bag_completeness
from hyst_bringup.bag.reader import (ChannelVectors, read_channel_vector_topics,
                                     read_channel_vectors)
from hyst_bringup.bag.stream import BagError
from hyst_bringup.summary import summarize, tracking_error
from hyst_interfaces import topics
from hyst_interfaces.console import console_main

#: Default channels of the hysteresis loop: the coil's magnetising current
#: (the Lambert-W operator's output y) against its current; both bench
#: configurations have coil 1.
LOOP_INPUT = f"{topics.TRUTH}:true_coil1_current"
LOOP_OUTPUT = f"{topics.TRUTH}:coil1_magnetising_current"
EXPORT_FORMATS = ("csv", "npz")
#: The exit codes, as ``--help`` prints them.
EXIT_CODES = """exit codes:
  0  done
  2  bad arguments, or a bag that cannot be read (one line on stderr says why)
  5  an incomplete bag: it lacks messages (without --allow-incomplete)"""


# -- bags -----------------------------------------------------------------------
def is_bag(path: Path) -> bool:
    """True for a bag folder (``metadata.yaml`` or an ``.mcap`` inside) or an ``.mcap`` file."""
    return path.suffix == ".mcap" or (path.is_dir() and (
        (path / "metadata.yaml").is_file() or any(path.glob("*.mcap"))))


def bags_in(path: Path) -> list[Path]:
    """``path`` itself when it is a bag, else the bags directly inside it (sorted)."""
    path = Path(path)
    if is_bag(path):
        return [path]
    if not path.is_dir():
        raise FileNotFoundError(f"no bag or folder at {path}")
    found = sorted(p for p in path.iterdir() if p.is_dir() and is_bag(p))
    if not found:
        raise FileNotFoundError(f"{path} is not a bag and holds no bag folders")
    return found


def _split(spec: str) -> tuple[str, str]:
    topic, sep, name = spec.rpartition(":")
    if not sep or not topic.startswith("/"):
        raise ValueError(f"{spec!r} is not topic:channel (e.g. /bench/truth:true_position)")
    return topic, name


def run_start_ns(bag: Path) -> int:
    """Time of the run's first sample: the first ``/bench/sensors`` stamp [ns]."""
    sensors = read_channel_vectors(bag, topics.SENSORS)
    return int(sensors.t_ns[0]) if len(sensors) else 0


def _tracking(bag: Path) -> tuple[str, str, str]:
    return tuple(experiment_parameter(bag, f"tracking_{k}")
                 for k in ("reference", "output", "unit"))


# -- metrics --------------------------------------------------------------------
def analyze_bag(bag: Path) -> dict[str, Any]:
    """Generic and experiment metrics of one bag (a JSON-serialisable mapping).

    Keys: ``bag``, ``type`` (the experiment type, "" when unknown), ``run``
    (generic figures; absent without the tracking parameters), ``analysis``
    (the experiment module's metrics, None when none is registered) and
    ``note`` (why ``analysis`` is None).
    """
    bag = Path(bag)
    kind = experiment_type(bag)
    out: dict[str, Any] = {"bag": str(bag), "type": kind}
    reference, output, unit = _tracking(bag)
    if reference and output:
        # one pass reads every topic the summary needs
        read_channel_vector_topics(bag, [topics.SENSORS, topics.COMMAND,
                                         _split(reference)[0], _split(output)[0]])
        run = summarize(bag, reference, output, unit).as_dict()
        run.pop("bag")
        out["run"] = run
    try:
        module = analysis_module(kind)
    except KeyError:
        out["analysis"] = None
        out["note"] = f"no analysis for type {kind!r}" if kind else \
            "no analysis: the bag names no experiment type (params.yaml)"
    except ImportError as e:
        out["analysis"] = None
        out["note"] = f"the analysis of type {kind!r} cannot be loaded: {e}"
    else:
        out["analysis"] = module.metrics(bag)
        out["note"] = ""
    return out


def flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    """Nested mappings as one level with dotted keys."""
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_cell(x) for x in v) + "]"
    return "-" if v is None else str(v)


def metrics_table(results: Sequence[dict[str, Any]]) -> str:
    """Metrics of one or more bags, one column per bag, one row per metric."""
    flat = [flatten({k: v for k, v in r.items() if k != "note"}) for r in results]
    keys: list[str] = []
    for f in flat:
        keys += [k for k in f if k not in keys]
    cols = [[_cell(f.get(k)) for k in keys] for f in flat]
    width = max(len(k) for k in keys)
    colw = [max(len(c) for c in col) for col in cols]
    lines = [f"{k:<{width}}  " + "  ".join(f"{col[i]:<{w}}" for col, w in zip(cols, colw))
             for i, k in enumerate(keys)]
    lines += [r["note"] for r in results if r.get("note")]
    return "\n".join(line.rstrip() for line in lines)


# -- plots ----------------------------------------------------------------------
def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _series(bag: Path, spec: str, start_ns: int) -> tuple[np.ndarray, np.ndarray]:
    topic, name = _split(spec)
    vec = read_channel_vectors(bag, topic)
    return (vec.t_ns - start_ns) * 1e-9, vec.column(name)


def generic_plots(bags: Sequence[Path], out_dir: Path, loop_input: str = LOOP_INPUT,
                  loop_output: str = LOOP_OUTPUT, internals: Sequence[str] | None = None
                  ) -> list[Path]:
    """Reference/output, tracking error, hysteresis loop and internals of one or more bags.

    Each figure overlays the bags (labelled by folder name); returns the PNG
    files written into ``out_dir``.
    """
    plt = _pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    starts = [run_start_ns(b) for b in bags]
    written = []

    def save(fig, name: str) -> None:
        fig.tight_layout()
        path = out_dir / name
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)

    tracked = [(b, s, *_tracking(b)) for b, s in zip(bags, starts)]
    tracked = [x for x in tracked if x[2] and x[3]]
    if tracked:
        fig, ax = plt.subplots(figsize=(9, 4))
        fig_e, ax_e = plt.subplots(figsize=(9, 4))
        for bag, start, reference, output, unit in tracked:
            for spec, style in ((reference, "--"), (output, "-")):
                t, y = _series(bag, spec, start)
                ax.plot(t, y, style, label=f"{bag.name}: {spec}")
            t_ns, e = tracking_error(bag, reference, output)
            ax_e.plot((t_ns - start) * 1e-9, e, label=bag.name)
        unit = tracked[0][4]
        ax.set(xlabel="t [s]", ylabel=f"[{unit}]", title="reference and output")
        ax_e.set(xlabel="t [s]", ylabel=f"reference - output [{unit}]", title="tracking error")
        for a in (ax, ax_e):
            a.grid(True)
            a.legend(fontsize="small")
        save(fig, "reference_output.png")
        save(fig_e, "tracking_error.png")

    fig, ax = plt.subplots(figsize=(6, 5))
    for bag, start in zip(bags, starts):
        _, u = _series(bag, loop_input, start)
        _, y = _series(bag, loop_output, start)
        ax.plot(u, y, label=bag.name)
    ax.set(xlabel=loop_input, ylabel=loop_output, title="hysteresis loop")
    ax.grid(True)
    ax.legend(fontsize="small")
    save(fig, "hysteresis_loop.png")

    vecs = [read_channel_vectors(b, topics.INTERNALS) for b in bags]
    names = list(internals or vecs[0].names)
    if names:
        cols = min(3, len(names))
        rows = math.ceil(len(names) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.2 * rows), sharex=True,
                                 squeeze=False)
        for ax, name in zip(axes.flat, names):
            for bag, start, vec in zip(bags, starts, vecs):
                if name in vec.names:
                    ax.plot((vec.t_ns - start) * 1e-9, vec.column(name), label=bag.name)
            ax.set_title(name, fontsize="small")
            ax.grid(True)
        for ax in list(axes.flat)[len(names):]:
            ax.set_visible(False)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        save(fig, "internals.png")
    return written


def experiment_plots(bag: Path, out_dir: Path) -> list[Path]:
    """The experiment module's plots of a bag ([] when its type has no analysis)."""
    try:
        module = analysis_module(experiment_type(bag))
    except (KeyError, ImportError):
        return []
    out_dir.mkdir(parents=True, exist_ok=True)
    return list(module.plots(bag, out_dir))


# -- export ---------------------------------------------------------------------
def export(bag: Path, fmt: str, topic_names: Sequence[str], fields: Sequence[str] | None,
           out_dir: Path) -> list[Path]:
    """Write channel-vector topics as CSV (one file per topic) or one ``.npz``.

    Columns (CSV) or arrays (npz, keys ``<topic>:t_s`` and ``<topic>:<channel>``):
    ``t_s``, the sample time in seconds from the run start, then each chosen
    channel (all when ``fields`` is None; a topic lacking a chosen field
    raises ``KeyError``). Returns the files written.
    """
    if fmt not in EXPORT_FORMATS:
        raise ValueError(f"export format {fmt!r} is not one of {', '.join(EXPORT_FORMATS)}")
    bag = Path(bag)
    out_dir.mkdir(parents=True, exist_ok=True)
    start = run_start_ns(bag)
    arrays: dict[str, np.ndarray] = {}
    written = []
    for topic in topic_names:
        vec: ChannelVectors = read_channel_vectors(bag, topic)
        names = list(fields) if fields else list(vec.names)
        columns = [vec.column(n) for n in names]
        t_s = (vec.t_ns - start) * 1e-9
        if fmt == "csv":
            path = out_dir / f"{bag.name}{topic.replace('/', '_')}.csv"
            table = np.column_stack([t_s] + columns) if len(vec) else np.zeros((0, len(names) + 1))
            np.savetxt(path, table, delimiter=",", header=",".join(["t_s"] + names),
                       comments="", fmt="%.17g")
            written.append(path)
        else:
            arrays[f"{topic}:t_s"] = t_s
            arrays.update({f"{topic}:{n}": c for n, c in zip(names, columns)})
    if fmt == "npz":
        path = out_dir / f"{bag.name}.npz"
        np.savez(path, **arrays)
        written.append(path)
    return written


# -- command line ---------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_analyze", description=__doc__.split("\n\n")[0],
                                epilog=EXIT_CODES,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bags", type=Path, nargs="*", help="bag folders, or folders of bags")
    p.add_argument("--compare", type=Path, nargs=2, metavar=("A", "B"),
                   help="two bags: overlay them and print their metrics side by side")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--plots", type=Path, metavar="DIR", help="write PNG plots into DIR")
    p.add_argument("--loop-input", default=LOOP_INPUT, metavar="TOPIC:CHANNEL",
                   help=f"hysteresis loop abscissa (default {LOOP_INPUT})")
    p.add_argument("--loop-output", default=LOOP_OUTPUT, metavar="TOPIC:CHANNEL",
                   help=f"hysteresis loop ordinate (default {LOOP_OUTPUT})")
    p.add_argument("--internals", nargs="+", metavar="CHANNEL",
                   help="controller internals to plot (default all)")
    p.add_argument("--export", choices=EXPORT_FORMATS, help="export topics as CSV or npz")
    p.add_argument("--topics", nargs="+", default=[topics.SENSORS, topics.COMMAND],
                   help="topics to export (default /bench/sensors /bench/command)")
    p.add_argument("--fields", nargs="+", metavar="CHANNEL",
                   help="channels to export (default all of each topic)")
    p.add_argument("--out", type=Path, default=Path("."), help="export folder (default .)")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="compute metrics and plots also from a bag that lacks messages "
                        "(with a warning); without it such a bag exits with 5")
    return p


def incomplete_bags(bags: Sequence[Path]) -> dict[Path, str]:
    """The bags among ``bags`` that lack messages, with what they lack (one line each)."""
    out = {}
    for b in bags:
        folder = b.parent if b.suffix == ".mcap" else b
        c = bag_completeness(folder) if (folder / "metadata.yaml").is_file() else None
        if c is None:
            out[b] = "no metadata.yaml (the recorder did not finish; hyst_bag_info --repair)"
        elif not c.complete:
            out[b] = c.reason + (f" (missing {c.missing_text()})" if c.missing else "")
    return out


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_analyze``; 0 done, 2 bad arguments or no bag, 5 an incomplete
    bag (without ``--allow-incomplete``)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.compare:
            bags = list(args.compare)
            for b in bags:
                if not is_bag(b):
                    raise FileNotFoundError(f"no bag at {b}")
        else:
            if not args.bags:
                parser.error("name a bag, a folder of bags, or --compare A B")
            bags = [b for path in args.bags for b in bags_in(path)]
        incomplete = incomplete_bags(bags)
        for b, why in incomplete.items():
            if args.export or args.allow_incomplete:
                print(f"hyst_analyze: warning: {b} is incomplete: {why}; "
                      f"{'exported' if args.export else 'metrics computed'} anyway",
                      file=sys.stderr)
            else:
                print(f"hyst_analyze: {b} is incomplete: {why}; no metrics from it "
                      "(--allow-incomplete to compute them anyway)", file=sys.stderr)
        if incomplete and not (args.export or args.allow_incomplete):
            return topics.EXIT_INCOMPLETE
        if args.export:
            for b in bags:
                for path in export(b, args.export, args.topics, args.fields, args.out):
                    print(f"wrote {path}", file=sys.stderr)
            return 0
        results = [analyze_bag(b) for b in bags]
        for b, r in zip(bags, results):
            if b in incomplete:
                r["incomplete"] = incomplete[b]
        if args.plots:
            groups = [bags] if args.compare else [[b] for b in bags]
            for group in groups:
                out = args.plots if len(groups) == 1 else args.plots / group[0].name
                files = generic_plots(group, out, args.loop_input, args.loop_output,
                                      args.internals)
                for b in group:
                    files += experiment_plots(b, out / b.name if args.compare else out)
                for f in files:
                    print(f"wrote {f}", file=sys.stderr)
    except (BagError, FileNotFoundError, KeyError, ValueError) as e:
        text = e.args[0] if isinstance(e, KeyError) and e.args else e  # KeyError quotes
        print(f"hyst_analyze: {text}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(results if len(results) > 1 else results[0], indent=2))
    else:
        print(metrics_table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
