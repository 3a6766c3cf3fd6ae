"""Calibration of the piezo stage's Preisach truth on its characterisation loops (``hyst_calibrate_piezo``).

The piezo preset's default truth is a Preisach model plus creep
(:mod:`hyst_plant_node.core.hysteretic_stage`, NOTES section 7). Its density
is fitted so that the characterisation run of the stage
(``piezo_stage_characterise``: a 1 Hz sine around 50 V whose amplitude steps
through 20, 40 and 70 V) gives the loops the bench had with its earlier
truth, the Prandtl-Ishlinskii model without creep: for every amplitude the
loop height (span of ``equilibrium_displacement`` over the amplitude's last
period) and the loop width (the widest gap between the falling and the
rising branch at the same amplifier output) within 10 %. The fit evaluates
the plant itself (the batch path of the scenario, creep included) and looks
at nothing else: no compensator result enters it.

The command prints the loops of both truths and the fitted parameters; with
``--write FILE`` it writes them as a YAML ``hyst_plant`` section. The
preset's defaults (:class:`~hyst_plant_node.core.hysteretic_stage.PiezoPreisachParams`)
are the printed values.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import yaml

from hyst_common.console import console_main

#: The characterisation scenario of the stage.
SCENARIO = "piezo_stage_characterise"
#: The earlier truth the loops are matched to: Prandtl-Ishlinskii, no creep.
REFERENCE_TRUTH = ("hyst_plant.hysteresis.model=prandtl_ishlinskii",
                   "hyst_plant.creep.gains=[0.0]", "hyst_plant.creep.time_constants_s=[1.0]")
#: The fitted Preisach parameters (``hysteresis.preisach.*``) and their bounds.
FITTED = {"coercive_median": (0.5, 200.0), "coercive_log_sigma": (0.05, 2.5),
          "interaction_sigma": (5.0, 2000.0), "reversible_gain": (0.0, 1e4),
          "reversible_field": (5.0, 1e4)}
#: Largest relative error of a loop height or width the fit must reach.
TOLERANCE = 0.10


def loop_height_width(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Height and width of one closed loop of ``y`` against the input ``x``.

    Parameters
    ----------
    x, y : numpy.ndarray
        Input and output over one period.

    Returns
    -------
    height : float
        ``max y - min y``.
    width : float
        The widest gap between the falling and the rising branch (output
        at the same input, on 201 inputs of the common range).
    """
    dx = np.diff(x)
    xm, ym = 0.5 * (x[1:] + x[:-1]), 0.5 * (y[1:] + y[:-1])
    up, down = dx > 0, dx < 0
    ou, od = np.argsort(xm[up]), np.argsort(xm[down])
    ux, uy = xm[up][ou], ym[up][ou]
    dnx, dny = xm[down][od], ym[down][od]
    grid = np.linspace(max(ux.min(), dnx.min()), min(ux.max(), dnx.max()), 201)
    gap = np.interp(grid, dnx, dny) - np.interp(grid, ux, uy)
    return float(y.max() - y.min()), float(np.max(np.abs(gap)))


def characterisation_loops(overrides: list[str] | tuple[str, ...] = ()) -> dict:
    """Loop heights and widths of the characterisation run on the batch path.

    Parameters
    ----------
    overrides : list of str
        ``NODE.KEY=VALUE`` overrides of the scenario (the truth).

    Returns
    -------
    dict
        ``amplitudes_v``, ``heights_m`` and ``widths_m`` (one per amplitude,
        over its last period).
    """
    from hyst_experiments.batch import run_batch, scenario_cores
    from hyst_experiments.scenarios import CONTROLLER, load_scenario

    scenario = load_scenario(SCENARIO, list(overrides))
    ctl = scenario.resolved[CONTROLLER]
    amplitudes = [float(a) for a in ctl["amplitudes_v"]]
    periods, period = int(ctl["periods_per_amplitude"]), 1.0 / float(ctl["frequency_hz"])
    start = float(ctl["start_s"])
    sim, controller, n = scenario_cores(scenario)
    rec = run_batch(sim, controller, n)
    t = rec.t_ns * 1e-9
    x = rec.truth[:, rec.truth_channels.index("hysteresis_input")]
    y = rec.truth[:, rec.truth_channels.index("equilibrium_displacement")]
    heights, widths = [], []
    for j in range(len(amplitudes)):
        t1 = start + (j + 1) * periods * period
        m = (t >= t1 - period - 1e-9) & (t < t1 - 1e-9)
        h, w = loop_height_width(x[m], y[m])
        heights.append(h)
        widths.append(w)
    return {"amplitudes_v": amplitudes, "heights_m": heights, "widths_m": widths}


def _candidate(values: dict[str, float]) -> list[str]:
    return ["hyst_plant.hysteresis.model=preisach"] + [
        f"hyst_plant.hysteresis.preisach.{k}={v!r}" for k, v in values.items()]


