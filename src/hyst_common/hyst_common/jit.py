"""Compiled kernels: the one decorator every core kernel uses, and its cache.

Every plant and controller step is a plain function over floats and float
arrays, compiled with :func:`kernel` (``numba.njit(cache=True)``, no
``fastmath``: IEEE results, the same numbers in every caller). The node and
the batch path call the same compiled function, so their results are equal
bit for bit by construction.

The cache and its one rule
--------------------------
numba invalidates a function's cached machine code only when that
function's own source file changes (its index is keyed on the file's time
stamp and size). A cached kernel that calls or inlines a kernel of another
file, or reads another module's constant (numba freezes globals into the
code), would keep the old callee's code after that file is edited: the old
physics, silently. So the cache is keyed on the source of every kernel
together: the folder numba uses is ``<base>/kernels-<digest>``, the digest
(:func:`kernel_source_digest`) of every ``.py`` file of the packages that
define kernels (:data:`KERNEL_PACKAGES`; a test holds that every module
importing :func:`kernel` is in one of them). An edit to any of those files
gives a new, empty folder; nothing compiled from other source is ever loaded.
The digest reads those files once per process, at import.

The base is the workspace's ``ros2_ws/.numba_cache`` (ignored by git), or
``NUMBA_CACHE_DIR`` when set by the user (``ros2_ws/env.sh`` exports the
workspace's unless set before sourcing). :func:`numba_cache_environment`
sets ``NUMBA_CACHE_DIR`` to the digest folder before numba is imported
(importing this module does it for the process and every child it starts; a
child recomputes the digest of the source it runs). ``ros2_ws/setup.sh``
fills the folder (``python -m hyst_experiments.warm_kernels --prune``) so a
first run after set-up pays no compilation, and removes the base's other
``kernels-*`` folders (:func:`prune_kernel_caches`); an import never deletes
anything.

``NUMBA_DISABLE_JIT=1`` runs the same functions as plain Python (slow, for
debugging; a test compares the two).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import re
import shutil
import sys
import tempfile
from collections.abc import Callable, MutableMapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

#: The cache's base folder inside the workspace (relative to the repository root).
CACHE_SUBDIR = Path("ros2_ws") / ".numba_cache"

#: The packages whose modules define kernels: the digest covers all their ``.py`` files.
KERNEL_PACKAGES = ("hyst_common", "hyst_plant_node", "hyst_controller_node", "hyst_experiments")

#: Name of a digest folder inside the base: ``kernels-`` and 16 hex digits.
DIGEST_FOLDER = re.compile(r"kernels-[0-9a-f]{16}")


def _repository_root() -> Path | None:
    """The bench repository this module belongs to: ``HYST_BENCH_ROOT`` or found upwards."""
    root = os.environ.get("HYST_BENCH_ROOT")
    if root:
        return Path(root)
    for parent in Path(__file__).resolve().parents:
        if (parent / "ros2_ws").is_dir() and (parent / "src").is_dir():
            return parent
    return None


def kernel_source_files(packages: Sequence[str] = KERNEL_PACKAGES) -> list[tuple[str, Path]]:
    """Every ``.py`` file of ``packages``, in a fixed order, found without importing them.

    Parameters
    ----------
    packages : sequence of str
        Top-level package names; one that is not installed is skipped.

    Returns
    -------
    list of (str, Path)
        Each file's name inside the package tree (``"hyst_common/jit.py"``)
        and its path, package by package, sorted by name within each.
    """
    files: list[tuple[str, Path]] = []
    for package in packages:
        spec = importlib.util.find_spec(package)
        for folder in (spec.submodule_search_locations or []) if spec else []:
            found = []
            for parent, subfolders, names in os.walk(folder):
                subfolders[:] = [s for s in subfolders if s != "__pycache__"]
                inside = Path(package, os.path.relpath(parent, folder))
                found += [((inside / n).as_posix(), Path(parent, n)) for n in names if n.endswith(".py")]
            files += sorted(found)
    return files


@functools.lru_cache(maxsize=1)
def kernel_source_digest() -> str:
    """The kernels' source digest: SHA-256 over every file of :func:`kernel_source_files`.

    Each file's name and bytes go in, so an edit, a rename, a new or a removed
    module changes it. Computed once per process.

    Returns
    -------
    str
        The first 16 hex digits.
    """
    digest = hashlib.sha256()
    for name, path in kernel_source_files():
        digest.update(f"{name}\0".encode())
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def kernel_cache_base(env: MutableMapping[str, str] | None = None) -> Path:
    """The folder that holds the digest folders: the user's ``NUMBA_CACHE_DIR`` or the workspace's.

    Parameters
    ----------
    env : mutable mapping, optional
        The environment to read (default ``os.environ``). A ``NUMBA_CACHE_DIR``
        that is itself a digest folder (set by :func:`numba_cache_environment`
        in a parent process) stands for its parent folder.

    Returns
    -------
    Path
        ``NUMBA_CACHE_DIR`` if set, else ``<repository>/ros2_ws/.numba_cache``,
        else (no repository around this module) ``$XDG_CACHE_HOME/hyst_bench/numba``.
    """
    env = os.environ if env is None else env
    preset = env.get("NUMBA_CACHE_DIR")
    if preset:
        path = Path(preset)
        return path.parent if DIGEST_FOLDER.fullmatch(path.name) else path
    root = _repository_root()
    return root / CACHE_SUBDIR if root is not None else _user_cache_base(env)


def _user_cache_base(env: MutableMapping[str, str]) -> Path:
    """The user's cache base: ``$XDG_CACHE_HOME/hyst_bench/numba`` (default ``~/.cache``)."""
    user_cache = env.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(user_cache) / "hyst_bench" / "numba"


