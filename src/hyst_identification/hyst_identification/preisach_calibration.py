"""Calibration of the Preisach truths on the loops the bench had (``hyst_calibrate_preisach``).

Two plants take a Preisach core (NOTES section 7), each fitted to the loops
of its earlier truth, never to a compensator's result:

``--plant piezo`` (the default)
    The piezo preset's default truth is a Preisach model plus creep
(:mod:`hyst_plant_node.core.hysteretic_stage`, NOTES section 7). Its density
is fitted so that the characterisation run of the stage
(``piezo_stage_characterise``: a 1 Hz sine around 50 V whose amplitude steps
through 20, 40 and 70 V) gives the loops the bench had with its earlier
truth, the Prandtl-Ishlinskii model without creep: for every amplitude the
loop height (span of ``equilibrium_displacement`` over the amplitude's last
period) and the loop width (the widest gap between the falling and the
rising branch at the same amplifier output) within 10 %. The fit evaluates
the plant itself (the batch path of the scenario, creep included).
``--plant reluctance``
    The reluctance actuators' Preisach core (``hysteresis.model:
    preisach``, the robustness case of examples 1 and 2) in amperes, fitted
    to the loops of the Lambert-W operator of liu2014 (``l1 = 0.02 A``,
    ``l2 = 10``): from the demagnetised state, 0 -> A -> 0 twice for A = 0.5,
    1 and 2 A (the force range of the examples needs up to about 2 A), the
    second cycle's height and width.

The command prints the loops of both truths and the fitted parameters; with
``--write FILE`` it writes them as a YAML ``hyst_plant`` section. The
presets' defaults (:class:`~hyst_plant_node.core.hysteretic_stage.PiezoPreisachParams`,
:class:`~hyst_plant_node.core.plant.ReluctancePreisachParams`) are the
printed values.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from hyst_common.console import console_main
from hyst_common.topics import EXIT_FINISHED, STATE_EXIT_CODES, STATE_SAFE_STOP, run_exit_code

#: The characterisation scenario of the stage.
SCENARIO = "piezo_stage_characterise"
#: The earlier truth the loops are matched to: Prandtl-Ishlinskii, no creep.
REFERENCE_TRUTH = ("hyst_plant.hysteresis.model=prandtl_ishlinskii",
                   "hyst_plant.creep.gains=[0.0]", "hyst_plant.creep.time_constants_s=[1.0]")
#: The fitted Preisach parameters (``hysteresis.preisach.*``) and their bounds, per plant.
FITTED = {
    "piezo": {"coercive_median": (0.5, 200.0), "coercive_log_sigma": (0.05, 2.5),
              "interaction_sigma": (5.0, 2000.0), "reversible_gain": (0.0, 1e4),
              "reversible_field": (5.0, 1e4)},
    "reluctance": {"saturation_output": (0.05, 100.0), "coercive_median": (1e-3, 0.5),
                   "coercive_log_sigma": (0.05, 2.5), "interaction_sigma": (0.05, 100.0),
                   "reversible_gain": (0.0, 100.0), "reversible_field": (0.1, 100.0)},
}
#: The reluctance loops: amplitudes (A) and input samples per ramp.
RELUCTANCE_AMPLITUDES_A = (0.5, 1.0, 2.0)
RELUCTANCE_RAMP_SAMPLES = 400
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


class FaultedRun(RuntimeError):
    """A characterisation run that entered the plant's safe state or ended short.

    Attributes
    ----------
    exit_code : int
        The run's exit code (:data:`hyst_common.topics.STATE_EXIT_CODES`):
        3 (safe stop) for a fault, 5 (incomplete) for a run short of its
        samples without one.
    """

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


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

    Raises
    ------
    FaultedRun
        When the run faulted or ended short (its loops cannot be measured).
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
    if rec.fault or len(rec.t_ns) != n:
        truth = " ".join(overrides) or "the preset's truth"
        code = (STATE_EXIT_CODES[STATE_SAFE_STOP] if rec.fault
                else run_exit_code(EXIT_FINISHED, incomplete=True))
        raise FaultedRun(f"{SCENARIO} with {truth}: {len(rec.t_ns)} of {n} samples"
                         + (f", fault {rec.fault}" if rec.fault else ""), code)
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


def _reluctance_drive(amplitude: float) -> tuple[np.ndarray, slice]:
    """0 -> A -> 0 twice from rest; the slice of the second cycle."""
    n = RELUCTANCE_RAMP_SAMPLES
    up = np.linspace(0.0, amplitude, n + 1)[1:]
    down = up[::-1][1:].copy()
    cycle = np.concatenate([up, down, [0.0]])
    return np.concatenate([cycle, cycle]), slice(len(cycle), 2 * len(cycle))


def reluctance_loops(values: dict[str, float] | None = None) -> dict:
    """Heights and widths of the reluctance core's loops (A): Lambert-W, or Preisach with ``values``.

    Parameters
    ----------
    values : dict, optional
        ``hysteresis.preisach.*`` values of a Preisach core (default: the
        Lambert-W operator of the preset).
    """
    from hyst_plant_node.core.hysteresis.preisach import preisach_sequence
    from hyst_plant_node.core.hysteresis.lambert_w import (LambertWParams, lambert_w_advance,
                                               lambert_w_initial_state)
    from hyst_plant_node.core.plant import ReluctancePreisachParams

    heights, widths = [], []
    for a in RELUCTANCE_AMPLITUDES_A:
        r, second = _reluctance_drive(a)
        if values is None:
            lw = LambertWParams()
            x = lambert_w_initial_state(np.zeros(1))
            y = np.empty((len(r), 1))
            lambert_w_advance(x, np.ascontiguousarray(r[:, None]), lw.l1, lw.l2, y)
            y = y[:, 0]
        else:
            y = preisach_sequence(r, ReluctancePreisachParams(**values))
        h, w = loop_height_width(r[second], y[second])
        heights.append(h)
        widths.append(w)
    return {"amplitudes_v": list(RELUCTANCE_AMPLITUDES_A), "heights_m": heights,
            "widths_m": widths}


def preisach_overrides(values: Mapping[str, Any]) -> list[str]:
    """Scenario overrides selecting a plant's Preisach truth with ``values``.

    Parameters
    ----------
    values : mapping
        ``hysteresis.preisach.*`` values by field name (all of them, e.g.
        :func:`hyst_common.params.flatten` of a parameter set, or some).

    Returns
    -------
    list of str
        ``hyst_plant.hysteresis.model=preisach``, then one
        ``hyst_plant.hysteresis.preisach.NAME=VALUE`` per value.
    """
    return ["hyst_plant.hysteresis.model=preisach"] + [
        f"hyst_plant.hysteresis.preisach.{k}={v!r}" for k, v in values.items()]


def relative_errors(loops: dict, reference: dict) -> np.ndarray:
    """Relative errors of the heights, then of the widths, against the reference loops."""
    h = np.array(loops["heights_m"]) / np.array(reference["heights_m"]) - 1.0
    w = np.array(loops["widths_m"]) / np.array(reference["widths_m"]) - 1.0
    return np.concatenate([h, w])


def candidate_loops(plant: str, values: dict[str, float]) -> dict:
    """Loops of a plant's Preisach truth with ``values`` (``hysteresis.preisach.*``)."""
    if plant == "reluctance":
        return reluctance_loops(values)
    return characterisation_loops(preisach_overrides(values))


