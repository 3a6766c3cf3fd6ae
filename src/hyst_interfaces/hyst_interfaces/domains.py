"""Reserve a ROS domain id on this machine, so concurrent bench runs never meet.

Two runs of the bench on one machine with the same ``ROS_DOMAIN_ID`` see each
other's topics: a recorder would record the other run's messages and a plant
would receive the other controller's commands. :func:`reserve_domain` picks
a domain id that no other bench process on this machine holds, and holds it
(an exclusive ``flock`` on a file in the temporary directory, released by
the operating system when the process ends, even on SIGKILL) until
:meth:`DomainReservation.release`.

It protects bench runs from each other, not from other ROS software that
uses a domain id without asking; pick the range accordingly.
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path

#: Where the lock files live (one per domain id).
LOCK_DIR = Path(tempfile.gettempdir()) / "hyst_bench_domains"
#: Domain ids the bench hands out. 0 (the ROS default) stays free for the
#: user's own graph; ids above 101 collide with Linux's ephemeral ports.
FIRST_ID, LAST_ID = 1, 101


class DomainReservation:
    """A domain id held by this process; a context manager.

    Attributes
    ----------
    domain_id : int
        The reserved id.
    """

    def __init__(self, domain_id: int, fd: int) -> None:
        self.domain_id = domain_id
        self._fd: int | None = fd

    def release(self) -> None:
        """Give the id back (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the lock
            self._fd = None

    def __enter__(self) -> "DomainReservation":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def reserve_domain(first: int = FIRST_ID, last: int = LAST_ID,
                   rng: random.Random | None = None) -> DomainReservation:
    """Reserve a free domain id in ``[first, last]``, trying them in random order.

    Raises
    ------
    RuntimeError
        When every id in the range is held by another bench process.
    """
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    ids = list(range(first, last + 1))
    (rng or random.SystemRandom()).shuffle(ids)
    for domain_id in ids:
        fd = os.open(LOCK_DIR / f"{domain_id}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        return DomainReservation(domain_id, fd)
    raise RuntimeError(f"every ROS domain id in [{first}, {last}] is held by another bench "
                       f"process (lock files in {LOCK_DIR})")


#: Fast DDS transports of the bench: UDP only. Fast DDS 2.14's shared-memory
#: transport can stop delivering a topic to a reader for the rest of a run,
#: notably after other participants were killed (eProsima/Fast-DDS issues
#: 5053, 5469, 5759); the bench saw recorders lose the tail of a topic that
#: way. Set FASTDDS_BUILTIN_TRANSPORTS yourself to choose otherwise.
BENCH_TRANSPORTS = "UDPv4"
#: Fast DDS XML profile of the bench (``FASTRTPS_DEFAULT_PROFILES_FILE``): 4 MiB
#: UDP sockets and a 20 ms heartbeat; the file says why.
BENCH_PROFILES = Path(__file__).with_name("fastdds_bench.xml")


def bench_dds_environment(environ: dict | None = None) -> None:
    """Set the bench's Fast DDS defaults in ``environ`` (``os.environ``), unless set.

    ``FASTDDS_BUILTIN_TRANSPORTS`` = :data:`BENCH_TRANSPORTS` and
    ``FASTRTPS_DEFAULT_PROFILES_FILE`` = :data:`BENCH_PROFILES`. Fast DDS reads
    both when the process creates its first participant (``rclpy.init``),
    so call this before; child processes inherit them.
    """
    env = os.environ if environ is None else environ
    env.setdefault("FASTDDS_BUILTIN_TRANSPORTS", BENCH_TRANSPORTS)
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(BENCH_PROFILES))


def isolate_run(environ: dict | None = None) -> DomainReservation | None:
    """Give this process (and its children) a reserved domain, unless one is set.

    When ``ROS_DOMAIN_ID`` is already set (by the user, to talk to another
    machine, or by a test session that reserved one), it is respected and
    nothing is reserved. Otherwise a free id is reserved and exported, and
    discovery is limited to this machine unless
    ``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise. In both cases the
    bench's Fast DDS defaults (:func:`bench_dds_environment`) apply where
    the environment does not set them.

    Returns
    -------
    DomainReservation or None
        The reservation to hold for the run, None when the environment chose.
    """
    env = os.environ if environ is None else environ
    bench_dds_environment(env)
    if env.get("ROS_DOMAIN_ID"):
        return None
    reservation = reserve_domain()
    env["ROS_DOMAIN_ID"] = str(reservation.domain_id)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return reservation
