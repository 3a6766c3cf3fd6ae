"""Fill the compiled-kernel cache: every scenario's cores run for a few samples.

``ros2_ws/setup.sh`` runs ``python -m hyst_experiments.warm_kernels --prune``
after the colcon build when a Python source changed, so the first run after
set-up loads the compiled kernels of :mod:`hyst_common.jit` from the workspace
cache instead of compiling them (``--prune`` removes the cache folders of
older kernel sources, :func:`hyst_common.jit.prune_kernel_caches`). Every
scenario of ``config/*.yaml`` runs on the batch path
(:func:`hyst_experiments.batch.run_batch`, the functions the nodes call) with
each choice of its controller's ``compensation`` parameter, so every kernel
is compiled for the argument types it is called with: once through the pair's
compiled loop where it has one (:mod:`hyst_experiments.compiled_loop`) and
once through the drivers' per-message methods, as the nodes call them. The
swarm kernel of ``hyst_identify``'s PSO JA fit
(:func:`hyst_controller_node.core.ja_inverse.ja_inverse_sequences`) is warmed too.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from hyst_experiments.batch import run_batch, scenario_cores
from hyst_experiments.compiled_loop import COMPILED_LOOPS
from hyst_experiments.scenarios import CONTROLLER, config_dir, load_scenario
from hyst_common.jit import numba_cache_environment, prune_kernel_caches
from hyst_controller_node.core.ja_inverse import ja_inverse_sequences
from hyst_controller_node.core.registry import controller_variants

#: Samples each scenario runs: enough to reach every branch a run's first samples take.
WARM_SAMPLES = 50


def warm(samples: int = WARM_SAMPLES) -> list[str]:
    """Run every scenario's cores for ``samples`` samples; the scenarios that failed.

    Parameters
    ----------
    samples : int
        Samples per scenario and variant.

    Returns
    -------
    list of str
        ``"<scenario> [<variant>]: <error>"`` for each run that raised.
    """
    failures = []
    for path in sorted(config_dir().glob("*.yaml")):
        controller = load_scenario(str(path)).resolved[CONTROLLER]["controller"]
        for variant in controller_variants(controller):
            overrides = [f"{CONTROLLER}.{variant}"] if variant else []
            try:
                scenario = load_scenario(str(path), overrides)
                sim, ctl, n = scenario_cores(scenario)
                run_batch(sim, ctl, min(samples, n))
                if (type(sim), type(ctl)) in COMPILED_LOOPS:  # and the nodes' calls
                    sim, ctl, n = scenario_cores(scenario)
                    run_batch(sim, ctl, min(samples, n), per_message=True)
            except Exception as exc:  # noqa: BLE001 (reported, the others still warm)
                failures.append(f"{path.stem} [{variant or 'default'}]: {exc}")
    ja_inverse_sequences(np.linspace(0.0, 0.1, samples), np.full((2, 8), 0.5), 1e-3)
    return failures


def main(args: list[str] | None = None) -> int:
    """Command line: ``python -m hyst_experiments.warm_kernels [--samples N] [--prune]``; 1 if a run failed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=WARM_SAMPLES,
                        help=f"samples per scenario (default {WARM_SAMPLES})")
    parser.add_argument("--prune", action="store_true",
                        help="first remove the cache folders compiled from other kernel sources")
    ns = parser.parse_args(args)
    t0 = time.perf_counter()
    if ns.prune:
        for path in prune_kernel_caches():
            print(f"[setup] removed the stale kernel cache {path}")
    failures = warm(ns.samples)
    for line in failures:
        print(f"warm_kernels: {line}", file=sys.stderr)
    print(f"[setup] compiled kernels cached in {numba_cache_environment()} "
          f"({time.perf_counter() - t0:.1f} s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
