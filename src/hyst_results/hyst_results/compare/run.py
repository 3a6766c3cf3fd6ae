"""Running one comparison case through the batch path, and the plants' open-loop figures.

A case is (compensator, plant, reference, controller values): a scenario
file is written with the plant section of the plant's preset and a
controller section made of the tuned values, the plant's channels and
command range and the reference; :func:`hyst_experiments.scenarios.load_scenario`
checks it and :func:`hyst_experiments.batch.run_batch` runs it on
:func:`~hyst_experiments.batch.scenario_cores` (the cores the node graph runs,
bit for bit). The error is ``r(t_k) - y(t_k)`` with ``r`` recomputed from the
controller's reference parameters and ``y`` the true displacement
(``/bench/truth``), from ``settle_s`` on (steps: without the first
``transient_s`` after each level change).
"""

from __future__ import annotations

import sys
import time
import traceback
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.scenarios import CONTROLLER, EXPERIMENT, PLANT, load_scenario, scenario_path
from hyst_controller_node.core.references import ReferenceParams, reference
from hyst_controller_node.core.registry import CONTROLLERS
from hyst_common.params import build, describe

from hyst_experiments.analysis.metrics import error_metrics
from hyst_identification.preisach_calibration import loop_height_width
from hyst_results.compare.cases import DIVERGED_SPANS, PlantCase, RefCase, Variant, flat, nest


def controller_section(variant: Variant, plant: PlantCase, ref: RefCase, dt: float,
                       values: dict[str, Any]) -> dict[str, Any]:
    """Flat controller values of a case: ``values``, then channels, range, reference, method."""
    names = {i.name for i in describe(CONTROLLERS[variant.controller].params)}
    out: dict[str, Any] = {"controller": variant.controller, **values}
    if "sample_time_s" in names:
        out["sample_time_s"] = dt
    out.update({"io.sensor_channel": plant.sensor_channel,
                "io.command_channel": plant.command_channel,
                "io.command_min": plant.command_min, "io.command_max": plant.command_max})
    out.update({f"reference.{k}": v for k, v in ref.values.items()})
    out.update(variant.overrides)
    return out


def case_document(variant: Variant, plant: PlantCase, ref: RefCase, values: dict[str, Any],
                  duration_s: float | None = None) -> dict[str, Any]:
    """The scenario document of one case (plant preset + overrides + controller section)."""
    doc = yaml.safe_load(scenario_path(plant.scenario).read_text())
    plant_flat = {**flat(doc[PLANT]["ros__parameters"]), **plant.overrides,
                  "duration_s": float(duration_s or ref.duration_s)}
    dt = float(plant_flat["sample_time_s"])
    return {EXPERIMENT: doc.get(EXPERIMENT, {"ros__parameters": {}}),
            PLANT: {"ros__parameters": nest(plant_flat)},
            CONTROLLER: {"ros__parameters": nest(controller_section(variant, plant, ref, dt,
                                                                    values))}}


