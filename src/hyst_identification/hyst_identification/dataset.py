"""The LATM characterisation data set: arrays exported from characterisation bags.

:func:`export_dataset` reads the bags of ``hyst_characterise`` (one per
dispersion and test frequency), or the runs of its batch path
(:func:`~hyst_experiments.analysis.latm_characterisation.run_from_record`:
the same cores, the same samples bit for bit), and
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

import zipfile
from pathlib import Path
from typing import Iterable

import numpy as np

from hyst_experiments.analysis.latm_characterisation import CharacterisationRun, load_run

FORMAT_VERSION = 2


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
        If the file is no ``.npz`` archive of arrays (cut short, another
        format) or its format version is not :data:`FORMAT_VERSION`.
    """
    try:
        with np.load(Path(path), allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise ValueError(f"{path}: not a data set of hyst_characterise "
                         f"({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})"
                         ) from None
    version = int(data.get("format_version", -1))
    if version != FORMAT_VERSION:
        raise ValueError(f"{path}: data set format {version}, expected {FORMAT_VERSION}")
    return data


__all__ = ["FORMAT_VERSION", "export_dataset", "export_runs", "load_dataset"]
