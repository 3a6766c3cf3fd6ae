"""``hyst_benchmark_study``: the study engine's overhead on the LATM matrix.

Runs the cases of the shipped study ``latm_matrix`` (``--quick``:
``latm_matrix_quick``) two ways, one process per core each way:

* directly: a :class:`multiprocessing.pool.Pool` of a process per core
  (spawned, with the environment Dask's nanny gives its workers: one
  OpenMP/BLAS thread each) calls
  :func:`hyst_experiments.study.cases.run_case` on each case (what the
  engine's workers call), the next case as soon as a process is free;
* on the engine: ``hyst_study``'s path (:func:`hyst_experiments.study.run.run_study`
  on a :class:`distributed.LocalCluster` of a single-threaded worker per
  core: the task traffic, the journal and the Parquet/CSV writes included).

On a shared machine the load changes during a run, so the two paths take
turns: the cases are dealt into ``slices`` slices (every ``slices``-th
case, so each slice is a sample of the whole matrix), and each slice runs
directly and on the engine back to back, the path that goes first
alternating from slice to slice. The engine's slices go into one study
folder, each run resuming the table of the last one, so at the end it
holds the whole study's table as one ``hyst_study`` run would.

Both paths start cold (their processes' imports fall in their first
slice) and their start and shut-down (the pool's, the cluster's) are
counted. The overhead is ``engine wall / direct wall - 1`` over all
slices, target at most :data:`OVERHEAD_TARGET`, with each slice's ratio
and their spread; the CPU time of both paths is a cross-check the load
hardly moves: each path is charged this process (its threads, the
cluster's scheduler and nannies among them) and its own processes only
(the pool's workers; the cluster's workers, with their children), while
the other path's idle processes run meanwhile. A path's processes are
sampled every :data:`CPU_SAMPLE_PERIOD_S` while it runs
(:class:`CpuSampler`), so a worker that dies and is replaced (by the pool,
by its nanny) is charged its CPU time up to its last sample, and its
replacement from its start. The engine's table must hold the direct rows,
bit for bit.

Exit codes: 0 the target met; 1 the target not met, or a case failed on
either path (one line naming the case, no figures).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import json
import multiprocessing
import os
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

from hyst_common.console import console_main
from hyst_experiments.study.engine import positive_int

#: Issue 19's target: the engine costs at most 10 % over the direct calls.
OVERHEAD_TARGET = 0.10

#: Slices of the matrix the two paths take turns on (``--slices``).
DEFAULT_SLICES = 8

#: How often a running path's processes are sampled for their CPU time [s]
#: (a process that ends is charged up to its last sample).
CPU_SAMPLE_PERIOD_S = 0.5


class CaseFailed(RuntimeError):
    """A case of the matrix failed on one path; the message names the case and the error."""

    def __init__(self, path: str, index: int, scenario: str, values: dict[str, Any],
                 error: str) -> None:
        super().__init__(f"case {index} ({scenario}, {json.dumps(values, default=str)}) "
                         f"failed {path}: {error}")


def cpu_seconds(pids: Iterable[int] = ()) -> dict[int, float]:
    """CPU time (user + system) by pid of this process and of the processes ``pids``
    with their live descendants (a process gone is left out)."""
    import psutil
    procs = [psutil.Process()]
    for pid in pids:
        with contextlib.suppress(psutil.Error):
            proc = psutil.Process(pid)
            procs += [proc, *proc.children(recursive=True)]
    seconds = {}
    for proc in procs:
        with contextlib.suppress(psutil.Error):
            t = proc.cpu_times()
            seconds[proc.pid] = t.user + t.system
    return seconds


def child_pids(recursive: bool = True) -> set[int]:
    """The pids of this process's live descendants (``recursive=False``: its children)."""
    import psutil
    return {proc.pid for proc in psutil.Process().children(recursive=recursive)}


def cpu_between(before: dict[int, float], after: dict[int, float]) -> float:
    """CPU seconds spent between two :func:`cpu_seconds` (a process gone since counts
    until ``before``, a new one from its start)."""
    return sum(t - before.get(pid, 0.0) for pid, t in after.items())


