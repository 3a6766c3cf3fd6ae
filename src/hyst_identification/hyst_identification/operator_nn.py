"""Identification of the (v, h[v]) neural hysteresis model and of the KP comparison model.

Hysteretic-operator paper, example 1: the actuator is driven with 5 Hz
exponentially decaying sinusoidal voltages sampled at 1 kHz, 1200 pairs
are normalised to [-1, 1], part of them identify the model, the rest
validate it; a 2-12-1 network (sigmoid hidden layer, linear output) on
``(v, h[v])`` is trained (the paper: conjugate gradient with Powell-Beale
restarts, 463 epochs) and compared with a 210-operator KP model; the paper
reports validation max errors 0.0267 (network) and 0.0363 (KP).

Here:

* data: two open-loop runs of a plant scenario (default
  ``piezo_stage_characterise``, the piezo stage) through the plant core, one sample per
  controller sample, ``n`` samples each (default 1200):
  ``v(t) = v_c + A e^(-t / tau) sin(2 pi f t)`` with ``f = 5 Hz``, ``v_c``
  the middle of the plant's command range and ``A`` a fraction of its width; the
  identification run decays with ``tau = T / 3``, the validation run with
  ``tau = T / 1.5`` and starts at 0.8 ``A`` (other minor loops than the
  ones learnt). Output: the plant's ``displacement`` sensor;
* normalisation: ``v`` and ``y`` to [-1, 1] by the identification run's
  range (the network is trained on, and the errors are reported in, these
  normalised units, as in the paper, and in the sensor's SI unit);
* network: torch, float64, full-batch L-BFGS with strong-Wolfe line search
  (a quasi-Newton method in place of the paper's conjugate gradient, which
  torch does not offer), ``epochs`` iterations, seeded;
* KP: :func:`hyst_controller_node.core.kp_operator.fit_kp_model` with 20
  thresholds (210 operators);
* scoring: both models run from the first sample, errors (and the fits)
  count from the first reversal of the input on: before it the output is on
  the virgin curve of the plant's initial state, which ``(v, h[v])`` does not
  represent (see the core's tests).

``hyst_identify_operator`` prints the validation errors of both models and
writes the two model files into a new folder ``./models_<UTC time>``
(``--out DIR``: that folder; ``--install``: the installed models folder, see
:mod:`hyst_identification.model_output`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from hyst_controller_node.core.hysteretic_operator import (OperatorNnModel,
                                                           hysteretic_operator_sequence,
                                                           operator_nn_simulate,
                                                           save_operator_nn_model)
from hyst_controller_node.core.kp_operator import (fit_kp_model, input_normalisation, kp_simulate,
                                                   save_kp_model)
from hyst_common.console import console_main

from hyst_identification.model_output import add_model_output_arguments, model_output_dir
from hyst_experiments.analysis.metrics import error_metrics
from hyst_identification.open_loop_runs import plant_command_range, plant_open_loop, plant_sample_time
from hyst_identification.sigmoid_net import fit_sigmoid_network
from hyst_common.topics import DISPLACEMENT

#: Figures of the paper (example 1), normalised units.
PAPER_NN_MAX_ERROR = 0.026735
PAPER_KP_MAX_ERROR = 0.0363
PAPER_KP_OPERATORS = 210
#: The piezo stage preset (open-loop characterisation scenario).
DEFAULT_SCENARIO = "piezo_stage_characterise"


def decaying_sine(n: int, dt: float, centre: float, amplitude: float, frequency_hz: float,
                  tau_s: float) -> np.ndarray:
    """``centre + amplitude e^(-t/tau) sin(2 pi f t)`` at ``t = k dt``, k < n (V)."""
    t = np.arange(n) * dt
    return centre + amplitude * np.exp(-t / tau_s) * np.sin(2.0 * math.pi * frequency_hz * t)


def align(v: np.ndarray, y: np.ndarray, lag: int) -> tuple[np.ndarray, np.ndarray]:
    """Input and output pairs with ``y`` taken ``lag`` samples after ``v``."""
    return (v[:-lag], y[lag:]) if lag > 0 else (v, y)


@dataclass
class OperatorNnTraining:
    """Result of :func:`train_operator_nn`: the model and the torch network it came from."""

    model: OperatorNnModel
    net: Any
    losses: np.ndarray


def first_reversal(v: np.ndarray) -> int:
    """Index of the first extremum of ``v`` (where its direction first changes), 0 if none."""
    d = np.sign(np.diff(np.asarray(v, dtype=float)))
    k = np.flatnonzero(d != 0)
    if k.size == 0:
        return 0
    flips = k[1:][d[k[1:]] != d[k[:-1]]]
    return int(flips[0]) if flips.size else 0


def train_operator_nn(v: np.ndarray, y: np.ndarray, *, hidden: int = 12, epochs: int = 500,
                      seed: int = 0, v_offset: float | None = None,
                      v_scale: float | None = None, start: int = 0) -> OperatorNnTraining:
    """Fit the 2-``hidden``-1 sigmoid network on ``(x, h[x])`` -> ``y`` (torch, float64).

    Parameters
    ----------
    v, y : array_like, shape (N,)
        Input (V) and output (any unit) of one contiguous record.
    hidden : int
        Hidden sigmoid units (paper: 12).
    epochs : int
        L-BFGS iterations (full batch).
    seed : int
        Seed of the initial weights.
    v_offset, v_scale : float, optional
        Input normalisation; default: centre and half range of ``v``.
    start : int
        First sample of the loss (the operator runs from sample 0): samples
        of the virgin curve, before the first reversal, are not a function
        of ``(v, h[v])`` and are left out.
    """
    v = np.asarray(v, dtype=float)
    y = np.asarray(y, dtype=float)
    v_offset, v_scale = input_normalisation(v, v_offset, v_scale)
    x = (v - v_offset) / v_scale
    z = np.column_stack((x, hysteretic_operator_sequence(x)))[start:]
    y = y[start:]
    z_mean, z_scale = z.mean(axis=0), np.maximum(z.std(axis=0), 1e-12)
    y_mean, y_scale = float(y.mean()), max(float(y.std()), 1e-300)
    net, losses = fit_sigmoid_network((z - z_mean) / z_scale, (y - y_mean) / y_scale, hidden,
                                      epochs, seed)
    w1, b1 = net[0].weight.detach().numpy().copy(), net[0].bias.detach().numpy().copy()
    w2, b2 = net[2].weight.detach().numpy()[0].copy(), float(net[2].bias.detach().numpy()[0])
    model = OperatorNnModel(w1, b1, w2, b2, z_mean, z_scale, y_mean, y_scale, float(v_offset),
                            float(v_scale))
    return OperatorNnTraining(model, net, losses)


def torch_operator_nn_predict(net, model: OperatorNnModel, z: np.ndarray) -> np.ndarray:
    """The torch network's outputs for rows ``z = (x, h)`` (for the numpy-equality check)."""
    # heavy import: torch, only to train or run a network
    import torch
    with torch.no_grad():
        out = net(torch.from_numpy((np.asarray(z, float) - model.z_mean) / model.z_scale))
    return model.y_mean + model.y_scale * out.numpy()[:, 0]


