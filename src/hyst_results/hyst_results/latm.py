"""The ja_nn test matrix on the LATM bench, which ``hyst_sweep`` runs.

Runs every case through the batch path (:func:`hyst_experiments.batch.run_batch`
on :func:`~hyst_experiments.batch.scenario_cores` of the scenarios
``latm_sine`` / ``latm_steps``: the plant and controller cores the node
graph runs, bit for bit), in a pool of ``--jobs`` processes, and analyses
them with :mod:`hyst_experiments.analysis.latm_control`.

Matrix (the paper's section 4):

* sines of varying amplitude (4, 8, 12, 16 deg) at 0.5, 1, 2.5, 5, 7.5 and
  10 Hz, ``round(2 f)`` periods per amplitude (8 s at every frequency),
  metric: mean absolute tracking error;
* twenty steps, each held ``--step-hold-s`` (the paper's 5 s by default),
  at 0.5, 1 and 1.5 Kp; metrics: 63 % rise time and overshoot averaged
  over the steps;
* at every dispersion 0-50 mA in 5 mA steps, for the JA and the NN
  feedforward, and on the held-out plants 12.5, 37.5 and 60 mA (never used
  for the fit or the training), on the default truth (``preisach``).

Cross-class cases (issue 17): the sines at every dispersion once more for
each compensator (``none``: the PI alone, ``ja``, ``nn``) on each LATM
truth (:data:`TRUTHS`), each truth with the compensators identified on it
(:data:`TRUTH_OVERRIDES`: the JA truth, the control case, keeps the model
files identified on it before issue 17, ``latm_*_inverse_ja_truth.npz``);
the cases of the main matrix are not run twice.

The quick matrix (:data:`QUICK`: 0, 25 and 50 mA; 2.5 and 10 Hz, 1.6 s
each; 1 Kp; held out 37.5 mA; steps of 0.2 s) is for tests. ``hyst_sweep``
(:mod:`hyst_results.latm_sweep`) runs a matrix and writes its report.
"""

from __future__ import annotations

import multiprocessing
from dataclasses import asdict, dataclass

from hyst_experiments.analysis.latm_control import sine_metrics, step_metrics
from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.progress import ProgressBar
from hyst_experiments.scenarios import load_scenario

FREQUENCIES_HZ = (0.5, 1.0, 2.5, 5.0, 7.5, 10.0)
DISPERSIONS_MA = tuple(float(d) for d in range(0, 55, 5))
HELD_OUT_MA = (12.5, 37.5, 60.0)
KP_FACTORS = (0.5, 1.0, 1.5)
FEEDFORWARDS = ("ja", "nn")
#: The LATM truths (``hyst_plant.hysteresis.model``); the first is the default.
TRUTHS = ("preisach", "ja")
#: Compensators of the cross-class table: the PI alone and the two feedforwards.
CROSS_FEEDFORWARDS = ("none", "ja", "nn")
#: The model class each compensator is built from (None: model-free).
MODEL_CLASS = {"none": None, "ja": "ja", "nn": None}
#: Overrides of each truth: its core, and the compensators identified on it.
TRUTH_OVERRIDES = {
    "preisach": ("hyst_plant.hysteresis.model=preisach",),
    "ja": ("hyst_plant.hysteresis.model=ja",
           "hyst_controller.ja_model_file=package://hyst_bringup/models/"
           "latm_ja_inverse_ja_truth.npz",
           "hyst_controller.nn_model_file=package://hyst_bringup/models/"
           "latm_nn_inverse_ja_truth.npz"),
}
STEP_HOLD_S = 5.0
#: Sine periods per amplitude per Hz of frequency (at least one): 8 s runs.
SINE_PERIODS_PER_HZ = 2.0
QUICK = {"dispersions": (0.0, 25.0, 50.0), "frequencies": (2.5, 10.0), "kp_factors": (1.0,),
         "held_out": (37.5,), "step_hold_s": 0.2, "sine_periods_per_hz": 0.4}
#: Zero reference before the first step (so that the first step is one too), s.
STEP_START_S = 0.01


@dataclass(frozen=True)
class Case:
    """One run of the matrix.

    Attributes
    ----------
    test : str
        ``sine`` or ``steps``.
    feedforward : str
        ``ja`` or ``nn``.
    dispersion_ma : float
        Backlash width, mA.
    frequency_hz : float
        Sine frequency (0 for steps), Hz.
    kp_factor : float
        Factor on Kp.
    held_out : bool
        Dispersion never seen in fitting or training.
    truth : str
        The plant's core hysteresis, one of :data:`TRUTHS`.
    cross : bool
        A case of the cross-class table only (not of the main matrix).
    """

    test: str
    feedforward: str
    dispersion_ma: float
    frequency_hz: float = 0.0
    kp_factor: float = 1.0
    held_out: bool = False
    truth: str = TRUTHS[0]
    cross: bool = False


@dataclass(frozen=True)
class Timing:
    """Lengths of the runs of a matrix.

    Attributes
    ----------
    step_hold_s : float
        Hold time of each of the twenty steps, s.
    sine_periods_per_hz : float
        Sine periods per amplitude per Hz (rounded, at least one).
    """

    step_hold_s: float = STEP_HOLD_S
    sine_periods_per_hz: float = SINE_PERIODS_PER_HZ


