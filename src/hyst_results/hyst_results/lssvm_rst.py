"""``hyst_results_lssvm``: RST-LSSVM against PID-LSSVM on the piezo stage.

Writes ``docs/results/lssvm_rst.md``.

Every run goes through the batch path (:func:`hyst_experiments.batch.run_batch`:
the plant and controller cores of the node graph, bit for bit) with the
scenario ``piezo_rst_lssvm`` (plant preset, model files) and overrides:

1. **Tuning**, on a tuning reference that is none of the test references
   (``reversals``, 0.5 Hz, 12 um around 17.5 um, 6 s): the incremental PID
   over a grid of ``kp`` x ``ki`` and the RST over a grid of dominant-pole
   natural frequency x damping (designs that fail the robustness bounds of
   :class:`~hyst_controller_node.core.rst.RstBounds` are not run); both with
   the LS-SVM feedforward; the pair with the smallest RMSE wins.
2. **Test**: both tuned loops with the feedforward, the feedforward alone,
   and both loops without it, on five references (the scenario's stepped
   sine, sines at 1 and 5 Hz, a reversal-rich profile at 1 Hz, steps):
   RMSE, MAE and max of ``r - y_true`` from 0.5 s on (steps: leaving out
   0.1 s after each level change).
3. **Held-out plant**: the five variants on the same stage with Bouc-Wen
   hysteresis (model mismatch: the inverse and the design plant were
   identified on the stage's default Preisach-plus-creep truth).
4. The margins of the tuned RST. The per-step cost of the controller is a
   benchmark (``hyst_benchmark_lssvm``, :mod:`hyst_benchmarks.lssvm`), not part
   of this document: benchmarks sit above result documents.

``--write-scenarios`` puts the tuned gains into ``piezo_rst_lssvm.yaml`` and
``piezo_pid_lssvm.yaml`` (source tree; run ``make setup`` after).
"""

from __future__ import annotations

import argparse
import datetime
import itertools
import math
import re
import sys
import time
from typing import Any
from pathlib import Path

import numpy as np

from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.study.engine import add_scheduler_argument, dask_client, map_tasks
from hyst_experiments.analysis.metrics import error_metrics
from hyst_experiments.scenarios import config_dir, load_scenario
from hyst_controller_node.core.lssvm import load_lssvm_model
from hyst_controller_node.core.rst import (RstBounds, RstDesignParams, check_design,
                                           design_rst, load_linear_plant, sensitivity_report)
from hyst_common.console import console_main
from hyst_controller_node.core.model_files import resolve_model_path

SCENARIO = "piezo_rst_lssvm"
C = "hyst_controller"
SETTLE_S = 0.5
KP_GRID = (0.0, 1e5, 3e5, 1e6, 3e6)
KI_GRID = (5e7, 1.5e8, 4.5e8, 1e9)
RST_F_GRID = (10.0, 20.0, 30.0, 50.0, 70.0, 100.0, 150.0)
RST_ZETA_GRID = (0.7, 0.9)
TUNING_REF = {"reference.kind": "reversals", "reference.frequency_hz": 0.5,
              "reference.amplitude": 12e-6, "reference.offset": 17.5e-6,
              "hyst_plant.duration_s": 6.0}
TEST_REFS: dict[str, dict] = {
    "stepped sine 1 Hz, 5/10/15 um (scenario)": {},
    "sine 1 Hz, 10 um": {"reference.kind": "sine", "reference.frequency_hz": 1.0,
                         "reference.amplitude": 10e-6},
    "sine 5 Hz, 10 um": {"reference.kind": "sine", "reference.frequency_hz": 5.0,
                         "reference.amplitude": 10e-6, "hyst_plant.duration_s": 3.0},
    "reversals 1 Hz, 12 um": {"reference.kind": "reversals", "reference.frequency_hz": 1.0,
                              "reference.amplitude": 12e-6},
    "steps, 0.5 s each": {"reference.kind": "steps", "reference.hold_s": 0.5,
                          "hyst_plant.duration_s": 3.0},
}
#: Held-out plant: the same stage with Bouc-Wen hysteresis (the inverse was identified on the
#: default Preisach-plus-creep one; the creep stays), on two of the test references.
MISMATCH = {"hyst_plant.hysteresis.model": "bouc_wen"}
MISMATCH_REFS = ("stepped sine 1 Hz, 5/10/15 um (scenario)", "reversals 1 Hz, 12 um")
#: The paper's figures (Baziyad et al. 2022, tables of the tracking experiments), um.
PAPER = {"RST-LSSVM": 0.0186, "PID-LSSVM": 0.0238,
         "RST-LSSVM, data D-G": 0.0198, "PID-LSSVM, data D-G": 0.0232,
         "RST-LSSVM, data H-K": 0.0173, "PID-LSSVM, data H-K": 0.0244}