@contextlib.contextmanager
def environment(values: dict[str, Any]) -> Iterator[None]:
    """``os.environ`` updated with ``values`` inside the block, as it was after it."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update({k: str(v) for k, v in values.items()})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class CpuSampler:
    """CPU seconds of this process and of a changing set of processes, sampled in a thread.

    Every ``period_s`` (and at :meth:`stop`) it reads :func:`cpu_seconds` of
    ``processes()`` (the processes as they are then, with their live
    descendants) and keeps each pid's latest figure: a process that ends is
    charged up to its last sample, one that starts from its start
    (:func:`cpu_between` of the first sample and the latest ones).

    Parameters
    ----------
    processes : callable
        The pids whose CPU time counts (besides this process's), at each sample.
    period_s : float, optional
        Sample period [s].
    """

    def __init__(self, processes: Callable[[], Iterable[int]],
                 period_s: float = CPU_SAMPLE_PERIOD_S) -> None:
        import threading
        self._processes = processes
        self._period_s = period_s
        self._first = cpu_seconds(processes())
        self._latest = dict(self._first)
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._run, name="cpu-sampler", daemon=True)
        self._thread.start()

    def _sample(self) -> None:
        self._latest.update(cpu_seconds(self._processes()))

    def _run(self) -> None:
        while not self._stopped.wait(self._period_s):
            self._sample()

    def stop(self) -> float:
        """Stop sampling; the CPU seconds spent since the sampler started."""
        self._stopped.set()
        self._thread.join()
        self._sample()
        return cpu_between(self._first, self._latest)


@dataclass
class PathTimes:
    """Wall and CPU seconds one path took: its start and stop, and each slice.

    ``processes`` says which processes are the path's own at a moment (set
    when they start; the pool's workers change when one is replaced): its
    CPU time is theirs (with their descendants) and this process's.
    """

    start_wall: float = 0.0
    start_cpu: float = 0.0
    stop_wall: float = 0.0
    stop_cpu: float = 0.0
    slice_wall: list[float] = field(default_factory=list)
    slice_cpu: list[float] = field(default_factory=list)
    processes: Callable[[], Iterable[int]] = lambda: ()

    @property
    def wall(self) -> float:
        return self.start_wall + sum(self.slice_wall) + self.stop_wall

    @property
    def cpu(self) -> float:
        return self.start_cpu + sum(self.slice_cpu) + self.stop_cpu


@contextlib.contextmanager
def timed(times: PathTimes, phase: str) -> Iterator[None]:
    """Add the wall and CPU time of the block to ``times`` (``start``, ``slice`` or ``stop``):
    the CPU time of this process and of ``times.processes()``, sampled during the block
    (:class:`CpuSampler`)."""
    w0, sampler = time.monotonic(), CpuSampler(lambda: times.processes())
    try:
        yield
    finally:
        cpu = sampler.stop()
    wall = time.monotonic() - w0
    if phase == "slice":
        times.slice_wall.append(wall)
        times.slice_cpu.append(cpu)
    else:
        setattr(times, f"{phase}_wall", getattr(times, f"{phase}_wall") + wall)
        setattr(times, f"{phase}_cpu", getattr(times, f"{phase}_cpu") + cpu)


def deal(n: int, slices: int) -> list[list[int]]:
    """Case indices ``0..n-1`` dealt into ``slices`` slices (every ``slices``-th one)."""
    return [list(range(k, n, slices)) for k in range(min(slices, n))]


def measure(quick: bool = False, processes: int | None = None,
            slices: int = DEFAULT_SLICES, first: int | None = None,
            log: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """The engine's overhead as rows (``figure``, ``value``, ``unit``, ``target``,
    ``target_met``, ``note``) for ``docs/PERFORMANCE.md``.

    Parameters
    ----------
    quick : bool, optional
        The quick matrix (a smoke run) instead of the full one.
    processes : int, optional
        Processes each way (default: one per core).
    slices : int, optional
        Slices the two paths take turns on.
    first : int, optional
        Run only the first ``first`` slices (a sample of the matrix, every
        ``slices``-th case, for a busy machine); default all.
    log : callable, optional
        Called with a line of progress after each slice.

    Raises
    ------
    CaseFailed
        A case failed on either path (the pool and the cluster are closed).
    """
    import dask

    from hyst_experiments.study.cases import run_case
    from hyst_experiments.study.engine import dask_client
    from hyst_experiments.study.run import run_study
    from hyst_experiments.study.spec import load_study
    from hyst_experiments.study.table import plain, same_rows

    name = "latm_matrix_quick" if quick else "latm_matrix"
    study = load_study(name)
    cases = study.cases
    processes = processes or os.cpu_count() or 1
    parts = deal(len(cases), slices)[:first]
    direct, engine = PathTimes(), PathTimes()
    direct_rows: dict[int, dict[str, Any]] = {}
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="hyst_benchmark_study_") as tmp:
        out, bags = Path(tmp) / "study", Path(tmp) / "direct_bags"
        done: list[int] = []
        outcome = None
        # the cluster and the pool in one stack: whatever raises (a Pool() that fails,
        # a Ctrl-C during the spawn, a failed case), the pool is terminated (not the
        # cases still queued) and the cluster closed
        with contextlib.ExitStack() as stack:
            with timed(engine, "start"):
                client = stack.enter_context(dask_client(workers=processes))
                nannies = frozenset(client.run(os.getpid).values())  # the nannies run here
                engine.processes = lambda: nannies
            # the pool's processes start here with the environment the engine's workers
            # get from their nanny (one thread each for OpenMP and BLAS)
            with timed(direct, "start"), \
                    environment(dask.config.get("distributed.nanny.pre-spawn-environ")):
                before = child_pids(recursive=False) | nannies
                pool = multiprocessing.get_context("spawn").Pool(processes)
                stack.callback(pool.terminate)
                # the pool's workers: this process's children it started, and any worker
                # the pool starts in place of one that died
                direct.processes = lambda: child_pids(recursive=False) - before
            call = functools.partial(run_case, metrics=study.metrics, graph=study.graph,
                                     bags_dir=bags)

            def run_direct(part: list[int]) -> None:
                rows = pool.imap(call, [cases[j] for j in part])
                for j in part:  # imap hands the rows back in the cases' order
                    try:
                        row = next(rows)
                    except Exception as exc:
                        raise CaseFailed("directly", cases[j].index, cases[j].scenario,
                                         dict(cases[j].values),
                                         f"{type(exc).__name__}: {exc}") from exc
                    direct_rows[j] = {k: plain(v) for k, v in row.items()}

            def run_engine(part: list[int]) -> None:
                nonlocal outcome
                done.extend(part)
                sub = dataclasses.replace(study, cases=tuple(cases[j] for j in sorted(done)))
                outcome = run_study(sub, out, client, progress=False)
                if outcome.failures:
                    f = outcome.failures[0]
                    more = len(outcome.failures) - 1
                    raise CaseFailed("on the engine", f["case_index"], f["scenario"],
                                     f["values"], f["error"]
                                     + (f" ({more} more cases failed)" if more else ""))

            for k, part in enumerate(parts):
                turns = [(direct, run_direct), (engine, run_engine)]
                for times, run in (turns if k % 2 == 0 else turns[::-1]):
                    with timed(times, "slice"):
                        run(part)
                if log:
                    log(f"slice {k + 1}/{len(parts)} ({len(part)} cases): wall direct "
                        f"{direct.slice_wall[-1]:.1f} s, engine {engine.slice_wall[-1]:.1f} s; "
                        f"CPU direct {direct.slice_cpu[-1]:.1f} s, engine "
                        f"{engine.slice_cpu[-1]:.1f} s; load {os.getloadavg()[0]:.1f}")
            with timed(direct, "stop"):
                pool.close()
                pool.join()
            with timed(engine, "stop"):
                stack.close()  # the pool's terminate (a no-op now), then the cluster
    load1 = os.getloadavg()[0]
    ran = sorted(j for part in parts for j in part)
    same = outcome is not None and same_rows(outcome.rows, [direct_rows[j] for j in ran])
    row = overhead_row(name, len(ran), processes, direct, engine, same, (load0, load1))
    row["matrix_cases"] = len(cases)
    if len(ran) < len(cases):
        row["note"] += f"; {len(parts)} of {slices} slices: {len(ran)} of {len(cases)} cases"
    return [row]


def overhead_row(study: str, cases: int, processes: int, direct: PathTimes, engine: PathTimes,
                 same: bool, load: tuple[float, float]) -> dict[str, Any]:
    """The figures of a measurement (``figure``, ``value`` in %, ``unit``, ``target``,
    ``target_met``, ``note`` and the times of both paths).

    Parameters
    ----------
    study : str
        The study measured.
    cases, processes : int
        Its cases; processes each way.
    direct, engine : PathTimes
        The times of both paths, a slice each in the same order.
    same : bool
        Whether the engine's table held the direct rows, bit for bit.
    load : tuple of float
        The load average (1 min) before and after.
    """
    overhead = engine.wall / direct.wall - 1.0
    cpu_overhead = engine.cpu / direct.cpu - 1.0
    ratios = [e / d - 1.0 for e, d in zip(engine.slice_wall, direct.slice_wall)]
    spread = statistics.stdev(ratios) if len(ratios) > 1 else 0.0
    note = (f"`{study}`: {cases} cases in {len(ratios)} slices taking turns, "
            f"{processes} processes each way; wall: direct {direct.wall:.1f} s, engine "
            f"{engine.wall:.1f} s (start and stop {direct.start_wall + direct.stop_wall:.1f} s "
            f"and {engine.start_wall + engine.stop_wall:.1f} s); per slice "
            f"{', '.join(f'{100 * r:+.1f}' for r in ratios)} % (mean "
            f"{100 * statistics.fmean(ratios):+.1f} %, standard deviation {100 * spread:.1f} %); "
            f"CPU: direct {direct.cpu:.1f} s, engine {engine.cpu:.1f} s "
            f"({100 * cpu_overhead:+.1f} %; each path's own processes and this one, the "
            f"other path's idle processes running meanwhile); "
            f"rows {'identical' if same else 'DIFFERENT'}; "
            f"load average {load[0]:.1f} -> {load[1]:.1f}")
    return {"figure": "study engine overhead on the LATM matrix (Dask against direct calls)",
            "value": round(100 * overhead, 1), "unit": "%",
            "target": 100 * OVERHEAD_TARGET, "target_met": overhead <= OVERHEAD_TARGET and same,
            "note": note, "direct_s": direct.wall, "engine_s": engine.wall,
            "direct_start_stop_s": direct.start_wall + direct.stop_wall,
            "engine_start_stop_s": engine.start_wall + engine.stop_wall,
            "direct_cpu_s": direct.cpu, "engine_cpu_s": engine.cpu,
            "cpu_overhead_pct": round(100 * cpu_overhead, 1),
            "slice_overhead_pct": [round(100 * r, 1) for r in ratios],
            "slice_spread_pct": round(100 * spread, 1),
            "slices": len(ratios), "cases": cases, "processes": processes,
            "load_average": [round(load[0], 2), round(load[1], 2)], "rows_identical": same}


@console_main
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hyst_benchmark_study``.

    Returns
    -------
    int
        0 the target met; 1 the target not met, or a case failed (one line
        naming it on stderr).
    """
    p = argparse.ArgumentParser(prog="hyst_benchmark_study", description=__doc__.split("\n\n")[0],
                                epilog="exit codes: 0 the target met; 1 the target not met, "
                                       "or a case failed on either path (one line naming it)")
    p.add_argument("--quick", action="store_true", help="the quick matrix (a smoke run)")
    p.add_argument("--processes", type=positive_int,
                   help="processes each way (default: one per core)")
    p.add_argument("--slices", type=positive_int, default=DEFAULT_SLICES,
                   help=f"slices the two paths take turns on (default {DEFAULT_SLICES})")
    p.add_argument("--first", type=positive_int, metavar="N",
                   help="run only the first N slices (a sample of the matrix; default all)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = p.parse_args(argv)
    try:
        rows = measure(args.quick, args.processes, args.slices, args.first,
                       log=lambda line: print(f"hyst_benchmark_study: {line}", file=sys.stderr,
                                              flush=True))
    except CaseFailed as exc:
        print(f"hyst_benchmark_study: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        for r in rows:
            print(f"{r['figure']}: {r['value']} {r['unit']} (target <= {r['target']:g}: "
                  f"{'met' if r['target_met'] else 'NOT met'}); {r['note']}")
    return 0 if all(r["target_met"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
