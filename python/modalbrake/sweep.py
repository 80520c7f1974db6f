"""One way to run many independent jobs: in this process, in local processes, or on Dask.

Every long batch in modalbrake (the braking map, the optimal-reference NLP batches, the
Annex B grid) goes through :func:`map_jobs`, so all of them show progress and all of
them scale out to a Dask cluster with the same ``scheduler`` argument.

- ``scheduler=None`` (default) and ``workers=1``: a plain loop in this process.
- ``scheduler=None`` and ``workers>1`` (or ``None`` = one per core): local processes
  (``concurrent.futures.ProcessPoolExecutor``).
- ``scheduler="tcp://HOST:PORT"`` (or a ``dask.distributed.Client``): the jobs run on
  that Dask cluster; ``workers`` is then ignored (the cluster has its own).

Results come back in the order of ``jobs`` whatever the execution, so a sweep's output
does not depend on where it ran. ``function`` must be picklable (a module-level
function, or a ``functools.partial`` of one). Each job is one task: give jobs that take
at least tens of milliseconds (batch small items into chunks), or the scheduling
overhead (about a millisecond per task on Dask) dominates.

Workers end with the process that started them: while a batch runs, SIGTERM raises
``SystemExit`` here (:func:`sigterm_exits`), so the local workers are stopped and a Dask
batch is cancelled, and each local worker also ends by itself within a fraction of a
second once its parent is gone, even after a SIGKILL that no cleanup sees.
"""

from __future__ import annotations

import collections
import contextlib
import multiprocessing
import numbers
import os
import signal
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Callable, Iterable, Optional, Union

from .errors import InvalidInputError


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def map_jobs(function: Callable[[Any], Any], jobs: Iterable[Any], *, scheduler: Union[None, str, Any] = None,
             workers: Optional[int] = None, progress: bool = True, description: str = "jobs") -> list:
    """``[function(job) for job in jobs]``, run where ``scheduler``/``workers`` say, with a progress bar.

    An exception in a job is raised here; the jobs not yet started are cancelled first,
    and local workers are stopped mid-job.
    Callers that must keep going on a failing job (an NLP that does not converge) return
    a status instead. Raises :class:`modalbrake.InvalidInputError` (a ValueError) if
    ``workers`` is not an integer >= 1.
    """
    from tqdm.auto import tqdm

    workers = _checked_workers(workers)
    jobs = list(jobs)
    bar = tqdm(total=len(jobs), desc=description, disable=not progress, unit="job")
    with sigterm_exits():
        try:
            if scheduler is not None:
                return _on_dask(function, jobs, scheduler, bar)
            if workers == 1 or len(jobs) <= 1:
                results = []
                for job in jobs:
                    results.append(function(job))
                    bar.update()
                return results
            return _on_processes(function, jobs, min(workers, len(jobs)), bar)
        finally:
            bar.close()


#: Values one worker thread keeps: enough for the few kinds one batch needs, few enough
#: that a long-lived Dask worker does not accumulate robots and solvers of old batches.
KEPT_WORKER_VALUES = 8

_worker_values = threading.local()


def worker_value(key, build: Callable[[], Any]) -> Any:
    """``build()``, made once per ``key`` in this worker thread and reused by its later jobs.

    A job shipped to a process or a Dask worker carries plain values; what it builds from
    them (a robot, its planners, an NLP solver) is built on the worker's first job and kept
    for the next ones. Per thread, as Pinocchio data and CasADi functions are not shared
    between threads. ``key`` is hashable and names everything ``build`` depends on; the
    least recently used of more than :data:`KEPT_WORKER_VALUES` values is dropped.
    """
    values = _worker_values.__dict__.setdefault("values", collections.OrderedDict())
    if key in values:
        values.move_to_end(key)
        return values[key]
    value = values[key] = build()
    while len(values) > KEPT_WORKER_VALUES:
        values.popitem(last=False)
    return value


def _checked_workers(workers) -> int:
    if workers is None:
        return default_workers()
    if isinstance(workers, bool) or not isinstance(workers, numbers.Integral):
        raise InvalidInputError(f"workers = {workers!r} must be an integer >= 1 (or None: one per core)",
                                field="workers")
    if workers < 1:
        raise InvalidInputError(f"workers = {workers} must be >= 1", field="workers", value=float(workers),
                                bound=1.0)
    return int(workers)


@contextlib.contextmanager
def sigterm_exits():
    """While active, SIGTERM raises ``SystemExit(143)`` in the main thread instead of ending
    the process on the spot, so that cleanup runs first (workers stopped, temporary files
    removed). Only where SIGTERM still has its default action: an application's own
    handler, or one outside the main thread, is left alone."""
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield
        return
    signal.signal(signal.SIGTERM, _exit_on_signal)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _exit_on_signal(signum, frame):
    raise SystemExit(128 + signum)


def _end_with_parent(parent_pid) -> None:
    """Pool initializer: the worker ends (os._exit) as soon as its parent is gone.

    ``parent_pid`` None: the parent is the forkserver, which itself ends with the main
    process. SIGTERM gets its default action back: a forked worker inherits the parent's
    handler, which would turn a SIGTERM into an error result of the job it is running.
    """
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    parent_pid = os.getppid() if parent_pid is None else parent_pid
    if os.getppid() != parent_pid:  # the parent ended before this worker started
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="modalbrake-parent-watch", daemon=True).start()


def _watch_parent(parent_pid: int) -> None:
    # An orphan is adopted by init or a subreaper: its parent id changes.
    while os.getppid() == parent_pid:
        time.sleep(0.2)
    os._exit(1)


def _on_processes(function, jobs, workers, bar) -> list:
    results: list = [None] * len(jobs)
    context = multiprocessing.get_context()
    parent = None if context.get_start_method() == "forkserver" else os.getpid()
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_end_with_parent,
                               initargs=(parent,))
    try:
        futures = {pool.submit(function, job): i for i, job in enumerate(jobs)}
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            bar.update()
    except BaseException:
        # A failed job, Ctrl-C or SIGTERM: the batch is void, so its workers end now, mid-job.
        for process in list((pool._processes or {}).values()):  # no public way before Python 3.14
            process.kill()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return results


def _on_dask(function, jobs, scheduler, bar) -> list:
    from dask.distributed import Client, as_completed as dask_as_completed

    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    futures = []
    try:
        # pure=False: jobs that look alike (same arguments) still each run.
        futures = client.map(function, jobs, pure=False)
        index = {future.key: i for i, future in enumerate(futures)}
        results: list = [None] * len(jobs)
        for future in dask_as_completed(futures):
            results[index[future.key]] = future.result()
            bar.update()
        return results
    except BaseException:
        # A caller's long-lived client must not keep running the rest of a failed batch.
        client.cancel(futures)
        raise
    finally:
        if client is not scheduler:
            client.close()
