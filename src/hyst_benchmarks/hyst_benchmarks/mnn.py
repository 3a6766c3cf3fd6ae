"""``hyst_benchmark_mnn``: per-step cost of the MNN current compensator (forward plus update).

Steps a :class:`~hyst_controller_node.core.mnn.MnnCompensator` of one net
(the force loop's) and of two nets (the stage loop's, one per actuator)
with force demands and measured forces
that keep the update active (a 50 N/s ramp with a load-cell-sized error),
after a warm-up, and prints the median over repeats of the mean cost per
``step`` plus ``norms`` call (what a controller sample does) in
microseconds, for a few hidden layer sizes (the default ``l = 40`` first).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from hyst_controller_node.core.mnn import MnnCompensator, MnnParams
from hyst_common.console import console_main


def step_cost_us(hidden_units: int, steps: int, repeats: int, nets: int = 1) -> float:
    """Median over ``repeats`` of the mean wall time of one ``step`` plus ``norms`` [us].

    Parameters
    ----------
    hidden_units : int
        Hidden units ``l`` of each net.
    steps, repeats : int
        Steps per repeat and repeats.
    nets : int
        Nets stepped together (1: the force loop's, 2: the stage loop's).
    """
    dt = 0.5e-3
    comp = MnnCompensator(MnnParams(hidden_units=hidden_units), 3.0, nets)

    def step(k: int, f: float, f_m: float, i_d: float) -> None:
        comp.step(k * dt, (f,) * nets, (f_m,) * nets, (i_d,) * nets)
        comp.norms()
    for k in range(1000):
        step(k, 50.0, 49.9, 1.4)
    costs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(steps):
            f = 20.0 + 0.025 * k
            step(k, f, f - 0.05, 1.0)
        costs.append((time.perf_counter() - t0) / steps * 1e6)
    return statistics.median(costs)


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_benchmark_mnn``."""
    p = argparse.ArgumentParser(prog="hyst_benchmark_mnn", description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=20000, help="steps per repeat")
    p.add_argument("--repeats", type=int, default=5, help="repeats (the median is printed)")
    p.add_argument("--hidden-units", type=int, nargs="+", default=[40, 10, 128])
    p.add_argument("--nets", type=int, nargs="+", default=[1, 2],
                   help="nets stepped together (1: the force loop's; 2: the stage's)")
    args = p.parse_args(argv)
    print("MNN compensator, forward plus update plus norms per step (median of "
          f"{args.repeats} x {args.steps} steps):")
    for n in args.nets:
        for l in args.hidden_units:
            print(f"  nets = {n}, l = {l:4d}: "
                  f"{step_cost_us(l, args.steps, args.repeats, n):7.2f} us/step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
