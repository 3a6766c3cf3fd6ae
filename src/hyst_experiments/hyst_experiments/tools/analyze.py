"""``hyst_analyze``: metrics, plots and exports of bench bags.

For every bag (a bag folder, or a folder of bags) it prints

* the run's generic figures, read back from the bag by
  :func:`hyst_experiments.summary.summarize` with the tracking reference, output
  and unit the run recorded (``hyst_experiment.tracking_*`` in its
  ``params.yaml``): final state, samples, commands, tracking error, counters;
* the figures of the bag's experiment type, from the module the analysis
  registry (:mod:`hyst_experiments.analysis.registry`) names for it, or the line
  ``no analysis for type X`` when none is registered;

as a table, or as JSON with ``--json``. ``--plots DIR`` writes PNG files in
engineering units (um, mN, mrad, mA, ...): reference and output, tracking
error, a hysteresis loop (``--loop-output`` against ``--loop-input``,
``topic:channel`` each; by default the hysteresis element of the bag's
plant) and the controller internals over time (the two coils' channels of
a pair, ``voltage1`` and ``voltage2``, in one panel), plus the experiment
module's own plots.
``--compare A B`` overlays two runs in those plots (into ``--plots DIR``,
by default ``./compare_<A>_vs_<B>``), legends naming each run by its
scenario and the parameters that differ, and prints their metrics side by
side. ``--export csv|npz`` writes chosen topics and channels with
time in seconds from the run start (the first ``/bench/sensors`` sample).

A bag that lacks messages (:func:`hyst_recorder.bag.completeness.bag_completeness`)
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
import os
import re
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from hyst_experiments.analysis.figures import fix_ticks, round_ticks, save_png
from hyst_experiments.analysis.registry import (analysis_module, experiment_parameter,
                                                experiment_type)
from hyst_experiments.analysis.units import channel_unit, engineering, unit_label
from hyst_recorder.bag.completeness import bag_completeness
from hyst_recorder.bag.reader import (ChannelVectors, bag_parameters, read_channel_vector_topics,
                                     read_channel_vectors)
from hyst_recorder.bag.stream import BagError
from hyst_experiments.summary import summarize, tracking_error
from hyst_common import topics
from hyst_common.console import console_main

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
    return _first_stamp_ns(read_channel_vectors(bag, topics.SENSORS))


def _first_stamp_ns(sensors: ChannelVectors) -> int:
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
#: Default hysteresis loop of each plant model (``hyst_plant.plant``): the
#: input and the output of its hysteresis element, ``topic:channel`` each.
LOOP_CHANNELS: dict[str, tuple[str, str]] = {
    # the coil's current against its magnetising current (the Lambert-W operator's
    # input and output y); both configurations have coil 1
    "reluctance": (f"{topics.TRUTH}:true_coil1_current",
                   f"{topics.TRUTH}:coil1_magnetising_current"),
    # the core hysteresis (Preisach or Jiles-Atherton): the motor current after the
    # backlash against the equilibrium angle the core gives
    "latm": (f"{topics.TRUTH}:motor_current", f"{topics.TRUTH}:equilibrium_angle"),
    "hysteretic_stage": (f"{topics.TRUTH}:hysteresis_input",
                         f"{topics.TRUTH}:hysteresis_output"),
}
#: Parameters that differ between any two runs and say nothing about them.
RUN_SPECIFIC_PARAMETERS = frozenset({"hyst_recorder.output_dir", "hyst_recorder.run_name"})
#: Parameters named first in a legend when they differ.
LEGEND_FIRST = ("hyst_experiment.description", "hyst_controller.controller",
                "hyst_controller.compensation", "hyst_plant.plant")
#: At most this many differing parameters name a run in a legend.
LEGEND_PARAMETERS = 3
#: Layout of the figures [inches]: fixed margins, so no layout pass at save time.
_MARGIN = {"left": 0.8, "right": 0.2, "top": 0.5, "bottom": 0.5}
_GAP_W, _GAP_H = 0.75, 0.5
_TITLE_H, _LEGEND_ROW_H = 0.3, 0.22
_DPI = 100


def plant_of(bag: Path) -> str:
    """The plant model of a bag's run (``hyst_plant.plant``; the node's default when absent)."""
    return bag_parameters(bag).get("hyst_plant", {}).get("plant", "reluctance")


def _scenario(bag: Path) -> str:
    return bag_parameters(bag).get("hyst_experiment", {}).get("description", "") or bag.name


def _value_text(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value_text(x) for x in v) + "]"
    return str(v)


def run_labels(bags: Sequence[Path]) -> list[str]:
    """Legend names of runs: the scenario and what differs between them.

    The parameters come from each bag's ``params.yaml``. One run is named by
    its scenario (``hyst_experiment.description``), its controller and its
    compensation; several runs by the scenario and the parameters whose
    values differ between them (the controller, the compensation and the
    plant first, then the others by name; at most
    :data:`LEGEND_PARAMETERS`, the rest counted), or by their folder names
    when nothing differs.
    """
    flat = [{k: v for k, v in flatten(bag_parameters(b)).items()
             if k not in RUN_SPECIFIC_PARAMETERS} for b in bags]
    if len(bags) == 1:
        ctl = flat[0]
        parts = [f"{k.rpartition('.')[2]} {ctl[k]}" for k in
                 ("hyst_controller.controller", "hyst_controller.compensation") if k in ctl]
        return [_scenario(bags[0]) + (f" ({', '.join(parts)})" if parts else "")]
    keys = list(dict.fromkeys(k for f in flat for k in f))
    differ = [k for k in keys if len({repr(f.get(k)) for f in flat}) > 1]
    differ = [k for k in LEGEND_FIRST if k in differ] + sorted(
        k for k in differ if k not in LEGEND_FIRST)
    labels = []
    for bag, f in zip(bags, flat):
        parts = [f"{k.removeprefix('hyst_')}={_value_text(f.get(k, '-'))}"
                 for k in differ[:LEGEND_PARAMETERS] if k != "hyst_experiment.description"]
        more = len(differ) - LEGEND_PARAMETERS
        text = ", ".join(parts) + (f" (+{more} more)" if more > 0 else "")
        labels.append(f"{_scenario(bag)}: {text}" if text else _scenario(bag))
    if len(set(labels)) < len(labels):  # same parameters: the folders tell them apart
        labels = [f"{label} [{b.name}]" for label, b in zip(labels, bags)]
    return labels


def _figure(rows: int, cols: int, panel_w: float, panel_h: float, title: str = "",
            legend_rows: int = 0, **kw):
    """A figure of ``rows x cols`` panels [inches] with fixed margins (no layout engine).

    ``title`` goes on top, then ``legend_rows`` lines of room for a figure legend.
    The figure is not pyplot's (nothing to close); ``savefig`` renders it with Agg.
    """
    # heavy import: matplotlib, only to draw
    from matplotlib.figure import Figure

    top = _MARGIN["top"] + (_TITLE_H if title else 0.0) + legend_rows * _LEGEND_ROW_H
    width = cols * panel_w + (cols - 1) * _GAP_W + _MARGIN["left"] + _MARGIN["right"]
    height = rows * panel_h + (rows - 1) * _GAP_H + top + _MARGIN["bottom"]
    grid = {"left": _MARGIN["left"] / width, "right": 1 - _MARGIN["right"] / width,
            "bottom": _MARGIN["bottom"] / height, "top": 1 - top / height,
            "wspace": _GAP_W / panel_w, "hspace": _GAP_H / panel_h}
    fig = Figure(figsize=(width, height))
    axes = fig.subplots(rows, cols, squeeze=False, gridspec_kw=grid, **kw)
    if title:  # one line, cut to the figure's width (about 12 characters an inch)
        cut = int(width * 12)
        fig.suptitle(title if len(title) <= cut else title[:cut - 3] + "...",
                     y=1 - 0.12 / height, va="top", fontsize=9)
    return fig, axes


#: The coil digit of a channel name: a 1 or a 2 that is no part of a longer number.
_COIL_DIGIT = re.compile(r"(?<!\d)([12])(?!\d)")
#: Line styles of the two channels of a pair panel when colours name the runs.
_PAIR_STYLES = ("-", "--")


def internals_panels(names: Sequence[str]) -> list[tuple[str, ...]]:
    """The internals channels grouped by panel, in the order of ``names``.

    The two channels of a coil pair (``voltage1`` and ``voltage2``, ``mnn1_w_norm``
    and ``mnn2_w_norm``: the names differ only in a lone digit 1 and 2) share a
    panel, placed where the first of them is; every other channel has its own.
    """
    panels: list[tuple[str, ...]] = []
    paired: set[str] = set()
    for name in names:
        if name in paired:
            continue
        m = _COIL_DIGIT.search(name)
        twin = m and m.group(1) == "1" and f"{name[:m.start()]}2{name[m.end():]}"
        if twin and twin in names:
            panels.append((name, twin))
            paired.add(twin)
        else:
            panels.append((name,))
    return panels


def panel_title(panel: Sequence[str]) -> str:
    """A panel's channels as the README writes them: ``force{1,2}_demand`` for a pair."""
    if len(panel) == 1:
        return panel[0]
    m = _COIL_DIGIT.search(panel[0])
    return f"{panel[0][:m.start()]}{{1,2}}{panel[0][m.end():]}"


