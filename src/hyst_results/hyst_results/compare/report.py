"""``compare.md`` from the results of ``hyst_compare``: plants, applicability, rankings, papers."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hyst_results.compare.cases import MODEL_CLASS, OPERATOR_MODEL_CLASS, PLANTS

#: The papers' own figures, set beside the bench's in the report: (paper, method, what,
#: figure, the bench's (plant, compensator) rankings shown beside it).
PAPER_FIGURES: tuple[tuple[str, str, str, str, tuple[tuple[str, str], ...]], ...] = (
    ("LS-SVM paper (Baziyad et al. 2022)", "RST-LSSVM", "tracking RMSE, piezo stage",
     "0.0186 um (data D-G mean 0.0198 um, H-K mean 0.0173 um)",
     (("piezo_preisach", "RST-LSSVM"), ("piezo_preisach_no_creep", "RST-LSSVM"),
      ("piezo_pi", "RST-LSSVM"), ("piezo_bouc_wen", "RST-LSSVM"))),
    ("LS-SVM paper (Baziyad et al. 2022)", "PID-LSSVM", "tracking RMSE, piezo stage",
     "0.0238 um (data D-G mean 0.0232 um, H-K mean 0.0244 um)",
     (("piezo_preisach", "PID-LSSVM"), ("piezo_preisach_no_creep", "PID-LSSVM"),
      ("piezo_pi", "PID-LSSVM"), ("piezo_bouc_wen", "PID-LSSVM"))),
    ("hysteretic-operator paper", "NN on (v, h[v]), 12 hidden", "model validation, piezo "
     "PZT-753.21C, normalised", "max error 0.0267, MSE 0.01027", ()),
    ("hysteretic-operator paper", "KP model, 210 operators", "model validation, same data",
     "max error 0.0363, MSE 0.013", ()),
    ("hysteretic-operator paper", "pseudo-control vs PID", "tracking, backlash-sum example",
     "qualitative only (figs. 7-9: smaller error than the PID)",
     (("backlash_sum_example", "pseudo-control + neural estimator"),
      ("backlash_sum_example", "PID of the hysteretic-operator paper"))),
    ("variable-phaser paper", "variable vs constant phaser", "loops of a bimorph piezo",
     "qualitative only (figs. 6-9: thinner loops with the variable phaser)",
     (("piezo_preisach", "variable phaser"), ("piezo_preisach", "constant phaser"))),
)


def rankings(rows: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Per plant: the compensators that ran, sorted by mean RMSE over the references.

    Failed cases (safe state, divergence, error) rank a compensator last.
    """
    out: dict[str, list[dict[str, Any]]] = {}
    for plant in sorted({r["plant"] for r in rows}):
        per: dict[str, list[dict[str, Any]]] = {}
        for r in rows:
            if r["plant"] == plant and r["status"] not in ("refused", "untuned"):
                per.setdefault(r["variant"], []).append(r)
        entries = []
        for name, rs in per.items():
            ok = [r for r in rs if r["status"] == "ok" and r["rmse"] is not None]
            failed = len(rs) - len(ok)
            entries.append({"variant": name, "cases": len(rs), "failed": failed,
                            "tuning": rs[0].get("tuning", ""),
                            "mean_rmse": float(np.mean([r["rmse"] for r in ok])) if ok else None,
                            "mean_mae": float(np.mean([r["mae"] for r in ok])) if ok else None,
                            "worst_max_error": float(max(r["max_error"] for r in ok))
                            if ok else None})
        entries.sort(key=lambda e: (e["failed"] > 0, e["failed"],
                                    e["mean_rmse"] if e["mean_rmse"] is not None else math.inf))
        out[plant] = entries
    return out


def _fmt(v: float | None, scale: float) -> str:
    return "-" if v is None else f"{v * scale:.4g}"


def _plants_section(results: dict[str, Any]) -> list[str]:
    lines = ["## Plants", "",
             "| plant | description | drive range | output span | loop width / span |",
             "| --- | --- | --- | --- | --- |"]
    for p in PLANTS:
        fig = results["plants"].get(p.name, {})
        if fig:
            lines.append(f"| `{p.name}` | {p.description} | {fig['drive_range'][0]:g} .. "
                         f"{fig['drive_range'][1]:g} V | {_fmt(fig['span'], p.scale)} "
                         f"{p.scale_unit} | {100 * fig['loop_width_fraction']:.1f} % |")
        else:
            lines.append(f"| `{p.name}` | {p.description} | - | - | - |")
    return lines + ["", "Loop width: the widest gap between the falling and the rising branch "
                    "of the static output (`equilibrium_displacement` against the amplifier "
                    "output) over the second period of a full-range open-loop sine, over the "
                    "output span.", ""]