def errors(y_model: np.ndarray, y: np.ndarray, scale: float) -> dict[str, float]:
    """Max error, RMSE and MSE of a model, normalised by ``scale`` (half range of y)."""
    m = error_metrics(np.asarray(y_model) - np.asarray(y), scale)
    return {k: m[k] for k in ("max_error", "rmse", "mse")}


def identify(scenario: str, overrides: list[str] = (), n: int = 1200, frequency_hz: float = 5.0,
             amplitude_fraction: float = 0.45, epochs: int = 500, levels: int = 20,
             seed: int = 0, lag: int = 2) -> dict[str, Any]:
    """Identification and validation of both models on a plant scenario.

    Returns
    -------
    dict
        ``nn``, ``kp`` (models), ``training`` (torch result), ``report``
        (JSON-ready errors and set-up).
    """
    dt = plant_sample_time(scenario, overrides)
    sets = list(overrides) + [f"hyst_plant.duration_s={(n + 10) * dt!r}"]
    lo, hi = plant_command_range(scenario, overrides)
    centre, amp = 0.5 * (lo + hi), amplitude_fraction * (hi - lo)
    period = n * dt
    v_id = decaying_sine(n, dt, centre, amp, frequency_hz, period / 3.0)
    v_val = decaying_sine(n, dt, centre, 0.8 * amp, frequency_hz, period / 1.5)
    a_id = align(v_id, plant_open_loop(scenario, v_id, sets, DISPLACEMENT), lag)
    a_val = align(v_val, plant_open_loop(scenario, v_val, sets, DISPLACEMENT), lag)
    y_off = 0.5 * (a_id[1].max() + a_id[1].min())
    y_half = 0.5 * (a_id[1].max() - a_id[1].min())
    v_off, v_half = 0.5 * (a_id[0].max() + a_id[0].min()), 0.5 * (a_id[0].max() - a_id[0].min())
    s_id, s_val = first_reversal(a_id[0]), first_reversal(a_val[0])
    training = train_operator_nn(a_id[0], a_id[1], epochs=epochs, seed=seed, v_offset=v_off,
                                 v_scale=v_half, start=s_id)
    kp = fit_kp_model(a_id[0], a_id[1], levels=levels, v_offset=v_off, v_scale=v_half,
                      start=s_id)

    def err(sim, pair, start):
        return errors(sim[start:], pair[1][start:], y_half)

    report = {
        "scenario": scenario, "overrides": list(overrides), "samples_per_run": n,
        "sample_time_s": dt, "frequency_hz": frequency_hz, "output_half_range_m": y_half,
        "output_offset_m": y_off, "nn_hidden": int(training.model.w1.shape[0]),
        "kp_operators": int(kp.p1.size), "lag_samples": lag,
        "scored_from_sample": {"identification": s_id, "validation": s_val},
        "nn": {"identification": err(operator_nn_simulate(training.model, a_id[0]), a_id, s_id),
               "validation": err(operator_nn_simulate(training.model, a_val[0]), a_val, s_val)},
        "kp": {"identification": err(kp_simulate(kp, a_id[0]), a_id, s_id),
               "validation": err(kp_simulate(kp, a_val[0]), a_val, s_val)},
        "paper": {"nn_max_error": PAPER_NN_MAX_ERROR, "kp_max_error": PAPER_KP_MAX_ERROR,
                  "kp_operators": PAPER_KP_OPERATORS},
    }
    return {"nn": training.model, "kp": kp, "training": training, "report": report,
            "validation_data": a_val}


