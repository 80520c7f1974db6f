"""Batches of braking NLPs, through :func:`modalbrake.sweep.map_jobs` (progress, processes, Dask).

Each worker builds the solver once (the first job of the batch it runs,
:func:`modalbrake.sweep.worker_value`) and reuses it for every further state of the batch.
Every state starts from its own real-time plan,
never from another state's solution, so the results do not depend on which worker
solved which state (workers=1 and workers=2 agree; the tests check it).
"""

from __future__ import annotations

import uuid
from typing import Any, Iterable, Optional, Union

from ..sweep import map_jobs, worker_value


def solve_many(robot, states: Iterable, intervals: int = 100, *, scheduler: Union[None, str, Any] = None,
               workers: Optional[int] = None, progress: bool = True, **options) -> list:
    """The minimum-time stop from every state of ``states`` (``robot.state(...)`` each).

    Args:
        robot: the :class:`modalbrake.Robot` of every state.
        states: iterable of :class:`modalbrake.BrakeState`.
        intervals: grid intervals N of every NLP.
        scheduler, workers, progress: as :func:`modalbrake.sweep.map_jobs` (None/None:
            one local process per core; workers=1: this process; a Dask address or
            client: that cluster).
        **options: further :class:`OptimalBraking` keyword arguments (tie_break, hessian, ...).

    Returns:
        One :class:`OptimalStop` per state, in order; a state IPOPT could not solve has
        ``success=False`` and its status (the batch goes on).
    """
    from .nlp import OptimalBraking

    OptimalBraking._check_options(intervals, options)  # bad options fail here, not in every worker
    token = uuid.uuid4().hex
    jobs = [(token, robot, int(intervals), dict(options), state) for state in states]
    return map_jobs(_solve_job, jobs, scheduler=scheduler, workers=workers, progress=progress,
                    description=f"optimal stops (N={intervals})")


def _solve_job(job):
    """One state of a batch: the worker's solver for this batch (built on first use)."""
    from .nlp import OptimalBraking

    token, robot, intervals, options, state = job
    solver = worker_value(("modalbrake.optimal.batch", token), lambda: OptimalBraking(robot, intervals, **options))
    return solver.solve(state)
