"""Open-loop runs of a scenario's plant for the identification commands (no controller node).

One place builds a plant simulator from a scenario (:func:`plant_from_scenario`)
and drives it with a recorded voltage, either through the batch path
(:class:`OpenLoopVoltage` as the controller of
:func:`hyst_experiments.batch.run_batch`) or sample by sample
(:func:`plant_open_loop`); :func:`plant_sample_time` and
:func:`plant_command_range` read a scenario's plant timing and drive range.
"""

from __future__ import annotations

import numpy as np

from hyst_common.topics import DISPLACEMENT, DRIVE_VOLTAGE


def plant_from_scenario(scenario: str, overrides: list[str] = (),
                        duration_s: float | None = None):
    """The plant simulator of a scenario and its parameters.

    Parameters
    ----------
    scenario : str
        Scenario name or path.
    overrides : list of str
        ``NODE.KEY=VALUE`` overrides.
    duration_s : float, optional
        Run length to set, s (default: the scenario's).

    Returns
    -------
    sim
        The plant model's simulator.
    params
        Its parameter set.
    """
    # heavy import: the cores (numba kernels, scipy), only for a run
    from hyst_experiments.batch import scenario_plant
    from hyst_experiments.scenarios import PLANT, load_scenario

    sets = list(overrides)
    if duration_s is not None:
        sets.append(f"{PLANT}.duration_s={duration_s!r}")
    return scenario_plant(load_scenario(scenario, sets))


class OpenLoopVoltage:
    """Batch-path driver that plays a voltage record, one value per sample (no feedback)."""

    sensor_channels = (DISPLACEMENT,)
    command_channels = (DRIVE_VOLTAGE,)
    internal_channels = ("voltage",)

    def __init__(self, voltages: np.ndarray) -> None:
        self.voltages = np.asarray(voltages, dtype=float)
        self.k = 0

    def reset(self) -> None:
        """Back to the first value."""
        self.k = 0

    def step(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The next value of the record (the last one after its end), V."""
        u = self.voltages[min(self.k, self.voltages.size - 1)]
        self.k += 1
        return np.array((u,)), np.array((u,))


def plant_open_loop(scenario: str, v: np.ndarray, overrides: list[str] = (),
                    channel: str = DISPLACEMENT) -> np.ndarray:
    """Sensor ``channel`` of an open-loop run of the scenario's plant driven by ``v``.

    The command answering sample ``k`` is ``v[k]`` (the batch path's rule);
    the returned array holds the measured samples ``y[k]``, so with the
    plant's one-sample delay ``y[k]`` answers ``v[k - 2]`` and earlier.

    Raises
    ------
    RuntimeError
        The plant entered its safe state.
    """
    sim, _ = plant_from_scenario(scenario, overrides)
    i = sim.sensor_channels.index(channel)
    y = np.empty(len(v))
    for k, vk in enumerate(v):
        y[k] = sim.measure()[i]
        sim.advance(np.array([vk]))
        if sim.safe_state:
            raise RuntimeError(f"plant entered its safe state at sample {k}: {sim.fault}")
    return y


def plant_sample_time(scenario: str, overrides: list[str] = ()) -> float:
    """The plant's sample time of a scenario, s."""
    # heavy import: the cores (numba kernels, scipy), only for a run
    from hyst_experiments.scenarios import PLANT, load_scenario
    return float(load_scenario(scenario, list(overrides)).resolved[PLANT]["sample_time_s"])


def plant_command_range(scenario: str, overrides: list[str] = ()) -> tuple[float, float]:
    """The plant amplifier's accepted command range of a scenario, V."""
    # heavy import: the cores (numba kernels, scipy), only for a run
    from hyst_experiments.scenarios import PLANT, load_scenario
    values = load_scenario(scenario, list(overrides)).resolved[PLANT]
    return float(values["amplifier.command_min_v"]), float(values["amplifier.command_max_v"])