#: The channel-vector topics the plots read, once per bag.
PLOTTED_TOPICS = (topics.SENSORS, topics.COMMAND, topics.TRUTH, topics.INTERNALS)


def _series(vectors: dict[str, ChannelVectors], spec: str, start_ns: int
            ) -> tuple[np.ndarray, np.ndarray]:
    """Times [s from ``start_ns``] and values of ``topic:channel`` from a bag's topics."""
    topic, name = _split(spec)
    if topic not in vectors:
        raise KeyError(f"{topic} is not a channel-vector topic of the bench "
                       f"({', '.join(PLOTTED_TOPICS)})")
    vec = vectors[topic]
    return (vec.t_ns - start_ns) / 1e9, vec.column(name)


def _loop_specs(bags: Sequence[Path], loop_input: str | None,
                loop_output: str | None) -> tuple[str, str] | None:
    """The loop's channels: the ones given, else those of the runs' plant (None: unknown)."""
    plants = {plant_of(b) for b in bags}
    defaults = [LOOP_CHANNELS.get(p) for p in sorted(plants)]
    if loop_input and loop_output:
        return loop_input, loop_output
    if len(plants) > 1:
        raise ValueError(f"the runs' plants differ ({', '.join(sorted(plants))}): give "
                         "--loop-input and --loop-output")
    if defaults[0] is None:
        return None
    return loop_input or defaults[0][0], loop_output or defaults[0][1]


