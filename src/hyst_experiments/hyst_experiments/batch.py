"""The batch path: the plant and controller cores in one loop, no ROS.

:func:`run_batch` does exactly what the lockstep node graph does per sample
(measure, convert the stamp, select the controller's channels by name, step
the controller, advance the plant), so a bag recorded through the graph and
the arrays returned here hold the same numbers, bit for bit. Sweeps and
tests use it where the ROS transport is not under study. The rows go
straight into the record's arrays, allocated once for the whole run.

A pair with a compiled loop (:data:`hyst_experiments.compiled_loop.COMPILED_LOOPS`:
the LATM with ``latm_pi``, the hysteretic stage with ``lssvm_loop``) runs
every sample inside it, over the same kernels its drivers call; every other pair runs a plain Python loop over the
drivers' ``measure``, ``truth``, ``step`` and ``advance``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hyst_experiments.compiled_loop import COMMAND_OK, COMPILED_LOOPS
from hyst_experiments.scenarios import CONTROLLER, PLANT, Scenario
from hyst_controller_node.core.registry import CONTROLLERS
from hyst_common.stamps import ns_to_s
from hyst_plant_node.core.registry import PLANT_MODELS
from hyst_plant_node.core.simulator import NOISE_BLOCK


@dataclass(frozen=True)
class LoopRecord:
    """The samples of one closed-loop run, one row per sample.

    Attributes
    ----------
    t_ns : ndarray of int64
        Sample times [ns].
    sensors, truth, commands, internals : ndarray
        Channel vectors per sample, columns named by the ``*_channels``.
    sensor_channels, truth_channels, command_channels, internal_channels : tuple of str
        Column names.
    fault : str or None
        Why the plant entered its safe state, if it did.
    """

    t_ns: np.ndarray
    sensors: np.ndarray
    truth: np.ndarray
    commands: np.ndarray
    internals: np.ndarray
    sensor_channels: tuple[str, ...]
    truth_channels: tuple[str, ...]
    command_channels: tuple[str, ...]
    internal_channels: tuple[str, ...]
    fault: str | None


def run_batch(sim: Any, controller: Any, n_samples: int, *, truth: bool = True,
              per_message: bool = False) -> LoopRecord:
    """Run plant and controller cores in lockstep for ``n_samples`` samples.

    Parameters
    ----------
    sim : object
        A fresh plant simulator (see :mod:`hyst_plant_node.core.registry`).
    controller : object
        A controller driver (``step(t, y) -> (u, internals)``,
        ``sensor_channels``, ``command_channels``, ``internal_channels``).
    n_samples : int
        Samples to run; the run stops earlier if the plant enters its safe
        state.
    truth : bool, optional
        Record the plant's truth (default). ``False`` skips ``sim.truth()``
        (a read-only view of the state: the other records do not change) and
        leaves ``truth`` with no rows, for sweeps that only need the sensors
        and the controller's internals.
    per_message : bool, optional
        Step the drivers' per-message methods (what the nodes call) even
        where the pair has a compiled loop: the same kernels and records,
        one call per sample; for filling the kernel cache of the nodes'
        calls and for checking the compiled loop. Default False.
    """
    index = [sim.sensor_channels.index(c) for c in controller.sensor_channels]
    select = None if index == list(range(len(sim.sensor_channels))) else np.array(index)
    t = np.empty(n_samples, dtype=np.int64)
    ys = np.empty((n_samples, len(sim.sensor_channels)))
    zs = np.empty((n_samples if truth else 0, len(sim.truth_channels)))
    us = np.empty((n_samples, len(controller.command_channels)))
    ws = np.empty((n_samples, len(controller.internal_channels)))
    loop = None if per_message else COMPILED_LOOPS.get((type(sim), type(controller)))
    if loop is None:
        n = _python_loop(sim, controller, select, t, ys, zs, us, ws)
    else:
        n = _compiled_loop(loop, sim, controller, select, t, ys, zs, us, ws)
    return _record(sim, controller, t[:n], ys[:n], zs[:n], us[:n], ws[:n])


def _python_loop(sim: Any, controller: Any, select: np.ndarray | None, t: np.ndarray,
                 ys: np.ndarray, zs: np.ndarray, us: np.ndarray, ws: np.ndarray) -> int:
    """The loop over the drivers' methods (pairs without a compiled loop); rows filled."""
    measure, advance, step = sim.measure, sim.advance, controller.step
    read_truth = sim.truth if zs.shape[0] else None
    n, n_samples = 0, t.shape[0]
    while n < n_samples:
        t_ns = sim.t_ns
        y = measure()
        if read_truth is not None:
            zs[n] = read_truth()
        u, w = step(ns_to_s(t_ns), y if select is None else y[select])
        t[n] = t_ns
        ys[n] = y
        us[n] = u
        ws[n] = w
        n += 1
        advance(u)
        if sim.safe_state:
            break
    return n


