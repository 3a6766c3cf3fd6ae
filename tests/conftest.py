"""Test isolation: the test session reserves its own ROS domain, localhost only.

Tests that start nodes (in-process or as child processes) inherit these
variables. The domain id is reserved with a lock file
(:mod:`hyst_common.domains`) for the whole session, so parallel test
runs and bench runs on one machine never share a domain. The compiled kernels load from
the workspace's cache (``NUMBA_CACHE_DIR``, :mod:`hyst_common.jit`).
"""

import os
import subprocess
from pathlib import Path

import pytest

from hyst_common.domains import bench_dds_environment, reserve_domain
from hyst_common.jit import numba_cache_environment

_RESERVATION = reserve_domain()
os.environ["ROS_DOMAIN_ID"] = str(_RESERVATION.domain_id)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
bench_dds_environment()
numba_cache_environment()  # the workspace's compiled-kernel cache, for children too


@pytest.fixture(scope="session")
def run_experiment():
    """``run_experiment(bags, scenario, name, *args)``: run ``hyst_experiment`` to the bag
    ``bags/name`` and return its folder; the test fails with the runner's stderr unless it
    exits 0."""
    def run(bags: Path, scenario: str, name: str, *args: str, timeout: float = 180) -> Path:
        proc = subprocess.run(["hyst_experiment", scenario, "--bags-dir", str(bags),
                               "--run-name", name, "--json", *args],
                              capture_output=True, text=True, timeout=timeout)
        assert proc.returncode == 0, proc.stderr
        return bags / name
    return run
