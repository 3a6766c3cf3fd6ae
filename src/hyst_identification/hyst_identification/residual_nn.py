"""Offline training of the pseudo-control's neural residual estimator (``hyst_identify_residual``).

Hysteretic-operator paper, example 2: the estimator (4 inputs, 35 hidden
neurons, 1 output) is first trained offline (conjugate gradient) and then
adapts online. Here:

* data: closed-loop runs of the scenario (default ``pseudo_control_example``)
  through the batch path with ``law: pid`` and a PID that keeps the plant on
  the references (gains ``--pid``), on references **other than** the test
  reference ``sin_minus_cos``: the reversal-rich profile, a sine and a
  stepped-amplitude sine (``TRAINING_REFERENCES``), 20 s each, spanning
  the test reference's range of ``y`` and ``v``;
* inputs per sample, exactly as the controller builds them (its internals
  ``velocity_estimate`` and ``operator_h``): ``(1, y / y_s, y' / y_s,
  (v_{k-1} - v_0) / v_s, h[...]_k)``;
* target: the residual of the model ``y'' = b_hat (v - v_0) + Delta``:
  ``Delta_k = (y_{k+1} - 2 y_k + y_{k-1}) / T^2 - b_hat (v_{k-1} - v_0)``
  (the command ``v_{k-1}`` is the one held over ``[t_k, t_{k+1})`` with the
  bench's one-sample delay);
* network: torch, float64, 4 -> ``hidden`` sigmoid -> 1, full-batch L-BFGS,
  seeded; exported as the controller's ``(V, W)``.

Writes the model file (``--out FILE``; by default ``residual_nn_example.npz``
in a new folder ``./models_<UTC time>``, with ``--install`` in the installed
models folder: see :mod:`hyst_identification.model_output`) and prints the training
and held-out RMSE of the residual (the held-out part: the last 20 % of each
run).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from hyst_controller_node.core.pseudo_control import save_residual_model
from hyst_common.console import console_main

from hyst_identification.model_output import add_model_output_arguments, model_output_file
from hyst_identification.sigmoid_net import fit_sigmoid_network

#: File name of the estimator's weights when ``--out`` does not give one.
DEFAULT_FILE = "residual_nn_example.npz"

TRAINING_REFERENCES: tuple[tuple[str, ...], ...] = (
    ("hyst_controller.reference.kind=reversals", "hyst_controller.reference.amplitude=0.7",
     "hyst_controller.reference.frequency_hz=0.15"),
    ("hyst_controller.reference.kind=sine", "hyst_controller.reference.amplitude=0.6",
     "hyst_controller.reference.frequency_hz=0.2"),
    ("hyst_controller.reference.kind=stepped_sine",
     "hyst_controller.reference.amplitudes=[0.2, 0.4, 0.6]",
     "hyst_controller.reference.periods_per_amplitude=2",
     "hyst_controller.reference.frequency_hz=0.3"),
)


def collect(scenario: str, overrides: list[str], pid: tuple[float, float, float],
            duration_s: float) -> list[dict[str, np.ndarray]]:
    """Records (y, velocity, h, v, and the controller's constants) of the training runs."""
    # heavy import: the cores (numba kernels, scipy), only for a run
    from hyst_experiments.batch import run_batch, scenario_cores
    from hyst_experiments.scenarios import load_scenario
    runs = []
    for ref in TRAINING_REFERENCES:
        sets = list(overrides) + list(ref) + [
            "hyst_controller.law=pid", f"hyst_controller.pid.kp={pid[0]!r}",
            f"hyst_controller.pid.ki={pid[1]!r}", f"hyst_controller.pid.kd={pid[2]!r}",
            f"hyst_plant.duration_s={duration_s!r}"]
        sim, ctl, n = scenario_cores(load_scenario(scenario, sets))
        rec = run_batch(sim, ctl, n)
        if rec.fault:
            raise RuntimeError(f"training run faulted: {rec.fault}")
        ch = rec.internal_channels
        runs.append({"y": rec.sensors[:, sim.sensor_channels.index(ctl.sensor_channels[0])],
                     "vel": rec.internals[:, ch.index("velocity_estimate")],
                     "h": rec.internals[:, ch.index("operator_h")],
                     "v": rec.internals[:, ch.index("voltage")], "params": ctl.params})
    return runs


def features(run: dict) -> tuple[np.ndarray, np.ndarray]:
    """Estimator inputs (N-2, 5) and residual targets (N-2,) of one run (samples 1..N-2)."""
    p = run["params"]
    dt, b, v0 = p.sample_time_s, p.law_gains.b_hat, p.v_offset
    ys, vs = p.estimator.y_scale, p.estimator.v_scale
    y, vel, h, v = run["y"], run["vel"], run["h"], run["v"]
    k = np.arange(1, y.size - 1)
    acc = (y[k + 1] - 2.0 * y[k] + y[k - 1]) / dt ** 2
    target = acc - b * (v[k - 1] - v0)
    x = np.column_stack((np.ones(k.size), y[k] / ys, vel[k] / ys, (v[k - 1] - v0) / vs, h[k]))
    return x, target


def train(x: np.ndarray, t: np.ndarray, hidden: int, iterations: int, seed: int):
    """L-BFGS fit of ``W^T [sigmoid(V^T x); 1]`` to ``t``; returns ``(V, W)``."""
    scale = float(np.std(t)) or 1.0
    net, _ = fit_sigmoid_network(x[:, 1:], t / scale, hidden, iterations, seed)
    w1, b1 = net[0].weight.detach().numpy(), net[0].bias.detach().numpy()
    w2, b2 = net[2].weight.detach().numpy()[0], float(net[2].bias.detach().numpy()[0])
    v = np.vstack((b1[None, :], w1.T))
    w = np.append(w2, b2) * scale
    return v, w


def predict(v: np.ndarray, w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The controller's estimator output for input rows ``x`` (N, 5)."""
    s = 0.5 * (1.0 + np.tanh(0.5 * (x @ v)))
    return np.column_stack((s, np.ones(len(x)))) @ w


@console_main
def main(argv: list[str] | None = None) -> int:
    """``hyst_identify_residual``."""
    ap = argparse.ArgumentParser(prog="hyst_identify_residual",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="pseudo_control_example")
    ap.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE")
    ap.add_argument("--pid", type=float, nargs=3, default=(10.0, 100.0, 0.3),
                    metavar=("KP", "KI", "KD"), help="PID of the data runs (V/m, V/(m s), V s/m)")
    ap.add_argument("--duration", type=float, default=20.0, help="length of each run, s")
    ap.add_argument("--hidden", type=int, default=35)
    ap.add_argument("--iterations", type=int, default=600)
    ap.add_argument("--seed", type=int, default=0)
    add_model_output_arguments(ap, "--out", metavar="FILE",
                               what=f"the model file (default name {DEFAULT_FILE})")
    a = ap.parse_args(argv)
    runs = collect(a.scenario, a.set, tuple(a.pid), a.duration)
    parts = [features(r) for r in runs]
    split = [int(0.8 * len(t)) for _, t in parts]
    x_tr = np.concatenate([x[:s] for (x, _), s in zip(parts, split)])
    t_tr = np.concatenate([t[:s] for (_, t), s in zip(parts, split)])
    x_te = np.concatenate([x[s:] for (x, _), s in zip(parts, split)])
    t_te = np.concatenate([t[s:] for (_, t), s in zip(parts, split)])
    v, w = train(x_tr, t_tr, a.hidden, a.iterations, a.seed)
    p = runs[0]["params"].estimator
    report = {"scenario": a.scenario, "pid": list(a.pid), "samples": int(t_tr.size),
              "residual_std": float(np.std(t_tr)),
              "train_rmse": float(np.sqrt(np.mean((predict(v, w, x_tr) - t_tr) ** 2))),
              "held_out_rmse": float(np.sqrt(np.mean((predict(v, w, x_te) - t_te) ** 2))),
              "held_out_std": float(np.std(t_te))}
    out = model_output_file(a.out, a.install, DEFAULT_FILE)
    save_residual_model(out, v, w, p.y_scale, p.v_scale, report=np.array(json.dumps(report)))
    print(json.dumps(report, indent=2))
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