def reference_loops(plant: str) -> dict:
    """Loops of a plant's earlier truth (PI without creep; the Lambert-W operator)."""
    return reluctance_loops(None) if plant == "reluctance" else characterisation_loops(
        REFERENCE_TRUTH)


def fit(plant: str, reference: dict, start: dict[str, float],
        max_evaluations: int = 400) -> dict:
    """Fit the :data:`FITTED` Preisach parameters of a plant to its reference loops (least squares).

    The residuals are the relative errors of the heights and widths
    (:func:`relative_errors`); the parameters move in log space within
    their bounds (``reversible_gain`` linearly).

    Returns
    -------
    dict
        The fitted values, by parameter name.
    """
    from scipy.optimize import least_squares

    bounds = FITTED[plant]
    names = list(bounds)
    log = [n != "reversible_gain" for n in names]

    def to_values(z: np.ndarray) -> dict[str, float]:
        return {n: float(math.exp(v) if lg else v) for n, v, lg in zip(names, z, log)}

    def residuals(z: np.ndarray) -> np.ndarray:
        return relative_errors(candidate_loops(plant, to_values(z)), reference)

    z0 = np.array([math.log(start[n]) if lg else start[n] for n, lg in zip(names, log)])
    lo = np.array([math.log(bounds[n][0]) if lg else bounds[n][0] for n, lg in zip(names, log)])
    hi = np.array([math.log(bounds[n][1]) if lg else bounds[n][1] for n, lg in zip(names, log)])
    sol = least_squares(residuals, np.clip(z0, lo, hi), bounds=(lo, hi), diff_step=1e-3,
                        max_nfev=max_evaluations)
    return to_values(sol.x)


