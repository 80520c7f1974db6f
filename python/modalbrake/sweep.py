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
"""

from __future__ import annotations

import numbers
import os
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

    An exception in a job is raised here; the jobs not yet started are cancelled first.
    Callers that must keep going on a failing job (an NLP that does not converge) return
    a status instead. Raises :class:`modalbrake.InvalidInputError` (a ValueError) if
    ``workers`` is not an integer >= 1.
    """
    from tqdm.auto import tqdm

    workers = _checked_workers(workers)
    jobs = list(jobs)
    bar = tqdm(total=len(jobs), desc=description, disable=not progress, unit="job")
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


def _on_processes(function, jobs, workers, bar) -> list:
    results: list = [None] * len(jobs)
    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        futures = {pool.submit(function, job): i for i, job in enumerate(jobs)}
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            bar.update()
    except BaseException:
        # A failed job (or Ctrl-C): do not wait for the jobs not yet started.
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
