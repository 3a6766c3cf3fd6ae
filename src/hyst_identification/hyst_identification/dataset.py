"""The LATM characterisation data set: arrays exported from characterisation bags.

:func:`export_dataset` reads the bags of ``hyst_characterise`` (one per
dispersion and test frequency), or the runs of its batch path
(:func:`run_from_record`: the same cores, the same samples bit for bit), and
writes one ``.npz`` file (``numpy.savez_compressed``) that identification
reads with :func:`load_dataset`. Format version 2; every per-sample array has
one entry per recorded sample, runs concatenated in order of increasing
dispersion, then frequency:

=====================  ========  =====  =============================================
key                    dtype     unit   content
=====================  ========  =====  =============================================
``current``            float64   A      current clamp reading (``/bench/sensors``)
``angle``              float64   rad    encoder reading (``/bench/sensors``)
``direction``          int8      --     +1 / -1: the current command rose / fell into
                                        this sample (``/controller/internals``
                                        ``ref_current``; a sample that does not move
                                        keeps the previous direction; +1 at the start)
``dispersion_a``       float64   A      backlash width of the sample's run (its label)
``amplitude_a``        float64   A      amplitude of the command at the sample
``t_s``                float64   s      sample time within its run
``run_start``          int64     --     index of each run's first sample, shape (R,)
``run_dispersion_a``   float64   A      each run's dispersion, shape (R,)
``run_frequency_hz``   float64   Hz     each run's sine frequency, shape (R,)
``run_name``           str       --     each run's bag folder name, shape (R,)
``sample_time_s``      float64   s      sample time (scalar)
``format_version``     int64     --     2
=====================  ========  =====  =============================================

Only what a real bench records goes in (sensor readings and the played
command); the emulator's truth stays in the bags.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np

from hyst_experiments.analysis.registry import bag_parameters
from hyst_recorder.bag.reader import read_channel_vectors
from hyst_common import topics
from hyst_common.topics import CURRENT_CLAMP, ENCODER_ANGLE

FORMAT_VERSION = 2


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
        Per-sample arrays as in the module table.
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


def export_dataset(bags: Iterable[Path], path: Path) -> Path:
    """Write the data set of ``bags`` (sorted by dispersion) to ``path`` (.npz).

    Parameters
    ----------
    bags : iterable of Path
        Characterisation bag folders.
    path : Path
        Output file.

    Returns
    -------
    Path
        ``path``.
    """
    return export_runs([load_run(b) for b in bags], path)


def export_runs(runs: Iterable[CharacterisationRun], path: Path) -> Path:
    """Write the data set of ``runs`` (sorted by dispersion, frequency) to ``path`` (.npz)."""
    runs = sorted(runs, key=lambda r: (r.dispersion_a, r.frequency_hz, r.name))
    if not runs:
        raise ValueError("no characterisation bags to export")
    dts = {r.sample_time_s for r in runs}
    if len(dts) != 1:
        raise ValueError(f"runs with different sample times {sorted(dts)} in one data set")
    lengths = [len(r.t_s) for r in runs]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        path,
        current=np.concatenate([r.current for r in runs]),
        angle=np.concatenate([r.angle for r in runs]),
        direction=np.concatenate([r.direction for r in runs]),
        dispersion_a=np.repeat([r.dispersion_a for r in runs], lengths),
        amplitude_a=np.concatenate([r.amplitude_a for r in runs]),
        t_s=np.concatenate([r.t_s for r in runs]),
        run_start=np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64),
        run_dispersion_a=np.array([r.dispersion_a for r in runs]),
        run_frequency_hz=np.array([r.frequency_hz for r in runs]),
        run_name=np.array([r.name for r in runs]),
        sample_time_s=np.float64(dts.pop()),
        format_version=np.int64(FORMAT_VERSION))
    return path


def load_dataset(path: Path) -> dict[str, np.ndarray]:
    """Read a data set written by :func:`export_dataset` (arrays by key).

    Raises
    ------
    ValueError
        If the file's format version is not :data:`FORMAT_VERSION`.
    """
    with np.load(Path(path), allow_pickle=False) as f:
        data = {k: f[k] for k in f.files}
    version = int(data.get("format_version", -1))
    if version != FORMAT_VERSION:
        raise ValueError(f"{path}: data set format {version}, expected {FORMAT_VERSION}")
    return data


__all__ = ["FORMAT_VERSION", "CharacterisationRun", "command_direction", "load_run",
           "run_from_record", "export_dataset", "export_runs", "load_dataset"]
