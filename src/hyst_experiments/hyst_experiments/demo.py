"""``hyst_demo``: the bench's point in one command (what ``make demo`` runs).

It runs the example-2 stage move of liu2014 (scenario
``reluctance_stage_move``: a jerk-limited 350 um move of a 10 kg stage
between two EI actuators, lockstep, three processes) twice with
``hyst_experiment``, first without hysteresis compensation and then with
the adaptive MNN current compensator (``--compensation mnn``), one run
after the other. Both summaries are computed from the two bags
(:func:`hyst_experiments.summary.summarize` and
:func:`hyst_experiments.analysis.reluctance.stage_move_metrics`) and printed
side by side with their ratio (without / with). One figure in the style of
the paper's figures 10-13 (reference, tracking error of both runs, zooms on
the constant-velocity and the stop segments;
:func:`hyst_experiments.analysis.reluctance.plot_stage_move`) is written into
the bags folder next to the two bags, and its path is printed.

Each run's own output (node logs, its summary) is kept and shown only when
that run fails; after an invalid scenario or parameter, or a stop by a
signal, the second run is not made. Exit code: 0 when both runs finished; otherwise the first
failing run's ``hyst_experiment`` exit code (1 failure, 2 invalid scenario
or parameter, 3 safe stop, 4 command timeout, 130/143 stopped by a
signal), after the lines of what was recorded.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from hyst_experiments.analysis import reluctance as stage_analysis
from hyst_recorder.bag.reader import bag_parameters
from hyst_experiments.scenarios import bags_root
from hyst_experiments.summary import summarize
from hyst_common.console import console_main

#: The demo's scenario: example 2 of liu2014 (experiment type ``stage_move``).
SCENARIO = "reluctance_stage_move"
#: (label, ``--compensation``) of the two runs, in run order.
RUNS = (("without MNN", "none"), ("with MNN", "mnn"))
#: Exit code of a demo whose runs left no bag to compare.
EXIT_FAILURE = 1
#: Runner exit codes after which the second run is not made: invalid scenario or
#: parameter (the second run has the same ones), stopped by SIGINT or SIGTERM.
STOP_CODES = (2, 130, 143)


@dataclass(frozen=True)
class DemoRow:
    """One line of the side-by-side table.

    Attributes
    ----------
    label : str
        What the line shows, with its unit.
    key : str
        Key of the value in :func:`run_figures`.
    scale : float
        Factor from the SI value to the unit of ``label``.
    digits : int
        Decimals shown.
    """

    label: str
    key: str
    scale: float = 1e6
    digits: int = 3


#: The table: the generic summary's error figures, then the paper's segments.
ROWS = (
    DemoRow("max |error| [um]", "max_abs_error_m"),
    DemoRow("RMS error [um]", "rms_error_m"),
    DemoRow("max |error| after the move [um]", "max_abs_error_stop_m"),
    DemoRow("final |error| [um]", "final_abs_error_m"),
    DemoRow("max |error| constant velocity [um]", "max_abs_error_constant_velocity_m"),
    DemoRow("max |error| acceleration [um]", "max_abs_error_acceleration_m"),
    DemoRow("max |error| deceleration [um]", "max_abs_error_deceleration_m"),
    DemoRow("settled to 1 um after the move [ms]", "stop_settling_after_segment_start_s",
            1e3, 1),
)


def run_figures(bag: Path) -> dict[str, Any]:
    """The figures of one stage-move bag the demo shows (SI units).

    The generic summary (state, steps, tracking error over the run) and the
    stage-move metrics (per segment, settling) are both computed from the
    bag alone.
    """
    exp = bag_parameters(bag).get("hyst_experiment", {})
    summary = summarize(bag, exp["tracking_reference"], exp["tracking_output"],
                        exp["tracking_unit"])
    stage = stage_analysis.stage_move_metrics(bag)
    return {"bag": str(bag), "state": summary.state, "fault": summary.fault,
            "steps": summary.steps, "commands": summary.commands,
            "loop_wall_s": summary.loop_wall_s,
            "max_abs_error_m": summary.max_abs_error, "rms_error_m": summary.rms_error,
            "final_abs_error_m": summary.final_abs_error,
            **{k: v for k, v in stage.items() if k.startswith("max_abs_error_")
               or k.endswith("_settling_after_segment_start_s")}}


def ratio(without: float | None, with_: float | None) -> float | None:
    """``without / with``; None when either is missing or ``with`` is 0."""
    if without is None or with_ is None or with_ == 0 or math.isnan(without / with_):
        return None
    return without / with_


def side_by_side(figures: Sequence[dict[str, Any]], labels: Sequence[str]) -> str:
    """The two runs' figures as a table with the ratio (first / second run)."""
    def cell(v: float | None, row: DemoRow) -> str:
        return "not settled" if v is None else f"{v * row.scale:.{row.digits}f}"

    head = ["", *labels, "ratio"]
    body = [["state", *(f["state"] + (f" ({f['fault']})" if f["fault"] else "")
                        for f in figures), ""],
            ["samples, commands", *(f"{f['steps']}, {f['commands']}" for f in figures), ""]]
    for row in ROWS:
        a, b = (f.get(row.key) for f in figures)
        r = ratio(a, b)
        body.append([row.label, cell(a, row), cell(b, row), "-" if r is None else f"{r:.1f}"])
    widths = [max(len(line[i]) for line in [head, *body]) for i in range(len(head))]
    lines = ["  ".join([line[0].ljust(widths[0])]
                      + [c.rjust(w) for c, w in zip(line[1:], widths[1:])]).rstrip()
             for line in [head, *body]]
    return "\n".join(lines)


