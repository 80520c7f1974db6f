"""Batches of braking NLPs, through :func:`modalbrake.sweep.map_jobs` (progress, processes, Dask).

Each worker process builds the solver once (the first job it runs) and reuses it for
every further state of the same batch. Every state starts from its own real-time plan,
never from another state's solution, so the results do not depend on which worker
solved which state (workers=1 and workers=2 agree; the tests check it).
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from typing import Any, Iterable, Optional, Union

import numpy as np

from ..sweep import map_jobs

# Solvers built in this process, by batch token: {token: OptimalBraking}. Only the most
# recent batch is kept, so a long-lived Dask worker does not accumulate solvers.
_SOLVERS: dict = {}


@dataclass(frozen=True)
class RobotSpec:
    """What a worker needs to rebuild the robot: the reduced Pinocchio model (picklable)
    and the limits as arrays. (``Robot`` itself does not pickle: its limits hold the C++
    limits object.)"""

    model: Any
    limits: dict
    name: str
    ee_frame: str

    @classmethod
    def from_robot(cls, robot) -> "RobotSpec":
        from ..limits import _UNITS

        return cls(model=robot.model, limits={k: np.array(getattr(robot.limits, k)) for k in _UNITS},
                   name=robot.name, ee_frame=robot.ee_frame)

    def build(self):
        """The robot: the reduced model with every joint moving (nothing left to lock)."""
        import pinocchio as pin

        from ..limits import Limits
        from ..robot import Robot

        return Robot(self.model, Limits(**self.limits), moving_joints=list(range(1, self.model.njoints)),
                     locked_configuration=pin.neutral(self.model), ee_frame=self.ee_frame, name=self.name)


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
    spec = RobotSpec.from_robot(robot)
    token = uuid.uuid4().hex
    jobs = [(token, spec, int(intervals), dict(options), state) for state in states]
    return map_jobs(_solve_job, jobs, scheduler=scheduler, workers=workers, progress=progress,
                    description=f"optimal stops (N={intervals})")


def _solve_job(job):
    """One state of a batch: the worker's solver for this batch (built on first use)."""
    from .nlp import OptimalBraking

    token, spec, intervals, options, state = job
    solver = _SOLVERS.get(token)
    if solver is None:
        _SOLVERS.clear()
        solver = _SOLVERS[token] = OptimalBraking(spec.build(), intervals, **options)
    return solver.solve(state)
