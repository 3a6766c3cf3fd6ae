"""The engine of every sweep: tasks on Dask distributed, on this machine or a cluster.

One mechanism for ``hyst_study`` and every tool that runs many cases
(``hyst_sweep``, ``hyst_characterise``, ``hyst_compare``, the PSO of
``hyst_identify``, the ``hyst_results_*`` runs): :func:`dask_client` opens
a client, :func:`map_tasks` submits one task per item and hands each result
(or failure, with its traceback) back as it comes, with a progress bar
(rate and time left) over the futures.

Where the tasks run:

* ``scheduler`` (``--scheduler tcp://HOST:8786``) or the environment's
  ``DASK_SCHEDULER_ADDRESS``: the existing cluster there (its workers need
  this workspace installed and sourced, and the scenario, model and bag
  paths on storage they share with this machine);
* otherwise a :class:`distributed.LocalCluster` on this machine, one
  single-threaded worker process per core (``workers`` to choose).

A worker that dies mid-task (killed, out of memory) is replaced by Dask,
which runs its tasks again on another worker: a task's result does not
depend on where it ran (seeded cases), so the results are the same.
"""

from __future__ import annotations

import contextlib
import logging
import os
import traceback
import uuid
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence

from hyst_experiments.progress import ProgressBar

if TYPE_CHECKING:  # distributed is imported on use: the tools' --help stays quick
    from distributed import Client

#: The environment variable Dask itself reads for the scheduler's address.
SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"


def scheduler_address(scheduler: str | None) -> str | None:
    """The cluster to use: ``scheduler``, else ``$DASK_SCHEDULER_ADDRESS``, else None (local)."""
    return scheduler or os.environ.get(SCHEDULER_ENV) or None


#: Dask settings of the local cluster: its periodic book-keeping made rarer (the
#: workers' profiler, every server's event-loop tick, the memory and system
#: monitors, work stealing). With Dask's defaults an idle cluster's
#: book-keeping takes CPU time the cases lose on a busy machine
#: (``hyst_benchmark_study`` measures the overhead, docs/PERFORMANCE.md). The
#: profiler and the system monitor only feed the diagnostics page; the memory
#: limit is still enforced, checked every second: a worker may overshoot its
#: memory limit for up to 1 s before its nanny acts.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "10s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.scheduler.work-stealing-interval": "1s",
}


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None
                ) -> Iterator["Client"]:
    """A Dask client on the given cluster, or on a new local one (closed on exit).

    Parameters
    ----------
    scheduler : str, optional
        Scheduler address (``tcp://HOST:8786``); default
        ``$DASK_SCHEDULER_ADDRESS``, else a :class:`LocalCluster`.
    workers : int, optional
        Worker processes of the local cluster (default: one per core).
    """
    import dask
    from distributed import Client, LocalCluster

    address = scheduler_address(scheduler)
    if address:
        with Client(address, timeout="30s") as client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    with dask.config.set(LOCAL_CLUSTER_CONFIG), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                         # a free port for the diagnostics page (8787 may be another cluster's)
                         dashboard_address=":0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client


@dataclass(frozen=True)
class TaskFailure:
    """A task that raised.

    Attributes
    ----------
    index : int
        Position of its item.
    error : str
        ``Type: message``.
    traceback : str
        Where it raised (on the worker).
    """

    index: int
    error: str
    traceback: str


def map_tasks(client: "Client", fn: Callable[..., Any], items: Sequence[Any], *,
              label: str, unit: str = "case", key_prefix: str | None = None,
              note: Callable[[int, Any], str] | None = None,
              on_result: Callable[[int, Any], None] | None = None,
              on_failure: Callable[[TaskFailure], None] | None = None,
              progress: bool = True, args: tuple = ()) -> list[Any]:
    """Run ``fn(item, *args)`` for every item as Dask tasks; results in the items' order.

    Parameters
    ----------
    client : Client
        Where the tasks run (:func:`dask_client`).
    fn : callable
        A function importable on the workers (a module's top level).
    items : sequence
        One task each.
    label, unit : str
        The progress bar's label and unit.
    key_prefix : str, optional
        Prefix of the task keys (default ``label``; a fresh suffix makes
        every call's keys its own).
    note : callable, optional
        ``note(index, result)``: text shown after the bar when a task ends.
    on_result : callable, optional
        Called in this process with ``(index, result)`` as each task ends.
    on_failure : callable, optional
        Called with a :class:`TaskFailure` when a task raises; the others go
        on, and the failed item's result is None. Without it the first
        failure cancels the rest and raises.
    progress : bool, optional
        Draw the bar (stderr).
    args : tuple, optional
        More arguments of every call (a large one is sent to every worker once).

    Raises
    ------
    Exception
        The first task's exception, when ``on_failure`` is None.
    """
    from distributed import as_completed

    results: list[Any] = [None] * len(items)
    if not items:
        return results
    prefix = f"{key_prefix or label}-{uuid.uuid4().hex[:12]}"  # never an earlier call's key
    shared = [client.scatter(a, broadcast=True) if _large(a) else a for a in args]
    futures = {client.submit(fn, item, *shared, key=f"{prefix}-{j}", pure=False): j
               for j, item in enumerate(items)}
    bar = ProgressBar(label, len(items), enabled=progress, unit=unit)
    try:
        for future in as_completed(futures):
            j = futures[future]
            if future.status == "error":
                exc = future.exception()
                tb = "".join(traceback.format_tb(future.traceback()))
                failure = TaskFailure(j, f"{type(exc).__name__}: {exc}", tb)
                if on_failure is None:
                    raise exc
                on_failure(failure)
                bar.advance(f"item {j} failed")
                continue
            results[j] = future.result()
            if on_result is not None:
                on_result(j, results[j])
            bar.advance(note(j, results[j]) if note else "")
    finally:
        bar.close()
        client.cancel(list(futures))
    return results


def _large(value: Any) -> bool:
    """Worth sending to the workers once, not with every task (arrays, big lists)."""
    nbytes = getattr(value, "nbytes", None)
    return (nbytes is not None and nbytes > 1 << 16) or \
        (isinstance(value, (list, tuple, dict)) and len(value) > 1000)


def run_tasks(fn: Callable[..., Any], items: Sequence[Any], *, label: str,
              scheduler: str | None = None, workers: int | None = None,
              client: "Client | None" = None, **kw: Any) -> list[Any]:
    """:func:`map_tasks` on ``client``, or on a client of :func:`dask_client` made for it."""
    if client is not None:
        return map_tasks(client, fn, items, label=label, **kw)
    with dask_client(scheduler, workers) as c:
        return map_tasks(c, fn, items, label=label, **kw)


def positive_int(text: str) -> int:
    """An argparse type: a positive integer (a one-line error otherwise)."""
    import argparse
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return n


def add_scheduler_argument(parser: Any) -> None:
    """The ``--scheduler`` (and ``--workers``) options every sweeping tool has."""
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="Dask scheduler of an existing cluster, e.g. tcp://HOST:8786 "
                             f"(default ${SCHEDULER_ENV}, else a local cluster)")
    parser.add_argument("--workers", type=positive_int, metavar="N",
                        help="worker processes of the local cluster (default: one per core)")


__all__ = ["LOCAL_CLUSTER_CONFIG", "SCHEDULER_ENV", "TaskFailure", "add_scheduler_argument", "dask_client",
           "map_tasks", "positive_int", "run_tasks", "scheduler_address"]