def case_scenario(variant: Variant, plant: PlantCase, ref: RefCase, folder: Path,
                  duration_s: float | None = None,
                  values: dict[str, Any] | None = None) -> Path:
    """Write the scenario file of one case into ``folder`` and return its path.

    Parameters
    ----------
    variant, plant, ref
        The case.
    folder : Path
        Where to write it.
    duration_s : float, optional
        Run length (default: the reference's).
    values : dict, optional
        Flat controller values (default: none, the controller's defaults).
    """
    doc = case_document(variant, plant, ref, values or {}, duration_s)
    key = zlib.crc32(f"{variant.name}|{plant.name}|{ref.name}|{sorted((values or {}).items())}"
                     .encode())
    path = folder / f"case_{key:08x}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def run_case(variant: Variant, plant: PlantCase, ref: RefCase, folder: Path,
             duration_s: float | None = None, values: dict[str, Any] | None = None,
             tuning: str = "") -> dict[str, Any]:
    """Run one case through the batch path and compute its metrics.

    Returns
    -------
    dict
        ``variant``, ``controller``, ``plant``, ``reference``, ``tuning``,
        ``status`` (``ok``, ``safe_state``, ``diverged``, ``error`` or
        ``refused``: the controller did not start with these values),
        ``reason``, ``rmse``, ``mae``, ``max_error`` (plant unit),
        ``samples``, ``wall_s``.
    """
    row: dict[str, Any] = {"variant": variant.name, "controller": variant.controller,
                           "plant": plant.name, "reference": ref.name, "tuning": tuning,
                           "status": "ok", "reason": "", "rmse": None, "mae": None,
                           "max_error": None, "samples": 0, "wall_s": 0.0}
    t0 = time.perf_counter()
    try:
        sc = load_scenario(str(case_scenario(variant, plant, ref, folder, duration_s, values)))
        sim, controller, n = scenario_cores(sc)
    except Exception as e:  # noqa: BLE001 - a controller that refuses these values
        row.update(status="refused", reason=f"{type(e).__name__}: {e}"[:300])
        return row
    try:
        rec = run_batch(sim, controller, n)
    except Exception as e:  # noqa: BLE001 - reported, ranked last
        row.update(status="error", reason=f"{type(e).__name__}: {e}"[:300],
                   wall_s=time.perf_counter() - t0)
        traceback.print_exc(file=sys.stderr)
        return row
    row["wall_s"] = time.perf_counter() - t0
    row["samples"] = len(rec.t_ns)
    rp = build(ReferenceParams, {k: v for k, v in sc.resolved[CONTROLLER].items()
                                 if k.startswith("reference.")}, prefix="reference")
    t = rec.t_ns * 1e-9
    r = np.array([reference(float(tk), rp)[0] for tk in t])
    y = rec.truth[:, rec.truth_channels.index("true_displacement")] \
        if "true_displacement" in rec.truth_channels \
        else rec.sensors[:, rec.sensor_channels.index(plant.sensor_channel)]
    window = t >= plant.settle_s
    if rp.kind == "steps" and ref.transient_s > 0.0:
        since = np.mod(t - rp.start_s, rp.hold_s)
        window &= (t < rp.start_s) | (since >= ref.transient_s)
    e = (r - y)[window]
    if rec.fault is not None:
        row.update(status="safe_state", reason=rec.fault[:300])
    elif not np.all(np.isfinite(e)) or np.max(np.abs(e)) > DIVERGED_SPANS * plant.span:
        row.update(status="diverged", reason="error beyond "
                   f"{DIVERGED_SPANS:g} x the plant's span")
    if len(e) and np.all(np.isfinite(e)):
        m = error_metrics(e)
        row.update(rmse=m["rmse"], mae=m["mae"], max_error=m["max_error"])
    return row


def plant_figures(plant: PlantCase, folder: Path) -> dict[str, Any]:
    """Open-loop figures of a plant: a quasi-static full-range sine of the drive.

    Drives ``open_loop_signal`` from ``command_min`` to ``command_max`` (the
    piezo: 1 Hz; the normalised example: +-1 V at 0.1 Hz) for two periods
    and measures, on the second, the static output span and the widest
    vertical gap between the rising and the falling branch of
    ``equilibrium_displacement`` against ``hysteresis_input``.
    """
    if plant.command_channel != "drive_voltage":
        return {}
    if plant.name.startswith("piezo"):
        lo, hi, f = plant.command_min, plant.command_max, 1.0
    else:
        lo, hi, f = -1.0, 1.0, 0.1
    variant = Variant("open loop", "open_loop_signal")
    values = {"kind": "sine", "offset_v": 0.5 * (lo + hi), "amplitude_v": 0.5 * (hi - lo),
              "frequency_hz": f, "start_s": 0.75 / f}
    doc = case_document(variant, plant, RefCase("full range", {}, 2.75 / f), values)
    ctl = doc[CONTROLLER]["ros__parameters"]
    ctl.pop("reference", None)
    path = folder / f"figures_{plant.name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    sim, controller, n = scenario_cores(load_scenario(str(path)))
    rec = run_batch(sim, controller, n)
    t = rec.t_ns * 1e-9
    x = rec.truth[:, rec.truth_channels.index("hysteresis_input")]
    y = rec.truth[:, rec.truth_channels.index("equilibrium_displacement")]
    last = t >= 1.75 / f  # the second period
    xs, ys = x[last], y[last]
    span, width = loop_height_width(xs, ys)
    return {"drive_range": [lo, hi], "output_min": float(ys.min()),
            "output_max": float(ys.max()), "span": span,
            "loop_width_fraction": float(width / span) if span > 0 else 0.0}
