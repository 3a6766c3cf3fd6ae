"""``hyst_benchmark_lssvm``: per-step cost of the ``lssvm_loop`` controller and of its parts.

Steps, on a 1 Hz sine reference with a measurement that follows it, after a
warm-up, and prints the median over repeats of the mean wall time per call
in microseconds:

* the LS-SVM feedforward alone (:meth:`LssvmInverse.step_measured`), with
  the installed model file (its support-vector count and stop count printed)
  and with subsampled copies of it (fewer support vectors), to show how the
  cost scales;
* the incremental PID and the RST law alone;
* the whole controller step (``lssvm_loop`` with ``law: rst`` and ``pid``).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from typing import Callable

import numpy as np

from hyst_controller_node.core.incremental_pid import (INCREMENTAL_PID_ZERO_STATE,
                                                       IncrementalPidGains,
                                                       incremental_pid_step)
from hyst_controller_node.core.lssvm import LssvmInverse, load_lssvm_model
from hyst_controller_node.core.lssvm_loop import LssvmLoop, LssvmLoopParams
from hyst_controller_node.core.rst import (RstDesignParams, design_rst, load_linear_plant,
                                           rst_step, rst_zero_state)
from hyst_common.console import console_main


def _cost_us(step: Callable[[int], None], steps: int, repeats: int) -> float:
    for k in range(500):
        step(k)
    costs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(steps):
            step(k)
        costs.append((time.perf_counter() - t0) / steps * 1e6)
    return statistics.median(costs)


def _y(k: int) -> float:
    return 17.5e-6 + 10e-6 * math.sin(2.0 * math.pi * k * 0.002)


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_benchmark_lssvm``."""
    p = argparse.ArgumentParser(prog="hyst_benchmark_lssvm", description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=5000, help="steps per repeat")
    p.add_argument("--repeats", type=int, default=5, help="repeats (the median is printed)")
    args = p.parse_args(argv)
    defaults = LssvmLoopParams()
    model = load_lssvm_model(defaults.model_file)
    n_sv, n_stop = model.support.shape[0], model.thresholds.size
    print(f"per-step cost, median of {args.repeats} x {args.steps} steps:")
    for n in sorted({n_sv, n_sv // 2, n_sv // 4}, reverse=True):
        idx = np.linspace(0, n_sv - 1, n).round().astype(int)
        inv = LssvmInverse(model._replace(support=model.support[idx], alpha=model.alpha[idx]))
        inv.prime(_y(0))
        c = _cost_us(lambda k: inv.step_measured(_y(k), _y(k + 2)), args.steps, args.repeats)
        tag = " (installed model)" if n == n_sv else " (cost only: subsampled copy)"
        print(f"  LS-SVM feedforward, {n:4d} support vectors x {n_stop + 1} features"
              f"{tag}: {c:7.2f} us")
    gains = IncrementalPidGains()
    state = [INCREMENTAL_PID_ZERO_STATE]

    def pid(k: int) -> None:
        state[0], _ = incremental_pid_step(state[0], 1e-9, gains, 0.002, -20.0, 120.0)

    print(f"  incremental PID: {_cost_us(pid, args.steps, args.repeats):7.2f} us")
    rst = design_rst(load_linear_plant(defaults.plant_model_file), RstDesignParams())
    rstate = [rst_zero_state(rst)]

    def rst_law(k: int) -> None:
        rstate[0], _ = rst_step(rstate[0], _y(k), _y(k) - 1e-9, rst, -20.0, 120.0)

    print(f"  RST law (deg R = {rst.r.size - 1}, deg S = {rst.s.size - 1}): "
          f"{_cost_us(rst_law, args.steps, args.repeats):7.2f} us")
    for law in ("rst", "pid"):
        ctl = LssvmLoop(LssvmLoopParams(law=law))
        y = np.zeros(1)

        def whole(k: int) -> None:
            y[0] = _y(k)
            ctl.step(k * 0.002, y)

        print(f"  lssvm_loop step, law {law}: {_cost_us(whole, args.steps, args.repeats):7.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
