"""Reserve a ROS domain id on this machine, so concurrent bench runs never meet.

Two runs of the bench on one machine with the same ``ROS_DOMAIN_ID`` see each
other's topics: a recorder would record the other run's messages and a plant
would receive the other controller's commands. :func:`reserve_domain` picks
a domain id that no other bench process on this machine holds, and holds it
(an exclusive ``flock`` on a file in the temporary directory, released by
the operating system when the last process holding it ends, even on
SIGKILL) until :meth:`DomainReservation.release`. :func:`reserve_domain_id`
takes the reservation of one given id (a preset ``ROS_DOMAIN_ID``) and
raises :class:`DomainBusy` when a live bench run holds it.

A reservation belongs to a process tree: the lock file names the process
that took it, and a process whose ancestor holds the reservation (a run's
nodes, the test session's runs) joins it instead of being refused. The
runner hands its lock descriptor to its children (:meth:`DomainReservation.
pass_fds`, :data:`LOCK_FD_ENV`), so the id stays reserved until the last
process of the run is gone.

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
#: Environment variable naming the inherited descriptor of a run's lock file
#: (set by the runner for its children).
LOCK_FD_ENV = "HYST_DOMAIN_LOCK_FD"


class DomainBusy(RuntimeError):
    """The domain id asked for is held by a live bench run outside this process tree."""


class DomainReservation:
    """A domain id held (or joined) by this process; a context manager.

    Attributes
    ----------
    domain_id : int
        The reserved id.
    holder : int
        Process id that took the reservation (this one, or the ancestor it joined).
    """

    def __init__(self, domain_id: int, fd: int | None, holder: int | None = None) -> None:
        self.domain_id = domain_id
        self._fd: int | None = fd
        self.holder = os.getpid() if holder is None else holder

    @property
    def joined(self) -> bool:
        """True when an ancestor holds the reservation and this process only joined it."""
        return self._fd is None

    def pass_fds(self) -> tuple[int, ...]:
        """Descriptors a child process must inherit to hold the reservation with this one.

        Give them to :class:`subprocess.Popen` (``pass_fds``) with :meth:`child_env`.
        """
        return () if self._fd is None else (self._fd,)

    def child_env(self, env: dict) -> dict:
        """``env`` with :data:`LOCK_FD_ENV` naming the lock descriptor of :meth:`pass_fds`."""
        out = dict(env)
        if self._fd is not None:
            out[LOCK_FD_ENV] = str(self._fd)
        return out

    def release(self) -> None:
        """Give the id back (idempotent); children that inherited the lock keep it."""
        if self._fd is not None:
            os.close(self._fd)  # the lock drops when no process holds the file any more
            self._fd = None

    def __enter__(self) -> "DomainReservation":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def lock_file(domain_id: int) -> Path:
    """The lock file of ``domain_id``."""
    return LOCK_DIR / f"{domain_id}.lock"


def _try_lock(domain_id: int) -> int | None:
    """An open, exclusively locked descriptor of the id's lock file, None when it is held."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    fd = os.open(lock_file(domain_id), os.O_CREAT | os.O_RDWR, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    # the holder's process id, for processes that ask who holds it (its tree may join)
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