def _applicability_section(results: dict[str, Any]) -> list[str]:
    names = [p.name for p in PLANTS]
    lines = ["## Applicability", "",
             "A compensator applies to a plant when its controller is a SISO loop of the bench "
             "(`io` and `reference` parameter groups), its channels are the plant's and the "
             "method's assumptions hold there (`METHOD_LIMITS` in `cases.py`). It runs only "
             "with the values identified and tuned for that plant (`hyst_compare "
             "--identify`); \"untuned\" marks an applicable pair with no tuned file.", "",
             "| compensator | controller | " + " | ".join(f"`{n}`" for n in names) + " |",
             "| --- | --- | " + " | ".join("---" for _ in names) + " |"]
    by_variant: dict[str, dict[str, Any]] = {}
    for a in results["applicability"]:
        by_variant.setdefault(a["variant"], {"controller": a["controller"]})[a["plant"]] = a
    reasons: list[str] = []
    for name, per in by_variant.items():
        cells = []
        for pn in names:
            a = per.get(pn)
            if a is None:
                cells.append("-")
            elif a["applies"]:
                cells.append("yes" if a.get("tuned", True) else "untuned")
            else:
                if a["reason"] not in reasons:
                    reasons.append(a["reason"])
                cells.append(f"no ({reasons.index(a['reason']) + 1})")
        lines.append(f"| {name} | `{per['controller']}` | " + " | ".join(cells) + " |")
    return lines + [""] + [f"({i}) {r}." for i, r in enumerate(reasons, 1)] + [""]


def _tuning_section(summary: dict[str, Any]) -> list[str]:
    if not summary:
        return ["## Identification and tuning", "", "No `hyst_compare --identify` summary "
                "(`models/compare_identification.json`).", ""]
    runs = summary.get("runs") or [{"date": summary.get("date", "unknown"),
                                     "wall_s": summary.get("wall_s", "unknown"),
                                     "quick": summary.get("quick", False), "plants": []}]

    def run_text(r: dict) -> str:
        plants = (": " + ", ".join(f"`{p}`" for p in r["plants"])) if len(runs) > 1 else ""
        wall = r.get("wall_s", "unknown")
        return (f"{r.get('date', 'unknown')}, "
                + (f"{wall:.0f} s" if isinstance(wall, (int, float)) else f"time {wall}")
                + (", reduced `--quick` settings" if r.get("quick") else "") + plants)

    lines = ["## Identification and tuning", "",
             "`hyst_compare --identify` (" + "; ".join(run_text(r) for r in runs) + "): per "
             "plant, the model files are identified on open-loop runs of that plant and the "
             "gains chosen on its tuning reference (lowest RMSE over the grid).", "",
             "| plant | controller | tuned file | identification | chosen (tuning RMSE) |",
             "| --- | --- | --- | --- | --- |"]
    for plant in PLANTS:
        per = summary["plants"].get(plant.name)
        if not per:
            continue
        s = plant.scale

        def best(block: dict) -> str:
            rows = [r for r in block["rows"] if r["values"] == block["best"]]
            vals = ", ".join(f"{k.split('.')[-1]} {v:g}" for k, v in block["best"].items()
                             if not isinstance(v, str))
            rmse = _fmt(rows[0]["rmse"], s) if rows else "-"
            ok = sum(r["status"] == "ok" for r in block["rows"])
            return f"{vals} ({rmse} {plant.scale_unit}; {ok}/{len(block['rows'])} grid runs ok)" \
                if block["best"] else f"none of {len(block['rows'])} grid runs ok"

        if "lssvm_loop" in per:
            t = per["lssvm_loop"]
            ident = t["identification"]
            acc = sum(d["accepted"] for d in t["rst"]["designs"])
            lines.append(
                f"| `{plant.name}` | `lssvm_loop` | `{t['scenario']}` | LS-SVM RMS voltage error "
                + ", ".join(f"{k} {v:.4f} V" for k, v in ident["lssvm_rms_v"].items())
                + f"; ARX design plant at {ident['design_plant_sample_time_s'] * 1e3:g} ms, "
                f"d = {ident['design_plant_delay']} | PID: {best(t['pid'])}; RST "
                f"({acc}/{len(t['rst']['designs'])} designs pass the bounds): "
                f"{best(t['rst'])} |")
        if "phaser" in per:
            t = per["phaser"]
            lines.append(f"| `{plant.name}` | `phaser` | `{t['scenario']}` | "
                         f"`{t['identification']['design_command']}` | variable phaser, PID: "
                         f"{best(t['pid'])} |")
        if "pseudo_control" in per:
            t = per["pseudo_control"]
            lines.append(f"| `{plant.name}` | `pseudo_control` | `{t['scenario']}` | "
                         f"{t['note']} | pseudo-control: {best(t['pseudo_control'])}; the "
                         f"paper's PID: {best(t['pid'])} |")
    lines += ["", "The \"no compensation\" rows of `lssvm_loop` run the gains tuned with the "
              "feedforward (the same loop with the compensator removed).", ""]
    return lines


