"""Results of the hysteretic-operator and variable-phaser methods (``hyst_results_pseudo_phaser``).

Regenerates ``docs/results/pseudo_control_phaser.md`` through the batch path
(the same numbers as the node graph, bit for bit):

1. **Hysteresis models** (hysteretic-operator paper, example 1):
   :func:`hyst_identification.operator_nn.identify` on the piezo
   stage: validation errors of the 2-12-1 network on ``(v, h[v])`` and of the
   210-operator KP model, beside the paper's 0.0267 and 0.0363.
2. **Pseudo-control** (example 2) on ``pseudo_control_example`` (20 s of
   ``y_d = 0.1 pi (sin 2t - cos t)``): the paper's PID gains (scaled by
   ``1 / b_hat``), a PID tuned on this plant by a 27-point grid, the
   pseudo-control without estimator, with the online estimator (the
   paper's law from a seeded start) and with the offline-trained estimator
   (``models/residual_nn_example.npz``, ``hyst_identify_residual``) plus
   online adaptation.
3. **Phasers** on ``phaser_piezo`` (8 s stepped-amplitude sine after 1 s of
   settling): no phaser, constant, variable on the instantaneous ``|u|``
   (the paper's implementation), variable on the feedforward's half swing
   at reversals; each as pure feedforward (PID off, feedforward on) and inside
   the scenario's loop.
4. **Phasers on the example plant** (``phaser_backlash_example``, 20 s of
   ``y_d``), the same variants.

Errors: RMSE, MAE and max of ``reference - displacement``; for the example
plant over the second half of the run (after the adaptation's first 10 s)
and over the whole run.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path
from typing import Any

from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.study.engine import add_scheduler_argument, dask_client, map_tasks
from hyst_experiments.analysis.metrics import error_metrics
from hyst_experiments.scenarios import load_scenario
from hyst_common.console import console_main
from hyst_identification.operator_nn import identify

TUNING_GRID = {"kp": (1.0, 3.0, 10.0), "ki": (10.0, 30.0, 100.0), "kd": (0.1, 0.3, 1.0)}
RESIDUAL_MODEL = "package://hyst_bringup/models/residual_nn_example.npz"


def run_errors(scenario: str, overrides: list[str], *skips: int) -> list[dict[str, float]]:
    """RMSE, MAE, max of the tracking error of one batch run, from each sample of ``skips``."""
    sim, ctl, n = scenario_cores(load_scenario(scenario, overrides))
    rec = run_batch(sim, ctl, n)
    e = rec.internals[:, rec.internal_channels.index("tracking_error")]
    out = []
    for skip in skips or (0,):
        m = error_metrics(e[skip:])
        out.append({"rmse": m["rmse"], "mae": m["mae"], "max": m["max_error"],
                    "fault": rec.fault})
    return out


#: The cases of section 2 beside the PID tuned on the plant (label, overrides).
PSEUDO_CONTROL_CASES = (
    ("PID, paper gains 22, 1, 13 / b_hat", ["hyst_controller.law=pid"]),
    ("pseudo-control, no estimator", ["hyst_controller.estimator.enabled=false",
                                      "hyst_controller.robust.enabled=false"]),
    ("pseudo-control, online estimator (paper law)", []),
    ("pseudo-control, offline-trained estimator + online adaptation",
     [f"hyst_controller.estimator.model_file={RESIDUAL_MODEL}"]),
)
#: The phasers of sections 3 and 4 (name, overrides).
PHASER_VARIANTS = (
    ("none", ["hyst_controller.phaser.mode=none"]),
    ("constant", ["hyst_controller.phaser.mode=constant"]),
    ("variable, instantaneous \\|u\\|", [
        "hyst_controller.phaser.mode=variable",
        "hyst_controller.phaser.amplitude_source=instantaneous",
        "hyst_controller.phaser.magnitude_of=input"]),
    ("variable, half swing at reversals", [
        "hyst_controller.phaser.mode=variable",
        "hyst_controller.phaser.amplitude_source=reversal",
        "hyst_controller.phaser.magnitude_of=feedforward"]),
)
#: The loops each phaser runs in (name, overrides).
PHASER_LOOPS = (("feedforward only", ["hyst_controller.pid.kp=0.0", "hyst_controller.pid.ki=0.0",
                                      "hyst_controller.feedforward=true"]),
                ("with PID", []))
def _errors(job: tuple) -> list[dict[str, float]]:
    """A task: :func:`run_errors` of ``(scenario, overrides, *skips)``."""
    return run_errors(*job)


def pseudo_control_cases(client: Any) -> tuple[list[dict], dict]:
    """The example-plant cases (section 2) and the PID tuning result, as Dask tasks."""
    sc = "pseudo_control_example"
    n_half = 10000
    best = None
    grid = list(itertools.product(*TUNING_GRID.values()))
    jobs = [(sc, ["hyst_controller.law=pid", f"hyst_controller.pid.kp={kp}",
                  f"hyst_controller.pid.ki={ki}", f"hyst_controller.pid.kd={kd}",
                  "hyst_plant.duration_s=10.0"], 5000) for kp, ki, kd in grid]
    for (kp, ki, kd), errors in zip(grid, map_tasks(client, _errors, jobs, unit="run",
                                                    label="pseudo-control PID grid")):
        e = errors[0]
        if e["fault"] is None and (best is None or e["rmse"] < best[0]):
            best = (e["rmse"], kp, ki, kd)
    tuned = [f"hyst_controller.pid.kp={best[1]}", f"hyst_controller.pid.ki={best[2]}",
             f"hyst_controller.pid.kd={best[3]}"]
    cases = list(PSEUDO_CONTROL_CASES)
    cases.insert(1, (f"PID tuned on this plant (kp {best[1]:g}, ki {best[2]:g}, kd {best[3]:g})",
                     ["hyst_controller.law=pid"] + tuned))
    runs = map_tasks(client, _errors, [(sc, sets, n_half, 0) for _, sets in cases],
                     label="pseudo-control cases", unit="run")  # one run, two windows each
    out = [{"case": label, "overrides": sets, "second_half": second_half, "whole": whole}
           for (label, sets), (second_half, whole) in zip(cases, runs)]
    return out, {"grid": {k: list(v) for k, v in TUNING_GRID.items()}, "best": list(best)}


def phaser_cases(client: Any, scenario: str = "phaser_piezo", skip: int = 500) -> list[dict]:
    """The phaser cases of one scenario (sections 3 and 4), as Dask tasks."""
    pairs = list(itertools.product(PHASER_LOOPS, PHASER_VARIANTS))
    runs = map_tasks(client, _errors, [(scenario, lsets + psets, skip)
                                       for (_, lsets), (_, psets) in pairs],
                     label=f"phasers on {scenario}", unit="run")
    return [{"loop": loop, "phaser": name, "errors": errors[0]}
            for ((loop, _), (name, _)), errors in zip(pairs, runs)]


def _phaser_rows(cases: list[dict], scale: float, fmt: str) -> list[str]:
    """Rows ``| loop | phaser | RMSE | MAE | max |`` of phaser cases, errors times ``scale``."""
    return [f"| {c['loop']} | {c['phaser']} | " + " | ".join(
        f"{c['errors'][k] * scale:{fmt}}" for k in ("rmse", "mae", "max")) + " |" for c in cases]


def report(ident: dict, pc: list[dict], tuning: dict, ph: list[dict],
           ph_backlash: list[dict]) -> str:
    """The markdown page."""
    lines = [
        "# Hysteretic-operator NN, pseudo-control and phasers on the bench", "",
        "Generated by `hyst_results_pseudo_phaser` (batch path; the node graph gives the same "
        "numbers, tested). Papers: hysteretic-operator NN / pseudo-control, and "
        "Cruz-Hernandez and Hayward (variable phaser); NOTES section 4.", "",
        "## 1. Hysteresis models on (v, h[v]) against KP (piezo stage)", "",
        f"`hyst_identify_operator` on `{ident['scenario']}`: {ident['samples_per_run']} samples "
        f"per run at {ident['sample_time_s'] * 1e3:g} ms, 5 Hz exponentially decaying sines "
        "(identification and a validation run with another decay and amplitude), errors "
        f"normalised by the output half range ({ident['output_half_range_m'] * 1e6:.3f} um), "
        "counted from the first reversal.", "",
        "| model | validation max error | validation RMSE | identification max error | "
        "paper max error |", "| --- | --- | --- | --- | --- |"]
    for key, label, paper in (("nn", f"NN 2-{ident['nn_hidden']}-1 on (v, h[v])",
                               ident["paper"]["nn_max_error"]),
                              ("kp", f"KP, {ident['kp_operators']} operators",
                               ident["paper"]["kp_max_error"])):
        v, i = ident[key]["validation"], ident[key]["identification"]
        lines.append(f"| {label} | {v['max_error']:.4f} | {v['rmse']:.4f} | "
                     f"{i['max_error']:.4f} | {paper:.4f} |")
    lines += [
        "", "## 2. Pseudo-control against PID (example plant, y_d = 0.1 pi (sin 2t - cos t))",
        "", "Plant: `pseudo_control_example` (sum of 50 backlash operators, 2 Hz / zeta 0.7 "
        "second-order lag, normalised units shown as m and V). PID tuning grid: "
        + ", ".join(f"{k} {v}" for k, v in tuning["grid"].items())
        + " (10 s runs, RMSE of the last 5 s).", "",
        "| controller | RMSE 10-20 s | MAE 10-20 s | max 10-20 s | RMSE 0-20 s | max 0-20 s |",
        "| --- | --- | --- | --- | --- | --- |"]
    for c in pc:
        h, w = c["second_half"], c["whole"]
        lines.append(f"| {c['case']} | {h['rmse']:.4f} | {h['mae']:.4f} | {h['max']:.4f} | "
                     f"{w['rmse']:.4f} | {w['max']:.4f} |")
    lines += [
        "", "The paper shows (figures only, no numbers) a smaller tracking error for the "
        "pseudo-control than for its PID.", "",
        "## 3. Constant and variable phaser (piezo stage, stepped-amplitude sine 2-14 um)", "",
        "Scenario `phaser_piezo`; phasers from `hyst_design_phaser` "
        "(docs/results/phaser_design.md). Errors from 1 s on.", "",
        "| loop | phaser | RMSE [nm] | MAE [nm] | max [nm] |", "| --- | --- | --- | --- | --- |"]
    lines += _phaser_rows(ph, 1e9, ".1f")
    lines += [
        "", "## 4. Phasers on the example plant (y_d = 0.1 pi (sin 2t - cos t))", "",
        "Scenario `phaser_backlash_example`; phasers from `hyst_design_phaser` "
        "(docs/results/phaser_design_backlash.md). Errors over the second half (10-20 s).", "",
        "| loop | phaser | RMSE | MAE | max |", "| --- | --- | --- | --- | --- |"]
    lines += _phaser_rows(ph_backlash, 1.0, ".4f")
    lines += ["", "The paper reports loops (figures) narrowed more by the variable than by the "
              "constant phaser, no tracking numbers."]
    return "\n".join(lines) + "\n"


@console_main
def main(argv: list[str] | None = None) -> int:
    """``hyst_results_pseudo_phaser``."""
    ap = argparse.ArgumentParser(prog="hyst_results_pseudo_phaser",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--report", type=Path, default=Path("docs/results/pseudo_control_phaser.md"))
    ap.add_argument("--json", type=Path, default=None, help="also write the raw results")
    add_scheduler_argument(ap)
    a = ap.parse_args(argv)
    print("hyst_results_pseudo_phaser: identifying the operator models", file=sys.stderr)
    ident = identify("piezo_stage_characterise")["report"]
    with dask_client(a.scheduler, a.workers) as client:
        pc, tuning = pseudo_control_cases(client)
        ph = phaser_cases(client)
        ph_backlash = phaser_cases(client, "phaser_backlash_example", 10000)
    text = report(ident, pc, tuning, ph, ph_backlash)
    a.report.parent.mkdir(parents=True, exist_ok=True)
    a.report.write_text(text)
    if a.json is not None:
        a.json.write_text(json.dumps({"identification": ident, "pseudo_control": pc,
                                      "tuning": tuning, "phaser": ph,
                                      "phaser_backlash": ph_backlash}, indent=2))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