def _yaml_value(v) -> str:
    """``v`` as a YAML scalar that reads back as the same type (``1e-05`` is a string in YAML)."""
    if isinstance(v, float):
        text = repr(v)
        return text.replace("e", ".0e") if "e" in text and "." not in text else text
    return str(v)


def _sets(ref: dict, ctl: dict) -> list[str]:
    out = []
    for k, v in {**ref, **ctl}.items():
        key = k if k.startswith("hyst_") else f"{C}.{k}"
        out.append(f"{key}={_yaml_value(v)}")
    return out


def run_case(ref: dict, ctl: dict) -> dict:
    """One batch run: RMSE, MAE, max error (m) and whether it faulted or saturated."""
    sim, controller, n = scenario_cores(load_scenario(SCENARIO, _sets(ref, ctl)))
    rec = run_batch(sim, controller, n)
    t = rec.t_ns * 1e-9
    r = rec.internals[:, rec.internal_channels.index("ref_displacement")]
    y = rec.truth[:, rec.truth_channels.index("true_displacement")]
    keep = t >= SETTLE_S
    if ref.get("reference.kind") == "steps":
        hold = ref.get("reference.hold_s", 0.5)
        keep &= (t % hold) >= 0.1
    m = error_metrics((r - y)[keep])
    sat = int(rec.internals[:, rec.internal_channels.index("saturated")].sum())
    return {"rmse": m["rmse"], "mae": m["mae"], "max": m["max_error"], "fault": rec.fault,
            "saturated": sat}


def _run_case_task(job: tuple[dict, dict]) -> dict:
    """A task: :func:`run_case` of ``(reference, controller values)``."""
    return run_case(*job)


def run_cases(client: Any, jobs: list[tuple[dict, dict]], label: str,
              progress: bool = True) -> list[dict]:
    """:func:`run_case` of every ``(reference, controller values)``, a Dask task each."""
    return map_tasks(client, _run_case_task, jobs, label=label, unit="run", progress=progress)


def tune(client: Any, progress: bool) -> tuple[dict, dict, list, list]:
    """Grid searches of both laws on the tuning reference (see the module docstring)."""
    plant = load_linear_plant(scenario_cores(load_scenario(SCENARIO))[1].params.plant_model_file)
    grid = list(itertools.product(KP_GRID, KI_GRID))
    rst_grid = list(itertools.product(RST_F_GRID, RST_ZETA_GRID))
    pid_runs = run_cases(client, [(TUNING_REF, {"law": "pid", "pid.kp": kp, "pid.ki": ki})
                                  for kp, ki in grid], "tuning PID", progress)
    pid_rows = [(kp, ki, m) for (kp, ki), m in zip(grid, pid_runs)]
    designs = []
    for f, z in rst_grid:
        c = design_rst(plant, RstDesignParams(natural_frequency_hz=f, damping=z))
        designs.append((f, z, sensitivity_report(c), check_design(c, RstBounds())))
    good = [(f, z) for f, z, _, bad in designs if not bad]
    rst_runs = iter(run_cases(client, [(TUNING_REF, {"law": "rst", "rst.natural_frequency_hz": f,
                                                     "rst.damping": z}) for f, z in good],
                              "tuning RST", progress))
    rst_rows = [(f, z, rep, bad, None if bad else next(rst_runs))
                for f, z, rep, bad in designs]

    def score(m):
        return math.inf if m is None or m["fault"] else m["rmse"]

    kp, ki, _ = min(pid_rows, key=lambda row: score(row[2]))
    f, z, *_ = min(rst_rows, key=lambda row: score(row[4]))
    return ({"pid.kp": kp, "pid.ki": ki}, {"rst.natural_frequency_hz": f, "rst.damping": z},
            pid_rows, rst_rows)


def _um(x: float) -> str:
    return f"{x * 1e6:.4f}"


