"""``hyst_tune_latm``: PI gains of the LATM loop by ITAE on steps (ja_nn section 3.1).

Runs the twenty-step reference (the controller's default levels, each held
``--hold-s``, default 0.1 s: the loop settles in a few ms) at one dispersion
with one feedforward through the batch path, for every pair of a grid of
``kp`` and ``ki`` (multiples of the paper's Kp = 20, Ki = 3500 read as mV of
command per degree: see :mod:`hyst_controller_node.core.pi_feedforward`),
and prints the ITAE of each (:func:`~hyst_experiments.analysis.latm_control.step_itae`;
``inf`` when the run is unstable by the criterion of
:mod:`hyst_experiments.analysis.latm_control`: saturated or chattering).
The table and the best pair go to ``<out>/tune.json``, which the LATM
results document quotes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from hyst_experiments.analysis.latm_control import (CHATTER_STEP_V, UNSTABLE_CHATTER,
                                                UNSTABLE_SATURATION, step_itae)
from hyst_experiments.batch import scenario_cores
from hyst_experiments.study.engine import add_scheduler_argument, run_tasks
from hyst_results.latm import Case, Timing, case_overrides
from hyst_experiments.scenarios import bags_root, load_scenario
from hyst_common.console import console_main
from hyst_common.stamps import ns_to_s
from hyst_controller_node.core.pi_feedforward import PAPER_KI_A_PER_RAD_S, PAPER_KP_A_PER_RAD

#: Grid multiples of the paper's gains (kp beyond 16x limit-cycles on the steps, and a
#: limit cycle makes the plant's JA integration slow: thousands of substeps per sample).
#: ki reaches 4096x (41 kA/(rad s)): far enough that the loop goes unstable at every kp, so
#: the optimum lies inside the grid (up to 64x it fell on the edge).
KP_MULTIPLES = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
KI_MULTIPLES = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0, 256.0, 512.0, 1024.0,
                2048.0, 4096.0)


def itae_of(job: tuple) -> float:
    """ITAE of one (kp, ki) pair, ``inf`` when unstable.

    The batch path's loop (:func:`hyst_experiments.batch.run_batch`'s order of
    calls), stopped as soon as the run is certain to be unstable by the
    criterion of :func:`~hyst_experiments.analysis.latm_control.stability`: once
    the saturated samples or the chattering moves exceed their fraction of
    the whole run, nothing later can bring the fractions back below it. A
    limit cycle swings the current over the whole loop every sample, which
    the plant's JA integration pays for in thousands of field steps per
    sample; stopping there keeps the wide grid affordable.
    """
    kp, ki, feedforward, dispersion_ma, hold = job
    scenario, sets = case_overrides(Case("steps", feedforward, dispersion_ma),
                                    Timing(step_hold_s=hold),
                                    [f"hyst_controller.pi.kp={kp!r}",
                                     f"hyst_controller.pi.ki={ki!r}"])
    sim, controller, n = scenario_cores(load_scenario(scenario, sets))
    names = controller.internal_channels
    i_ref, i_sat, i_volt = (names.index(k) for k in ("ref_angle", "saturated", "voltage"))
    i_angle = sim.sensor_channels.index("encoder_angle")
    sat_limit, chatter_limit = UNSTABLE_SATURATION * n, UNSTABLE_CHATTER * (n - 1)
    t, ref, angle = np.empty(n), np.empty(n), np.empty(n)
    saturated = chatter = 0
    last_v = None
    for k in range(n):
        t_ns = sim.t_ns
        y = sim.measure()
        u, w = controller.step(ns_to_s(t_ns), y)
        t[k], ref[k], angle[k] = t_ns * 1e-9, w[i_ref], y[i_angle]
        saturated += w[i_sat] != 0.0
        if last_v is not None and abs(w[i_volt] - last_v) > CHATTER_STEP_V:
            chatter += 1
        last_v = w[i_volt]
        if saturated > sat_limit or chatter > chatter_limit:
            return math.inf
        sim.advance(u)
    return step_itae(t, ref, angle)


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_tune_latm``."""
    p = argparse.ArgumentParser(prog="hyst_tune_latm", description=__doc__.split("\n\n")[0])
    p.add_argument("--feedforward", choices=("none", "ja", "nn"), default="ja")
    p.add_argument("--dispersion-ma", type=float, default=25.0)
    p.add_argument("--hold-s", type=float, default=0.1)
    add_scheduler_argument(p)
    p.add_argument("--out", type=Path, help="folder of tune.json (default bags/latm_sweep)")
    args = p.parse_args(argv)
    kps = [m * PAPER_KP_A_PER_RAD for m in KP_MULTIPLES]
    kis = [m * PAPER_KI_A_PER_RAD_S for m in KI_MULTIPLES]
    jobs = [(kp, ki, args.feedforward, args.dispersion_ma, args.hold_s) for kp in kps
            for ki in kis]
    t0 = time.monotonic()
    itae = run_tasks(itae_of, jobs, label="hyst_tune_latm", unit="run",
                     scheduler=args.scheduler, workers=args.workers)
    table = np.array(itae).reshape(len(kps), len(kis))
    best = np.unravel_index(np.argmin(table), table.shape)
    print(f"ITAE [rad s^2], {args.feedforward} feedforward, {args.dispersion_ma:g} mA, "
          f"20 steps of {args.hold_s:g} s; rows kp, columns ki (x the paper's gains read "
          f"as mV/deg: kp {PAPER_KP_A_PER_RAD:.4g} A/rad, ki {PAPER_KI_A_PER_RAD_S:.4g} "
          f"A/(rad s))")
    print("kp \\ ki  " + " ".join(f"{m:>9g}" for m in KI_MULTIPLES))
    for m, row in zip(KP_MULTIPLES, table):
        print(f"{m:>8g}  " + " ".join(f"{v:9.3g}" for v in row))
    kp_best, ki_best = kps[best[0]], kis[best[1]]
    print(f"best: kp = {kp_best:.4g} A/rad ({KP_MULTIPLES[best[0]]:g} x), ki = {ki_best:.4g} "
          f"A/(rad s) ({KI_MULTIPLES[best[1]]:g} x), ITAE {table[best]:.4g}; "
          f"{time.monotonic() - t0:.0f} s")
    out = (args.out or bags_root() / "latm_sweep").resolve()
    out.mkdir(parents=True, exist_ok=True)
    (out / "tune.json").write_text(json.dumps({
        "feedforward": args.feedforward, "dispersion_ma": args.dispersion_ma,
        "hold_s": args.hold_s, "kp_multiples": KP_MULTIPLES, "ki_multiples": KI_MULTIPLES,
        "kp": kps, "ki": kis,
        "itae": [[None if math.isinf(v) else v for v in row] for row in table.tolist()],
        "best": {"kp": kp_best, "ki": ki_best, "kp_multiple": KP_MULTIPLES[best[0]],
                 "ki_multiple": KI_MULTIPLES[best[1]], "itae": float(table[best])}}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
