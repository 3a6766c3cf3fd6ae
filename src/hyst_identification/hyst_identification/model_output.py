"""Where the identification tools write model files: a new folder, or the installed one by name.

The package's model files (``src/hyst_bringup/models``, installed as share
data) are committed: the scenarios name them as
``package://hyst_bringup/models/...``. A plain run of an identification
tool (``hyst_identify``, ``hyst_identify_lssvm``, ``hyst_identify_operator``,
``hyst_identify_residual``, ``hyst_design_phaser``, ``hyst_compare
--identify``) must not overwrite them, so each writes into

* the folder given with its output option (``--models-dir`` / ``--out``), or
* with ``--install``, the installed models folder :data:`INSTALLED_MODELS`
  (then ``make setup`` makes a new file visible in the share folder), or
* by default a new folder ``./<prefix>_<UTC date>_<time>`` in the working
  directory (:func:`new_folder`), named on stderr.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

#: The package's models folder in the source tree (colcon installs it as share data).
INSTALLED_MODELS = Path(__file__).resolve().parents[2] / "hyst_bringup" / "models"


def new_folder(parent: Path, prefix: str) -> Path:
    """Create and return a folder ``parent/<prefix>_<YYYYmmdd_HHMMSS>`` that did not exist.

    A second folder within the same second gets ``_2``, ``_3``, ...
    """
    stem = f"{prefix}_{time.strftime('%Y%m%d_%H%M%S', time.gmtime())}"
    parent.mkdir(parents=True, exist_ok=True)
    for n in range(1, 1000):
        path = parent / (stem if n == 1 else f"{stem}_{n}")
        try:
            path.mkdir()
        except FileExistsError:
            continue
        return path
    raise FileExistsError(f"{parent / stem}: a thousand folders of that name exist")


def add_model_output_arguments(parser: argparse.ArgumentParser, flag: str = "--models-dir",
                               *, metavar: str = "DIR", prefix: str = "models",
                               what: str = "the model files") -> None:
    """Add ``flag`` (a path) and ``--install``, mutually exclusive, to ``parser``."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(flag, type=Path, metavar=metavar,
                       help=f"where {what} go (default: a new folder ./{prefix}_<UTC time>)")
    group.add_argument("--install", action="store_true",
                       help=f"write {what} into the installed models folder {INSTALLED_MODELS} "
                            "(replaces the committed files; `make setup` after a new file)")


def model_output_dir(given: Path | None, install: bool, prefix: str = "models") -> Path:
    """The folder to write into, created: ``given``, :data:`INSTALLED_MODELS` or a new one."""
    if install:
        path = INSTALLED_MODELS
    elif given is not None:
        path = given
    else:
        return new_folder(Path.cwd(), prefix)
    path.mkdir(parents=True, exist_ok=True)
    return path


def model_output_file(given: Path | None, install: bool, name: str,
                      prefix: str = "models") -> Path:
    """The file to write: ``given``, or ``name`` in :func:`model_output_dir`'s folder."""
    if given is not None and not install:
        given.parent.mkdir(parents=True, exist_ok=True)
        return given
    return model_output_dir(None, install, prefix) / name


__all__ = ["INSTALLED_MODELS", "add_model_output_arguments", "model_output_dir",
           "model_output_file", "new_folder"]
