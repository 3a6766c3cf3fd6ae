"""``hyst_calibrate_truth``: fit the LATM's Preisach truth to the JA truth's loops, and check it.

The LATM's default truth is a Preisach core (issue 17, NOTES section 7); it
is calibrated so that the characterisation loops keep their sizes: the loop
heights and widths at the stepped amplitudes over the 0-50 mA dispersion
match the Jiles-Atherton truth's (the control case) within 10 %. Only the
characterisation loops enter: no compensator runs, so no truth parameter is
chosen by looking at a compensator's result.

Fit (``--fit``, the default)
    The cores alone (motor current in, ``theta_eq`` out, from the
    demagnetised state) at the loops the characterisation measures: for
    each dispersion ``w`` of the check and each of its staggered amplitudes
    ``A`` (:func:`characterisation_loops`, the same levels the check runs)
    a sine of amplitude ``A - w/2`` (a backlash of width ``w`` before the
    core shrinks the core's amplitude by ``w/2`` and widens the measured
    loop by ``w``) of two periods, the last period's height (peak to peak)
    and width (the current between the rising and the falling branch at
    ``theta_eq = 0``, plus ``w``: the loop as the characterisation sees
    it). The backlash, the amplifier and the rotor are the plant's, the
    same for both truths. Each relative error is divided by what is left of
    the tolerance after the sensors' quantisation (one encoder count of
    the JA loop's height, one clamp step of its width; :func:`budgets`): the
    small loops of the large dispersions are few encoder counts high, so one
    count is a large part of the tolerance there, and a fit that uses the
    whole tolerance can fail the check by a count. The model is the moving
    Preisach model with a Lorentzian interaction density; its seven
    parameters (the density, the reversible part and the mean field,
    :data:`FITTED`) minimise the sum of the sixth powers of the scaled
    errors (a smooth stand-in for the largest: ``scipy``'s
    ``least_squares`` on their cubes; logarithmic parameters, the mean
    field as a fraction of its well-posedness bound; from the fixed
    :data:`START`). Only characterisation loops enter, of the JA truth.
Check (``--check``, the default)
    The characterisation itself through the batch path (the scenario
    ``latm_characterise`` with the staggered amplitudes of
    ``hyst_characterise``, every dispersion of the fit, the analysis
    :func:`hyst_experiments.analysis.latm.loop_figures` on the encoder and
    the clamp), once with ``hysteresis.model: ja`` and once with the
    Preisach parameters: per dispersion and amplitude both truths' heights
    and widths and the relative differences, and the largest.

It prints the fit and the check (``--out FILE`` writes the same as
Markdown). Exit code 0 when every loop is within ``--tolerance`` (10 %),
1 when one is not, 2 on bad arguments (the dispersions are checked
before the fit: :func:`validate_dispersions`).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from hyst_common.console import console_main
from hyst_common.params import ParameterError, flatten
from hyst_experiments.study.engine import add_scheduler_argument, run_tasks
from hyst_identification.characterise import (DEFAULT_DISPERSIONS_MA,
                                              DEFAULT_STAGGER_RANGE_A,
                                              amplitude_overrides, staggered_levels)
from hyst_identification.latm_truths import (COORDINATES, TRUTH_A_ORIGIN, fit_coordinates,
                                             truth_a)
from hyst_identification.preisach_calibration import preisach_overrides
from hyst_plant_node.core.hysteresis.jiles_atherton import JilesAthertonParams, ja_sequence
from hyst_plant_node.core.hysteresis.preisach import preisach_sequence
from hyst_plant_node.core.latm import CurrentClampParams, LatmEncoderParams, LatmPreisachParams

#: Dispersions of the fit and the check, mA (the characterisation's).
DISPERSIONS_MA = tuple(float(d) for d in DEFAULT_DISPERSIONS_MA)
#: Dispersions the fit and the check accept, mA (issue 17's range, the characterisation's).
DISPERSION_RANGE_MA = (0.0, 50.0)
#: Samples per sine period of the core-level loops.
SAMPLES_PER_PERIOD = 1000
#: The fitted parameters of :class:`LatmPreisachParams`, in the order of the fit vector.
FITTED = ("saturation_output", "coercive_median", "coercive_log_sigma", "interaction_sigma",
          "reversible_gain", "reversible_field", "mean_field")
#: Interaction-field density of the fit.
DENSITY = "lorentzian"
#: Start of the fit (``mean_field`` as the fraction of its bound): truth A of
#: :mod:`hyst_identification.latm_truths`, the previous defaults of
#: :class:`LatmPreisachParams` (:data:`START_ORIGIN`); the report prints it and whether it
#: equals the installed defaults.
START = tuple(fit_coordinates(truth_a())[name] for name in COORDINATES)
#: Where :data:`START` comes from, as the report states it.
START_ORIGIN = TRUTH_A_ORIGIN
#: Largest fraction of the mean field's well-posedness bound the fit may use.
KAPPA_MAX = 0.95
#: Default tolerance of the check (the issue's 10 %).
TOLERANCE = 0.10


def core_loops(theta_of, amplitudes_a: tuple[float, ...],
               per: int = SAMPLES_PER_PERIOD) -> tuple[np.ndarray, np.ndarray]:
    """Height and width of a core's loop at each amplitude (last of two sine periods).

    Parameters
    ----------
    theta_of : callable
        ``theta_of(i)``: the core's output (rad) for a current sequence (A)
        from the demagnetised state.
    amplitudes_a : tuple of float
        Current amplitudes, A.
    per : int
        Samples per period.

    Returns
    -------
    heights, widths : numpy.ndarray
        Peak-to-peak output (rad) and the current between the rising and the
        falling branch at zero output (A), one per amplitude.
    """
    k = np.arange(2 * per + 1)
    phase = 2.0 * math.pi * k / per
    heights, widths = [], []
    for a in amplitudes_a:
        i = a * np.sin(phase)
        theta = theta_of(i)[per:]
        cur = i[per:]
        heights.append(float(theta.max() - theta.min()))
        # the last period's first quarter rises from the reversal at -a (its zero crossing
        # lags to a positive current); the second and third quarters fall from +a
        up = slice(0, per // 4 + 1)
        down = slice(per // 4, 3 * per // 4 + 1)
        i_up = np.interp(0.0, theta[up], cur[up])
        i_down = np.interp(0.0, theta[down][::-1], cur[down][::-1])
        widths.append(float(i_up - i_down))
    return np.array(heights), np.array(widths)


def characterisation_loops(dispersions_ma: tuple[float, ...] = DISPERSIONS_MA
                           ) -> list[tuple[float, float]]:
    """``(dispersion A, amplitude A)`` of every loop the characterisation measures.

    The staggered amplitudes of ``hyst_characterise`` (they depend on a
    dispersion's place in the list), the same levels :func:`check` runs.
    """
    levels = staggered_levels(list(dispersions_ma))
    return [(1e-3 * d, float(a)) for d in dispersions_ma for a in levels[d]]


def _levels(dispersions_ma) -> dict[float, list[str]]:
    """The staggered amplitude override of each dispersion (``hyst_characterise``'s)."""
    return amplitude_overrides(list(dispersions_ma), [], "staggered", *DEFAULT_STAGGER_RANGE_A)


def measured_loops(theta_of, loops: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """A core's loops as the characterisation sees them behind the backlash.

    Parameters
    ----------
    theta_of : callable
        As in :func:`core_loops`.
    loops : list of (float, float)
        ``(dispersion A, amplitude A)`` (:func:`characterisation_loops`).

    Returns
    -------
    heights, widths : numpy.ndarray
        The core's loop at the amplitude ``A - w/2``: its height (rad) and
        its width plus the backlash ``w`` (A).
    """
    w = np.array([d for d, _ in loops])
    h, width = core_loops(theta_of, tuple(a - d / 2.0 for d, a in loops))
    return h, width + w


def budgets(h_ja: np.ndarray, w_ja: np.ndarray, tolerance: float = TOLERANCE
            ) -> tuple[np.ndarray, np.ndarray]:
    """What the tolerance leaves for the model after the sensors' quantisation.

    ``tolerance`` less one encoder count relative to the JA loop's height,
    and less one current-clamp step relative to its width.
    """
    count = 2.0 * math.pi / LatmEncoderParams().counts_per_rev
    return tolerance - count / h_ja, tolerance - CurrentClampParams().resolution_a / w_ja


def ja_targets(ja: JilesAthertonParams, loops: list[tuple[float, float]]
               ) -> tuple[np.ndarray, np.ndarray]:
    """The JA core's loops as measured (:func:`measured_loops`)."""
    return measured_loops(lambda i: ja_sequence(i, ja)[0], loops)


def preisach_of(x: np.ndarray, digits: int = 12) -> LatmPreisachParams:
    """The parameter set of a fit vector.

    Parameters
    ----------
    x : numpy.ndarray, shape (7,)
        Logarithms of the first six of :data:`FITTED`, then the logit of the
        mean field's fraction of ``KAPPA_MAX`` times its bound
        ``1 / (2 max f_u)``.
    digits : int
        Significant digits kept.
    """
    values = {name: float(f"{math.exp(v):.{digits}g}") for name, v in zip(FITTED[:6], x[:6])}
    peak = 1.0 / (math.pi * values["interaction_sigma"])
    fraction = KAPPA_MAX / (1.0 + math.exp(-x[6]))
    values["mean_field"] = float(f"{fraction / (2.0 * peak):.{digits}g}")
    return LatmPreisachParams(interaction_density=DENSITY, **values)


def fit_vector(start: tuple[float, ...]) -> np.ndarray:
    """The fit vector of :data:`START` (the inverse of :func:`preisach_of`)."""
    fraction = start[6] / KAPPA_MAX
    return np.concatenate([np.log(start[:6]), [math.log(fraction / (1.0 - fraction))]])


def seeded_start(seed: int, member: int, spread: float,
                 centre: tuple[float, ...] = START) -> tuple[float, ...]:
    """A start of the fit drawn around ``centre`` (a member of a family of refits).

    Each coordinate of the fit vector (:func:`fit_vector`: the logarithms of
    the first six of :data:`FITTED`, the logit of the mean field's fraction
    of ``KAPPA_MAX`` times its bound) moves by a normal draw of standard
    deviation ``spread``, from ``numpy.random.default_rng([seed, member])``:
    the same ``(seed, member)`` gives the same start on every machine.

    Parameters
    ----------
    seed, member : int
        The draw's seed (not negative).
    spread : float
        Standard deviation of each coordinate's move.
    centre : tuple of float
        Coordinates moved (:data:`START`'s; default :data:`START`, e.g.
        :func:`hyst_identification.latm_truths.fit_coordinates` of a truth).

    Returns
    -------
    tuple of float
        The start in :data:`START`'s coordinates (the six parameters, then
        the mean field's fraction of its bound).
    """
    if seed < 0 or member < 0:
        raise ValueError(f"seed {seed} and member {member} must not be negative")
    x = fit_vector(centre) + np.random.default_rng([seed, member]).normal(0.0, spread, len(START))
    return (*(float(math.exp(v)) for v in x[:6]), float(KAPPA_MAX / (1.0 + math.exp(-x[6]))))


def fit(ja: JilesAthertonParams, dispersions_ma: tuple[float, ...] = DISPERSIONS_MA, *,
        start: tuple[float, ...] = START, max_evaluations: int = 200) -> dict:
    """Least-squares fit of the Preisach core to the JA truth's characterisation loops.

    Parameters
    ----------
    ja : JilesAthertonParams
        The JA truth whose loops are the targets.
    dispersions_ma : tuple of float
        Dispersions of the loops.
    start : tuple of float
        Start in :data:`START`'s coordinates (default :data:`START`;
        :func:`seeded_start` draws others).
    max_evaluations : int
        ``least_squares``' ``max_nfev`` (the Jacobian's finite differences
        are not counted: each costs ``len(FITTED)`` more evaluations).

    Returns
    -------
    dict
        ``params`` (:class:`LatmPreisachParams`), ``loops``
        (:func:`characterisation_loops`), ``targets`` and ``fitted`` (heights
        and widths of both), ``budgets`` (:func:`budgets`), ``cost`` (RMS
        relative error), ``worst`` (largest relative error), ``worst_scaled``
        (largest error over its budget), ``evaluations``, ``status``
        (``least_squares``' status: 0 when it stopped at ``max_evaluations``),
        ``seconds``.
    """
    t0 = time.monotonic()
    loops = characterisation_loops(dispersions_ma)
    h_ja, w_ja = ja_targets(ja, loops)
    b_h, b_w = budgets(h_ja, w_ja)

    def relative(p: LatmPreisachParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h, w = measured_loops(lambda i: preisach_sequence(i, p), loops)
        return h, w, np.concatenate([(h - h_ja) / h_ja, (w - w_ja) / w_ja])

    scale = np.concatenate([b_h, b_w])

    def residual(x: np.ndarray) -> np.ndarray:
        try:
            p = preisach_of(x)
        except ParameterError:
            return np.full(2 * len(h_ja), 1e3)
        return (relative(p)[2] / scale) ** 3

    result = least_squares(residual, fit_vector(start), diff_step=1e-4,
                           max_nfev=max_evaluations)
    # the printed (rounded) parameters are the truth: evaluate those
    p = preisach_of(result.x, digits=4)
    h, w, rel = relative(p)
    return {"params": p, "loops": loops, "targets": (h_ja, w_ja), "fitted": (h, w),
            "budgets": (b_h, b_w),
            "cost": float(np.sqrt(np.mean(rel ** 2))), "worst": float(np.max(np.abs(rel))),
            "worst_scaled": float(np.max(np.abs(rel / scale))),
            "evaluations": int(result.nfev), "status": int(result.status),
            "seconds": time.monotonic() - t0}


def seeded_fit(seed: int, member: int, spread: float, max_evaluations: int,
               centre: tuple[float, ...] = START) -> dict:
    """:func:`fit` on the JA truth's loops from :func:`seeded_start`, its figures JSON-ready.

    A member of a family of refits (``hyst_truth_sensitivity --family``):
    only the JA truth's characterisation loops enter.

    Returns
    -------
    dict
        ``start`` (by coordinate), ``params`` (the fitted
        :class:`LatmPreisachParams`, flattened), ``evaluations``, ``status``,
        ``seconds``, ``cost``, ``worst``, ``worst_scaled`` (:func:`fit`'s).
    """
    start = seeded_start(seed, member, spread, centre)
    result = fit(JilesAthertonParams(), DISPERSIONS_MA, start=start,
                 max_evaluations=max_evaluations)
    return {"start": dict(zip(COORDINATES, start)), "params": flatten(result["params"]),
            **{k: result[k] for k in ("evaluations", "status", "seconds", "cost", "worst",
                                      "worst_scaled")}}


def validate_dispersions(dispersions_ma: list[float], tolerance: float = TOLERANCE, *,
                         fitting: bool = True) -> None:
    """Refuse dispersions the fit or the check cannot use, before either runs.

    Parameters
    ----------
    dispersions_ma : list of float
        ``--dispersions-ma``.
    tolerance : float
        The check's tolerance (the budgets leave one sensor step less).
    fitting : bool
        Also refuse a loop whose budget (:func:`budgets`) is not positive.

    Raises
    ------
    ValueError
        Naming the first bad value: outside :data:`DISPERSION_RANGE_MA`, a
        duplicate, a width that leaves a core amplitude (amplitude less half
        the width) of zero or less, or, fitting, a budget of zero or less.
    """
    low, high = DISPERSION_RANGE_MA
    seen = set()
    for d in dispersions_ma:
        if not low <= d <= high:
            raise ValueError(f"--dispersions-ma {d:g}: outside {low:g}-{high:g} mA")
        if d in seen:
            raise ValueError(f"--dispersions-ma {d:g}: given twice")
        seen.add(d)
    loops = characterisation_loops(tuple(dispersions_ma))
    for w, a in loops:
        if a - w / 2.0 <= 0.0:
            raise ValueError(f"--dispersions-ma {1e3 * w:g}: the loop at {a:g} A leaves a core "
                             f"amplitude of {1e3 * (a - w / 2.0):.1f} mA (amplitude less half "
                             f"the width)")
    if fitting:
        b_h, b_w = budgets(*ja_targets(JilesAthertonParams(), loops), tolerance)
        for (w, a), bh, bw in zip(loops, b_h, b_w, strict=True):
            if min(bh, bw) <= 0.0:
                raise ValueError(f"--dispersions-ma {1e3 * w:g}: the loop at {a:g} A leaves no "
                                 f"budget within --tolerance {tolerance:g} after one sensor "
                                 f"step (height {100 * bh:.1f} %, width {100 * bw:.1f} %)")


def _characterise(job: tuple[float, list[str]]):
    from hyst_experiments.analysis.latm import loop_figures
    from hyst_identification.characterise import batch_characterisation_run

    dispersion_ma, overrides = job
    return dispersion_ma, loop_figures(batch_characterisation_run((dispersion_ma, 1.0, overrides)),
                                       1.0)


def check(p: LatmPreisachParams, dispersions_ma: list[float], *, scheduler: str | None = None,
          workers: int | None = None) -> list[dict]:
    """Both truths' characterisation loops at every dispersion (batch path), a task each.

    ``scheduler`` and ``workers`` choose the Dask cluster
    (:func:`hyst_experiments.study.engine.dask_client`).

    Returns
    -------
    list of dict
        One per dispersion and amplitude: ``dispersion_ma``, ``amplitude_a``,
        the JA and Preisach ``height_rad`` and ``width_a``.

    Raises
    ------
    RuntimeError
        A run faulted, or a loop of one truth has no partner of the same
        amplitude on the other (the loops are paired by amplitude).
    """
    levels = _levels(dispersions_ma)
    truths = {"ja": ["hyst_plant.hysteresis.model=ja"], "preisach": preisach_overrides(flatten(p))}
    work = [(d, truths[t] + levels[d]) for t in truths for d in dispersions_ma]
    done = run_tasks(_characterise, work, label="hyst_calibrate_truth", unit="run",
                     scheduler=scheduler, workers=workers)
    n = len(dispersions_ma)
    rows = []
    for (d, ja_loops), (d_pr, pr_loops) in zip(done[:n], done[n:], strict=True):
        ja_by, pr_by = ({lp["amplitude_a"]: lp for lp in x} for x in (ja_loops, pr_loops))
        if d != d_pr or ja_by.keys() != pr_by.keys():
            raise RuntimeError(
                f"check at {d:g} mA: the truths' loops do not pair up (JA at "
                f"{sorted(ja_by)} A, Preisach at {d_pr:g} mA at {sorted(pr_by)} A)")
        for amplitude in sorted(ja_by):
            a, b = ja_by[amplitude], pr_by[amplitude]
            rows.append({"dispersion_ma": d, "amplitude_a": amplitude,
                         "ja_height_rad": a["height_rad"], "preisach_height_rad": b["height_rad"],
                         "ja_width_a": a["width_a"], "preisach_width_a": b["width_a"]})
    return rows


def _rel(a: float, b: float) -> float:
    return (b - a) / a if a else math.nan


def _difference(row: dict) -> float:
    """Largest relative height or width difference of a check row; inf when one is not
    a number (a loop that could not be measured fails the check)."""
    d = max(abs(_rel(row["ja_height_rad"], row["preisach_height_rad"])),
            abs(_rel(row["ja_width_a"], row["preisach_width_a"])))
    return d if math.isfinite(d) else math.inf


def loop_check(rows: list[dict], tolerance: float = TOLERANCE) -> tuple[int, dict]:
    """The check's verdict: how many loops are within ``tolerance``, and the worst loop.

    Parameters
    ----------
    rows : list of dict
        :func:`check`'s rows.
    tolerance : float
        Largest relative height or width difference accepted.

    Returns
    -------
    within : int
        Loops whose both differences are within ``tolerance``.
    worst : dict
        The worst loop's ``dispersion_ma``, ``amplitude_a`` and ``difference``
        (the larger relative difference; inf for a loop not measured).
    """
    if not rows:
        raise ValueError("loop check of no loops")
    worst = max(rows, key=_difference)
    return (sum(_difference(r) <= tolerance for r in rows),
            {"dispersion_ma": worst["dispersion_ma"], "amplitude_a": worst["amplitude_a"],
             "difference": _difference(worst)})


def _fitted_differences(p: LatmPreisachParams, q: LatmPreisachParams) -> list[str]:
    """The :data:`FITTED` parameters in which ``p`` and ``q`` differ."""
    return [n for n in FITTED if getattr(p, n) != getattr(q, n)]


def report(result: dict | None, rows: list[dict] | None, command: str,
           tolerance: float) -> tuple[str, float]:
    """The fit and the check as Markdown, and the largest relative loop difference."""
    lines = ["# LATM Preisach truth: calibration against the JA truth's loops", "",
             f"Generated by `{command}`; do not edit by hand "
             "(`hyst_identification.calibrate_truth`).", ""]
    worst = 0.0
    if result is not None:
        p = result["params"]
        h_ja, w_ja = result["targets"]
        h, w = result["fitted"]
        b_h, b_w = result["budgets"]
        loops = result["loops"]
        lines += ["## Fit on the cores at the characterisation's loops", "",
                  f"{len(loops)} loops (every dispersion and staggered amplitude of the "
                  f"check below), each the core alone at the amplitude the backlash leaves "
                  f"(amplitude less half the dispersion), two sine periods of "
                  f"{SAMPLES_PER_PERIOD} samples, the last period's height and width (plus "
                  f"the dispersion); {p.interaction_density} interaction density, moving "
                  f"model; `least_squares` on the cubes of the relative errors, each over its "
                  f"budget (the {100 * TOLERANCE:g} % less one encoder count of the JA "
                  f"height, less one clamp step of the JA width; the sum of their sixth "
                  f"powers): {result['evaluations']} evaluations, {result['seconds']:.0f} s, "
                  f"RMS relative error **{100 * result['cost']:.2f} %**, largest "
                  f"**{100 * result['worst']:.2f} %**, largest error over its budget "
                  f"**{result['worst_scaled']:.2f}**.", "",
                  "| parameter | value |", "| --- | --- |"]
        start = preisach_of(fit_vector(START), digits=4)
        installed = LatmPreisachParams()
        same = not _fitted_differences(start, installed)
        lines[-2:-2] = ["Start of the fit: " + ", ".join(
            f"{n} {getattr(start, n):.4g}" for n in FITTED)
            + f" ({START[6]:g} of its bound); "
            + ("equal to the installed defaults of `LatmPreisachParams`, which are " if same
               else "not the installed defaults of `LatmPreisachParams`; it is ")
            + f"{START_ORIGIN}.", ""]
        differ = _fitted_differences(p, installed)
        lines[-2:-2] = ["The installed defaults (the truth in force): " + ", ".join(
            f"{n} {getattr(installed, n):.4g}" for n in FITTED) + "; the fit's result "
            + ("equals them." if not differ else "differs from them in " + ", ".join(
                f"{n} ({getattr(p, n):.4g} against {getattr(installed, n):.4g})"
                for n in differ) + "; it is not installed."), ""]
        lines += [f"| interaction_density | {p.interaction_density} |"]
        lines += [f"| {name} | {getattr(p, name):.4g} |" for name in FITTED]
        lines += ["", "| dispersion [mA] | amplitude [A] | core amplitude [mA] | "
                  "JA height [deg] | Preisach height [deg] | diff [%] | budget [%] | "
                  "JA width [mA] | Preisach width [mA] | diff [%] |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for (d, a), hj, hp, bh, wj, wp in zip(loops, h_ja, h, b_h, w_ja, w):
            lines.append(f"| {1e3 * d:g} | {a:g} | {1e3 * (a - d / 2):.1f} | "
                         f"{math.degrees(hj):.3f} | {math.degrees(hp):.3f} | "
                         f"{100 * _rel(hj, hp):+.1f} | {100 * bh:.1f} | {1e3 * wj:.2f} | "
                         f"{1e3 * wp:.2f} | {100 * _rel(wj, wp):+.1f} |")
        lines.append("")
    if rows is not None:
        lines += ["## Check: the characterisation through the batch path", "",
                  "`latm_characterise` with `hyst_characterise`'s staggered amplitudes, "
                  "encoder and clamp as the characterisation reads them "
                  "(`hyst_experiments.analysis.latm.loop_figures`), JA truth against "
                  "the Preisach truth:", "",
                  "| dispersion [mA] | amplitude [A] | JA height [deg] | Preisach height [deg] "
                  "| diff [%] | JA width [mA] | Preisach width [mA] | diff [%] |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for r in rows:
            dh = _rel(r["ja_height_rad"], r["preisach_height_rad"])
            dw = _rel(r["ja_width_a"], r["preisach_width_a"])
            lines.append(f"| {r['dispersion_ma']:g} | {r['amplitude_a']:g} | "
                         f"{math.degrees(r['ja_height_rad']):.2f} | "
                         f"{math.degrees(r['preisach_height_rad']):.2f} | {100 * dh:+.1f} | "
                         f"{1e3 * r['ja_width_a']:.1f} | {1e3 * r['preisach_width_a']:.1f} | "
                         f"{100 * dw:+.1f} |")
        within, worst_loop = loop_check(rows, tolerance) if rows else (0, {"difference": 0.0})
        worst = worst_loop["difference"]
        verdict = "within" if worst <= tolerance else "**outside**"
        count = 2.0 * math.pi / LatmEncoderParams().counts_per_rev
        outside = [r for r in rows if _difference(r) > tolerance]
        lines += ["", f"Largest relative difference: **{100 * worst:.1f} %**, {verdict} the "
                  f"{100 * tolerance:g} % of issue 17; {within} of "
                  f"{len(rows)} loops within it."]
        lines += [f"Outside: {r['dispersion_ma']:g} mA at {r['amplitude_a']:g} A, a loop "
                  f"{round(r['ja_height_rad'] / count)} encoder counts high on the JA truth "
                  f"and {round(r['preisach_height_rad'] / count)} on the Preisach truth "
                  f"(one count is {math.degrees(count):.2f} deg), width "
                  f"{1e3 * r['ja_width_a']:.1f} against {1e3 * r['preisach_width_a']:.1f} mA."
                  for r in outside]
        lines.append("")
    return "\n".join(lines), worst


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_calibrate_truth",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--no-fit", action="store_true",
                   help="no fit: check the Preisach parameters in force (the defaults, "
                   "or --set)")
    p.add_argument("--no-check", action="store_true", help="fit only, no characterisation runs")
    p.add_argument("--dispersions-ma", type=float, nargs="+",
                   default=list(DISPERSIONS_MA),
                   help="dispersions of the fit and the check, mA, distinct, in 0-50 "
                   "(default 0 5 ... 50)")
    add_scheduler_argument(p)
    p.add_argument("--tolerance", type=float, default=TOLERANCE,
                   help="largest relative loop difference accepted (default 0.1)")
    p.add_argument("--out", type=Path, metavar="FILE", help="also write the report here")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_calibrate_truth``."""
    args = build_parser().parse_args(argv)
    if args.no_fit and args.no_check:
        print("hyst_calibrate_truth: --no-fit and --no-check leave nothing to do",
              file=sys.stderr)
        return 2
    if not 0.0 < args.tolerance < 1.0:
        print("hyst_calibrate_truth: --tolerance must lie in (0, 1)",
              file=sys.stderr)
        return 2
    if args.out is not None and not args.out.parent.is_dir():
        print(f"hyst_calibrate_truth: --out: folder {args.out.parent} does not exist",
              file=sys.stderr)
        return 2
    try:
        validate_dispersions(args.dispersions_ma, args.tolerance, fitting=not args.no_fit)
    except ValueError as e:
        print(f"hyst_calibrate_truth: {e}", file=sys.stderr)
        return 2
    result = None if args.no_fit else fit(JilesAthertonParams(), tuple(args.dispersions_ma))
    p = result["params"] if result else LatmPreisachParams()
    try:
        rows = None if args.no_check else check(p, args.dispersions_ma,
                                                  scheduler=args.scheduler, workers=args.workers)
    except ValueError as e:  # a parameter or an override the check's scenario refuses
        print(f"hyst_calibrate_truth: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:  # a check run faulted or ended short
        print(f"hyst_calibrate_truth: {e}", file=sys.stderr)
        return 1
    command = "hyst_calibrate_truth " + " ".join(argv if argv is not None else sys.argv[1:])
    text, worst = report(result, rows, command.strip(), args.tolerance)
    print(text)
    if args.out is not None:
        try:
            args.out.write_text(text)
        except OSError as e:  # a full disk, a read-only file: the report was printed above
            print(f"hyst_calibrate_truth: --out: cannot write {args.out}: {e.strerror or e}",
                  file=sys.stderr)
            return 1
    return 0 if rows is None or worst <= args.tolerance else 1


if __name__ == "__main__":
    sys.exit(main())
