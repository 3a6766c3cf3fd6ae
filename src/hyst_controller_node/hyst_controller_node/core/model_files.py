"""Reading the controller's model files (``.npz`` with named arrays and a format field).

A model file is a ``numpy.savez`` archive with a string ``format``, an
integer ``format_version`` and named arrays. :func:`read_model_file` checks
all three against what the reader expects and raises :class:`ModelFileError`
with the file, the key and what was wrong, so a controller refuses a file
that does not match before the first sample.

Paths are plain file paths or ``package://<package>/<path>`` (resolved in
the package's installed share folder, the ROS convention for installed data).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory


class ModelFileError(ValueError):
    """A model file is missing, of another format, or its arrays do not match."""


def resolve_model_path(path: str | Path) -> Path:
    """File path of ``path``; ``package://pkg/rel`` is looked up in ``pkg``'s share folder."""
    text = str(path)
    if text.startswith("package://"):
        package, _, rel = text[len("package://"):].partition("/")
        try:
            return Path(get_package_share_directory(package)) / rel
        except PackageNotFoundError:
            raise ModelFileError(f"model file {text}: package {package!r} not found") from None
    return Path(text)


def read_model_file(path: str | Path, fmt: str, version: int,
                    shapes: Mapping[str, tuple]) -> dict[str, np.ndarray]:
    """Arrays of a model file, checked against the expected format and shapes.

    Parameters
    ----------
    path : str or Path
        File path or ``package://`` URI.
    fmt : str
        Expected ``format`` field.
    version : int
        Expected ``format_version``.
    shapes : mapping of str to tuple
        Required keys and their shapes; ``None`` in a shape matches any length.

    Returns
    -------
    dict of str to numpy.ndarray
        Every array of the file (float arrays as float64).

    Raises
    ------
    ModelFileError
        If the file cannot be read, its format or version differ, a key is
        missing, an array has another shape, or a float array is not finite.
    """
    file = resolve_model_path(path)
    if not str(path):
        raise ModelFileError("no model file given (empty path)")
    try:
        with np.load(file, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except (OSError, ValueError) as e:
        raise ModelFileError(f"model file {path}: cannot be read ({e})") from None
    found = str(data.get("format", "<none>"))
    if found != fmt:
        raise ModelFileError(f"model file {path}: format {found!r}, expected {fmt!r}")
    found_version = int(data.get("format_version", -1))
    if found_version != version:
        raise ModelFileError(f"model file {path}: format version {found_version}, "
                             f"expected {version}")
    for key, shape in shapes.items():
        if key not in data:
            raise ModelFileError(f"model file {path}: array {key!r} is missing")
        arr = data[key]
        if arr.ndim != len(shape) or any(s is not None and s != n
                                         for s, n in zip(shape, arr.shape)):
            want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
            raise ModelFileError(f"model file {path}: array {key!r} has shape "
                                 f"{arr.shape}, expected {want}")
        if arr.dtype.kind == "f":
            data[key] = arr = arr.astype(np.float64)
            if not np.all(np.isfinite(arr)):
                raise ModelFileError(f"model file {path}: array {key!r} is not finite")
    return data


__all__ = ["ModelFileError", "resolve_model_path", "read_model_file"]
