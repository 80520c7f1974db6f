"""Building a braking map: the rows of sampled configurations, computed in chunks
through :func:`modalbrake.sweep.map_jobs` (see :mod:`modalbrake.map`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Optional, Sequence

import numpy as np

from .._core import __version__
from ..errors import InvalidInputError, ModalbrakeError
from ..modal_limits import modal_decomposition, modal_limits
from ..planner import FLAGS, METHODS  # METHODS: every planner method, the modal-limit ones and beyond
from ..sweep import worker_value
from ..validation import positive_int
from .boxes import SYMMETRIC_METHODS, worst_state
from .columns import BOXES, column_names
from .file import FORMAT, FORMAT_VERSION, table
from .query import BrakingMap, checked_configuration
from .recipe import LIMIT_FIELDS, RobotRecipe
from .sampling import design_velocities, sample_configurations, state_dynamics, velocity_vertices


def _worker_context(recipe: RobotRecipe, methods: tuple):
    """The worker's robot and its planners of ``methods``, built on its first chunk."""
    def build():
        from ..planner import BrakePlanner

        robot = recipe.build()
        return robot, {m: BrakePlanner(robot.limits, m) for m in methods}
    return worker_value(("modalbrake.map", recipe, methods), build)


@dataclass(frozen=True)
class _Job:
    """What a worker needs besides the configurations: plain values only (picklable)."""

    recipe: RobotRecipe
    speed: float
    dt: float
    methods: tuple


def _configuration(robot, planners: dict, job: _Job, q: np.ndarray) -> dict:
    """One row of the map: modal limits at the design states, worst-case stops over the vertices."""
    L = robot.limits
    dofs = robot.dofs
    row: dict = {f"q_j{j}": float(x) for j, x in zip(robot.moving_joints, q)}
    M = robot.mass_matrix(q)
    Q, m = modal_decomposition(M)
    row.update({f"m_{i + 1}": float(x) for i, x in enumerate(m)})
    Mdot_s, n_s = state_dynamics(robot, q, design_velocities(L.dq_max, job.speed))
    Mdot_w, n_w = worst_state(L, Q, Mdot_s, n_s)
    for method in SYMMETRIC_METHODS:
        lim = modal_limits(M, L, method, Mdot=Mdot_w, n=n_w)
        for box in BOXES:
            row.update({f"{method}_{box}_{i + 1}": float(x) for i, x in enumerate(getattr(lim, box))})
    for method in job.methods:
        time_, path, disp = -np.inf, -np.inf, -np.inf
        angles = np.zeros(dofs)
        flags, worst = 0, -1
        for k, dq in enumerate(velocity_vertices(L.dq_max, job.speed)):
            plan = robot.plan(planners[method], robot.state(q, dq))  # 'direct': checked along the stop
            pred = robot.predict(plan, job.dt)
            time_ = max(time_, pred.stopping_time)
            if pred.path_length > path:
                path, worst = pred.path_length, k
            disp = max(disp, pred.displacement)
            angles = np.maximum(angles, np.abs(pred.stopping_angles))
            flags |= sum(FLAGS[name] for name in plan.flags)
        row.update({f"{method}_stopping_time": time_, f"{method}_path_length": path,
                    f"{method}_displacement": disp, f"{method}_flags": flags, f"{method}_worst_vertex": worst})
        row.update({f"{method}_stopping_angle_j{j}": float(a) for j, a in zip(robot.moving_joints, angles)})
    row["error"] = ""
    return row


def _map_chunk(job: _Job, qs: np.ndarray) -> list[dict]:
    """The rows of a chunk of configurations; a configuration the core refuses gets NaN
    values and its reason in ``error`` instead of stopping the whole sweep."""
    robot, planners = _worker_context(job.recipe, job.methods)
    names = column_names(robot.moving_joints, job.methods)
    rows = []
    for q in qs:
        try:
            rows.append(_configuration(robot, planners, job, q))
        except ModalbrakeError as error:
            row = {name: (-1 if name.endswith(("_flags", "_worst_vertex")) else np.nan) for name in names}
            row.update({f"q_j{j}": float(x) for j, x in zip(robot.moving_joints, q)})
            row["error"] = f"{type(error).__name__}: {error}"
            rows.append(row)
    return rows


