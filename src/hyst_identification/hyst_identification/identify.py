"""``hyst_identify``: fit the JA inverse (PSO) and train the NN inverse from the data set.

Reads the characterisation data set (``hyst_characterise`` writes
``bags/latm_characterisation/dataset.npz``), then

* fits the inverse Jiles-Atherton model to the 25 mA run by PSO
  (:mod:`.ja_fit`) and writes ``<models-dir>/latm_ja_inverse.npz``;
* trains the 5-128-1 NN inverse on all runs (:mod:`.nn_train`) and writes
  ``<models-dir>/latm_nn_inverse.npz`` (weights, input and output
  normalisation, loss curves, timings);
* with ``--report DIR``: ``DIR/latm_fit_loops.png`` (both inverses against
  the 25 mA data: the paper's figure 5) and ``DIR/latm_nn_loss.png`` (the
  loss curves).

The model files are what the controller reads (``latm_pi``,
``ja_model_file`` / ``nn_model_file``). They go to a new folder
``./models_<UTC time>`` unless ``--models-dir DIR`` names one or
``--install`` asks for the installed models folder ``src/hyst_bringup/models``
(the committed files the scenarios use; run ``ros2_ws/setup.sh`` after adding
a file there): see :mod:`hyst_identification.model_output`. ``--report-only`` reads
the installed files unless ``--models-dir`` is given.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
import resource

import numpy as np

from hyst_identification.model_output import (INSTALLED_MODELS, add_model_output_arguments,
                                       model_output_dir)
from hyst_experiments.scenarios import bags_root
from hyst_experiments.study.engine import add_scheduler_argument
from hyst_controller_node.core.ja_inverse import (JA_MODEL_KEYS, ja_inverse_sequence,
                                                  load_ja_model, save_ja_model)
from hyst_controller_node.core.nn_inverse import load_nn_model, nn_predict, save_nn_model
from hyst_common.console import console_main

from hyst_identification.dataset import load_dataset
from hyst_identification.ja_fit import SEARCH_SPACE, fit_ja_inverse, run_samples
from hyst_identification.nn_train import dataset_features, run_features, train_nn_inverse

JA_FILE = "latm_ja_inverse.npz"
NN_FILE = "latm_nn_inverse.npz"


def default_models_dir() -> Path:
    """The installed models folder (``src/hyst_bringup/models``): where the committed files are."""
    return INSTALLED_MODELS


def default_dataset() -> Path:
    """The data set ``hyst_characterise`` writes by default."""
    return bags_root() / "latm_characterisation" / "dataset.npz"


def identify_ja(data: dict, out: Path, args: argparse.Namespace) -> Path:
    """PSO fit of the JA inverse; writes its model file."""
    t0 = time.monotonic()
    fit = fit_ja_inverse(data, dispersion_a=args.ja_dispersion_ma * 1e-3, seed=args.seed,
                         particles=args.particles, iterations=args.iterations,
                         scheduler=args.scheduler, workers=args.workers)
    return save_ja_model(
        out / JA_FILE, fit.model, loss_rms_a=np.float64(fit.loss_a),
        pso_history=fit.pso.history, pso_evaluations=np.int64(fit.pso.evaluations),
        pso_seed=np.int64(args.seed), pso_particles=np.int64(args.particles),
        fit_dispersion_a=np.float64(fit.dispersion_a), fit_decimate=np.int64(fit.decimate),
        fit_max_step=np.float64(fit.max_step), fit_time_s=np.float64(time.monotonic() - t0),
        search_low=np.array([SEARCH_SPACE[k][0] for k in JA_MODEL_KEYS]),
        search_high=np.array([SEARCH_SPACE[k][1] for k in JA_MODEL_KEYS]),
        search_log=np.array([SEARCH_SPACE[k][2] for k in JA_MODEL_KEYS]))


def identify_nn(data: dict, out: Path, args: argparse.Namespace) -> Path:
    """Training of the NN inverse; writes its model file."""
    x, y = dataset_features(data)  # features of every sample, at the full rate
    d = max(1, args.nn_decimate)
    x, y = x[::d], y[::d]  # then every d-th row (the lags stay one and two samples)
    tr = train_nn_inverse(x, y, seed=args.seed, max_epochs=args.max_epochs,
                          patience=args.patience, block=max(1, 2500 // d))
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux
    return save_nn_model(
        out / NN_FILE, tr.model, train_loss=tr.train_loss, val_loss=tr.val_loss,
        best_epoch=np.int64(tr.best_epoch), test_rms_a=np.float64(tr.test_rms_a),
        train_time_s=np.float64(tr.train_time_s),
        seconds_per_epoch=np.float64(tr.seconds_per_epoch), samples=np.int64(len(y)),
        runs=np.int64(len(data["run_start"])),
        run_frequency_hz=np.asarray(data["run_frequency_hz"], float),
        amplitude_levels_a=np.unique(np.asarray(data["amplitude_a"], float)),
        train_peak_rss_mib=np.float64(peak_mib), nn_decimate=np.int64(d),
        max_epochs=np.int64(args.max_epochs), patience=np.int64(args.patience),
        seed=np.int64(args.seed))


def plot_fit(data: dict, ja_file: Path, nn_file: Path, out: Path,
             dispersion_a: float = 0.025) -> Path:
    """Both inverses against one run (the paper's figure 5): current against angle."""
    # heavy import: matplotlib, only to draw
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    part = run_samples(data, dispersion_a)
    angle, current = data["angle"][part], data["current"][part]
    ja = load_ja_model(ja_file)
    i_ja = ja_inverse_sequence(angle, ja, 1e-3)

    i_nn = nn_predict(load_nn_model(nn_file), run_features(angle))
    last = slice(-10000, None)  # the last 1 Hz period at the largest amplitude
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    for ax, sl, title in ((axes[0], slice(None), "whole run"),
                          (axes[1], last, "last period, zoom on the reversal")):
        ax.plot(np.degrees(angle[sl]), 1e3 * current[sl], "k.", ms=1, label="data (clamp)")
        ax.plot(np.degrees(angle[sl]), 1e3 * i_ja[sl], lw=0.8, label="JA inverse")
        ax.plot(np.degrees(angle[sl]), 1e3 * i_nn[sl], lw=0.8, label="NN inverse")
        ax.set_xlabel("angle (encoder) [deg]")
        ax.set_ylabel("current [mA]")
        ax.set_title(title)
        ax.grid(True, lw=0.3)
    axes[1].set_xlim(14, 21)
    axes[1].set_ylim(150, 520)
    axes[0].legend()
    fig.suptitle(f"Inverse models on the {1e3 * dispersion_a:g} mA data set "
                 "(cf. ja_nn paper fig. 5)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_losses(nn_file: Path, out: Path) -> Path:
    """Training and validation loss per epoch of the NN inverse."""
    # heavy import: matplotlib, only to draw
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with np.load(nn_file) as f:
        train, val, best = f["train_loss"], f["val_loss"], int(f["best_epoch"])
    fig, ax = plt.subplots(figsize=(6, 3.6))
    epochs = np.arange(1, train.size + 1)
    ax.semilogy(epochs, train, label="training")
    ax.semilogy(epochs, val, label="validation")
    ax.axvline(best, color="k", lw=0.6, ls="--", label=f"kept (epoch {best})")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE (normalised current)")
    ax.grid(True, lw=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_identify", description=__doc__.split("\n\n")[0])
    p.add_argument("--dataset", type=Path, help="characterisation data set (.npz; default "
                   "bags/latm_characterisation/dataset.npz)")
    add_model_output_arguments(p, "--models-dir")
    p.add_argument("--only", choices=("ja", "nn"), help="identify one model only")
    p.add_argument("--seed", type=int, default=0, help="seed of PSO and training")
    p.add_argument("--ja-dispersion-ma", type=float, default=25.0,
                   help="run the JA inverse is fitted to (default 25)")
    p.add_argument("--particles", type=int, default=40, help="PSO swarm size")
    p.add_argument("--iterations", type=int, default=150, help="PSO iterations (default 150)")
    p.add_argument("--max-epochs", type=int, default=60, help="NN epoch cap")
    p.add_argument("--patience", type=int, default=6, help="NN early-stopping patience")
    p.add_argument("--nn-decimate", type=int, default=1,
                   help="train the NN on every N-th sample (features built at the full rate; "
                   "default 1: all)")
    add_scheduler_argument(p)  # where the PSO's particles run, one task each
    p.add_argument("--report", type=Path, metavar="DIR", help="write the figures to DIR")
    p.add_argument("--report-only", action="store_true",
                   help="no identification: the figures of the model files there are")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_identify``."""
    args = build_parser().parse_args(argv)
    dataset = args.dataset or default_dataset()
    if not dataset.exists():
        print(f"hyst_identify: no data set {dataset}; run hyst_characterise first",
              file=sys.stderr)
        return 2
    try:
        data = load_dataset(dataset)
    except ValueError as e:
        print(f"hyst_identify: {e}", file=sys.stderr)
        return 2
    if args.report_only:
        out = args.models_dir or default_models_dir()
    else:
        out = model_output_dir(args.models_dir, args.install)
        print(f"hyst_identify: model files into {out}", file=sys.stderr)
    t0 = time.monotonic()
    if args.only in (None, "ja") and not args.report_only:
        print(f"hyst_identify: {identify_ja(data, out, args)}", file=sys.stderr)
    if args.only in (None, "nn") and not args.report_only:
        print(f"hyst_identify: {identify_nn(data, out, args)}", file=sys.stderr)
    if args.report:
        for path in (plot_fit(data, out / JA_FILE, out / NN_FILE,
                              args.report / "latm_fit_loops.png"),
                     plot_losses(out / NN_FILE, args.report / "latm_nn_loss.png")):
            print(f"hyst_identify: figure {path}", file=sys.stderr)
    print(f"hyst_identify: done in {time.monotonic() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
