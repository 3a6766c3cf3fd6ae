"""The batch path: the plant and controller cores in a plain loop, no ROS.

:func:`run_direct` does exactly what the lockstep node graph does per sample
(measure, convert the stamp, select the controller's channels by name, step
the controller, advance the plant), so a bag recorded through the graph and
the arrays returned here hold the same numbers, bit for bit. Sweeps and
tests use it where the ROS transport is not under study.

A controller with ``step_values`` (plain floats in and out, the numbers of
its ``step``) runs with the plant's plain-float forms (``measure_values``,
``truth_values``, ``advance_values`` of
:class:`hyst_plant_node.core.simulator.SampledPlant`): no array per channel
vector per sample; the rows are collected in flat lists of floats and
become the record's arrays once, at the end. The numbers are the same as
with the array forms (a test compares the two loops bit for bit).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hyst_bringup.scenarios import CONTROLLER, PLANT, Scenario
from hyst_controller_node.core.registry import CONTROLLERS
from hyst_interfaces.params import build, describe
from hyst_interfaces.stamps import ns_to_s
from hyst_plant_node.core.registry import PLANT_MODELS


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


def run_direct(sim: Any, controller: Any, n_samples: int, *, truth: bool = True) -> LoopRecord:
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
    """
    index = [sim.sensor_channels.index(c) for c in controller.sensor_channels]
    identity = index == list(range(len(sim.sensor_channels)))
    if getattr(controller, "step_values", None) is not None:  # every SampledPlant has one
        return _run_values(sim, controller, n_samples, truth, None if identity else index)
    index = np.array(index)
    t, ys, zs, us, ws = [], [], [], [], []
    measure, advance, step = sim.measure, sim.advance, controller.step
    read_truth = sim.truth if truth else None
    for _ in range(n_samples):
        t_ns = sim.t_ns
        y = measure()
        if read_truth is not None:
            zs.append(read_truth())
        u, w = step(ns_to_s(t_ns), y if identity else y[index])
        t.append(t_ns)
        ys.append(y)
        us.append(u)
        ws.append(w)
        advance(u)
        if sim.safe_state:
            break
    truth_rows = np.array(zs) if truth else np.empty((0, len(sim.truth_channels)))
    return _record(sim, controller, np.array(t, dtype=np.int64), np.array(ys), truth_rows,
                   np.array(us), np.array(ws))


def _run_values(sim: Any, controller: Any, n_samples: int, truth: bool,
                index: list[int] | None) -> LoopRecord:
    """:func:`run_direct` through the plain-float forms (the same calls, the same numbers).

    The rows go into flat lists of floats (no container per sample: nothing
    for the cyclic garbage collector to scan, however long the run) and
    become arrays once, at the end.
    """
    t: list[int] = []
    ys: list[float] = []
    zs: list[float] = []
    us: list[float] = []
    ws: list[float] = []
    measure, advance, step = sim.measure_values, sim.advance_values, controller.step_values
    read_truth = sim.truth_values if truth else None
    add_t, add_y, add_z, add_u, add_w = t.append, ys.extend, zs.extend, us.extend, ws.extend
    for _ in range(n_samples):
        t_ns = sim.t_ns
        y = measure()
        if read_truth is not None:
            add_z(read_truth())
        u, w = step(ns_to_s(t_ns), y if index is None else [y[i] for i in index])
        add_t(t_ns)
        add_y(y)
        add_u(u)
        add_w(w)
        advance(u)
        if sim.safe_state:
            break

    def rows(values: list[float], names: tuple[str, ...], n_rows: int) -> np.ndarray:
        if len(values) != n_rows * len(names):
            raise ValueError(f"run_direct: {len(values)} values for {n_rows} rows of "
                             f"{len(names)} channels ({', '.join(names)})")
        return np.array(values, dtype=float).reshape(n_rows, len(names))

    n = len(t)
    return _record(sim, controller, np.array(t, dtype=np.int64),
                   rows(ys, sim.sensor_channels, n),
                   rows(zs, sim.truth_channels, n if truth else 0),
                   rows(us, controller.command_channels, n),
                   rows(ws, controller.internal_channels, n))


def _record(sim: Any, controller: Any, t_ns: np.ndarray, sensors: np.ndarray,
            truth: np.ndarray, commands: np.ndarray, internals: np.ndarray) -> LoopRecord:
    return LoopRecord(
        t_ns=t_ns, sensors=sensors, truth=truth, commands=commands, internals=internals,
        sensor_channels=tuple(sim.sensor_channels), truth_channels=tuple(sim.truth_channels),
        command_channels=tuple(controller.command_channels),
        internal_channels=tuple(controller.internal_channels), fault=sim.fault)


def _build(cls: type, values: dict[str, Any]) -> Any:
    names = {i.name for i in describe(cls)}
    return build(cls, {k: v for k, v in values.items() if k in names})


def scenario_plant(scenario: Scenario) -> tuple[Any, Any]:
    """A fresh plant simulator of a scenario and the parameter set it was built from."""
    plant_values = scenario.resolved[PLANT]
    plant = PLANT_MODELS[plant_values.get("plant", "reluctance")]
    params = _build(plant.params, plant_values)
    return plant.simulator(params), params


def scenario_cores(scenario: Scenario) -> tuple[Any, Any, int]:
    """A fresh plant simulator, controller driver and sample count for a scenario."""
    sim, _ = scenario_plant(scenario)
    ctl_values = scenario.resolved[CONTROLLER]
    controller = CONTROLLERS[ctl_values["controller"]]
    return sim, controller.driver(_build(controller.params, ctl_values)), sim.n_samples