def _plant_sections(results: dict[str, Any], ranks: dict[str, list]) -> list[str]:
    rows = results["cases"]
    lines: list[str] = []
    for p in PLANTS:
        prs = [r for r in rows if r["plant"] == p.name]
        if not prs:
            continue
        lines += [f"## `{p.name}`", "", p.description + f"; metrics from t = {p.settle_s:g} s.",
                  "", f"### Ranking (mean RMSE over the references, {p.scale_unit})", "",
                  "| rank | compensator | parameters from | mean RMSE | mean MAE | "
                  "worst max error | failed cases |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for i, e in enumerate(ranks.get(p.name, []), 1):
            lines.append(f"| {i} | {e['variant']} | `{e['tuning']}` | "
                         f"{_fmt(e['mean_rmse'], p.scale)} | {_fmt(e['mean_mae'], p.scale)} | "
                         f"{_fmt(e['worst_max_error'], p.scale)} | {e['failed']}/{e['cases']} |")
        skipped = sorted({f"{r['variant']} ({r['status']})" for r in prs
                          if r["status"] in ("refused", "untuned")})
        if skipped:
            lines += ["", "Not run on this plant (not ranked; reasons in the table below): "
                      + ", ".join(skipped) + "."]
        lines += ["", f"### Every case ({p.scale_unit})", "",
                  "| compensator | reference | status | RMSE | MAE | max error |",
                  "| --- | --- | --- | --- | --- | --- |"]
        shown: set[str] = set()
        for r in prs:
            if r["status"] in ("refused", "untuned"):
                if r["variant"] not in shown:
                    shown.add(r["variant"])
                    lines.append(f"| {r['variant']} | (every reference) | {r['status']}: "
                                 f"{r['reason'][:200]} | - | - | - |")
                continue
            status = r["status"] if r["status"] == "ok" else \
                f"{r['status']}: {r['reason'][:120]}"
            lines.append(f"| {r['variant']} | {r['reference']} | {status} | "
                         f"{_fmt(r['rmse'], p.scale)} | {_fmt(r['mae'], p.scale)} | "
                         f"{_fmt(r['max_error'], p.scale)} |")
        lines += [""]
    return lines


def _cross_class_section(results: dict[str, Any], ranks: dict[str, list]) -> list[str]:
    """Every compensator against every plant truth, its own model class marked."""
    plants = [p for p in PLANTS if p.truth and p.name in ranks]
    if not plants:
        return []
    lines = ["## Every compensator on every plant truth", "",
             "Mean RMSE over the plant's references and the rank among the compensators that "
             "ran on it (same figures as the rankings below). **Bold**: the plant's truth is "
             "in the compensator's own model class (the control case, where it meets its own "
             "model); `piezo_preisach` is the stage's default truth, outside every "
             "compensator's class (of the operator models below, identified but not run as "
             "compensators, the KP model is of the Preisach family), and "
             "`piezo_preisach_no_creep` the same Preisach core without its creep (the split "
             "below).", "",
             "| compensator | its model class | " + " | ".join(
                 f"`{p.name}`: {p.truth} ({p.scale_unit})" for p in plants) + " |",
             "| --- | --- | " + " | ".join("---" for _ in plants) + " |"]
    names = [v for v in MODEL_CLASS if any(
        e["variant"] == v for p in plants for e in ranks[p.name])]
    for name in names:
        cls, own = MODEL_CLASS[name]
        cells = []
        for p in plants:
            entries = ranks[p.name]
            i, e = next(((i, e) for i, e in enumerate(entries, 1) if e["variant"] == name),
                        (None, None))
            if e is None:
                cells.append("-")
                continue
            cell = (f"{_fmt(e['mean_rmse'], p.scale)} ({i}/{len(entries)})"
                    if e["failed"] == 0 else
                    f"{e['failed']}/{e['cases']} failed ({i}/{len(entries)})")
            cells.append(f"**{cell}**" if p.name in own else cell)
        lines.append(f"| {name} | {cls} | " + " | ".join(cells) + " |")
    ident = {name: per["operator_identification"] for name, per in
             results.get("identification", {}).get("plants", {}).items()
             if "operator_identification" in per}
    if ident:
        lines += ["", "The operator models of `hyst_identify_operator` (validation max error, "
                  "normalised by the output half range; identified on each plant, not run as "
                  "compensators):", "",
                  "| model | its model class | " + " | ".join(
                      f"`{p.name}`" for p in plants) + " |",
                  "| --- | --- | " + " | ".join("---" for _ in plants) + " |"]
        for key, (cls, own) in OPERATOR_MODEL_CLASS.items():
            cells = []
            for p in plants:
                d = ident.get(p.name)
                cell = "-" if d is None else f"{d[key]['max_error']:.4f}"
                cells.append(f"**{cell}**" if p.name in own and d is not None else cell)
            lines.append(f"| {key.upper()} | {cls} | " + " | ".join(cells) + " |")
    return lines + [""] + _creep_split_section(ranks)


#: The creep and hysteresis-class split: the default truth (Preisach plus creep), the
#: same Preisach core without creep, and the Prandtl-Ishlinskii control case (no creep).
CREEP_SPLIT = ("piezo_preisach", "piezo_preisach_no_creep", "piezo_pi")


def _creep_split_section(ranks: dict[str, list]) -> list[str]:
    """How much of each compensator's error on the default truth is creep, how much class.

    Per compensator that ran without a failed case on the three plants of
    :data:`CREEP_SPLIT`: its mean RMSE on each, the creep factor (Preisach
    plus creep over Preisach alone) and the class factor (Preisach alone
    over Prandtl-Ishlinskii); their product is the whole change from the
    control case to the default truth. One left out for a failed case, a
    zero RMSE or no result on one of them is named in the text, with why.
    """
    with_creep, no_creep, pi = CREEP_SPLIT
    if not all(p in ranks for p in CREEP_SPLIT):
        return []
    plants = {p.name: p for p in PLANTS}
    scale, unit = plants[pi].scale, plants[pi].scale_unit

    def rmse(plant: str, variant: str) -> tuple[float | None, str]:
        """Its mean RMSE on ``plant``, or None and why it is left out."""
        e = next((e for e in ranks[plant] if e["variant"] == variant), None)
        if e is None:  # not run, refused or untuned there
            return None, f"no result on `{plant}`"
        if e["failed"]:
            return None, f"{e['failed']} failed case(s) on `{plant}`"
        if not e["mean_rmse"] > 0.0:
            return None, f"zero RMSE on `{plant}`"
        return e["mean_rmse"], ""

    rows, dropped = [], []
    for name in MODEL_CLASS:
        got = [rmse(p, name) for p in CREEP_SPLIT]
        e = [v for v, _ in got]
        if all(v is not None for v in e):
            rows.append((name, *e, e[0] / e[1], e[1] / e[2]))
        elif any(why != f"no result on `{p}`" for (_, why), p in zip(got, CREEP_SPLIT)):
            # left out for a reason on some plant (one not run on any is not named)
            dropped.append(f"{name} ({', '.join(why for _, why in got if why)})")
    if not rows:
        return []
    creep = np.array([r[4] for r in rows])
    cls = np.array([r[5] for r in rows])
    creep_first = [r[0] for r in rows if abs(math.log(r[4])) > abs(math.log(r[5]))]
    lines = ["### Creep or hysteresis class", "",
             f"`{with_creep}` differs from the control case `{pi}` in two ways at once: its "
             f"hysteresis class (Preisach instead of Prandtl-Ishlinskii) and creep (on instead "
             f"of off). `{no_creep}` is the same calibrated Preisach core with creep off as in "
             f"the control cases, so the change from `{pi}` to `{with_creep}` splits into a "
             f"class factor (`{no_creep}` over `{pi}`) and a creep factor (`{with_creep}` over "
             f"`{no_creep}`), their product; each plant with its own identification and tuning. "
             f"Over the {len(rows)} compensators that ran without a failed case on all three, "
             f"creep multiplies the mean RMSE by {np.median(creep):.3g} (median; "
             f"{creep.min():.3g} to {creep.max():.3g}) and the Preisach class, against "
             f"Prandtl-Ishlinskii, by {np.median(cls):.3g} (median; {cls.min():.3g} to "
             f"{cls.max():.3g}); the creep factor is the larger one (further from 1) for "
             + (f"{len(creep_first)} of them" if creep_first else "none of them")
             + (f" ({', '.join(creep_first)})" if 0 < len(creep_first) < len(rows) else "")
             + ". A factor below 1: the compensator, identified and tuned on that plant, "
             "did better there."
             + (f" Left out: {'; '.join(dropped)}." if dropped else ""), "",
             f"| compensator | `{pi}` ({unit}) | `{no_creep}` ({unit}) | `{with_creep}` ({unit}) "
             f"| class factor | creep factor |",
             "| --- | --- | --- | --- | --- | --- |"]
    for name, e_c, e_p, e_pi, f_creep, f_cls in rows:
        lines.append(f"| {name} | {_fmt(e_pi, scale)} | {_fmt(e_p, scale)} | "
                     f"{_fmt(e_c, scale)} | {f_cls:.3g} | {f_creep:.3g} |")
    return lines + [""]


def _papers_section(results: dict[str, Any], ranks: dict[str, list]) -> list[str]:
    plants = {p.name: p for p in PLANTS}
    lines = ["## The papers' figures", "",
             "The papers' own numbers (not produced here), beside the bench's closest figure "
             "where one exists.", "",
             "| paper | method | what | paper's figure | bench |",
             "| --- | --- | --- | --- | --- |"]
    ident = {name: per["operator_identification"] for name, per in
             results.get("identification", {}).get("plants", {}).items()
             if "operator_identification" in per}
    for paper, method, what, fig, shown in PAPER_FIGURES:
        parts = []
        for plant_name, variant in shown:
            e = next((e for e in ranks.get(plant_name, []) if e["variant"] == variant), None)
            if e is not None and e["mean_rmse"] is not None:
                p = plants[plant_name]
                parts.append(f"{variant} on `{plant_name}`: mean RMSE "
                             f"{_fmt(e['mean_rmse'], p.scale)} {p.scale_unit}")
        bench = "; ".join(parts) if parts else "-"
        key = "nn" if method.startswith("NN") else "kp" if method.startswith("KP") else None
        if key and ident:
            bench = "; ".join(f"`{name}` ({d.get('frequency_hz', 5.0):g} Hz sines): max error "
                              f"{d[key]['max_error']:.4f}, MSE {d[key]['mse']:.3g}"
                              for name, d in ident.items())
        lines.append(f"| {paper} | {method} | {what} | {fig} | {bench} |")
    return lines + ["", "The LS-SVM paper's figures are tracking RMSEs on its own reference "
                    "data sets (D-K) on the real stage; the bench's are on the common references "
                    "above, on the emulated stage, so the comparison is of magnitude and of "
                    "order, not of equal conditions. The model-validation figures of the "
                    "hysteretic-operator paper are set beside those `hyst_identify_operator` "
                    "wrote for each plant (`models/operator_<stem>_identification.json`: "
                    "validation run, errors normalised by the output half range, as in the "
                    "paper; on the example plant with slower sines than the paper's 5 Hz, which "
                    "its 2 Hz lag would turn into a measurement of the lag).", ""]


def report(results: dict[str, Any], folder: Path) -> Path:
    """Write ``folder/compare.md`` from the results of :func:`hyst_results.compare.main`."""
    rows = results["cases"]
    ranks = rankings(rows)
    lines = [
        "# Hysteresis compensators compared on the bench", "",
        "Generated by `make compare` (`hyst_compare --identify`, then `hyst_compare --report "
        "docs/results`" + (" --quick" if results["quick"] else "") + "; "
        "`src/hyst_results/hyst_results/compare/`); do not edit by hand. Every case "
        "runs through the batch path (the plant and controller cores of the node graph, bit "
        "for bit). The error is the reference minus the true displacement, from each plant's "
        "`settle_s` on (steps: without a transient after each level change). Each compensator "
        "runs with the model files identified and the gains tuned for that plant (column "
        "\"parameters from\": `config/<file>.yaml`). Plants, references, compensators and the "
        "applicability rule: `cases.py`.", "",
        f"Run: {results['date']}, {len(rows)} cases, {results['wall_s']:.0f} s wall time"
        + (" (reduced `--quick` set: short runs, two references per plant)"
           if results["quick"] else "") + ".", ""]
    lines += _plants_section(results)
    lines += _applicability_section(results)
    lines += _tuning_section(results.get("identification", {}))
    lines += _cross_class_section(results, ranks)
    lines += _plant_sections(results, ranks)
    lines += _papers_section(results, ranks)
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / "compare.md"
    out.write_text("\n".join(lines))
    return out