def case_overrides(case: Case, timing: Timing,
                   extra: list[str] = ()) -> tuple[str, list[str]]:
    """Scenario name and ``--set`` overrides of a case."""
    sets = [f"hyst_plant.backlash.width_a={case.dispersion_ma * 1e-3!r}",
            f"hyst_controller.feedforward={case.feedforward}",
            f"hyst_controller.pi.kp_factor={case.kp_factor!r}", *TRUTH_OVERRIDES[case.truth]]
    if case.test == "sine":
        periods = max(1, round(timing.sine_periods_per_hz * case.frequency_hz))
        sets += [f"hyst_controller.reference.frequency_hz={case.frequency_hz!r}",
                 f"hyst_controller.reference.periods_per_amplitude={periods}",
                 f"hyst_plant.duration_s={4 * periods / case.frequency_hz!r}"]
        return "latm_sine", sets + list(extra)
    sets += [f"hyst_controller.reference.hold_s={timing.step_hold_s!r}",
             f"hyst_controller.reference.start_s={STEP_START_S!r}",
             f"hyst_plant.duration_s={STEP_START_S + 20 * timing.step_hold_s!r}"]
    return "latm_steps", sets + list(extra)


def run_case(case: Case, timing: Timing = Timing(), extra: list[str] = (), *,
             truth: bool = True):
    """The batch-path record of one case (``truth=False``: without the plant's truth)."""
    scenario, sets = case_overrides(case, timing, extra)
    sim, controller, n = scenario_cores(load_scenario(scenario, sets))
    return run_batch(sim, controller, n, truth=truth)


def case_metrics(case: Case, timing: Timing = Timing(), extra: list[str] = ()) -> dict:
    """Run one case and return its metrics (plus the case and the sample count)."""
    rec = run_case(case, timing, extra, truth=False)
    names = rec.internal_channels
    ref = rec.internals[:, names.index("ref_angle")]
    sat = rec.internals[:, names.index("saturated")]
    volts = rec.internals[:, names.index("voltage")]
    angle = rec.sensors[:, rec.sensor_channels.index("encoder_angle")]
    if case.test == "sine":
        m = sine_metrics(ref, angle, sat, volts)
    else:
        m = step_metrics(rec.t_ns * 1e-9, ref, angle, sat, volts)
    return {**asdict(case), **m, "samples": int(len(rec.t_ns)), "fault": rec.fault}


def matrix(quick: bool) -> tuple[list[Case], Timing]:
    """The cases of the full (or quick) matrix and their timing."""
    q = QUICK if quick else {"dispersions": DISPERSIONS_MA, "frequencies": FREQUENCIES_HZ,
                             "kp_factors": KP_FACTORS, "held_out": HELD_OUT_MA,
                             "step_hold_s": STEP_HOLD_S,
                             "sine_periods_per_hz": SINE_PERIODS_PER_HZ}
    cases = []
    for held, dispersions in ((False, q["dispersions"]), (True, q["held_out"])):
        for d in dispersions:
            for ff in FEEDFORWARDS:
                cases += [Case("sine", ff, d, f, 1.0, held) for f in q["frequencies"]]
                cases += [Case("steps", ff, d, 0.0, k, held) for k in q["kp_factors"]]
    for truth in TRUTHS:
        for ff in CROSS_FEEDFORWARDS:
            if truth == TRUTHS[0] and ff in FEEDFORWARDS:
                continue  # in the main matrix
            cases += [Case("sine", ff, d, f, 1.0, False, truth, True)
                      for d in q["dispersions"] for f in q["frequencies"]]
    return cases, Timing(q["step_hold_s"], q["sine_periods_per_hz"])


def _worker(job: tuple[Case, Timing, list[str]]) -> dict:
    return case_metrics(*job)


def run_matrix(cases: list[Case], timing: Timing, jobs: int, extra: list[str] = (),
               verbose: bool = True) -> list[dict]:
    """Every case's metrics (in the order of ``cases``), ``jobs`` processes at once."""
    # longest runs first so that the pool ends together
    order = sorted(range(len(cases)), key=lambda j: cases[j].test != "steps")
    results: list[dict | None] = [None] * len(cases)
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(jobs) as pool:  # forked before the bar's redraw thread starts
        bar = ProgressBar("hyst_sweep", len(cases), enabled=verbose, unit="case")
        work = [(cases[j], timing, list(extra)) for j in order]
        for done, (j, r) in enumerate(zip(order, pool.imap(_worker, work)), start=1):
            results[j] = r
            bar.update(done, f"{r['test']} {r['feedforward']} {r['dispersion_ma']:g} mA "
                             f"{r['truth']}")
    bar.close()
    return results


__all__ = ["FREQUENCIES_HZ", "DISPERSIONS_MA", "HELD_OUT_MA", "KP_FACTORS", "TRUTHS",
           "CROSS_FEEDFORWARDS", "MODEL_CLASS", "TRUTH_OVERRIDES", "Case", "Timing",
           "case_overrides", "run_case", "case_metrics", "matrix", "run_matrix"]