def relative_errors(loops: dict, reference: dict) -> np.ndarray:
    """Relative errors of the heights, then of the widths, against the reference loops."""
    h = np.array(loops["heights_m"]) / np.array(reference["heights_m"]) - 1.0
    w = np.array(loops["widths_m"]) / np.array(reference["widths_m"]) - 1.0
    return np.concatenate([h, w])


def fit(reference: dict, start: dict[str, float], max_evaluations: int = 400) -> dict:
    """Fit the :data:`FITTED` Preisach parameters to the reference loops (least squares).

    The residuals are the relative errors of the heights and widths
    (:func:`relative_errors`); the parameters move in log space within
    their bounds (``reversible_gain`` linearly).

    Returns
    -------
    dict
        The fitted values, by parameter name.
    """
    from scipy.optimize import least_squares

    names = list(FITTED)
    log = [n != "reversible_gain" for n in names]

    def to_values(z: np.ndarray) -> dict[str, float]:
        return {n: float(math.exp(v) if lg else v) for n, v, lg in zip(names, z, log)}

    def residuals(z: np.ndarray) -> np.ndarray:
        return relative_errors(characterisation_loops(_candidate(to_values(z))), reference)

    z0 = np.array([math.log(start[n]) if lg else start[n] for n, lg in zip(names, log)])
    lo = np.array([math.log(FITTED[n][0]) if lg else FITTED[n][0] for n, lg in zip(names, log)])
    hi = np.array([math.log(FITTED[n][1]) if lg else FITTED[n][1] for n, lg in zip(names, log)])
    sol = least_squares(residuals, np.clip(z0, lo, hi), bounds=(lo, hi), diff_step=1e-3,
                        max_nfev=max_evaluations)
    return to_values(sol.x)


def _table(reference: dict, loops: dict) -> list[str]:
    err = relative_errors(loops, reference)
    n = len(reference["amplitudes_v"])
    lines = ["| amplitude | height PI (um) | height Preisach (um) | error | width PI (um) | "
             "width Preisach (um) | error |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for j, a in enumerate(reference["amplitudes_v"]):
        lines.append(
            f"| {a:g} V | {reference['heights_m'][j] * 1e6:.3f} | {loops['heights_m'][j] * 1e6:.3f}"
            f" | {err[j]:+.1%} | {reference['widths_m'][j] * 1e6:.3f} | "
            f"{loops['widths_m'][j] * 1e6:.3f} | {err[n + j]:+.1%} |")
    return lines


def build_parser() -> argparse.ArgumentParser:
    """Command-line interface."""
    ap = argparse.ArgumentParser(
        prog="hyst_calibrate_piezo",
        description="Fit the piezo stage's Preisach density to its characterisation loops "
                    "(heights and widths at 20/40/70 V) of the earlier Prandtl-Ishlinskii "
                    "truth and print the fit; without --fit, print the fit of the preset's "
                    "defaults.")
    ap.add_argument("--fit", action="store_true",
                    help="fit the parameters (from the preset's defaults) instead of checking "
                         "the defaults")
    ap.add_argument("--write", metavar="FILE",
                    help="write the parameters as a YAML hyst_plant section to FILE")
    return ap


@console_main
def main(argv: list[str] | None = None) -> int:
    """Print the loops of both truths and the Preisach parameters.

    Exit code 0 within :data:`TOLERANCE`, 1 outside it, 2 when ``--write``
    cannot write its file (one line on stderr).
    """
    from hyst_plant_node.core.hysteretic_stage import PiezoPreisachParams

    args = build_parser().parse_args(argv)
    target = Path(args.write) if args.write else None
    if target is not None and not target.parent.is_dir():
        print(f"hyst_calibrate_piezo: --write {args.write}: folder {target.parent} does not "
              f"exist", file=sys.stderr)
        return 2
    defaults = PiezoPreisachParams()
    values = {n: float(getattr(defaults, n)) for n in FITTED}
    reference = characterisation_loops(REFERENCE_TRUTH)
    if args.fit:
        values = fit(reference, values)
    loops = characterisation_loops(_candidate(values))
    worst = float(np.max(np.abs(relative_errors(loops, reference))))
    print(f"piezo stage characterisation ({SCENARIO}): Preisach + creep (preset creep) against "
          f"the earlier Prandtl-Ishlinskii truth")
    print("\n".join(_table(reference, loops)))
    print("parameters (hysteresis.preisach.*): " + ", ".join(
        f"{k} = {v:.6g}" for k, v in values.items()))
    print(f"largest relative error {worst:.1%} (tolerance {TOLERANCE:.0%}): "
          f"{'within' if worst <= TOLERANCE else 'OUTSIDE'}")
    if target is not None:
        doc = {"hyst_plant": {"ros__parameters": {"hysteresis": {
            "model": "preisach", "preisach": {k: float(f"{v:.6g}") for k, v in values.items()}}}}}
        try:
            target.write_text(yaml.safe_dump(doc, sort_keys=False))
        except OSError as exc:
            print(f"hyst_calibrate_piezo: --write {args.write}: {exc.strerror}", file=sys.stderr)
            return 2
    return 0 if worst <= TOLERANCE else 1


if __name__ == "__main__":
    sys.exit(main())