@console_main
def main(argv: list[str] | None = None) -> int:
    """``hyst_identify_operator``: identify both models, print and write the errors."""
    ap = argparse.ArgumentParser(prog="hyst_identify_operator", description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=DEFAULT_SCENARIO,
                    help="scenario whose plant is identified (default %(default)s)")
    ap.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                    help="scenario override (repeatable)")
    ap.add_argument("--samples", type=int, default=1200)
    ap.add_argument("--frequency", type=float, default=5.0,
                    help="frequency of the decaying sines, Hz (paper: 5)")
    ap.add_argument("--epochs", type=int, default=500)
    ap.add_argument("--levels", type=int, default=20, help="KP thresholds (20: 210 operators)")
    ap.add_argument("--seed", type=int, default=0)
    add_model_output_arguments(ap, "--out")
    ap.add_argument("--name", default="operator", help="file stem: <name>_nn.npz, <name>_kp.npz")
    ap.add_argument("--json", action="store_true", help="print the report as JSON")
    a = ap.parse_args(argv)
    res = identify(a.scenario, a.set, n=a.samples, frequency_hz=a.frequency, epochs=a.epochs,
                   levels=a.levels, seed=a.seed)
    rep = res["report"]
    out = model_output_dir(a.out, a.install)
    nn_path = save_operator_nn_model(out / f"{a.name}_nn.npz", res["nn"],
                                     losses=res["training"].losses,
                                     report=np.array(json.dumps(rep)))
    kp_path = save_kp_model(out / f"{a.name}_kp.npz", res["kp"], report=np.array(json.dumps(rep)))
    (out / f"{a.name}_identification.json").write_text(json.dumps(rep, indent=2) + "\n")
    if a.json:
        print(json.dumps(rep, indent=2))
        return 0
    print(f"scenario {rep['scenario']}, {rep['samples_per_run']} samples per run at "
          f"{rep['sample_time_s'] * 1e3:g} ms, errors normalised by the output half range "
          f"{rep['output_half_range_m']:.4g} m")
    print(f"{'model':<28} {'max error':>10} {'RMSE':>10} {'MSE':>10}   paper max error")
    for key, label, paper in (("nn", f"NN 2-{rep['nn_hidden']}-1 on (v, h[v])",
                               PAPER_NN_MAX_ERROR),
                              ("kp", f"KP, {rep['kp_operators']} operators", PAPER_KP_MAX_ERROR)):
        e = rep[key]["validation"]
        print(f"{label:<28} {e['max_error']:>10.4f} {e['rmse']:>10.4f} {e['mse']:>10.2e}   "
              f"{paper:.4f}")
    print(f"wrote {nn_path}, {kp_path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