class ExperimentRunner:
    """Makes ``hyst_experiment`` runs of :data:`SCENARIO`, one at a time (a context manager).

    While it is open, SIGINT and SIGTERM go on to the run in progress (which
    finishes its bag and exits with 130 or 143) and the first one is kept
    in :attr:`signum`, so no further run starts.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._proc: subprocess.Popen | None = None
        self._old: dict[int, Any] = {}

    def _forward(self, signum: int, frame: Any) -> None:
        if self.signum is None:
            self.signum = signum
        if self._proc is not None and self._proc.poll() is None:
            self._proc.send_signal(signum)

    def __enter__(self) -> "ExperimentRunner":
        self._old = {s: signal.signal(s, self._forward) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc: object) -> None:
        for s, handler in self._old.items():
            signal.signal(s, handler)
        self._old = {}

    def __call__(self, compensation: str, bags_dir: Path, run_name: str,
                 overrides: Sequence[str]) -> tuple[int, str]:
        """One run; its exit code and its output (node logs and the runner's summary).

        The output is returned, not printed, so the demo shows it only for a
        run that failed.
        """
        cmd = [sys.executable, "-m", "hyst_experiments.runner", SCENARIO,
               "--compensation", compensation, "--bags-dir", str(bags_dir),
               "--run-name", run_name]
        for o in overrides:
            cmd += ["--set", o]
        with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True) as proc:
            self._proc = proc
            try:
                output, _ = proc.communicate()
            finally:
                self._proc = None
        # killed by a signal before the runner took it over: as a shell reports it
        code = proc.returncode if proc.returncode >= 0 else 128 - proc.returncode
        return code, output


def _figures_or_error(bag: Path) -> dict[str, Any]:
    try:
        return run_figures(bag)
    except (KeyError, ValueError, IndexError) as e:  # a bag without the samples to compare
        return {"bag": str(bag), "error": f"{type(e).__name__}: {e}"}


def demo(bags_dir: Path, overrides: Sequence[str] = (),
         log: Callable[[str], None] = print) -> tuple[int, dict[str, Any]]:
    """Run both cases, compare them from their bags, write the figure.

    Parameters
    ----------
    bags_dir : Path
        Folder of the two bags and of the figure.
    overrides : sequence of str
        ``NODE.PARAM=VALUE`` given to both runs.
    log : callable
        Where the progress lines go.

    Returns
    -------
    code : int
        0, or the first failing run's exit code (128 + the signal when the
        demo was stopped).
    result : dict
        ``exit_codes`` (label -> code of every run made), ``runs`` (label ->
        :func:`run_figures` of every run that left a bag, or ``bag`` and
        ``error`` when its bag has nothing to compare), ``figure`` (the PNG,
        "" unless both bags have figures).
    """
    bags_dir = Path(bags_dir).resolve()
    bags_dir.mkdir(parents=True, exist_ok=True)
    base = f"{SCENARIO}_{time.strftime('%Y%m%d_%H%M%S')}"
    stem, i = base, 1
    while any((bags_dir / f"{stem}_{c}").exists() for _, c in RUNS):
        i += 1
        stem = f"{base}_{i}"
    codes: dict[str, int] = {}
    bags: dict[str, Path] = {}
    with ExperimentRunner() as run:
        for label, comp in RUNS:
            t0 = time.monotonic()
            code, output = run(comp, bags_dir, f"{stem}_{comp}", overrides)
            codes[label] = code
            bag = bags_dir / f"{stem}_{comp}"
            written = (bag / "metadata.yaml").exists()
            log(f"{label:<12} {bag if written else 'no bag'} (exit code {code}, "
                f"{time.monotonic() - t0:.1f} s)")
            if code != 0:
                log(f"--- output of the run {label} ---\n{output.rstrip()}\n---")
            if written:
                bags[label] = bag
            if code in STOP_CODES or run.signum is not None:
                break
    failed = next((c for c in codes.values() if c != 0), 0)
    if not failed and run.signum is not None:
        failed = 128 + int(run.signum)
    runs = {label: _figures_or_error(bag) for label, bag in bags.items()}
    result: dict[str, Any] = {"exit_codes": codes, "runs": runs, "figure": ""}
    if len(runs) == len(RUNS) and not any("error" in f for f in runs.values()):
        figure = stage_analysis.plot_stage_move(
            bags, bags_dir, f"{stem}_none_vs_mnn",
            title=f"{SCENARIO}: without and with the MNN compensator")[0]
        result["figure"] = str(figure)
    elif not failed:
        failed = EXIT_FAILURE
    return failed, result


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(prog="hyst_demo", description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bags-dir", type=Path,
                   help="folder of the two bags and the figure (default: bags/)")
    p.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                   help="override a parameter of both runs, e.g. hyst_plant.seed=3 "
                        "(repeatable)")
    p.add_argument("--json", action="store_true",
                   help="print the figures (SI units) as JSON instead of the table")
    return p


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_demo``; the exit codes are in the module docstring."""
    args = build_parser().parse_args(argv)
    t0 = time.monotonic()
    log = (lambda line: print(line, file=sys.stderr)) if args.json else print
    code, result = demo(args.bags_dir or bags_root(), args.set, log=log)
    result["wall_total_s"] = time.monotonic() - t0
    if args.json:
        print(json.dumps(result, indent=2))
        return code
    labels = [label for label, _ in RUNS]
    for label, figures in result["runs"].items():
        if "error" in figures:
            print(f"{label:<12} nothing to compare in {figures['bag']}: {figures['error']}")
    if result["figure"]:
        print()
        print(f"{SCENARIO}: example 2 of liu2014, tracking error r - x (true position); "
              "ratio = without / with")
        print(side_by_side([result["runs"][k] for k in labels], labels))
        print()
        print(f"figure            {result['figure']}")
    print(f"total wall time   {result['wall_total_s']:.1f} s")
    return code


if __name__ == "__main__":
    sys.exit(main())
