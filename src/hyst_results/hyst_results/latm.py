"""The ja_nn test matrix on the LATM bench, which ``hyst_sweep`` runs.

Runs every case through the batch path (:func:`hyst_experiments.batch.run_batch`
on :func:`~hyst_experiments.batch.scenario_cores` of the scenarios
``latm_sine`` / ``latm_steps``: the plant and controller cores the node
graph runs, bit for bit) as a study on the Dask engine
(:mod:`hyst_experiments.study`: the shipped study files ``latm_matrix`` and
``latm_matrix_quick`` in ``hyst_bringup/config/studies`` hold the matrix), and
analyses them with :mod:`hyst_experiments.analysis.latm_control` (the
study's metric set ``latm_tracking``).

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

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Sequence

from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.scenarios import load_scenario, parse_override
from hyst_experiments.study import spec
from hyst_experiments.study.metrics import CaseSignals, latm_tracking
from hyst_experiments.study.run import StudyOutcome, run_study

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
#: The shipped study files of the full and the quick matrix.
STUDY, QUICK_STUDY = "latm_matrix", "latm_matrix_quick"
#: Metrics of the other test, left out of a case's results.
_SINE_ONLY = ("tracking_error_rad", "max_error_rad")
_STEPS_ONLY = ("steps", "rise_time_s", "overshoot_pct", "steps_not_risen")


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


def results_entry(case: Case, metrics: dict[str, Any]) -> dict:
    """A case's entry of ``results.json``: the case, its test's metrics, samples and fault."""
    drop = _STEPS_ONLY if case.test == "sine" else _SINE_ONLY
    m = {k: v for k, v in metrics.items() if k not in drop and k != "dispersion_ma"}
    if case.test == "steps":
        m = {k: (None if isinstance(v, float) and v != v else v) for k, v in m.items()}
    return {**asdict(case), **m, "fault": metrics.get("fault") or None}


def case_metrics(case: Case, timing: Timing = Timing(), extra: list[str] = ()) -> dict:
    """Run one case and return its metrics (plus the case and the sample count).

    The figures are the study's (:func:`hyst_experiments.study.metrics.latm_tracking`).
    """
    scenario, sets = case_overrides(case, timing, extra)
    loaded = load_scenario(scenario, sets)
    sim, controller, n = scenario_cores(loaded)
    rec = run_batch(sim, controller, n, truth=False)
    return results_entry(case, latm_tracking(CaseSignals.from_record(rec), loaded))


def study_case(case: spec.Case) -> Case:
    """The matrix case of a case of the matrix's study."""
    v = case.values
    sine = case.scenario == "latm_sine"
    return Case("sine" if sine else "steps", v["hyst_controller.feedforward"],
                round(v["hyst_plant.backlash.width_a"] * 1e3, 9),
                v["hyst_controller.reference.frequency_hz"] if sine else 0.0,
                v["hyst_controller.pi.kp_factor"], bool(case.labels.get("held_out", False)),
                case.labels.get("truth", TRUTHS[0]), bool(case.labels.get("cross", False)))


def matrix_study(quick: bool, step_hold_s: float | None = None,
                 extra: Sequence[str] = ()) -> spec.Study:
    """The matrix's study (the shipped file), with another step hold and overrides.

    Parameters
    ----------
    quick : bool
        The quick matrix.
    step_hold_s : float, optional
        Hold time of each step (and the steps runs' duration to match).
    extra : sequence of str
        ``section.name=value`` overrides of every case.
    """
    doc, path = spec.read_study_document(QUICK_STUDY if quick else STUDY)
    for part in doc["parts"]:
        sets = part.setdefault("set", {})
        if step_hold_s is not None and part["scenario"] == "latm_steps":
            sets["hyst_controller.reference.hold_s"] = float(step_hold_s)
            sets["hyst_plant.duration_s"] = STEP_START_S + 20 * float(step_hold_s)
        for text in extra:
            section, name, value = parse_override(text)
            sets[f"{section}.{name}"] = value
    return spec.parse_study(doc, path)


def matrix(quick: bool) -> tuple[list[Case], Timing]:
    """The cases of the full (or quick) matrix (its study file) and their timing."""
    q = QUICK if quick else {"step_hold_s": STEP_HOLD_S,
                             "sine_periods_per_hz": SINE_PERIODS_PER_HZ}
    return ([study_case(c) for c in matrix_study(quick).cases],
            Timing(q["step_hold_s"], q["sine_periods_per_hz"]))


def run_matrix(study: spec.Study, out: Path, client: Any,
               verbose: bool = True) -> tuple[list[dict], StudyOutcome]:
    """Run the matrix's study on ``client`` (a Dask client) into ``out``; every case's entry.

    Raises
    ------
    RuntimeError
        When a case failed (each is reported with its traceback; the table
        keeps the others, a re-run runs only the failed ones).
    """
    outcome = run_study(study, out, client, progress=verbose)
    if outcome.failures:
        raise RuntimeError(f"{len(outcome.failures)} of {len(study.cases)} cases failed "
                           f"(see {out / 'failures.jsonl'}); run again to retry them")
    by_id = {r["case_id"]: r for r in outcome.rows}
    def metrics(c: spec.Case) -> dict:
        return {k: v for k, v in by_id[c.case_id].items()
                if k not in spec.CASE_COLUMNS and k not in c.values and k not in c.labels}
    return [results_entry(study_case(c), metrics(c)) for c in study.cases], outcome


__all__ = ["FREQUENCIES_HZ", "DISPERSIONS_MA", "HELD_OUT_MA", "KP_FACTORS", "TRUTHS",
           "CROSS_FEEDFORWARDS", "MODEL_CLASS", "TRUTH_OVERRIDES", "Case", "Timing",
           "case_overrides", "run_case", "case_metrics", "matrix", "matrix_study",
           "results_entry", "run_matrix", "study_case"]