def resolve_config_dir() -> Path:
    """The installed ``config`` folder of hyst_bringup (where the scenario files are)."""
    return config_dir()


def write_scenarios(pid: dict, rst: dict, config: Path) -> None:
    """Put the tuned gains into the two scenario files (the ``pid:`` / ``rst:`` blocks)."""
    for name in ("piezo_rst_lssvm.yaml", "piezo_pid_lssvm.yaml"):
        path = config / name
        text = path.read_text()
        text = re.sub(r"\n    pid:[^\n]*\n(      .*\n)+", "\n", text)
        text = re.sub(r"\n    rst:[^\n]*\n(      .*\n)+", "\n", text)
        block = ("    pid:  # tuned by hyst_results_lssvm --write-scenarios\n"
                 f"      kp: {_yaml_value(pid['pid.kp'])}\n      ki: {_yaml_value(pid['pid.ki'])}\n"
                 "      kd: 0.0\n"
                 "    rst:  # tuned by hyst_results_lssvm --write-scenarios\n"
                 f"      natural_frequency_hz: {_yaml_value(rst['rst.natural_frequency_hz'])}\n"
                 f"      damping: {_yaml_value(rst['rst.damping'])}\n")
        text = text.replace("    reference:\n", block + "    reference:\n", 1)
        path.write_text(text)


def _variants(pid: dict, rst: dict) -> dict[str, dict]:
    return {
        "RST-LSSVM": {"law": "rst", **rst},
        "PID-LSSVM": {"law": "pid", **pid},
        "LSSVM feedforward only": {"law": "none"},
        "RST, no compensation": {"law": "rst", "compensation": "none", **rst},
        "incremental PID, no compensation": {"law": "pid", "compensation": "none", **pid},
    }