def _writable(folder: Path) -> bool:
    """Whether ``folder`` exists or can be made, and a file can be written in it (numba's test)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def kernel_cache_folder(env: MutableMapping[str, str] | None = None) -> Path:
    """The folder numba caches the kernels in: ``<base>/kernels-<digest>``.

    Parameters
    ----------
    env : mutable mapping, optional
        The environment to read the base from (default ``os.environ``).

    Returns
    -------
    Path
        :func:`kernel_cache_base` / ``kernels-`` :func:`kernel_source_digest`.
    """
    return kernel_cache_base(env) / f"kernels-{kernel_source_digest()}"


def numba_cache_environment(env: MutableMapping[str, str] | None = None) -> str:
    """Set ``NUMBA_CACHE_DIR`` to the digest folder of the kernels' current source.

    Idempotent. On ``os.environ`` the folder is made; one that cannot be
    written (a bad ``NUMBA_CACHE_DIR``) gives a one-line warning on stderr
    and the user's cache base instead (``$XDG_CACHE_HOME/hyst_bench/numba``):
    numba itself would fall back silently to its own per-file caches, the
    stale kernels this module exists to prevent. With numba already
    imported, its configuration is reloaded too.

    Parameters
    ----------
    env : mutable mapping, optional
        The environment to complete (default ``os.environ``: this process and
        the processes it starts).

    Returns
    -------
    str
        The cache folder in effect (:func:`kernel_cache_folder`).
    """
    target = os.environ if env is None else env
    folder = kernel_cache_folder(target)
    if target is os.environ and not _writable(folder):
        fallback = _user_cache_base(target) / folder.name
        print(f"warning: the kernel cache folder {folder} cannot be written; using {fallback}",
              file=sys.stderr)
        folder = fallback
    target["NUMBA_CACHE_DIR"] = str(folder)
    if target is os.environ and "numba" in sys.modules:
        sys.modules["numba"].core.config.reload_config()
    return target["NUMBA_CACHE_DIR"]


def prune_kernel_caches(env: MutableMapping[str, str] | None = None) -> list[Path]:
    """Remove the base's digest folders other than the current one (``ros2_ws/setup.sh`` calls it).

    Only folders named like a digest folder (``kernels-`` and 16 hex digits)
    are removed; anything else in the base is left alone. A run of the
    older source still going may then recompile into its folder again.

    Parameters
    ----------
    env : mutable mapping, optional
        The environment to read the base from (default ``os.environ``).

    Returns
    -------
    list of Path
        The folders removed.
    """
    current = kernel_cache_folder(env)
    base = current.parent
    stale = sorted(p for p in base.iterdir() if p.is_dir() and p != current
                   and DIGEST_FOLDER.fullmatch(p.name)) if base.is_dir() else []
    for path in stale:
        shutil.rmtree(path, ignore_errors=True)
    return stale


numba_cache_environment()  # before numba reads its configuration

import numba  # noqa: E402  (after the cache folder is set)

F = TypeVar("F", bound=Callable[..., Any])


def kernel(function: F | None = None, *, inline: bool = False) -> Any:
    """Compile ``function`` in nopython mode, cached on disk, IEEE arithmetic (no fastmath).

    Parameters
    ----------
    function : callable
        A plain function over floats, ints, booleans and float arrays.
    inline : bool, optional
        Inline the kernel into its compiled callers at numba's IR level
        (``inline="always"``; used as ``@kernel(inline=True)``). A kernel that
        takes another kernel as an argument needs it: inlined, the argument is
        a constant of the caller and the call is direct, so the caller stays
        cacheable (not inlined, the kernel's address is passed at run time and
        numba cannot cache the caller).
    """
    options: dict[str, Any] = {"cache": True}
    if inline:
        options["inline"] = "always"
    if function is None:
        return numba.njit(**options)
    return numba.njit(**options)(function)


__all__ = ["CACHE_SUBDIR", "DIGEST_FOLDER", "KERNEL_PACKAGES", "kernel", "kernel_cache_base",
           "kernel_cache_folder", "kernel_source_digest", "kernel_source_files",
           "numba_cache_environment", "prune_kernel_caches"]
