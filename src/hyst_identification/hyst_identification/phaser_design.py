"""Design of the constant and variable phasers on a plant (``hyst_design_phaser``).

Cruz-Hernandez and Hayward: the phase lag between the output and the input
of a hysteretic actuator depends on the input magnitude (the paper measures
empirical transfer functions at two magnitudes); a phaser of the opposite
angle cancels it. Steps here:

1. **Lag versus amplitude.** Open-loop runs of the scenario's plant (default
   ``piezo_stage_characterise``, the piezo stage) with a sine of
   ``frequency_hz`` about ``centre_v`` at each amplitude ``A_j``; over the
   last of ``periods`` periods, the first harmonics of the displacement and
   of the drive give the phase lag ``phi_j`` (the plant's two-sample
   transport delay removed by aligning the records) and the gain ``G_j``.
2. **Phasers.** :func:`hyst_controller_node.core.phaser.make_phaser_model`:
   order ``n = 4`` (the paper's), zeros log-spaced over the band
   ``[f1, f2]``, poles fitted for each ``phi_j``, ``b_i(|u|)`` quadratic in
   the magnitude (the paper's form); the constant phaser takes the lag at the
   middle amplitude.
3. **Check.** The same open-loop runs with each phaser in front of the
   plant: the remaining lag and the loop width (largest output difference
   between the rising and the falling half at equal drive, relative to the
   output swing) per amplitude, for no phaser, the constant and the variable
   one.

The command writes the model file (``--out FILE``; by default
``phaser_piezo.npz`` in a new folder ``./models_<UTC time>``, with
``--install`` in the installed models folder: see
:mod:`hyst_identification.model_output`) and, with ``--report FILE``, a markdown
report.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from hyst_controller_node.core.phaser import (PhaserFilter, PhaserModel, lead_response,
                                              make_phaser_model, save_phaser_model)
from hyst_common.console import console_main

from hyst_identification.model_output import add_model_output_arguments, model_output_file
from hyst_identification.open_loop_runs import plant_open_loop, plant_sample_time

#: File name of the phaser model when ``--out`` does not give one.
DEFAULT_FILE = "phaser_piezo.npz"

DEFAULT_AMPLITUDES_V = (5.0, 15.0, 30.0, 45.0, 60.0, 70.0)


def first_harmonic(x: np.ndarray, t: np.ndarray, frequency_hz: float) -> complex:
    """Complex first-harmonic amplitude of ``x`` over a whole number of periods."""
    c = np.exp(-2j * math.pi * frequency_hz * t)
    return complex(2.0 * np.mean((x - np.mean(x)) * c))


def loop_width(v: np.ndarray, y: np.ndarray) -> float:
    """Largest gap between the rising and falling branches of one loop, relative to its span.

    Both branches are interpolated on a common grid of drive values inside
    the loop; the gap is divided by the output's peak-to-peak value.
    """
    k_hi, k_lo = int(np.argmax(v)), int(np.argmin(v))
    a, b = sorted((k_hi, k_lo))
    first, second = slice(a, b + 1), np.r_[b:v.size, 0:a + 1]
    grid = np.linspace(v.min(), v.max(), 202)[1:-1]
    branches = []
    for idx in (np.arange(v.size)[first], second):
        vv, yy = v[idx], y[idx]
        order = np.argsort(vv)
        branches.append(np.interp(grid, vv[order], yy[order]))
    return float(np.max(np.abs(branches[0] - branches[1])) / max(np.ptp(y), 1e-300))


def measure(scenario: str, overrides: list[str], amplitude: float, centre: float,
            frequency_hz: float, periods: int, lag: int, phaser: PhaserModel | None = None,
            variable: bool = False, source: str = "instantaneous") -> dict[str, float]:
    """Lag (rad), gain (m/V) and loop width of one open-loop run, optionally through a phaser."""
    dt = plant_sample_time(scenario, overrides)
    n_per = int(round(1.0 / (frequency_hz * dt)))
    n = periods * n_per + lag
    t = np.arange(n) * dt
    q = amplitude * np.sin(2.0 * math.pi * frequency_hz * t)
    if phaser is not None:
        f = PhaserFilter(phaser, variable, dt, 0.0, source)
        v = centre + np.array([f.step(x)[0] for x in q])
    else:
        v = centre + q
    sets = list(overrides) + [f"hyst_plant.duration_s={(n + 10) * dt!r}",
                              "hyst_plant.noise_enabled=false"]
    y = plant_open_loop(scenario, v, sets)
    sl = slice(n - n_per, n)
    ts = t[sl.start - lag:sl.stop - lag]
    # input reference: the phaser's input q (what the loop wants), output: y aligned by lag
    yq = y[sl]
    ref = q[sl.start - lag:sl.stop - lag]
    hy, hq = first_harmonic(yq, ts, frequency_hz), first_harmonic(ref, ts, frequency_hz)
    return {"amplitude_v": amplitude, "lag_rad": float(-np.angle(hy / hq)),
            "gain_m_per_v": float(abs(hy) / abs(hq)), "loop_width": loop_width(ref, yq),
            "y_mean_m": float(np.mean(yq))}


def design(scenario: str, overrides: list[str] = (), amplitudes=DEFAULT_AMPLITUDES_V,
           centre_v: float = 50.0, frequency_hz: float = 1.0, periods: int = 3,
           band_hz: tuple[float, float] = (0.1, 20.0), order: int = 4, lag: int = 2) -> dict:
    """Measure, design and check (steps 1-3 of the module docstring)."""
    overrides = list(overrides)
    plain = [measure(scenario, overrides, a, centre_v, frequency_hz, periods, lag)
             for a in amplitudes]
    lags = np.array([m["lag_rad"] for m in plain])
    mid = len(amplitudes) // 2
    band = (2.0 * math.pi * band_hz[0], 2.0 * math.pi * band_hz[1])
    model = make_phaser_model(np.array(amplitudes), np.maximum(lags, 0.0), band,
                              max(float(lags[mid]), 0.0), order=order,
                              plant_gain_m_per_v=plain[mid]["gain_m_per_v"],
                              u_centre_v=centre_v, y_centre_m=plain[mid]["y_mean_m"])
    checks = {name: [measure(scenario, overrides, a, centre_v, frequency_hz, periods, lag,
                             model, variable, source) for a in amplitudes]
              for name, variable, source in (("constant", False, "instantaneous"),
                                             ("variable", True, "instantaneous"),
                                             ("variable_reversal", True, "reversal"))}
    w = np.geomspace(*band, 7)
    response = {
        "frequency_hz": (w / (2 * math.pi)).tolist(),
        "constant_phase_deg": np.degrees(np.angle(lead_response(
            model.numerator, model.constant_denominator, model.constant_gain, w))).tolist(),
        "variable_phase_deg": {
            f"{a:g}": np.degrees(np.angle(lead_response(
                model.numerator, *model.variable_coefficients(a), w))).tolist()
            for a in amplitudes}}
    return {"model": model, "scenario": scenario, "overrides": overrides, "centre_v": centre_v,
            "frequency_hz": frequency_hz, "band_hz": list(band_hz), "order": order,
            "none": plain, **checks, "response": response}


def report_markdown(res: dict, command: str) -> str:
    """The design and its check as markdown."""
    m: PhaserModel = res["model"]
    lines = [
        "# Constant and variable phaser: design on the bench", "",
        f"Generated by `{command}`; every number below comes from that run.", "",
        f"Plant: scenario `{res['scenario']}` {' '.join(res['overrides'])}, open loop, "
        f"sines of {res['frequency_hz']:g} Hz about {res['centre_v']:g} V, lag and gain from "
        "the first harmonics over the last period (the plant's two-sample delay removed).",
        f"Phasers: order {res['order']}, zeros log-spaced over {res['band_hz'][0]:g} .. "
        f"{res['band_hz'][1]:g} Hz, poles fitted per angle, denominator coefficients "
        "quadratic in |u| (Cruz-Hernandez and Hayward, eq. 8), gain for magnitude 1 at the "
        f"band centre. Constant phaser: {math.degrees(m.constant_angle_rad):.2f} deg (the lag "
        "at the middle amplitude). Feedforward scaling: "
        f"G = {m.plant_gain_m_per_v:.4g} m/V, y_c = {m.y_centre_m:.4g} m, "
        f"u_c = {m.u_centre_v:g} V.", "",
        "Numerator `s^4 + a3 s^3 + ... + a0`: " + ", ".join(f"{a:.5g}" for a in m.numerator),
        "", "Denominator `b_i(|u|) = c2 |u|^2 + c1 |u| + c0` (|u| in V):", "",
        "| coefficient | c2 | c1 | c0 |", "| --- | --- | --- | --- |"]
    for i, c in enumerate(m.b_poly):
        lines.append(f"| b{m.numerator.size - 1 - i} | " + " | ".join(f"{x:.5g}" for x in c)
                     + " |")
    lines += ["", "Constant denominator: " + ", ".join(f"{b:.5g}" for b in
                                                      m.constant_denominator), "",
              "Per amplitude: the lag to compensate, then the remaining lag and the loop "
              "width (largest rising/falling output gap at equal input, over the output "
              "swing) without phaser, with the constant phaser, with the variable phaser "
              "on the instantaneous |u| (the paper's implementation) and on the half swing "
              "at the last reversal (`amplitude_source: reversal`, the paper's suggested "
              "improvement):", "",
              "| amplitude [V] | lag [deg] | gain [m/V] | width none | lag const [deg] | "
              "width const | lag var [deg] | width var | lag var-rev [deg] | width var-rev |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for a, c, v, w in zip(res["none"], res["constant"], res["variable"],
                          res["variable_reversal"]):
        lines.append(f"| {a['amplitude_v']:g} | {math.degrees(a['lag_rad']):.2f} | "
                     f"{a['gain_m_per_v']:.4g} | {a['loop_width']:.4f} | "
                     f"{math.degrees(c['lag_rad']):.2f} | {c['loop_width']:.4f} | "
                     f"{math.degrees(v['lag_rad']):.2f} | {v['loop_width']:.4f} | "
                     f"{math.degrees(w['lag_rad']):.2f} | {w['loop_width']:.4f} |")
    r = res["response"]
    lines += ["", "Phase of the filters over the band [deg]:", "",
              "| filter | " + " | ".join(f"{f:.3g} Hz" for f in r["frequency_hz"]) + " |",
              "| --- |" + " --- |" * len(r["frequency_hz"]),
              "| constant | " + " | ".join(f"{p:.2f}" for p in r["constant_phase_deg"]) + " |"]
    for a, ph in r["variable_phase_deg"].items():
        lines.append(f"| variable, \\|u\\| = {a} V | " + " | ".join(f"{p:.2f}" for p in ph) + " |")
    return "\n".join(lines) + "\n"


@console_main
def main(argv: list[str] | None = None) -> int:
    """``hyst_design_phaser``."""
    ap = argparse.ArgumentParser(prog="hyst_design_phaser", description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="piezo_stage_characterise")
    ap.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE")
    ap.add_argument("--amplitudes", type=float, nargs="+", default=list(DEFAULT_AMPLITUDES_V))
    ap.add_argument("--centre", type=float, default=50.0, help="drive centre, V")
    ap.add_argument("--frequency", type=float, default=1.0, help="design frequency, Hz")
    ap.add_argument("--band", type=float, nargs=2, default=(0.1, 20.0), help="band, Hz")
    add_model_output_arguments(ap, "--out", metavar="FILE",
                               what=f"the model file (default name {DEFAULT_FILE})")
    ap.add_argument("--report", type=Path, default=None, help="markdown report path")
    a = ap.parse_args(argv)
    res = design(a.scenario, a.set, tuple(a.amplitudes), a.centre, a.frequency,
                 band_hz=tuple(a.band))
    keep = {k: v for k, v in res.items() if k != "model"}
    out = model_output_file(a.out, a.install, DEFAULT_FILE)
    save_phaser_model(out, res["model"], design=np.array(json.dumps(keep)))
    cmd = "hyst_design_phaser " + " ".join(argv if argv is not None else sys.argv[1:])
    text = report_markdown(res, cmd.strip())
    if a.report is not None:
        a.report.parent.mkdir(parents=True, exist_ok=True)
        a.report.write_text(text)
    print(text)
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