def _variant_runs(client: Any, pid: dict, rst: dict, progress: bool) -> tuple[dict, dict]:
    """Every variant on the test references and on the mismatched plant, as Dask tasks."""
    variants = _variants(pid, rst)
    keys = [(v, r) for v in variants for r in TEST_REFS]
    runs = run_cases(client, [(TEST_REFS[r], variants[v]) for v, r in keys], "variants",
                     progress)
    results: dict[str, dict] = {v: {} for v in variants}
    for (v, r), m in zip(keys, runs):
        results[v][r] = m
    keys_m = [(v, r) for v in variants for r in MISMATCH_REFS]
    runs_m = run_cases(client, [({**TEST_REFS[r], **MISMATCH}, variants[v]) for v, r in keys_m],
                       "mismatched plant", progress)
    mismatch: dict[str, dict] = {v: {} for v in variants}
    for (v, r), m in zip(keys_m, runs_m):
        mismatch[v][r] = m
    return results, mismatch


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_results_lssvm``."""
    ap = argparse.ArgumentParser(prog="hyst_results_lssvm", description=__doc__.split("\n")[0])
    ap.add_argument("--report", type=Path, default=Path("docs/results"),
                    help="folder of lssvm_rst.md (default %(default)s)")
    ap.add_argument("--write-scenarios", type=Path, default=None, metavar="CONFIG_DIR",
                    help="write the tuned gains into the scenario files of this folder")
    ap.add_argument("--no-progress", action="store_true")
    add_scheduler_argument(ap)
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    with dask_client(args.scheduler, args.workers) as client:
        pid, rst, pid_rows, rst_rows = tune(client, not args.no_progress)
        results, mismatch = _variant_runs(client, pid, rst, not args.no_progress)
    variants = _variants(pid, rst)
    wall = time.monotonic() - t0
    base = scenario_cores(load_scenario(SCENARIO, _sets({}, variants["RST-LSSVM"])))[1]
    model = load_lssvm_model(base.params.model_file)
    c = base.rst
    rep = sensitivity_report(c)

    L = []
    L.append("# RST-LSSVM and PID-LSSVM on the piezo stage (LS-SVM paper)\n")
    L.append("Generated by `hyst_results_lssvm` (`src/hyst_results/hyst_results/"
             "lssvm_rst.py`); do not edit by hand. "
             f"Run: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, "
             f"{wall:.0f} s wall time (batch path, bit-identical to the node graph).\n")
    L.append("Plant: `hysteretic_stage`, piezo preset (scenario `piezo_rst_lssvm`: 0-35 um over "
             "-20 .. 120 V, Preisach hysteresis plus creep, 2100 Hz resonance with damping "
             "0.05, 3 kHz sensor, 0.1 nm resolution, 0.03 nm noise, 2 ms sampling, one-sample "
             "computation delay). Controller: `lssvm_loop` (LS-SVM inverse feedforward with "
             "55 stop operators, memory on the measured displacement; RST by pole placement "
             "or incremental PID). Error: reference minus the true displacement, from "
             f"{SETTLE_S} s on.\n")
    L.append("## Models (from `hyst_identify_lssvm`)\n")
    meta = dict(np.load(_resolve(base.params.model_file)))
    L.append(f"- LS-SVM inverse: {model.support.shape[0]} support vectors, "
             f"{model.thresholds.size} stop operators, gamma = {model.gamma:.4g}, "
             f"sigma2 = {model.sigma2:.4g} (normalised features), bias = {model.bias:.4g}; "
             f"PSO {int(meta['pso_particles'])} particles x {int(meta['pso_iterations'])} "
             f"iterations, seed {int(meta['pso_seed'])}. RMS voltage error: train "
             f"{float(meta['rms_train_v']):.4f} V, validation "
             f"{float(meta['rms_validation_v']):.4f} V, test {float(meta['rms_test_v']):.4f} V. "
             "(Paper: kernel parameter 3.13544, bias 1.831, in its own normalisation.)")
    pl = c.plant
    L.append(f"- Design plant (ARX, small-signal segment): A = "
             f"{np.array2string(pl.a, precision=4)}, B = "
             f"{np.array2string(pl.b, precision=4)} m/V, extra delay d = {pl.delay}.\n")
    L.append("## Tuning (reference: reversals 0.5 Hz, 12 um; RMSE in um)\n")
    L.append("Incremental PID with the feedforward (kd = 0):\n")
    L.append("| kp (V/m) \\ ki (V/(m s)) | " + " | ".join(f"{ki:.3g}" for ki in KI_GRID) + " |")
    L.append("| --- |" + " --- |" * len(KI_GRID))
    for kp in KP_GRID:
        cells = []
        for kpr, kir, m in pid_rows:
            if kpr == kp:
                cells.append("fault" if m["fault"] else _um(m["rmse"]))
        L.append(f"| {kp:.3g} | " + " | ".join(cells) + " |")
    L.append("\nRST with the feedforward (auxiliary poles 2 x 0.5, T = R):\n")
    L.append("| f0 (Hz) | damping | modulus margin | delay margin (ms) | max abs S_yb | "
             "accepted | RMSE |")
    L.append("| --- | --- | --- | --- | --- | --- | --- |")
    for f, z, r_, bad, m in rst_rows:
        L.append(f"| {f:g} | {z:g} | {r_.modulus_margin:.3f} | {r_.delay_margin_s * 1e3:.2f} | "
                 f"{r_.max_s_yb:.3f} | {'yes' if not bad else 'no: ' + '; '.join(bad)} | "
                 f"{'-' if m is None else _um(m['rmse'])} |")
    L.append(f"\nChosen: PID kp = {pid['pid.kp']:.3g} V/m, ki = {pid['pid.ki']:.3g} V/(m s); "
             f"RST f0 = {rst['rst.natural_frequency_hz']:g} Hz, damping "
             f"{rst['rst.damping']:g}.\n")
    L.append("## Tuned RST\n")
    L.append(f"R = {np.array2string(c.r, precision=5)}, S = {np.array2string(c.s, precision=5)}, "
             f"T = R. Modulus margin {rep.modulus_margin:.3f} (bound >= 0.5), delay margin "
             f"{rep.delay_margin_s * 1e3:.2f} ms (bound >= one sample, 2 ms), phase margin "
             f"{rep.phase_margin_deg:.1f} deg, gain margin {rep.gain_margin:.2f}, max abs S_yb "
             f"{rep.max_s_yb:.3f} (bound <= 1.5), max abs S_up {rep.s_up.max():.4g} V/m.\n")
    L.append("## Test references (um)\n")
    L.append("| compensator | " + " | ".join(TEST_REFS) + " | mean RMSE |")
    L.append("| --- |" + " --- |" * (len(TEST_REFS) + 1))
    for v, per in results.items():
        cells = []
        for m in per.values():
            cells.append("fault" if m["fault"] else
                         f"{_um(m['rmse'])} / {_um(m['mae'])} / {_um(m['max'])}")
        mean = np.mean([m["rmse"] for m in per.values()])
        L.append(f"| {v} | " + " | ".join(cells) + f" | {_um(mean)} |")
    L.append("\nCells: RMSE / MAE / max abs error.\n")
    L.append("## Held-out plant: Bouc-Wen hysteresis (um)\n")
    L.append("The same stage with `hysteresis.model: bouc_wen`; the inverse and the design "
             "plant stay those identified on the Preisach-plus-creep stage (model mismatch; "
             "the creep stays).\n")
    L.append("| compensator | " + " | ".join(MISMATCH_REFS) + " |")
    L.append("| --- |" + " --- |" * len(MISMATCH_REFS))
    for v, per in mismatch.items():
        L.append(f"| {v} | " + " | ".join(
            "fault" if m["fault"] else f"{_um(m['rmse'])} / {_um(m['mae'])} / {_um(m['max'])}"
            for m in per.values()) + " |")
    L.append("")
    rst_mean = np.mean([m["rmse"] for m in results["RST-LSSVM"].values()])
    pid_mean = np.mean([m["rmse"] for m in results["PID-LSSVM"].values()])
    L.append("## Against the paper\n")
    L.append("| | paper RMSE (um) | bench mean RMSE (um) |")
    L.append("| --- | --- | --- |")
    L.append(f"| RST-LSSVM | {PAPER['RST-LSSVM']} (tables: {PAPER['RST-LSSVM, data D-G']}, "
             f"{PAPER['RST-LSSVM, data H-K']}) | {_um(rst_mean)} |")
    L.append(f"| PID-LSSVM | {PAPER['PID-LSSVM']} (tables: {PAPER['PID-LSSVM, data D-G']}, "
             f"{PAPER['PID-LSSVM, data H-K']}) | {_um(pid_mean)} |")
    L.append(f"| ratio RST / PID | {PAPER['RST-LSSVM'] / PAPER['PID-LSSVM']:.3f} | "
             f"{rst_mean / pid_mean:.3f} |\n")
    mm_rst = np.mean([m["rmse"] for m in mismatch["RST-LSSVM"].values()])
    mm_pid = np.mean([m["rmse"] for m in mismatch["PID-LSSVM"].values()])
    L.append(f"On the nominal stage the two tuned loops are within "
             f"{abs(rst_mean / pid_mean - 1) * 100:.0f} % of each other (RST / PID = "
             f"{rst_mean / pid_mean:.3f}): with the feedforward the residual error is set by "
             "the inverse's error and the two-sample loop delay, which neither law removes. "
             f"On the held-out Bouc-Wen stage (model mismatch) the RST-LSSVM's mean RMSE is "
             f"{mm_rst / mm_pid:.3f} times the PID-LSSVM's ({_um(mm_rst)} against "
             f"{_um(mm_pid)} um): the robustness the paper claims for the RST "
             f"{'shows' if mm_rst < mm_pid else 'does not show'} there.")
    ff5 = results["LSSVM feedforward only"]["sine 5 Hz, 10 um"]["rmse"]
    fb5 = min(results[v]["sine 5 Hz, 10 um"]["rmse"] for v in ("RST-LSSVM", "PID-LSSVM"))
    if ff5 < fb5:
        L.append(f"The feedforward alone beats both loops on the 5 Hz sine ({_um(ff5)} against "
                 f"{_um(fb5)} um): there the feedback, acting two samples late, adds error.")
    L.append("")
    L.append("The paper's references (its data D-K) are not given in the text we have; ours "
             "are the five above. The emulated stage is a model (docs/models/piezo.md), so "
             "the absolute figures compare a bench with a real stage only loosely.\n")
    L.append("The per-step cost of the controller and of its parts is a benchmark: "
             "`hyst_benchmark_lssvm` prints it on the machine that runs it.\n")
    args.report.mkdir(parents=True, exist_ok=True)
    (args.report / "lssvm_rst.md").write_text("\n".join(L))
    print("\n".join(L))
    if args.write_scenarios is not None:
        write_scenarios(pid, rst, args.write_scenarios)
    return 0


def _resolve(path: str) -> Path:
    return resolve_model_path(path)


if __name__ == "__main__":
    sys.exit(main())