#: Per plant: the earlier truth's name, the amplitude unit, the loop unit and its factor.
_SHOWN = {"piezo": ("PI", "V", "um", 1e6), "reluctance": ("Lambert-W", "A", "mA", 1e3)}


def fit_table(plant: str, reference: dict, loops: dict) -> list[str]:
    """Markdown table of the loops of both truths and the relative errors."""
    old, a_unit, unit, f = _SHOWN[plant]
    err = relative_errors(loops, reference)
    n = len(reference["amplitudes_v"])
    lines = [f"| amplitude | height {old} ({unit}) | height Preisach ({unit}) | error | "
             f"width {old} ({unit}) | width Preisach ({unit}) | error |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for j, a in enumerate(reference["amplitudes_v"]):
        lines.append(
            f"| {a:g} {a_unit} | {reference['heights_m'][j] * f:.3f} | "
            f"{loops['heights_m'][j] * f:.3f} | {err[j]:+.1%} | "
            f"{reference['widths_m'][j] * f:.3f} | {loops['widths_m'][j] * f:.3f} | "
            f"{err[n + j]:+.1%} |")
    return lines


def build_parser() -> argparse.ArgumentParser:
    """Command-line interface."""
    ap = argparse.ArgumentParser(
        prog="hyst_calibrate_preisach",
        description="Fit a plant's Preisach density to the loops of its earlier truth "
                    "(piezo: the characterisation loops at 20/40/70 V of the Prandtl-Ishlinskii "
                    "stage; reluctance: the Lambert-W operator's 0.5/1/2 A loops) and print "
                    "the fit; without --fit, print the fit of the preset's defaults.")
    ap.add_argument("--plant", choices=tuple(FITTED), default="piezo",
                    help="the plant (default %(default)s)")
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
    cannot write its file, and a characterisation run's own code when one
    faulted (3, safe stop) or ended short (5, incomplete): the codes of
    :data:`hyst_common.topics.STATE_EXIT_CODES`, one line on stderr.
    """
    from hyst_plant_node.core.hysteretic_stage import PiezoPreisachParams
    from hyst_plant_node.core.plant import ReluctancePreisachParams

    args = build_parser().parse_args(argv)
    target = Path(args.write) if args.write else None
    if target is not None and not target.parent.is_dir():
        print(f"hyst_calibrate_preisach: --write {args.write}: folder {target.parent} does not "
              f"exist", file=sys.stderr)
        return 2
    defaults = (ReluctancePreisachParams if args.plant == "reluctance" else PiezoPreisachParams)()
    values = {n: float(getattr(defaults, n)) for n in FITTED[args.plant]}
    try:
        reference = reference_loops(args.plant)
        if args.fit:
            values = fit(args.plant, reference, values)
        loops = candidate_loops(args.plant, values)
    except FaultedRun as e:
        print(f"hyst_calibrate_preisach: {e}", file=sys.stderr)
        return e.exit_code
    worst = float(np.max(np.abs(relative_errors(loops, reference))))
    if args.plant == "reluctance":
        print("reluctance actuator core: Preisach against the Lambert-W operator (l1 = 0.02 A, "
              "l2 = 10), 0 -> A -> 0, second cycle")
    else:
        print(f"piezo stage characterisation ({SCENARIO}): Preisach + creep (preset creep) "
              f"against the earlier Prandtl-Ishlinskii truth")
    print("\n".join(fit_table(args.plant, reference, loops)))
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
            print(f"hyst_calibrate_preisach: --write {args.write}: {exc.strerror}", file=sys.stderr)
            return 2
    return 0 if worst <= TOLERANCE else 1


if __name__ == "__main__":
    sys.exit(main())
