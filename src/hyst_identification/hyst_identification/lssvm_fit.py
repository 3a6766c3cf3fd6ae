"""``hyst_identify_lssvm``: LS-SVM inverse and RST design plant from an open-loop run of the stage.

Data. The plant of a scenario (default ``piezo_rst_lssvm``: the piezo
preset of the hysteretic stage) is driven open loop through the batch path
(:func:`hyst_experiments.batch.run_batch`, the same plant core the node runs)
by :class:`~.open_loop_runs.OpenLoopVoltage` playing one voltage record made of four
segments (:func:`excitation`), each in ``[command_min, command_max]``:

* ``train``: an exponentially decaying 1 Hz sine over the whole drive range,
  random reversals (half-cosine moves between random extrema) and 1 Hz
  sines of increasing amplitude around three offsets (major loop, nested
  minor loops of every size and order);
* ``validation``: random reversals of another draw, the data PSO scores the
  hyper-parameters on;
* ``test``: 1 Hz sines of increasing amplitude around mid-range, used for
  nothing but the report;
* ``small_signal``: random +-2 V steps around mid-range, for the linear
  design plant of the RST.

LS-SVM inverse. Features: the measured displacement ``lag`` samples after
each command (``lag = delay_samples + 1``: the command answering sample
``k`` is applied over ``[t_(k+1), t_(k+2))``), normalised, with the 55
stop-operator states (:mod:`hyst_controller_node.core.lssvm`), computed
along the whole record so the memory is continuous; target: the command
(normalised). Support vectors: ``support_vectors`` samples evenly spaced
over the training segment (every point of an LS-SVM is a support vector;
the count sets the loop cost). Hyper-parameters: PSO (the paper's settings:
30 particles, 100 iterations, inertia 0.9 -> 0.4, learning factors 2,
seeded) over ``log10 gamma in [-1, 9]`` and ``log10 sigma2 in [-2, 3]``,
loss = RMS voltage error on the validation segment; a singular system is an
infinite loss.

Design plant. An ARX model ``A y = q^-d B u + c`` with ``deg A = 2``,
``B = b_1 q^-1 + b_2 q^-2``, fitted by least squares on the small-signal
segment for ``d = 0 .. 3``; the ``d`` with the smallest residual is kept.
The RST of the default specification (:class:`RstDesignParams`) is designed
for it and its margins printed (the controller repeats the design and the
check when it starts).

Wall time: about 100 s for the paper's 30 x 100 PSO with 600 support
vectors on this 2-core machine with ``OPENBLAS_NUM_THREADS=1`` (the
multi-threaded BLAS, competing with other loads, was about 4 times slower).

Outputs: ``<models-dir>/<name>_lssvm_inverse.npz`` and
``<models-dir>/<name>_linear_plant.npz`` (``--name``, default ``piezo``; with
provenance: RMS errors, PSO history, timings, seed, scenario and overrides).
They go to a new folder ``./models_<UTC time>`` unless ``--models-dir``
names one or ``--install`` asks for the installed models folder
(:mod:`hyst_identification.model_output`); run ``make setup`` after writing a new
file there so the installed share folder has it.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hyst_experiments.batch import run_batch
from hyst_identification.model_output import add_model_output_arguments, model_output_dir
from hyst_controller_node.core.lssvm import (LssvmInverseModel, lssvm_features,
                                             lssvm_inverse_sequence, lssvm_solve,
                                             save_lssvm_model, sq_distances, stop_thresholds)
from hyst_controller_node.core.rst import (LinearPlant, RstBounds, RstDesignParams,
                                           check_design, design_rst, save_linear_plant,
                                           sensitivity_report)
from hyst_common.console import console_main
from hyst_common.topics import DISPLACEMENT

from hyst_identification.open_loop_runs import OpenLoopVoltage, plant_from_scenario
from hyst_experiments.progress import ProgressBar
from hyst_identification.pso import pso_minimise

#: Files of the default ``--name`` (piezo).
LSSVM_FILE = "piezo_lssvm_inverse.npz"
PLANT_FILE = "piezo_linear_plant.npz"
DEFAULT_SCENARIO = "piezo_rst_lssvm"
#: Search box of PSO: (log10 low, log10 high) of gamma and sigma2.
SEARCH_LOG10 = {"gamma": (-1.0, 9.0), "sigma2": (-2.0, 3.0)}
SEGMENTS = ("train", "validation", "test", "small_signal")
#: Width of the command range the excitation's volt figures are given for (the piezo's), V.
EXCITATION_RANGE_V = 140.0


def random_reversals(rng: np.random.Generator, dt: float, duration_s: float, lo: float,
                     hi: float, min_s: float = 0.15, max_s: float = 0.6) -> np.ndarray:
    """Half-cosine moves between random extrema, uniform in ``[lo, hi]``.

    Each move lasts a random time in ``[min_s, max_s]``; the extrema are
    independent, so the record holds reversals at every level and loops of
    every size nested in every order (what the stop memory must learn).
    """
    out, x = [], 0.5 * (lo + hi)
    n_total = int(round(duration_s / dt))
    while sum(o.size for o in out) < n_total:
        target = rng.uniform(lo, hi)
        n = max(2, int(round(rng.uniform(min_s, max_s) / dt)))
        s = 0.5 - 0.5 * np.cos(np.pi * np.arange(1, n + 1) / n)
        out.append(x + (target - x) * s)
        x = target
    return np.concatenate(out)[:n_total]


def excitation(dt: float, u_min: float, u_max: float,
               seed: int = 0) -> tuple[np.ndarray, dict[str, slice]]:
    """The open-loop voltage record and the sample range of each segment.

    Segments, in order (from rest at 0 V, each continuing from the last):
    ``train`` = an exponentially decaying 1 Hz sine over the whole range
    (12 s), random reversals (:func:`random_reversals`, 24 s) and 1 Hz sines
    of increasing amplitude (3, 6, 12, 24 and 48 V on the piezo's -20 .. 120 V,
    two periods each) around three offsets; ``validation`` = random
    reversals of another draw (8 s); ``test`` = 1 Hz sines of increasing
    amplitude around mid-range (the kind of reference the loops track);
    ``small_signal`` = random +-2 V steps of 20 ms around mid-range (4 s).
    Volt figures are for the piezo's range; on another range they scale with
    its width (:data:`EXCITATION_RANGE_V`).

    Parameters
    ----------
    dt : float
        Sample time, s.
    u_min, u_max : float
        Command range, V.
    seed : int
        Seed of the random segments.

    Returns
    -------
    u : numpy.ndarray
        Voltages, V (inside ``[u_min, u_max]``).
    segments : dict of str to slice
        :data:`SEGMENTS` -> sample range.
    """
    rng = np.random.default_rng(seed)
    mid, half = 0.5 * (u_min + u_max), 0.5 * (u_max - u_min) * 0.98
    unit = half / (0.5 * EXCITATION_RANGE_V * 0.98)  # 1 on the piezo's range
    lo, hi = mid - half, mid + half

    def sines(center: float, amps: tuple) -> np.ndarray:
        t = np.arange(0.0, 2.0, dt)
        return np.concatenate([center + a * np.sin(2 * math.pi * t) for a in amps])

    t = np.arange(0.0, 12.0, dt)
    decay = mid + half * np.exp(-t / 4.0) * np.sin(2 * math.pi * 1.0 * t)
    ramp = lambda a, b: np.linspace(a, b, int(0.3 / dt))  # noqa: E731
    train = [decay, random_reversals(rng, dt, 24.0, lo, hi)]
    for c in (mid - 0.4 * half, mid, mid + 0.4 * half):
        amps = tuple(a * unit for a in (3.0, 6.0, 12.0, 24.0, 48.0)
                     if c - a * unit >= lo and c + a * unit <= hi)
        train += [ramp(train[-1][-1], c), sines(c, amps)]
    parts: list[tuple[str, np.ndarray]] = [("train", np.concatenate(train))]
    val = random_reversals(rng, dt, 8.0, lo, hi)
    parts.append(("validation", np.concatenate((ramp(parts[-1][1][-1], val[0]), val))))
    parts.append(("test", np.concatenate((ramp(val[-1], mid),
                                          sines(mid, (0.1 * half, 0.3 * half, 0.5 * half))))))
    hold = max(1, int(round(0.02 / dt)))
    steps = np.repeat(rng.choice((-2.0 * unit, 2.0 * unit), size=int(4.0 / dt) // hold + 1), hold)
    parts.append(("small_signal", mid + steps[:int(4.0 / dt)]))
    segments, k = {}, 0
    for name, seg in parts:
        segments[name] = slice(k, k + seg.size)
        k += seg.size
    u = np.clip(np.concatenate([p for _, p in parts]), u_min, u_max)
    return u, segments


@dataclass(frozen=True)
class LssvmFit:
    """Outcome of :func:`fit_lssvm_inverse`.

    Attributes
    ----------
    model : LssvmInverseModel
        The inverse.
    rms_v : dict of str to float
        RMS voltage error per segment (train, validation, test), V.
    pso_history : numpy.ndarray
        Best validation loss after each PSO iteration, V.
    fit_time_s : float
        Wall time of the PSO and the final solve, s.
    """

    model: LssvmInverseModel
    rms_v: dict
    pso_history: np.ndarray
    fit_time_s: float


def fit_lssvm_inverse(u: np.ndarray, y: np.ndarray, segments: dict[str, slice], lag: int,
                      u_min: float, u_max: float, *, n_stops: int = 55,
                      support_vectors: int = 600, particles: int = 30, iterations: int = 100,
                      seed: int = 0, validation_stride: int = 4,
                      progress: bool = True) -> LssvmFit:
    """PSO-tuned LS-SVM inverse from an open-loop record (see the module docstring).

    Parameters
    ----------
    u : numpy.ndarray, shape (N,)
        Commands, V.
    y : numpy.ndarray, shape (N,)
        Measured displacements (same samples), m.
    segments : dict of str to slice
        Sample ranges of ``train``, ``validation`` and ``test``.
    lag : int
        Samples from a command to the displacement paired with it.
    u_min, u_max : float
        Command range (output normalisation), V.
    validation_stride : int
        PSO scores every ``validation_stride``-th validation sample (the
        reported validation error uses all of them).
    """
    t0 = time.monotonic()
    y_off, y_sc = float(np.min(y)), float(np.ptp(y))
    u_off, u_sc = 0.5 * (u_min + u_max), 0.5 * (u_max - u_min)
    base = LssvmInverseModel(stop_thresholds(n_stops), np.zeros((1, n_stops + 1)),
                             np.zeros(1), 0.0, 1.0, 1.0, y_off, y_sc, u_off, u_sc)
    feats = lssvm_features(base, y)[lag:]          # row k: displacement lag samples after u[k]
    target = (u[:u.size - lag] - u_off) / u_sc

    def rows(name: str) -> np.ndarray:
        s = segments[name]
        return np.arange(s.start, min(s.stop, target.size))

    train = rows("train")
    sv = train[np.linspace(0, train.size - 1, support_vectors).round().astype(int)]
    val = rows("validation")[::validation_stride]
    d_sv = sq_distances(feats[sv], feats[sv])
    d_val = sq_distances(feats[val], feats[sv])
    (g_lo, g_hi), (s_lo, s_hi) = SEARCH_LOG10["gamma"], SEARCH_LOG10["sigma2"]

    def unit_to_hyper(z: np.ndarray) -> tuple[float, float]:
        return 10.0 ** (g_lo + z[0] * (g_hi - g_lo)), 10.0 ** (s_lo + z[1] * (s_hi - s_lo))

    def loss_one(z: np.ndarray) -> float:
        gamma, sigma2 = unit_to_hyper(z)
        try:
            alpha, b = lssvm_solve(np.exp(-d_sv / sigma2), target[sv], gamma)
        except np.linalg.LinAlgError:
            return math.inf
        pred = np.exp(-d_val / sigma2) @ alpha + b
        loss = float(np.sqrt(np.mean((pred - target[val]) ** 2))) * u_sc
        return loss if math.isfinite(loss) else math.inf

    bar = ProgressBar("PSO (gamma, sigma2)", iterations, enabled=progress,
                      unit="iteration")
    log = (lambda i, best: None) if progress else (
        lambda i, best: print(f"PSO iteration {i}/{iterations}: best {best:.5f} V",
                              flush=True) if i % 10 == 0 else None)
    pso = pso_minimise(lambda x: np.array([loss_one(z) for z in x]), 2, particles=particles,
                       iterations=iterations, seed=seed, inertia=0.9, inertia_end=0.4,
                       cognitive=2.0, social=2.0,
                       progress=lambda i, best: (bar.update(i, f"best {best:.4f} V"),
                                                 log(i, best)))
    bar.close()
    gamma, sigma2 = unit_to_hyper(pso.x)
    alpha, b = lssvm_solve(np.exp(-d_sv / sigma2), target[sv], gamma)
    model = base._replace(support=feats[sv].copy(), alpha=alpha, bias=b, sigma2=sigma2,
                          gamma=gamma)
    # errors of the model as the controller runs it: memory from rest along the whole record
    pred = lssvm_inverse_sequence(model, y)[lag:]
    rms = {name: float(np.sqrt(np.mean((pred[rows(name)] - u[rows(name)]) ** 2)))
           for name in ("train", "validation", "test")}
    return LssvmFit(model, rms, pso.history, time.monotonic() - t0)


def fit_arx(u: np.ndarray, y: np.ndarray, dt: float,
            max_delay: int = 3) -> tuple[LinearPlant, float]:
    """Least-squares ARX ``(1 + a1 q^-1 + a2 q^-2) y = q^-d (b1 q^-1 + b2 q^-2) u + c``.

    Returns the plant of the delay ``d`` (0 .. ``max_delay``) with the
    smallest residual and that residual's RMS, m, among the fits that admit
    an RST design. A second-order fit whose zero of ``B`` cancels a pole of
    ``A`` (the Bezout equation has no solution: the Bouc-Wen stage's
    small-signal response has a slow pole with a zero on it) does not; the
    first-order ARX ``(1 + a1 q^-1) y = q^-d b1 q^-1 u + c`` is a candidate
    too (never better than a designable second-order fit of the same delay,
    which contains it).
    """
    best = None
    for order in (2, 1):
        for d in range(max_delay + 1):
            k0 = d + 2
            k = np.arange(k0, y.size)
            cols = [-y[k - 1 - i] for i in range(order)] + [u[k - 1 - d - i]
                                                             for i in range(order)]
            phi = np.column_stack(cols + [np.ones(k.size)])
            theta, *_ = np.linalg.lstsq(phi, y[k], rcond=None)
            res = float(np.sqrt(np.mean((phi @ theta - y[k]) ** 2)))
            plant = LinearPlant(np.concatenate(((1.0,), theta[:order])),
                                np.concatenate(((0.0,), theta[order:2 * order])), d, dt)
            try:
                design_rst(plant, RstDesignParams())
            except ValueError:
                continue
            if best is None or res < best[1]:
                best = (plant, res)
    if best is None:
        raise ValueError("no ARX model of order 1 or 2 admits an RST design")
    return best


def identify_lssvm(scenario: str, overrides: list[str], out: Path, *, stem: str = "piezo",
                   support_vectors: int = 600, stops: int = 55, particles: int = 30,
                   iterations: int = 100, seed: int = 0, progress: bool = True) -> dict:
    """Open-loop run, LS-SVM inverse, design plant and RST check; writes both model files.

    Parameters
    ----------
    scenario : str
        Scenario whose plant is identified.
    overrides : list of str
        ``NODE.KEY=VALUE`` overrides of the scenario.
    out : Path
        Folder of the model files ``<stem>_lssvm_inverse.npz`` and
        ``<stem>_linear_plant.npz``.

    Returns
    -------
    dict
        ``lssvm_file``, ``plant_file`` (paths), ``rms_v`` (per segment, V),
        ``accepted`` (the default RST passes its bounds), ``sample_time_s``.

    Raises
    ------
    RuntimeError
        The open-loop run ended in the plant's safe state.
    """
    probe, params = plant_from_scenario(scenario, overrides, 1.0)
    dt = params.sample_time_s
    amp = params.amplifier
    u, segments = excitation(dt, amp.command_min_v, amp.command_max_v, seed)
    sim, _ = plant_from_scenario(scenario, overrides, u.size * dt)
    t0 = time.monotonic()
    rec = run_batch(sim, OpenLoopVoltage(u), u.size)
    if rec.fault is not None:
        raise RuntimeError(f"the open-loop run faulted: {rec.fault}")
    y = rec.sensors[:, rec.sensor_channels.index(DISPLACEMENT)]
    cmd = rec.commands[:, 0]
    print(f"open-loop run: {u.size} samples ({u.size * dt:.1f} s) in "
          f"{time.monotonic() - t0:.1f} s; displacement {y.min():.6g} .. {y.max():.6g} m")
    lag = params.delay_samples + 1
    fit = fit_lssvm_inverse(cmd, y, segments, lag, amp.command_min_v, amp.command_max_v,
                            n_stops=stops, support_vectors=support_vectors,
                            particles=particles, iterations=iterations, seed=seed,
                            progress=progress)
    m = fit.model
    print(f"LS-SVM inverse: {m.support.shape[0]} support vectors, {m.thresholds.size} stops, "
          f"gamma {m.gamma:.6g}, sigma2 {m.sigma2:.6g}, bias {m.bias:.6g} (normalised); "
          f"PSO + solve {fit.fit_time_s:.1f} s")
    print("  RMS voltage error: " + ", ".join(f"{k} {v:.4f} V" for k, v in fit.rms_v.items()))
    ss = segments["small_signal"]
    plant, res = fit_arx(cmd[ss], y[ss], dt)
    print(f"design plant (ARX on the small-signal segment, dt {dt * 1e3:g} ms): "
          f"A = {plant.a.tolist()}, B = {plant.b.tolist()} m/V, d = {plant.delay}; static "
          f"gain {plant.b.sum() / plant.a.sum():.6g} m/V; residual {res:.4g} m rms")
    c = design_rst(plant, RstDesignParams())
    rep = sensitivity_report(c)
    bad = check_design(c, RstBounds())
    print(f"RST (default rst.*): R = {c.r.tolist()}, S = {c.s.tolist()}; modulus margin "
          f"{rep.modulus_margin:.3f}, delay margin {rep.delay_margin_s * 1e3:.2f} ms, "
          f"phase margin {rep.phase_margin_deg:.1f} deg, gain margin {rep.gain_margin:.2f}, "
          f"max|S_yb| {rep.max_s_yb:.3f}: {'accepted' if not bad else '; '.join(bad)}")
    p1 = save_lssvm_model(
        out / f"{stem}_lssvm_inverse.npz", m, rms_train_v=np.float64(fit.rms_v["train"]),
        rms_validation_v=np.float64(fit.rms_v["validation"]),
        rms_test_v=np.float64(fit.rms_v["test"]), pso_history=fit.pso_history,
        pso_seed=np.int64(seed), pso_particles=np.int64(particles),
        pso_iterations=np.int64(iterations), lag_samples=np.int64(lag),
        fit_time_s=np.float64(fit.fit_time_s), scenario=np.array(scenario),
        overrides=np.array(" ".join(overrides)))
    p2 = save_linear_plant(out / f"{stem}_linear_plant.npz", plant, residual_m=np.float64(res),
                           scenario=np.array(scenario), overrides=np.array(" ".join(overrides)))
    print(f"wrote {p1} and {p2}")
    return {"lssvm_file": p1, "plant_file": p2, "rms_v": fit.rms_v, "accepted": not bad,
            "sample_time_s": dt}


@console_main
def main(argv: list[str] | None = None) -> int:
    """Command line entry point (``hyst_identify_lssvm``)."""
    ap = argparse.ArgumentParser(prog="hyst_identify_lssvm", description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=DEFAULT_SCENARIO,
                    help="scenario whose plant is identified (default %(default)s)")
    ap.add_argument("--set", action="append", default=[], metavar="NODE.KEY=VALUE",
                    help="scenario override (repeatable)")
    add_model_output_arguments(ap, "--models-dir")
    ap.add_argument("--name", default="piezo",
                    help="file stem: <name>_lssvm_inverse.npz, <name>_linear_plant.npz")
    ap.add_argument("--support-vectors", type=int, default=600)
    ap.add_argument("--stops", type=int, default=55)
    ap.add_argument("--particles", type=int, default=30)
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    try:
        res = identify_lssvm(args.scenario, args.set,
                             model_output_dir(args.models_dir, args.install),
                             stem=args.name, support_vectors=args.support_vectors,
                             stops=args.stops, particles=args.particles,
                             iterations=args.iterations, seed=args.seed,
                             progress=not args.no_progress)
    except RuntimeError as e:
        print(f"hyst_identify_lssvm: {e}", file=sys.stderr)
        return 1
    return 0 if res["accepted"] else 2


if __name__ == "__main__":
    raise SystemExit(main())
