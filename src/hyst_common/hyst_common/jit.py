"""Compiled kernels: the one decorator every core kernel uses, and its cache.

Every plant and controller step is a plain function over floats and float
arrays, compiled with :func:`kernel` (``numba.njit(cache=True)``, no
``fastmath``: IEEE results, the same numbers in every caller). The node and
the batch path call the same compiled function, so their results are equal
bit for bit by construction.

The compiled code is cached in the workspace, ``ros2_ws/.numba_cache``
(ignored by git), unless ``NUMBA_CACHE_DIR`` is set: :func:`numba_cache_environment`
sets it before numba is imported (importing this module does it for the
process and every child it starts), ``ros2_ws/env.sh`` exports it, and
``ros2_ws/setup.sh`` fills the cache (``python -m hyst_experiments.warm_kernels``)
so a first run after set-up pays no compilation.

``NUMBA_DISABLE_JIT=1`` runs the same functions as plain Python (slow, for
debugging; a test compares the two).
"""

from __future__ import annotations

import os
from collections.abc import Callable, MutableMapping
from pathlib import Path
from typing import Any, TypeVar

#: The cache folder inside the workspace (relative to the repository root).
CACHE_SUBDIR = Path("ros2_ws") / ".numba_cache"


def _repository_root() -> Path | None:
    """The bench repository this module belongs to: ``HYST_BENCH_ROOT`` or found upwards."""
    root = os.environ.get("HYST_BENCH_ROOT")
    if root:
        return Path(root)
    for parent in Path(__file__).resolve().parents:
        if (parent / "ros2_ws").is_dir() and (parent / "src").is_dir():
            return parent
    return None


def numba_cache_environment(env: MutableMapping[str, str] | None = None) -> str | None:
    """Set ``NUMBA_CACHE_DIR`` to the workspace cache unless it is set already.

    Parameters
    ----------
    env : mutable mapping, optional
        The environment to complete (default ``os.environ``: this process and
        the processes it starts).

    Returns
    -------
    str or None
        The cache folder in effect (None if neither set nor found).
    """
    env = os.environ if env is None else env
    if not env.get("NUMBA_CACHE_DIR"):
        root = _repository_root()
        if root is None:
            return None
        env["NUMBA_CACHE_DIR"] = str(root / CACHE_SUBDIR)
    return env["NUMBA_CACHE_DIR"]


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


__all__ = ["CACHE_SUBDIR", "kernel", "numba_cache_environment"]
