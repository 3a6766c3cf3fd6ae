"""What the bench's figures share: round ticks fixed inside the limits, PNG writing.

A figure of many panels costs mostly in matplotlib's per-axis machinery: a
tick object (two tick marks, a grid line, two labels) for every tick the
locator returns, also those beyond the limits, and the text drawn for each.
:func:`fix_ticks` places a few round ticks inside each axis's limits once, so
the drawing makes no locator pass and no tick that is not shown.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: Tick steps (round numbers: 0.1, 0.2, 0.25, 0.5, ...).
TICK_STEPS = [1, 2, 2.5, 5, 10]


def round_ticks(lo: float, hi: float, n: int) -> list[float]:
    """At most about ``n`` round tick values (steps 1, 2, 2.5, 5 x 10^k) inside ``[lo, hi]``."""
    # heavy import: matplotlib, only to draw
    from matplotlib.ticker import MaxNLocator
    eps = 1e-9 * (hi - lo)  # a limit that is a tick (0.35) within rounding (0.35000000000000003)
    return [float(v) for v in MaxNLocator(n, steps=TICK_STEPS).tick_values(lo, hi)
            if lo - eps <= v <= hi + eps]


def fix_ticks(ax: Any, x: int | None = None, y: int | None = None) -> None:
    """Fix about ``x`` and ``y`` round ticks inside the current limits of ``ax``.

    Call it once the data and the limits are set (the limits are read here);
    None leaves that axis's locator as it is.
    """
    # heavy import: matplotlib, only to draw
    from matplotlib.ticker import FixedLocator
    for n, axis, lim in ((x, ax.xaxis, ax.get_xlim), (y, ax.yaxis, ax.get_ylim)):
        if n:
            axis.set_major_locator(FixedLocator(round_ticks(*sorted(lim()), n)))


def save_png(fig: Any, path: Path, dpi: float) -> Path:
    """Write ``fig`` as a PNG at ``dpi``; returns ``path``.

    zlib level 1: a few percent larger files, several times faster to write
    than the default level.
    """
    fig.savefig(path, dpi=dpi, pil_kwargs={"compress_level": 1})
    return path