def build_map(recipe: Optional[RobotRecipe] = None, *, samples: int = 256, sampling: str = "halton",
              speed: float = 1.0, dt: float = 1e-2, seed: int = 0, methods: Sequence[str] = METHODS,
              configurations=None, chunk_size: Optional[int] = None, scheduler=None,
              workers: Optional[int] = None, progress: bool = True) -> "BrakingMap":
    """Samples and computes a braking map (see the module docstring).

    Args:
        recipe: the robot (:class:`RobotRecipe`); default the Panda, joints 1, 2, 4 moving,
            the others at the ready pose.
        samples, sampling, seed: see :func:`sample_configurations`.
        speed: fraction of dq_max of the velocity vertices, in (0, 1].
        dt: prediction grid [s] of the end-effector path (1e-2 s: path lengths within
            about 2e-5 relative of dt = 1e-3 on the Panda).
        methods: planner methods whose stops are stored.
        configurations: explicit configurations (rows, [rad]) instead of sampling.
        chunk_size: configurations per job (default: about 8 jobs per worker thread, at
            most 64; 16 threads assumed for a scheduler address).
        scheduler, workers, progress: as :func:`modalbrake.sweep.map_jobs`.
    """
    from ..sweep import default_workers, map_jobs

    recipe = RobotRecipe.panda() if recipe is None else recipe
    if not isinstance(recipe, RobotRecipe):
        raise InvalidInputError(f"recipe must be a RobotRecipe, not {type(recipe).__name__}", field="recipe")
    speed = float(speed)
    if not 0.0 < speed <= 1.0:
        raise InvalidInputError(f"speed = {speed:g} must be in (0, 1] (fraction of dq_max)", field="speed",
                                value=speed, bound=1.0)
    dt = float(dt)
    if not dt > 0.0 or not np.isfinite(dt):
        raise InvalidInputError(f"dt = {dt:g} must be > 0 [s]", field="dt", value=dt, bound=0.0)
    methods = tuple(methods)
    bad = [m for m in methods if m not in METHODS]
    if bad or not methods:
        raise InvalidInputError(f"methods {list(methods)} must be a non-empty subset of {METHODS}", field="methods")
    robot = recipe.build()
    if configurations is None:
        qs = sample_configurations(robot.limits, samples, sampling, seed)
    else:
        qs = _configurations(configurations, robot)
        sampling = "given"
    chunk = _chunk_size(chunk_size, len(qs), scheduler, workers, default_workers)
    job = _Job(recipe, speed, dt, methods)
    chunks = [qs[i:i + chunk] for i in range(0, len(qs), chunk)]
    parts = map_jobs(partial(_map_chunk, job), chunks, scheduler=scheduler, workers=workers, progress=progress,
                     description=f"braking map ({len(qs)} configurations)")
    rows = [row for part in parts for row in part]
    info = _metadata(robot, recipe, job, sampling, len(qs), seed, qs)
    return BrakingMap(table(rows, column_names(robot.moving_joints, methods)), info, robot)

def _chunk_size(chunk_size, count, scheduler, workers, default_workers) -> int:
    """About 8 jobs per worker thread (load balance), at most 64 configurations per job."""
    if chunk_size is not None:
        return positive_int(chunk_size, "chunk_size")
    if scheduler is None:
        parallel = default_workers() if workers is None else max(1, int(workers))
    else:
        parallel = _dask_threads(scheduler)
    return int(max(1, min(64, -(-count // (8 * parallel)))))


def _dask_threads(scheduler) -> int:
    """Worker threads of a Dask client's cluster; 16 for an address (not asked, to connect once)."""
    try:
        from dask.distributed import Client
    except ImportError:
        return 16
    if isinstance(scheduler, Client):
        return max(1, sum(w.get("nthreads", 1) for w in scheduler.scheduler_info()["workers"].values()))
    return 16


def _configurations(values, robot) -> np.ndarray:
    qs = np.atleast_2d(np.asarray(values, dtype=float))
    if qs.ndim != 2 or qs.shape[1] != robot.dofs or len(qs) == 0:
        raise InvalidInputError(f"configurations have shape {np.shape(values)}, expected (count, {robot.dofs})",
                                field="configurations")
    for q in qs:
        checked_configuration(q, robot)
    return qs


def _metadata(robot, recipe: RobotRecipe, job: _Job, sampling: str, count: int, seed: int, qs) -> dict:
    per_axis = None
    if sampling == "grid":
        per_axis = [int(len(np.unique(qs[:, j]))) for j in range(robot.dofs)]
    L = robot.limits
    return {
        "format": FORMAT, "format_version": FORMAT_VERSION, "modalbrake_version": __version__,
        "robot": recipe.to_dict(), "robot_name": robot.name, "joint_names": list(robot.joint_names),
        "moving_joints": list(robot.moving_joints), "locked_configuration": robot.q_locked.tolist(),
        "ee_frame": robot.ee_frame,
        "limits": {f: getattr(L, f).tolist() for f in LIMIT_FIELDS},
        "speed": job.speed, "dq_vertex": (job.speed * L.dq_max).tolist(), "dt": job.dt,
        "sampling": sampling, "samples": count, "seed": seed, "grid_shape": per_axis,
        "methods": list(job.methods), "limit_methods": list(SYMMETRIC_METHODS),
        "worst_case": "maximum, each quantity on its own, over the 2^n velocity vertices dq = s * speed * dq_max "
                      "(s in {-1, +1}^n), ddq = 0 at the trigger; worst_vertex k has s_j = +1 where bit j of k "
                      "is set (the vertex of the longest path)",
        "limit_states": "the modal limits hold at rest and at every velocity vertex (ddq = 0)",
        "units": {"q": "rad", "m": "kg m^2", "dq_max": "rad/s", "ddq_max": "rad/s^2", "dddq_max": "rad/s^3",
                  "stopping_time": "s", "path_length": "m", "displacement": "m", "stopping_angle": "rad"},
    }


# ---------------------------------------------------------------------------------------
