"""The runs of the LATM characterisation, read from its bags or its batch-path records.

:func:`load_run` reads one characterisation bag (``hyst_characterise``: one
per dispersion and test frequency) into a :class:`CharacterisationRun`: the
clamp current and the encoder angle (``/bench/sensors``), the played command's
direction and amplitude (``/controller/internals``), labelled with the run's
dispersion, frequency and sample time from its ``params.yaml``.
:func:`run_from_record` gives the same run from the batch path (the same
cores, the same samples bit for bit). The analysis of the characterisation
(:mod:`hyst_experiments.analysis.latm`) and the identification data set
(:mod:`hyst_identification.dataset`) read runs through this module.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hyst_common import topics
from hyst_common.topics import CURRENT_CLAMP, ENCODER_ANGLE
from hyst_recorder.bag.reader import bag_parameters
from hyst_recorder.bag.reader import read_channel_vectors


@dataclass(frozen=True)
class CharacterisationRun:
    """The samples of one characterisation bag.

    Attributes
    ----------
    name : str
        Bag folder name.
    dispersion_a : float
        Backlash width of the run, A.
    frequency_hz : float
        Frequency of the run's sine, Hz.
    sample_time_s : float
        Sample time, s.
    t_s, current, angle, direction, amplitude_a : numpy.ndarray
        Per-sample arrays, one entry per recorded sample: time within the run (s),
        clamp current (A), encoder angle (rad), direction of the command (+1 /
        -1 int8, :func:`command_direction`) and the command's amplitude (A).
    """

    name: str
    dispersion_a: float
    frequency_hz: float
    sample_time_s: float
    t_s: np.ndarray
    current: np.ndarray
    angle: np.ndarray
    direction: np.ndarray
    amplitude_a: np.ndarray


def command_direction(ref: np.ndarray) -> np.ndarray:
    """+1 / -1 where ``ref`` rose / fell into a sample; no move keeps the last; +1 first.

    Parameters
    ----------
    ref : numpy.ndarray, shape (N,)
        Command samples.

    Returns
    -------
    numpy.ndarray of int8, shape (N,)
    """
    step = np.sign(np.diff(np.asarray(ref, dtype=float), prepend=ref[:1]))
    moving = np.flatnonzero(step != 0.0)
    source = np.full(step.size, -1)
    source[moving] = moving
    source = np.maximum.accumulate(source)
    return np.where(source >= 0, step[np.maximum(source, 0)], 1.0).astype(np.int8)


def _plant_value(params: dict, dotted: str) -> float:
    node = params.get("hyst_plant", {})
    for key in dotted.split("."):
        node = node[key]
    return float(node)


def load_run(bag: Path) -> CharacterisationRun:
    """Read one characterisation bag.

    Parameters
    ----------
    bag : Path
        Bag folder (with the run's ``params.yaml``).

    Raises
    ------
    ValueError
        If the bag's sensor and internals samples do not line up.
    """
    bag = Path(bag)
    params = bag_parameters(bag)
    sensors = read_channel_vectors(bag, topics.SENSORS)
    internals = read_channel_vectors(bag, topics.INTERNALS)
    if not np.array_equal(sensors.t_ns, internals.t_ns):
        raise ValueError(f"{bag}: /bench/sensors and /controller/internals stamps differ")
    ref = internals.column("ref_current")
    return CharacterisationRun(
        name=bag.name, dispersion_a=_plant_value(params, "backlash.width_a"),
        frequency_hz=float(params.get("hyst_controller", {}).get("frequency_hz", 1.0)),
        sample_time_s=_plant_value(params, "sample_time_s"), t_s=sensors.t_s,
        current=sensors.column(CURRENT_CLAMP), angle=sensors.column(ENCODER_ANGLE),
        direction=command_direction(ref), amplitude_a=internals.column("ref_amplitude"))


def run_from_record(name: str, dispersion_a: float, frequency_hz: float, sample_time_s: float,
                    rec) -> CharacterisationRun:
    """The run of a batch-path record (:class:`hyst_experiments.batch.LoopRecord`).

    The batch path gives the node graph's samples bit for bit (tested), so
    this is the run :func:`load_run` reads from the bag of the same scenario.
    """
    names = rec.internal_channels
    return CharacterisationRun(
        name=name, dispersion_a=float(dispersion_a), frequency_hz=float(frequency_hz),
        sample_time_s=float(sample_time_s), t_s=rec.t_ns * 1e-9,
        current=rec.sensors[:, rec.sensor_channels.index(CURRENT_CLAMP)].copy(),
        angle=rec.sensors[:, rec.sensor_channels.index(ENCODER_ANGLE)].copy(),
        direction=command_direction(rec.internals[:, names.index("ref_current")]),
        amplitude_a=rec.internals[:, names.index("ref_amplitude")].copy())


__all__ = ["CharacterisationRun", "command_direction", "load_run", "run_from_record"]