def _holder(domain_id: int) -> int | None:
    """Process id written in the id's lock file by its holder (None when unreadable)."""
    try:
        return int(lock_file(domain_id).read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


def _parent(pid: int) -> int | None:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(stat[stat.rindex(")") + 2:].split()[1])  # the field after the state


def ancestors() -> list[int]:
    """This process and its ancestors, nearest first (Linux ``/proc``; else the parent only)."""
    chain = [os.getpid()]
    while chain[-1] > 1:
        parent = _parent(chain[-1])
        if parent is None:
            if len(chain) == 1:
                chain.append(os.getppid())
            break
        if parent in chain or parent < 1:
            break
        chain.append(parent)
    return chain


def _inherited(domain_id: int, environ: dict) -> bool:
    """True when :data:`LOCK_FD_ENV` names an open descriptor of the id's lock file."""
    try:
        fd = int(environ.get(LOCK_FD_ENV, ""))
        st, want = os.fstat(fd), os.stat(lock_file(domain_id))
    except (ValueError, OSError):
        return False
    return (st.st_dev, st.st_ino) == (want.st_dev, want.st_ino)


def reserve_domain_id(domain_id: int, environ: dict | None = None) -> DomainReservation:
    """Take the reservation of ``domain_id``, or join it when this process tree holds it.

    Parameters
    ----------
    domain_id : int
        The id (a preset ``ROS_DOMAIN_ID``).
    environ : dict, optional
        Environment that may name an inherited lock descriptor
        (:data:`LOCK_FD_ENV`); default ``os.environ``.

    Raises
    ------
    DomainBusy
        When a bench process outside this process's ancestry holds the id.
    """
    env = os.environ if environ is None else environ
    if _inherited(domain_id, env):
        return DomainReservation(domain_id, None, _holder(domain_id))
    fd = _try_lock(domain_id)
    if fd is not None:
        return DomainReservation(domain_id, fd)
    holder = _holder(domain_id)
    if holder is not None and holder in ancestors():
        return DomainReservation(domain_id, None, holder)
    who = f"process {holder}" if holder is not None else "another process"
    raise DomainBusy(f"ROS_DOMAIN_ID={domain_id} is held by a live bench run ({who}, lock "
                     f"{lock_file(domain_id)}); unset ROS_DOMAIN_ID to get a free domain "
                     f"or choose another id")


def reserve_domain(first: int = FIRST_ID, last: int = LAST_ID,
                   rng: random.Random | None = None) -> DomainReservation:
    """Reserve a free domain id in ``[first, last]``, trying them in random order.

    Raises
    ------
    RuntimeError
        When every id in the range is held by another bench process.
    """
    ids = list(range(first, last + 1))
    (rng or random.SystemRandom()).shuffle(ids)
    for domain_id in ids:
        fd = _try_lock(domain_id)
        if fd is not None:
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


def preset_domain_id(environ: dict | None = None) -> int | None:
    """The ``ROS_DOMAIN_ID`` set in ``environ`` (``os.environ``), None when unset.

    Raises
    ------
    DomainBusy
        When it is set but is not an integer in 0-232 (the ids Fast DDS can map to ports).
    """
    env = os.environ if environ is None else environ
    text = env.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return None
    try:
        domain_id = int(text)
    except ValueError:
        domain_id = -1
    if not 0 <= domain_id <= 232:
        raise DomainBusy(f"ROS_DOMAIN_ID={text!r} is not a domain id (an integer 0-232)")
    return domain_id


def isolate_run(environ: dict | None = None) -> DomainReservation:
    """Give this process (and its children) a reserved domain.

    When ``ROS_DOMAIN_ID`` is already set (by the user, to talk to another
    machine, or by a test session that reserved one), that id's reservation
    is taken, or joined when this process's tree holds it
    (:func:`reserve_domain_id`). Otherwise a free id is reserved and
    exported, and discovery is limited to this machine unless
    ``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise. In both cases the
    bench's Fast DDS defaults (:func:`bench_dds_environment`) apply where
    the environment does not set them.

    Returns
    -------
    DomainReservation
        The reservation to hold for the run.

    Raises
    ------
    DomainBusy
        When the preset id is held by a live bench run outside this process
        tree, or is not a domain id.
    """
    env = os.environ if environ is None else environ
    bench_dds_environment(env)
    preset = preset_domain_id(env)
    if preset is not None:
        return reserve_domain_id(preset, env)
    reservation = reserve_domain()
    env["ROS_DOMAIN_ID"] = str(reservation.domain_id)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return reservation


def join_domain(environ: dict | None = None) -> DomainReservation | None:
    """A tool that publishes into a chosen domain: the preset id's reservation, or None.

    Unlike :func:`isolate_run` an unset ``ROS_DOMAIN_ID`` stays unset (the
    ROS default domain 0, which the bench never hands out), so ``hyst_replay``
    still reaches the user's own graph.

    Raises
    ------
    DomainBusy
        As :func:`reserve_domain_id`.
    """
    env = os.environ if environ is None else environ
    bench_dds_environment(env)
    preset = preset_domain_id(env)
    return None if preset is None else reserve_domain_id(preset, env)
