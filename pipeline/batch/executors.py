"""Where a campaign's flights run: in this process, in a local process pool, or on Dask.

Each executor maps the one per-flight task, :func:`pipeline.run.process_flight`,
over keyword-argument dicts and yields the typed
:class:`~pipeline.run.FlightRecord` of each flight *as it finishes*, so that the
campaign writes that flight's stamp and run record at once (a run killed later
redoes only the unfinished flights).  A flight's own faults come back as a
failed record from ``process_flight``; what the executor itself must catch is a
worker that dies (killed, out of memory, a crash in native code): that flight is
recorded as failed and the others go on.

BLAS threads are pinned to one per worker: the numerical work is on 6×6
matrices, where a thread pool per worker only contends for the cores
(:mod:`pipeline.threads`).  ``process_flight`` pins them itself with
threadpoolctl; the environment variables set here make a worker that starts a
fresh interpreter (Dask, a spawned process) start with one thread too.
"""
from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Iterable, Iterator

from ..errors import EXIT_FAILED, UsageError
from ..record import FlightRecord

log = logging.getLogger(__name__)

#: The thread-count variables of the BLAS / OpenMP libraries numpy and scipy may use.
BLAS_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")


def default_workers() -> int:
    """The number of cores this process may use (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def pin_blas() -> None:
    """One BLAS / OpenMP thread in this process and the processes it starts."""
    for k in BLAS_ENV:
        os.environ[k] = "1"
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1)
    except ImportError:  # pragma: no cover - a declared dependency
        pass


#: how often a worker looks whether the campaign that started it is still alive, s
PARENT_POLL_S = 0.5


def die_with_parent(parent: int | None = None) -> None:
    """End this worker process (exit 1) as soon as its parent process is gone.

    ``kill -9`` of ``margins campaign --workers 2`` used to leave its workers running their flights (one
    for 15 minutes, holding the caller's pipes).  A daemon thread polls the parent's process id every
    :data:`PARENT_POLL_S`: when it is no longer ``parent`` (the process was reparented: its parent died),
    the worker ends at once with ``os._exit`` (no clean-up is owed: the campaign's outputs are written
    atomically, and a flight not finished is run again by the next campaign).  Portable; Linux's
    ``PR_SET_PDEATHSIG`` is not used because it follows the thread that started the worker, not the
    process."""
    import threading

    parent = os.getppid() if parent is None else parent
    if os.getppid() != parent:  # started by another process than the one named: nothing to watch
        log.debug("worker %d: its parent is %d, not %d: not watched", os.getpid(), os.getppid(), parent)
        return

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def worker_init() -> None:
    """A pool worker's start: one BLAS thread, and an end with its parent (:func:`die_with_parent`)."""
    pin_blas()
    die_with_parent()


def _lost(kw: dict, why: str, t0: float) -> FlightRecord:
    n = int(kw["flight_no"])
    return FlightRecord(n, "failed", EXIT_FAILED, f"flight {n:3d}: FAILED at worker: {why}", stage="worker",
                        kind="worker lost", elapsed_s=time.perf_counter() - t0)


def process_flight(**kw) -> FlightRecord:
    """:func:`pipeline.run.process_flight`, imported when a flight runs (not to plan or skip one)."""
    from ..run import process_flight as run

    return run(**kw)


def run_serial(kws: list[dict], fn: Callable[..., FlightRecord] = process_flight) -> Iterator[FlightRecord]:
    """One flight after the other in this process."""
    for kw in kws:
        yield fn(**kw)


def run_pool(kws: list[dict], workers: int, fn: Callable[..., FlightRecord] = process_flight
             ) -> Iterator[FlightRecord]:
    """``workers`` local processes.

    When a worker dies the pool is broken and every unfinished flight of it
    fails with it; those flights are then run again one per pool, so the flight
    that kills its worker is found and recorded, and the others complete.
    """
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    pending = {int(kw["flight_no"]): kw for kw in kws}
    isolate = False  # after a broken pool: one flight per pool
    while pending:
        batch = list(pending.items())[:1] if isolate else list(pending.items())
        t0 = time.perf_counter()
        broken = False
        with ProcessPoolExecutor(max_workers=1 if isolate else min(workers, len(batch)),
                                 initializer=worker_init) as ex:
            futs = {ex.submit(fn, **kw): n for n, kw in batch}
            for fut in as_completed(futs):
                n = futs[fut]
                try:
                    rec = fut.result()
                except BrokenProcessPool as exc:
                    if not isolate:
                        broken = True
                        continue
                    rec = _lost(pending[n], f"the worker process died ({exc or 'killed'})", t0)
                pending.pop(n)
                yield rec
        if broken:
            log.warning("a worker process died; running the %d unfinished flights one per process", len(pending))
            isolate = True


def run_dask(kws: list[dict], workers: int, scheduler: str | None,
             fn: Callable[..., FlightRecord] = process_flight) -> Iterator[FlightRecord]:
    """The same tasks on ``dask.distributed``: the cluster at ``scheduler``, or a ``LocalCluster``.

    The log and output directories must be on storage every worker reaches (they
    are passed as absolute paths).  A worker lost mid-flight fails that flight only.
    """
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise UsageError("--executor dask needs dask.distributed: pip install 'stability-margins[dask]'") from None
    pin_blas()  # a LocalCluster's worker processes inherit the environment
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        # no dashboard; the scheduler's HTTP server (health routes) still starts, and would take port 8787,
        # or warn and move on when another cluster has it: on a port of its own, on loopback
        cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=True,
                               dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                               silence_logs=logging.ERROR)
        client = Client(cluster)
        # the LocalCluster's worker processes are this process's children: they end with it
        client.run(die_with_parent, os.getpid())
    t0 = time.perf_counter()
    try:
        futs = {client.submit(fn, pure=False, key=f"flight-{int(kw['flight_no']):03d}-{os.getpid()}-{i}", **kw): kw
                for i, kw in enumerate(kws)}
        for fut in as_completed(futs):
            try:
                rec = fut.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker or a task the cluster could not run
                rec = _lost(futs[fut], f"{type(exc).__name__}: {exc}", t0)
            yield rec
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def executor(kind: str, workers: int, scheduler: str | None) -> Callable[[list[dict]], Iterable[FlightRecord]]:
    """The ``map`` of the campaign: ``"local"`` (serial for 1 worker, else a pool) or ``"dask"``."""
    if kind == "dask":
        try:
            import distributed  # noqa: F401 - checked before any flight runs
        except ImportError:
            raise UsageError("--executor dask needs dask.distributed: pip install 'stability-margins[dask]'") from None
        return lambda kws: run_dask(kws, workers, scheduler)
    if scheduler:
        raise UsageError("--scheduler needs --executor dask")
    if workers > 1:
        return lambda kws: run_pool(kws, workers) if len(kws) > 1 else run_serial(kws)
    return run_serial


__all__ = ["executor", "run_serial", "run_pool", "run_dask", "default_workers", "pin_blas", "BLAS_ENV"]
