"""Analysis of the LATM characterisation (experiment type ``characterisation``).

From a bag alone (through
:func:`~hyst_experiments.analysis.latm_characterisation.load_run`:
the encoder angle, the clamp current, the played command), per amplitude of
the stepped sine, using its last period (with the default five periods the
loop has settled; with a single period, the first amplitude's loop starts on
the virgin curve):

``height_rad``
    Peak-to-peak encoder angle of the loop.
``width_a``
    Loop width at zero angle: the mean clamp current of the rising-branch
    samples that read exactly 0 rad, minus that of the falling branch (twice
    the coercive current; a backlash of width ``w`` adds ``w``).
``samples``
    Samples played at that amplitude.

:func:`plot_loops` draws angle against current for several bags (the
paper's figure 2 shows 0, 25 and 50 mA of dispersion).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from hyst_recorder.bag.reader import bag_parameters
from hyst_experiments.analysis.latm_characterisation import CharacterisationRun, load_run


def _last_period(run: CharacterisationRun, amplitude: float, period_s: float) -> np.ndarray:
    """Indices of the last period played at ``amplitude``."""
    idx = np.flatnonzero(run.amplitude_a == amplitude)
    n = int(round(period_s / run.sample_time_s))
    return idx[-n:]


def loop_figures(run: CharacterisationRun, period_s: float) -> list[dict]:
    """Height, width and sample count of the loop at each amplitude (see module docstring).

    Parameters
    ----------
    run : CharacterisationRun
        One bag's samples.
    period_s : float
        Period of the sine, s.
    """
    out = []
    for amplitude in sorted(set(run.amplitude_a.tolist()) - {0.0}):
        last = _last_period(run, amplitude, period_s)
        angle, current, direction = run.angle[last], run.current[last], run.direction[last]
        zero = angle == 0.0
        rising, falling = zero & (direction > 0), zero & (direction < 0)
        width = (float(np.mean(current[rising]) - np.mean(current[falling]))
                 if rising.any() and falling.any() else float("nan"))
        out.append({"amplitude_a": amplitude,
                    "samples": int(np.count_nonzero(run.amplitude_a == amplitude)),
                    "height_rad": float(angle.max() - angle.min()), "width_a": width})
    return out


def _period_s(bag: Path) -> float:
    return 1.0 / float(bag_parameters(bag)["hyst_controller"]["frequency_hz"])


def metrics(bag: Path) -> dict:
    """The characterisation figures of one bag (SI units)."""
    run = load_run(bag)
    loops = loop_figures(run, _period_s(Path(bag)))
    return {"dispersion_a": run.dispersion_a, "samples": int(run.t_s.size),
            "sample_time_s": run.sample_time_s, "loops": loops}


def plot_loops(bags: Sequence[Path], out_path: Path, title: str = "") -> Path:
    """Angle [deg] against clamp current [mA] of several bags, one panel per bag.

    Parameters
    ----------
    bags : sequence of Path
        Characterisation bags, e.g. at 0, 25 and 50 mA of dispersion.
    out_path : Path
        PNG file to write.
    title : str, optional
        Figure title.
    """
    # heavy import: matplotlib, only to draw
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [load_run(b) for b in bags]
    fig, axes = plt.subplots(1, len(runs), figsize=(4.2 * len(runs), 4.0), sharey=True,
                             squeeze=False)
    for ax, run in zip(axes[0], runs):
        ax.plot(1e3 * run.current, np.degrees(run.angle), lw=0.4)
        ax.set_title(f"dispersion {1e3 * run.dispersion_a:g} mA")
        ax.set_xlabel("current (clamp) [mA]")
        ax.grid(True, lw=0.3)
    axes[0][0].set_ylabel("angle (encoder) [deg]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
    return out_path


def plots(bag: Path, out_dir: Path) -> list[Path]:
    """The loop of one bag as ``<out_dir>/<bag name>_loop.png``."""
    bag = Path(bag)
    return [plot_loops([bag], Path(out_dir) / f"{bag.name}_loop.png")]


__all__ = ["loop_figures", "metrics", "plot_loops", "plots"]
