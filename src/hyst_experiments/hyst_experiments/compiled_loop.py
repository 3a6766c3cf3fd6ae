"""The batch path's closed loop compiled: every sample of a run inside one kernel.

:func:`closed_loop` is the loop of :func:`hyst_experiments.batch.run_batch`
(measure, truth, select the controller's channels, control, check the
command, delay line, integrate) over the plant's and the controller's own
kernels, the ones their drivers call per message in the nodes: the same
compiled functions on the same state arrays, so the records are the node
graph's, bit for bit, and no algorithm is written twice.

Shape. One loop, written once, takes the four kernels as arguments
(``plant_output(x, w, pc) -> y``, ``plant_truth(x, pc) -> z``,
``plant_advance(x, u, pc)``, ``controller_step(t, y, cs, cc, u, w)``, with
the plant's state ``x`` and constants ``pc``, the controller's state ``cs``
and constants ``cc``). Each pair has one entry kernel (:data:`COMPILED_LOOPS`)
that names its four kernels and calls :func:`closed_loop` with them;
:func:`closed_loop` is inlined (``@kernel(inline=True)``), so its body
is compiled into the entry with the arguments bound to the pair's kernels:
direct calls, and an entry whose own arguments are only arrays, tuples and
numbers, which numba caches on disk like every other kernel. (Passing the
kernels as numba first-class function arguments of a cached loop was the
first try: numba keys such a compilation on the dispatchers' identity, and
kernels that allocate then make it uncacheable, so the loop was compiled
again in every process.) A pair costs its entry, not a copy of
the loop. A driver takes part by holding its state and constants as arrays
(``sim.state``, ``sim.kernel_constants``; ``controller.kernel_state``,
``controller.kernel_constants``), the arrays its own per-message methods
pass to the same kernels.

What stays in Python (``run_batch``): the noise (the simulator's own
:meth:`~hyst_plant_node.core.simulator.SampledPlant.noise_block`, one block of
:data:`~hyst_plant_node.core.simulator.NOISE_BLOCK` samples per call of the
kernel, so the generator is drawn in the same order and to the same point),
the delay line handed over as a ring buffer, and the fault text: the kernel
stops at a bad command and returns its sample and a reason code, and the
simulator's own check builds the text.

Pairs that run compiled: ``plant: latm`` with ``controller: latm_pi`` (every
feedforward, both hysteresis models) and ``plant: hysteretic_stage`` with
``controller: lssvm_loop`` (every law, feedforward and memory input, every
hysteresis model, creep on or off). The command check takes the simulator's
``command_range`` (the stage's asymmetric ``[command_min_v, command_max_v]``).
Every other pair runs the Python loop of ``run_batch`` over its driver's
methods.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from hyst_common.jit import kernel
from hyst_controller_node.core.lssvm_loop import LssvmLoop, lssvm_loop_step
from hyst_controller_node.core.pi_feedforward import LatmPiController, latm_pi_step
from hyst_plant_node.core.hysteretic_stage import (HystereticStageSimulator, stage_advance,
                                                   stage_measure, stage_truth_of)
from hyst_plant_node.core.latm import LatmSimulator, latm_advance, latm_measure, latm_truth_of

#: Reason codes of :func:`closed_loop`: no bad command, a non-finite entry, an entry
#: beyond the voltage limit.
COMMAND_OK, COMMAND_NOT_FINITE, COMMAND_OUTSIDE_LIMIT = range(3)


@kernel(inline=True)
def closed_loop(plant_output: Callable, plant_truth: Callable, plant_advance: Callable,
                controller_step: Callable, plant_state: np.ndarray, plant_constants: tuple,
                controller_state: tuple, controller_constants: tuple, k: int, dt_ns: int,
                noise: np.ndarray, noise_start: int, select: np.ndarray, command_min: float,
                command_max: float, safe: bool, pending: np.ndarray, head: int, t_ns: np.ndarray,
                sensors: np.ndarray, truth: np.ndarray, commands: np.ndarray,
                internals: np.ndarray, start: int, stop: int
                ) -> tuple[int, int, int, int, int]:
    """Rows ``start`` to ``stop`` of a run's records, from sample ``k`` on.

    Parameters
    ----------
    plant_output, plant_truth, plant_advance, controller_step : kernel
        The pair's kernels (module docstring).
    plant_state, plant_constants, controller_state, controller_constants
        Their state (advanced in place) and constants.
    k : int
        Sample index of row ``start``.
    dt_ns : int
        Sample time, ns.
    noise : numpy.ndarray, shape (NOISE_BLOCK, n_sensors)
        Standard normal draws of the samples from ``noise_start`` on (zeros
        when the noise is off); rows ``start`` to ``stop`` lie within it.
    noise_start : int
        Sample index of the first row of ``noise``.
    select : numpy.ndarray of int
        The sensor columns the controller reads, in its order (empty: all).
    command_min, command_max : float
        The accepted range of every command entry, V (the simulator's
        ``command_range``).
    safe : bool
        The plant is in its safe state (0 V on every amplifier).
    pending : numpy.ndarray, shape (delay_samples, n_commands)
        The delay line as a ring buffer, oldest command at ``head``.
    head : int
        Index of the oldest command in ``pending``.
    t_ns, sensors, truth, commands, internals : numpy.ndarray
        The records, written in place (``truth`` with no rows: not recorded).
    start, stop : int
        Rows to fill.

    Returns
    -------
    row, k, head, reason, channel : int
        The next row to fill and its sample, the ring's head, and the
        :data:`COMMAND_OK` ... :data:`COMMAND_OUTSIDE_LIMIT` code and
        command channel of a bad command (the loop stops after the sample
        that entered or found the safe state).
    """
    zero = np.zeros(commands.shape[1])
    record_truth = truth.shape[0] > 0
    delay = pending.shape[0]
    reason, channel = COMMAND_OK, -1
    row = start
    while row < stop:
        y = plant_output(plant_state, noise[k - noise_start], plant_constants)
        if record_truth:
            truth[row] = plant_truth(plant_state, plant_constants)
        u = commands[row]
        t = k * dt_ns
        controller_step(t * 1e-9, y if select.shape[0] == 0 else y[select],  # ns_to_s
                        controller_state, controller_constants, u, internals[row])
        t_ns[row] = t
        sensors[row] = y
        row += 1
        command = u
        for i in range(u.shape[0]):
            if not command_min <= u[i] <= command_max:  # nan fails it
                reason = COMMAND_NOT_FINITE if not math.isfinite(u[i]) else COMMAND_OUTSIDE_LIMIT
                channel = i
                command = zero
                safe = True
                break
        applied = pending[head] if delay > 0 else command  # the oldest in the line
        plant_advance(plant_state, zero if safe else applied, plant_constants)
        if delay > 0:
            pending[head] = command
            head = (head + 1) % delay
        k += 1
        if safe:
            break
    return row, k, head, reason, channel


@kernel
def latm_pi_loop(plant_state: np.ndarray, plant_constants: tuple, controller_state: tuple,
                 controller_constants: tuple, k: int, dt_ns: int, noise: np.ndarray,
                 noise_start: int, select: np.ndarray, command_min: float, command_max: float,
                 safe: bool, pending: np.ndarray, head: int, t_ns: np.ndarray,
                 sensors: np.ndarray, truth: np.ndarray, commands: np.ndarray,
                 internals: np.ndarray, start: int, stop: int) -> tuple[int, int, int, int, int]:
    """:func:`closed_loop` of ``plant: latm`` with ``controller: latm_pi``."""
    return closed_loop(latm_measure, latm_truth_of, latm_advance, latm_pi_step, plant_state,
                       plant_constants, controller_state, controller_constants, k, dt_ns,
                       noise, noise_start, select, command_min, command_max, safe, pending,
                       head, t_ns, sensors, truth, commands, internals, start, stop)


@kernel
def stage_lssvm_loop(plant_state: np.ndarray, plant_constants: tuple,
                     controller_state: tuple, controller_constants: tuple, k: int, dt_ns: int,
                     noise: np.ndarray, noise_start: int, select: np.ndarray,
                     command_min: float, command_max: float, safe: bool, pending: np.ndarray,
                     head: int, t_ns: np.ndarray, sensors: np.ndarray, truth: np.ndarray,
                     commands: np.ndarray, internals: np.ndarray, start: int,
                     stop: int) -> tuple[int, int, int, int, int]:
    """:func:`closed_loop` of ``plant: hysteretic_stage`` with ``controller: lssvm_loop``."""
    return closed_loop(stage_measure, stage_truth_of, stage_advance, lssvm_loop_step,
                       plant_state, plant_constants, controller_state, controller_constants,
                       k, dt_ns, noise, noise_start, select, command_min, command_max, safe,
                       pending, head, t_ns, sensors, truth, commands, internals, start, stop)


#: The compiled loop of each (simulator type, controller driver type) pair that has one.
COMPILED_LOOPS: dict[tuple[type, type], Any] = {
    (LatmSimulator, LatmPiController): latm_pi_loop,
    (HystereticStageSimulator, LssvmLoop): stage_lssvm_loop,
}


__all__ = ["COMMAND_OK", "COMMAND_NOT_FINITE", "COMMAND_OUTSIDE_LIMIT", "closed_loop",
           "latm_pi_loop", "stage_lssvm_loop", "COMPILED_LOOPS"]
