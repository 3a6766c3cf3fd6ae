"""Plots of a study's table: a metric against one or two parameters.

One parameter: the metric against it, one series per combination of the
table's text-valued columns (e.g. ``hyst_controller.feedforward``) and
labels. Two parameters: a scatter of the two, coloured by the metric.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Sequence


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def plot_file_name(metric: str, x: str, y: str | None = None) -> str:
    """``<metric>__<x>[__<y>].png`` with every character but letters, digits, ``_`` as ``-``."""
    parts = [metric, x] + ([y] if y else [])
    return "__".join(re.sub(r"[^A-Za-z0-9_]", "-", p) for p in parts) + ".png"


def plot_metric(rows: Sequence[dict[str, Any]], metric: str, x: str, out_dir: Path,
                y: str | None = None, group_by: Sequence[str] = (),
                title: str = "") -> Path:
    """Write the plot of ``metric`` against ``x`` (and ``y``) into ``out_dir``; its path.

    Rows without a finite number in ``metric``, ``x`` (or ``y``) are left out.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if y is None:
        groups: dict[tuple, list[tuple[float, float]]] = {}
        for r in rows:
            if _number(r.get(x)) and _number(r.get(metric)):
                groups.setdefault(tuple(r.get(g) for g in group_by), []).append(
                    (r[x], r[metric]))
        for key, points in sorted(groups.items(), key=lambda kv: str(kv[0])):
            points.sort()
            name = ", ".join(f"{g.rsplit('.', 1)[-1]}={v}" for g, v in zip(group_by, key))
            ax.plot([p[0] for p in points], [p[1] for p in points], "o-" if len(points) < 30
                    else "o", ms=3, lw=0.8, label=name or None)
        if any(group_by):
            ax.legend(fontsize=8)
        ax.set_ylabel(metric)
    else:
        pts = [(r[x], r[y], r[metric]) for r in rows
               if _number(r.get(x)) and _number(r.get(y)) and _number(r.get(metric))]
        sc = ax.scatter([p[0] for p in pts], [p[1] for p in pts], c=[p[2] for p in pts],
                        s=25, cmap="viridis")
        fig.colorbar(sc, ax=ax, label=metric)
        ax.set_ylabel(y)
    ax.set_xlabel(x)
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / plot_file_name(metric, x, y)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def text_columns(rows: Sequence[dict[str, Any]], exclude: Sequence[str]) -> list[str]:
    """Columns whose values are text or true/false and differ between rows (the series)."""
    names = list(dict.fromkeys(k for r in rows for k in r))
    out = []
    for n in names:
        if n in exclude:
            continue
        values = {r.get(n) for r in rows if n in r}
        if len(values) > 1 and all(isinstance(v, (str, bool)) for v in values):
            out.append(n)
    return out


def study_plots(rows: Sequence[dict[str, Any]], plots: Sequence[dict[str, Any]],
                out_dir: Path, title: str = "") -> list[Path]:
    """The plots a study file asks for (``plots: [{metric, x[, y]}]``)."""
    series = text_columns(rows, ("case_id", "scenario", "fault"))
    return [plot_metric(rows, p["metric"], p["x"], out_dir, p.get("y"),
                        [] if p.get("y") else [s for s in series if s != p["x"]], title)
            for p in plots]


__all__ = ["plot_file_name", "plot_metric", "study_plots", "text_columns"]