def generic_plots(bags: Sequence[Path], out_dir: Path, loop_input: str | None = None,
                  loop_output: str | None = None, internals: Sequence[str] | None = None
                  ) -> list[Path]:
    """Write the figures of :func:`generic_figures` into ``out_dir``; returns the PNG files."""
    figures = generic_figures(bags, loop_input, loop_output, internals)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [save_png(fig, out_dir / name, _DPI) for name, fig in figures]


def generic_figures(bags: Sequence[Path], loop_input: str | None = None,
                    loop_output: str | None = None, internals: Sequence[str] | None = None
                    ) -> list[tuple[str, Any]]:
    """Reference/output, tracking error, hysteresis loop and internals of one or more bags.

    Each figure overlays the bags, named by :func:`run_labels`; every axis is
    in engineering units (:mod:`hyst_experiments.analysis.units`). The loop is
    ``loop_output`` against ``loop_input`` (``topic:channel``; by default the
    input and output of the hysteresis element of the bags' plant,
    :data:`LOOP_CHANNELS`). Returns ``(file name, matplotlib figure)`` pairs.
    """
    # heavy import: matplotlib, only to draw
    import matplotlib
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FixedLocator
    data = [read_channel_vector_topics(b, PLOTTED_TOPICS) for b in bags]
    starts = [_first_stamp_ns(d[topics.SENSORS]) for d in data]
    labels = run_labels(bags)
    plants = [plant_of(b) for b in bags]
    title = labels[0] if len(bags) == 1 else ""
    figures: list[tuple[str, Any]] = []

    def save(fig, name: str) -> None:
        figures.append((name, fig))

    with matplotlib.rc_context({"axes.formatter.useoffset": False, "axes.grid": True,
                                "grid.alpha": 0.3, "legend.fontsize": "small",
                                "lines.linewidth": 0.9}):
        tracked = [(i, *_tracking(b)) for i, b in enumerate(bags)]
        tracked = [x for x in tracked if x[1] and x[2]]
        units = {x[3] for x in tracked}
        if len(units) > 1:
            raise ValueError(f"the runs track quantities in different units "
                             f"({', '.join(sorted(units))}); compare runs of one kind")
        if tracked:
            unit = tracked[0][3]
            ref_out = [(i, _series(data[i], r, starts[i]), _series(data[i], y, starts[i]))
                       for i, r, y, _ in tracked]
            scale, shown = engineering(unit, [s[1] for _, rs, ys in ref_out for s in (rs, ys)])
            fig, axes = _figure(1, 1, 8.0, 3.2, title)
            ax = axes[0, 0]
            for (i, reference, output, _), (_, (t_r, r), (t_y, y)) in zip(tracked, ref_out):
                run = f", {labels[i]}" if len(bags) > 1 else ""
                ax.plot(t_r, r * scale, "--", color=f"C{i}", label=_split(reference)[1] + run)
                ax.plot(t_y, y * scale, color=f"C{i}", label=_split(output)[1] + run)
            ax.set(xlabel="t [s]", ylabel=f"reference and output {unit_label(shown)}",
                   title="reference (dashed) and output")
            fix_ticks(ax, x=8, y=6)
            ax.legend()
            save(fig, "reference_output.png")
            errors = []
            for i, reference, output, _ in tracked:
                t_ns, e = tracking_error(bags[i], reference, output)
                errors.append((i, (t_ns - starts[i]) / 1e9, e, reference, output))
            scale, shown = engineering(unit, [e for _, _, e, _, _ in errors])
            fig, axes = _figure(1, 1, 8.0, 3.2, title)
            ax = axes[0, 0]
            for i, t, e, _, _ in errors:
                ax.plot(t, e * scale, color=f"C{i}", label=labels[i])
            _, _, _, reference, output = errors[0]
            ax.set(xlabel="t [s]", ylabel=f"error {unit_label(shown)}",
                   title=f"tracking error {_split(reference)[1]} - {_split(output)[1]}")
            fix_ticks(ax, x=8, y=6)
            if len(bags) > 1:
                ax.legend()
            save(fig, "tracking_error.png")

        specs = _loop_specs(bags, loop_input, loop_output)
        if specs is None:
            print(f"hyst_analyze: no default hysteresis loop for the plant {plants[0]!r}; "
                  "give --loop-input and --loop-output", file=sys.stderr)
        else:
            loops = [(_series(d, specs[0], s)[1], _series(d, specs[1], s)[1])
                     for d, s in zip(data, starts)]
            sx, ux = engineering(channel_unit(specs[0], plants[0]), [u for u, _ in loops])
            sy, uy = engineering(channel_unit(specs[1], plants[0]), [y for _, y in loops])
            fig, axes = _figure(1, 1, 5.0, 4.2, title)
            ax = axes[0, 0]
            for i, (u, y) in enumerate(loops):
                ax.plot(u * sx, y * sy, color=f"C{i}", label=labels[i])
            ax.set(xlabel=f"{_split(specs[0])[1]} {unit_label(ux)}",
                   ylabel=f"{_split(specs[1])[1]} {unit_label(uy)}", title="hysteresis loop")
            fix_ticks(ax, x=6, y=6)
            if len(bags) > 1:
                ax.legend()
            save(fig, "hysteresis_loop.png")

        vecs = [d[topics.INTERNALS] for d in data]
        names = list(internals or dict.fromkeys(n for v in vecs for n in v.names))
        if names:
            for name in names:
                if not any(name in v.names for v in vecs):
                    raise KeyError(f"{topics.INTERNALS} has no channel {name!r} in any "
                                   f"bag; channels: {', '.join(vecs[0].names)}")
            times = [(v.t_ns - s) / 1e9 for v, s in zip(vecs, starts)]
            span = [t for t in times if t.size]
            t_lim = (min(t[0] for t in span), max(t[-1] for t in span)) if span else (0, 1)
            x_ticks = round_ticks(*t_lim, 5)
            panels = internals_panels(names)
            cols = min(3, len(panels))
            rows = math.ceil(len(panels) / cols)
            with matplotlib.rc_context({"font.size": 8}):
                # many small panels: what costs is each axis's ticks and text, so
                # few ticks, titles at a fixed place (no search for the tick labels
                # above), no shared axes (their labels would be placed as a group)
                fig, axes = _figure(rows, cols, 3.4, 1.5, title,
                                    legend_rows=len(bags) if len(bags) > 1 else 0)
                for k, (ax, panel) in enumerate(zip(axes.flat, panels)):
                    drawn = [(j, name, i, v) for j, name in enumerate(panel)
                             for i, v in enumerate(vecs) if name in v.names]
                    scale, shown = engineering(channel_unit(panel[0], plants[drawn[0][2]]),
                                               [v.column(name) for _, name, _, v in drawn])
                    for j, name, i, v in drawn:
                        # one run: a colour per channel; several: a colour per run,
                        # a line style per channel of the pair
                        ax.plot(times[i], v.column(name) * scale,
                                color=f"C{j if len(bags) == 1 else i}",
                                linestyle=_PAIR_STYLES[j if len(bags) > 1 else 0],
                                label=name)
                    if len(panel) > 1:
                        styles = [Line2D([], [], color=f"C{j}" if len(bags) == 1 else "k",
                                         linestyle=_PAIR_STYLES[j if len(bags) > 1 else 0])
                                  for j in range(len(panel))]
                        ax.legend(styles, panel, loc="best", fontsize=6.5, framealpha=0.7,
                                  handlelength=1.5, borderpad=0.3, labelspacing=0.2)
                    ax.set_title(f"{panel_title(panel)} {unit_label(shown)}", fontsize=8,
                                 y=1.0, pad=3)
                    ax.set_xlim(*t_lim)
                    # ticks fixed here, inside the limits: no locator pass and no tick
                    # objects beyond the axis at draw time
                    ax.xaxis.set_major_locator(FixedLocator(x_ticks))
                    fix_ticks(ax, y=4)
                    last = k + cols >= len(panels)  # the last panel of its column
                    ax.tick_params(labelbottom=last)
                    if last:
                        ax.set_xlabel("t [s]")
                for ax in list(axes.flat)[len(panels):]:
                    ax.set_visible(False)
                if len(bags) > 1:
                    # above the panel titles, in the room _figure left for it
                    bottom = axes[0, 0].get_gridspec().top + 0.3 / fig.get_figheight()
                    fig.legend([Line2D([], [], color=f"C{i}") for i in range(len(bags))],
                               labels, loc="lower center", bbox_to_anchor=(0.5, bottom),
                               frameon=False)
                save(fig, "internals.png")
    return figures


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
        t_s = (vec.t_ns - start) / 1e9  # the float nearest each time: 0.0005, not 0.0005000...1
        if fmt == "csv":
            path = out_dir / f"{bag.name}{topic.replace('/', '_')}.csv"
            table = np.column_stack([t_s] + columns) if len(vec) else np.zeros((0, len(names) + 1))
            with open(path, "w", encoding="utf-8") as f:
                f.write(",".join(["t_s"] + names) + "\n")
                # repr: the shortest text that reads back as the same float
                f.writelines(",".join(map(repr, row)) + "\n" for row in table.tolist())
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
    p.add_argument("--plots", type=Path, metavar="DIR",
                   help="write PNG plots into DIR (with --compare: by default "
                        "./compare_<A>_vs_<B>)")
    p.add_argument("--loop-input", metavar="TOPIC:CHANNEL",
                   help="hysteresis loop abscissa (default: the input of the hysteresis "
                        "element of the bag's plant)")
    p.add_argument("--loop-output", metavar="TOPIC:CHANNEL",
                   help="hysteresis loop ordinate (default: that element's output)")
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
        # a metadata.yaml that is there but no regular file is refused (BagError) below
        present = os.path.lexists(folder / "metadata.yaml")
        c = bag_completeness(folder) if present else None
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
            return topics.run_exit_code(topics.EXIT_FINISHED, incomplete=True)
        if args.export:
            for b in bags:
                for path in export(b, args.export, args.topics, args.fields, args.out):
                    print(f"wrote {path}", file=sys.stderr)
            # what an incomplete bag holds is exported, and the exit code still says it lacks data
            return topics.run_exit_code(topics.EXIT_FINISHED,
                                        incomplete=bool(incomplete) and not args.allow_incomplete)
        results = [analyze_bag(b) for b in bags]
        for b, r in zip(bags, results):
            if b in incomplete:
                r["incomplete"] = incomplete[b]
        plots_dir = args.plots
        if args.compare and plots_dir is None:  # the overlay is what --compare is for
            plots_dir = Path(f"compare_{bags[0].name}_vs_{bags[1].name}")
        if plots_dir:
            groups = [bags] if args.compare else [[b] for b in bags]
            for group in groups:
                out = plots_dir if len(groups) == 1 else plots_dir / group[0].name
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