def _compiled_loop(loop: Any, sim: Any, controller: Any, select: np.ndarray | None,
                   t: np.ndarray, ys: np.ndarray, zs: np.ndarray, us: np.ndarray,
                   ws: np.ndarray) -> int:
    """The pair's compiled loop (:mod:`.compiled_loop`), one noise block per call; rows filled.

    The simulator's noise, delay line, safe state and fault text are its
    own: its generator is drawn by its own method, the ring buffer goes back
    into its delay line and a bad command is worded by its own check.
    """
    pending = sim.delay_line()
    delay = pending.shape[0]
    columns = np.zeros(0, dtype=np.int64) if select is None else select.astype(np.int64)
    command_min, command_max = sim.command_range
    n, n_samples, head = 0, t.shape[0], 0
    while n < n_samples:  # one noise block per call, drawn as the simulator draws it
        k = sim.k
        noise, block_start = sim.noise_block(k)
        n, k_next, head, reason, _ = loop(
            sim.state, sim.kernel_constants, controller.kernel_state,
            controller.kernel_constants, k, sim.dt_ns, noise, block_start, columns,
            command_min, command_max, bool(sim.safe_state), pending, head, t, ys, zs,
            us, ws, n, min(n_samples, n + block_start + NOISE_BLOCK - k))
        if reason != COMMAND_OK:  # the simulator's own check words the fault
            sim.k = k_next - 1  # the sample the bad command answered
            sim.reject_command(us[n - 1])
        sim.k = k_next
        if sim.safe_state:
            break
    sim.set_delay_line(np.roll(pending, -head, axis=0))
    return n


def _record(sim: Any, controller: Any, t_ns: np.ndarray, sensors: np.ndarray,
            truth: np.ndarray, commands: np.ndarray, internals: np.ndarray) -> LoopRecord:
    return LoopRecord(
        t_ns=t_ns, sensors=sensors, truth=truth, commands=commands, internals=internals,
        sensor_channels=tuple(sim.sensor_channels), truth_channels=tuple(sim.truth_channels),
        command_channels=tuple(controller.command_channels),
        internal_channels=tuple(controller.internal_channels), fault=sim.fault)


def scenario_plant(scenario: Scenario) -> tuple[Any, Any]:
    """A fresh plant simulator of a scenario and the parameter set it was built from."""
    plant = PLANT_MODELS[scenario.resolved[PLANT].get("plant", "reluctance")]
    params = scenario.parameter_set(PLANT, plant.params)
    return plant.simulator(params), params


def scenario_cores(scenario: Scenario) -> tuple[Any, Any, int]:
    """A fresh plant simulator, controller driver and sample count for a scenario."""
    sim, _ = scenario_plant(scenario)
    controller = CONTROLLERS[scenario.resolved[CONTROLLER]["controller"]]
    return (sim, controller.driver(scenario.parameter_set(CONTROLLER, controller.params)),
            sim.n_samples)
