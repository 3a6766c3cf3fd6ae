"""``hyst_results_studies``: the two shipped studies and docs/results/studies.md.

Runs the studies ``mnn_robustness`` and ``latm_dispersion``
(``hyst_bringup/config/studies``) on the Dask engine (a local cluster of a
worker per core, or ``--scheduler``), each into ``<bags>/<study>`` (its
table, so an interrupted run resumes; ``--fresh``: start over), and writes
``<docs>/studies.md`` with its figures, every number computed from the
two tables:

* MNN force tracking on 20 seeded random plants within +-20 % of l1, l2,
  k and the amplifier gain: the share that keeps the project's goal
  (:data:`hyst_results.reluctance.GOAL_FORCE_N` after the learning
  transient), the worst plants, the error against each parameter;
* the LATM's NN/JA ratio of the mean absolute tracking error over 40
  backlash widths drawn from 0-60 mA, with the truth model the runs used
  (read from the runs' resolved parameters).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from hyst_common.console import console_main
from hyst_experiments.scenarios import bags_root, load_scenario
from hyst_experiments.study.engine import add_scheduler_argument, dask_client
from hyst_experiments.study.plots import plot_metric, study_plots
from hyst_experiments.study.run import run_study
from hyst_experiments.study.spec import Study, load_study
from hyst_results.reluctance import GOAL_FORCE_N

MNN, LATM = "mnn_robustness", "latm_dispersion"
#: Widths beyond those of the fit and the training (latm_matrix's 0-50 mA), mA.
TRAINED_MAX_MA = 50.0
MNN_METRIC = "max_abs_error_after_transient_n"
MNN_PARAMETERS = ("hyst_plant.hysteresis.l1", "hyst_plant.hysteresis.l2",
                  "hyst_plant.actuator.k", "hyst_plant.amplifier.transconductance_a_per_v")


def _nominal(study: Study, name: str) -> float:
    section, leaf = name.split(".", 1)
    return float(load_scenario(study.cases[0].scenario).resolved[section][leaf])


def truth_model(study: Study) -> str:
    """The LATM truth of a study's runs: the plant's ``hysteresis.model`` as its scenario resolves."""
    plant = load_scenario(study.cases[0].scenario, study.cases[0].overrides).resolved["hyst_plant"]
    return f"`hyst_plant.hysteresis.model` = `{plant['hysteresis.model']}`"


def mnn_section(study: Study, rows: list[dict[str, Any]], docs: Path) -> list[str]:
    """The MNN robustness section and its figures."""
    errors = np.array([r[MNN_METRIC] for r in rows])
    kept = errors <= GOAL_FORCE_N
    lines = [f"## MNN force tracking over plant tolerances (`{study.name}`)", "",
             f"{study.description}. Scenario `{study.cases[0].scenario}` with "
             "`hyst_controller.compensation` = `mnn`; each plant draws l1, l2, k and the "
             "amplifier gain uniformly within +-20 % of the scenario's values "
             "(the controller keeps its nominal model) and uses its index as noise seed; "
             f"{len(rows)} plants on the batch path.", "",
             f"**{int(kept.sum())} of {len(rows)} plants ({100 * kept.mean():.0f} %) keep the "
             f"goal** of at most {GOAL_FORCE_N:g} N after the learning transient "
             f"(max |F_ref - F| for t >= {rows[0]['transient_s']:g} s); over the plants that "
             f"error is {errors.min():.4f} to {errors.max():.4f} N (median "
             f"{np.median(errors):.4f} N).", "",
             "| parameter | nominal | drawn range |", "| --- | --- | --- |"]
    for name in MNN_PARAMETERS:
        v = [r[name] for r in rows]
        lines.append(f"| `{name}` | {_nominal(study, name):.4g} | {min(v):.4g} - {max(v):.4g} |")
    lines += ["", "The five plants with the largest error:", "",
              "| plant (seed) | l1 | l2 | k | gain [A/V] | max error after transient [N] | "
              "rms [N] | goal |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in sorted(rows, key=lambda r: -r[MNN_METRIC])[:5]:
        lines.append(f"| {r['hyst_plant.seed']} | " + " | ".join(
            f"{r[n]:.4g}" for n in MNN_PARAMETERS)
            + f" | {r[MNN_METRIC]:.4f} | {r['rms_error_after_transient_n']:.4f} | "
            f"{'kept' if r[MNN_METRIC] <= GOAL_FORCE_N else 'missed'} |")
    lines.append("")
    for name in MNN_PARAMETERS:
        png = plot_metric(rows, MNN_METRIC, name, docs / "studies_figures", title=study.name)
        target = docs / f"studies_mnn_{name.rsplit('.', 1)[-1]}.png"
        png.replace(target)
        lines.append(f"![{MNN_METRIC} against {name}]({target.name})")
    return lines + [""]


def latm_section(study: Study, rows: list[dict[str, Any]], docs: Path) -> list[str]:
    """The LATM dispersion section and its figure."""
    by_width: dict[float, dict[str, float]] = {}
    for r in rows:
        by_width.setdefault(r["hyst_plant.backlash.width_a"], {})[
            r["hyst_controller.feedforward"]] = r["tracking_error_rad"]
    pairs = sorted((w * 1e3, e["nn"] / e["ja"]) for w, e in by_width.items()
                   if "nn" in e and "ja" in e)
    widths = np.array([p[0] for p in pairs])
    ratio = np.array([p[1] for p in pairs])
    unstable = sum(bool(r["unstable"]) for r in rows)
    lines = [f"## LATM: NN/JA ratio over a continuous dispersion (`{study.name}`)", "",
             f"{study.description}. Scenario `{study.cases[0].scenario}` (1 Hz "
             "stepped-amplitude sine, 8 s), both feedforwards at each of "
             f"{len(pairs)} backlash widths drawn uniformly from 0-60 mA, on the batch path; "
             f"{unstable} of {len(rows)} runs unstable. Truth of the runs: {truth_model(study)}.",
             "", "Ratio NN/JA of the mean absolute tracking error (below 1: the NN "
             "feedforward tracks better):", "",
             "| widths [mA] | plants | ratio mean | min | max |", "| --- | --- | --- | --- | --- |"]
    for lo in range(0, 60, 10):
        sel = (widths >= lo) & (widths < lo + 10)
        if sel.any():
            note = " (beyond the trained 0-50 mA)" if lo >= TRAINED_MAX_MA else ""
            lines.append(f"| {lo}-{lo + 10}{note} | {int(sel.sum())} | "
                         f"{ratio[sel].mean():.3f} | {ratio[sel].min():.3f} | "
                         f"{ratio[sel].max():.3f} |")
    inside = widths <= TRAINED_MAX_MA
    lines += ["", f"Over the trained range (0-{TRAINED_MAX_MA:g} mA) the ratio is "
              f"{ratio[inside].mean():.3f} on average; beyond it "
              + (f"{ratio[~inside].mean():.3f}." if (~inside).any() else "no width was drawn.")]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(widths, ratio, "o", ms=4)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvline(TRAINED_MAX_MA, color="grey", ls="--", lw=0.8, label="end of the trained widths")
    ax.set_xlabel("backlash width [mA]")
    ax.set_ylabel("NN / JA mean |error|")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    ratio_png = docs / "studies_latm_ratio.png"
    fig.savefig(ratio_png, dpi=110)
    plt.close(fig)
    lines += ["", f"![NN/JA ratio against the width]({ratio_png.name})"]
    for png in study_plots(rows, study.plots, docs / "studies_figures", study.name):
        target = docs / "studies_latm_error.png"
        png.replace(target)
        lines.append(f"![tracking error against the width]({target.name})")
    return lines + [""]


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_results_studies", description=__doc__.split("\n\n")[0])
    p.add_argument("--docs", type=Path, default=Path("docs/results"),
                   help="folder of studies.md and its figures (default %(default)s)")
    p.add_argument("--bags", type=Path, help="folder of the studies' tables (default bags/studies)")
    p.add_argument("--fresh", action="store_true", help="drop the tables there and rerun all")
    add_scheduler_argument(p)
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_results_studies``."""
    args = build_parser().parse_args(argv)
    bags = (args.bags or bags_root() / "studies").resolve()
    docs = args.docs.resolve()
    studies = [load_study(MNN), load_study(LATM)]
    t0 = time.monotonic()
    tables = {}
    ran = skipped = 0
    with dask_client(args.scheduler, args.workers) as client:
        for study in studies:
            out = bags / study.name
            if args.fresh and out.exists():
                shutil.rmtree(out)
            outcome = run_study(study, out, client)
            if outcome.failures:
                print(f"hyst_results_studies: {len(outcome.failures)} cases of {study.name} "
                      f"failed (see {out / 'failures.jsonl'})", file=sys.stderr)
                return 1
            tables[study.name] = outcome.rows
            ran, skipped = ran + outcome.ran, skipped + outcome.skipped
    wall = time.monotonic() - t0
    docs.mkdir(parents=True, exist_ok=True)
    command = "hyst_results_studies " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = ["# Studies: MNN robustness and the LATM over a continuous dispersion", "",
             f"Generated by `{command.strip()}` from the tables of the studies "
             f"`{MNN}` and `{LATM}` (`hyst_study`, files in `hyst_bringup/config/studies`; "
             "each row a case, `table.parquet` / `table.csv` in "
             f"`{os.path.relpath(bags)}/<study>`); do "
             "not edit by hand. Every case ran on the batch path, seeded: the same rows on "
             f"any machine or cluster. This run: {ran} cases in {wall:.0f} s, {skipped} "
             "taken from the tables (`--fresh` reruns them all).", ""]
    lines += mnn_section(studies[0], tables[MNN], docs)
    lines += latm_section(studies[1], tables[LATM], docs)
    shutil.rmtree(docs / "studies_figures", ignore_errors=True)
    path = docs / "studies.md"
    path.write_text("\n".join(lines))
    print(f"hyst_results_studies: {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
