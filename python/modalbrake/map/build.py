"""The braking map (paper Remark 1): braking properties and modal limits sampled over the workspace.

Offline, configurations q of the moving joints are sampled (Halton, grid or uniform
random) and, per configuration, stored in a Parquet file:

- the modal limits of the symmetric methods (``conservative``, ``optimized``): the
  half-widths of the modal velocity, acceleration and jerk boxes in the modal basis of
  M(q) (coordinate i of ascending eigenvalue m_i), chosen so that they hold at every
  *design state* of the map: rest (dq = 0) and the 2^n velocity vertices below;
- per planner method (``mb.METHODS``: ``conservative``, ``optimized``, ``orthant`` and any
  later planner mode), the worst-case stopping time, end-effector path length and
  displacement (``robot.predict``) and the largest stopping angle per joint.

**Worst case** means the maximum, each quantity on its own, over the 2^n velocity-sign
vertices ``dq = s * speed * dq_max``, ``s`` in {-1, +1}^n, with ``ddq = 0`` at the
trigger. It is not a bound over interior velocities or a non-zero ddq at the trigger.
The orthant box depends on the braking direction ``sign(Q^T dq)``, not on the
configuration alone, so the map stores its braking properties but no orthant limits.

At run time :meth:`BrakingMap.query` returns the stored values of the nearest sample,
interpolated ones, or the cautious maximum over the nearest samples, and the stored modal
limits checked at the actual configuration: against the actual M(q) and its modal basis
(:func:`feasible_modal_box`), scaled down where a joint limit would be exceeded, so the
returned limits always hold at the queried configuration.

Every batch runs through :func:`modalbrake.sweep.map_jobs` (local processes by default,
a Dask cluster with ``scheduler=``), in chunks of configurations; the file content does
not depend on where or in how many chunks it ran.

The file is tamper-evident: it records the SHA-256 of its own bytes and of its content
(columns and metadata), and :meth:`BrakingMap.load` refuses a file whose hashes, schema or
metadata do not check out with :class:`modalbrake.errors.CorruptMapError`. :meth:`BrakingMap.save`
replaces the file atomically (docs/braking_map.md).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import secrets
import threading
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from .errors import CorruptMapError, InfeasibleLimitsError, InvalidInputError, ModalbrakeError, TorqueBoundsError
from .limits import Limits
from .modal_limits import ModalLimits, modal_decomposition, modal_limits
from .planner import FLAGS, METHODS  # METHODS: every planner method, the modal-limit ones and beyond

#: Methods whose modal limits the map stores (symmetric boxes: a function of q alone).
LIMIT_METHODS = ("conservative", "optimized")
SAMPLINGS = ("halton", "grid", "random")
QUERY_MODES = ("nearest", "interpolate", "cautious")
FORMAT = "modalbrake-braking-map"
FORMAT_VERSION = 2
# Keys of the Parquet footer's key-value metadata.
_INFO_KEY = b"modalbrake"
_CONTENT_HASH_KEY = b"modalbrake_content_sha256"
_FILE_HASH_KEY = b"modalbrake_file_sha256"
_UNSET_FILE_HASH = b"0" * 64  # the file hash's digits while the file's own SHA-256 is taken
_HEX_SHA256 = re.compile(rb"[0-9a-f]{64}")
_LIMIT_FIELDS = ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_min", "tau_max", "dtau_max")
_BOXES = ("dq_max", "ddq_max", "dddq_max")  # stored modal half-widths: velocity, acceleration, jerk
_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53)


# ---------------------------------------------------------------------------------------
# The robot, rebuilt from plain values in every worker process and on load

@dataclass(frozen=True)
class RobotSpec:
    """Everything that rebuilds the map's robot in another process, as plain values.

    ``kind="panda"``: :meth:`Robot.panda` with ``moving_joints`` and
    ``locked_configuration`` (the 7 arm angles [rad]; None = ready pose).
    ``kind="urdf"``: :meth:`Robot.from_urdf` of the file ``urdf`` with ``limits``
    (a :class:`Limits` field -> values mapping), ``locked_configuration`` of the full
    model, ``ee_frame`` and ``name``. ``payload``: (mass [kg], com (3) [m], inertia (9,
    row-major) [kg m^2]) or None. Use :meth:`panda` / :meth:`from_urdf` to make one.
    """

    kind: str = "panda"
    moving_joints: Optional[tuple] = (1, 2, 4)
    locked_configuration: Optional[tuple] = None
    urdf: Optional[str] = None
    limits: Optional[tuple] = None
    ee_frame: Optional[str] = None
    name: Optional[str] = None
    payload: Optional[tuple] = None

    @classmethod
    def panda(cls, moving_joints: Optional[Sequence[int]] = (1, 2, 4),
              locked_configuration: Optional[Sequence[float]] = None, payload=None) -> "RobotSpec":
        """The embedded Panda; ``payload`` a :class:`modalbrake.Payload` or None."""
        return cls("panda", _ints(moving_joints), _floats(locked_configuration), payload=_payload_tuple(payload))

    @classmethod
    def from_urdf(cls, path, limits: Limits, moving_joints: Optional[Sequence[int]] = None,
                  locked_configuration: Optional[Sequence[float]] = None, ee_frame: Optional[str] = None,
                  name: Optional[str] = None, payload=None) -> "RobotSpec":
        """A URDF robot (see :meth:`Robot.from_urdf`); ``path`` must exist wherever the map runs."""
        values = tuple((f, tuple(float(x) for x in getattr(limits, f))) for f in _LIMIT_FIELDS)
        return cls("urdf", _ints(moving_joints), _floats(locked_configuration), str(Path(path).resolve()), values,
                   ee_frame, name, _payload_tuple(payload))

    def build(self):
        """The :class:`modalbrake.Robot` this spec describes."""
        from .payload import Payload
        from .robot import Robot

        payload = None
        if self.payload is not None:
            mass, com, inertia = self.payload
            payload = Payload(mass, com, np.reshape(inertia, (3, 3)))
        if self.kind == "panda":
            return Robot.panda(moving_joints=self.moving_joints, locked_configuration=self.locked_configuration,
                               payload=payload)
        if self.kind == "urdf":
            limits = Limits(**{f: np.array(v) for f, v in self.limits})
            return Robot.from_urdf(self.urdf, limits=limits, moving_joints=self.moving_joints,
                                   locked_configuration=self.locked_configuration, ee_frame=self.ee_frame,
                                   name=self.name, payload=payload)
        raise InvalidInputError(f"robot kind {self.kind!r} must be 'panda' or 'urdf'", field="robot.kind")

    def to_dict(self) -> dict:
        d = {name: getattr(self, name) for name in self.__dataclass_fields__}
        d["limits"] = None if self.limits is None else {f: list(v) for f, v in self.limits}
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RobotSpec":
        limits = d.get("limits")
        payload = d.get("payload")
        return cls(kind=d["kind"], moving_joints=_ints(d.get("moving_joints")),
                   locked_configuration=_floats(d.get("locked_configuration")), urdf=d.get("urdf"),
                   limits=None if limits is None else tuple((f, tuple(limits[f])) for f in _LIMIT_FIELDS),
                   ee_frame=d.get("ee_frame"), name=d.get("name"),
                   payload=None if payload is None else (float(payload[0]), tuple(payload[1]), tuple(payload[2])))


def _ints(values) -> Optional[tuple]:
    return None if values is None else tuple(int(v) for v in values)


def _floats(values) -> Optional[tuple]:
    return None if values is None else tuple(float(v) for v in np.ravel(values))


def _payload_tuple(payload) -> Optional[tuple]:
    if payload is None:
        return None
    return (float(payload.mass), tuple(float(x) for x in payload.com), tuple(float(x) for x in np.ravel(payload.inertia)))


_local = threading.local()  # one robot and planner set per thread: Pinocchio's data is not shared


def _worker_context(spec: RobotSpec, methods: tuple):
    cache = _local.__dict__.setdefault("contexts", {})
    key = (spec, methods)
    if key not in cache:
        from .planner import BrakePlanner

        robot = spec.build()
        cache[key] = (robot, {m: BrakePlanner(robot.limits, m) for m in methods})
    return cache[key]


# ---------------------------------------------------------------------------------------
# Sampling and design states

def halton(count: int, dims: int) -> np.ndarray:
    """The first ``count`` points of the Halton sequence in [0, 1)^dims, skipping the origin
    (point 0): radical inverses of 1..count in the first ``dims`` primes. (count, dims)."""
    if dims > len(_PRIMES):
        raise InvalidInputError(f"halton supports up to {len(_PRIMES)} dimensions, got {dims}", field="dims",
                                value=float(dims), bound=float(len(_PRIMES)))
    index = np.arange(1, count + 1)
    out = np.zeros((count, dims))
    for d, base in enumerate(_PRIMES[:dims]):
        i = index.copy()
        scale = 1.0
        while i.any():
            scale /= base
            out[:, d] += scale * (i % base)
            i //= base
    return out


def sample_configurations(limits: Limits, samples: int, sampling: str = "halton", seed: int = 0) -> np.ndarray:
    """Configurations (rows) inside ``[limits.q_min, limits.q_max]`` [rad].

    ``halton``: the first ``samples`` Halton points (low discrepancy). ``grid``: a full
    grid with ``floor(samples^(1/n))`` points per joint, the bounds included (at most
    ``samples`` rows). ``random``: uniform, seeded by ``seed``.
    """
    samples = _positive_int(samples, "samples")
    if sampling not in SAMPLINGS:
        raise InvalidInputError(f"sampling = {sampling!r} must be one of {SAMPLINGS}", field="sampling")
    lo, hi, n = limits.q_min, limits.q_max, limits.dofs
    if sampling == "halton":
        u = halton(samples, n)
    elif sampling == "random":
        u = np.random.default_rng(seed).uniform(size=(samples, n))
    else:
        per_axis = int(np.floor(samples ** (1.0 / n) + 1e-9))
        if per_axis < 2:
            raise InvalidInputError(f"samples = {samples} gives fewer than 2 grid points per joint for {n} joints; "
                                    f"a grid needs samples >= {2 ** n}", field="samples", value=float(samples),
                                    bound=float(2 ** n))
        axes = np.meshgrid(*[np.linspace(0.0, 1.0, per_axis)] * n, indexing="ij")
        u = np.stack([a.ravel() for a in axes], axis=1)
    return lo + u * (hi - lo)


def velocity_vertices(dq_max, speed: float) -> np.ndarray:
    """The 2^n velocities ``s * speed * dq_max`` [rad/s]; row k has s_j = +1 where bit j of k is set."""
    dq_max = np.asarray(dq_max, dtype=float)
    k = np.arange(2 ** dq_max.size)[:, None]
    signs = np.where((k >> np.arange(dq_max.size)) & 1, 1.0, -1.0)
    return signs * (speed * dq_max)


def state_dynamics(robot, q, dqs) -> tuple[np.ndarray, np.ndarray]:
    """``Mdot(q, dq_s)`` (S, n, n) [kg m^2/s] and ``n(q, dq_s) = C dq_s + g`` (S, n) [Nm] for
    the velocity rows ``dqs``. C(q, dq) is linear in dq, so n + 1 Pinocchio calls serve
    any number of states: C(q, dq) = sum_k dq_k C(q, e_k)."""
    import pinocchio as pin

    q = np.ascontiguousarray(q, dtype=float)
    dqs = np.atleast_2d(np.asarray(dqs, dtype=float))
    basis = np.eye(robot.dofs)
    C = np.array([np.array(pin.computeCoriolisMatrix(robot.model, robot.data, q, e)) for e in basis])
    Cs = np.einsum("sk,kij->sij", dqs, C)
    return Cs + Cs.transpose(0, 2, 1), robot.gravity(q) + np.einsum("sij,sj->si", Cs, dqs)


def design_velocities(dq_max, speed: float) -> np.ndarray:
    """Rest followed by the 2^n velocity vertices: the states the stored limits hold at."""
    return np.vstack([np.zeros(len(dq_max)), velocity_vertices(dq_max, speed)])


def _worst_state(limits: Limits, Q: np.ndarray, Mdot: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An (Mdot, n) whose modal-limit rows are the tightest over the states (Mdot[s], n[s]).

    The symmetric methods see the state only through the compensated torque bound
    ``min(tau_max - n, n - tau_min)`` and ``|Mdot Q|`` (docs/modal_limits.md). Taking per joint the
    n with the smallest bound, and ``Mdot = W Q^T`` with ``W`` the entrywise maximum of
    ``|Mdot_s Q|``, gives the modal limits that hold at every state at once.
    """
    bound = np.minimum(limits.tau_max - n, n - limits.tau_min)
    worst = bound.argmin(axis=0)
    W = np.abs(Mdot @ Q).max(axis=0)
    return W @ Q.T, n[worst, np.arange(n.shape[1])]


# ---------------------------------------------------------------------------------------
# Feasibility of a modal box at a configuration

def _shrink(b: np.ndarray, A: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boxes ``k b`` (rows of ``b``, (B, n)) with the largest k <= 1 each such that
    ``A (k b) <= c`` (A (R, n); c (R,) or (B, R)).

    Closed form ``k = min(1, min_r c_r / (A b)_r)``, re-checked in floating point on the
    scaled boxes themselves (a ratio can round up by an ulp). Every row of |Q| has a
    non-zero entry and b > 0, so no load is zero.
    """
    k = np.minimum(1.0, (c / (b @ A.T)).min(axis=1))
    out = b * k[:, None]
    for _ in range(8):
        over = ((out @ A.T) / c).max(axis=1)
        if not (over > 1.0).any():
            break
        k = np.where(over > 1.0, k / over * (1.0 - 4 * np.finfo(float).eps), k)
        out = b * k[:, None]
    return out, k


def _feasible_boxes(Q, m, limits: Limits, boxes: np.ndarray, Mdot: np.ndarray, n: np.ndarray):
    """:func:`feasible_modal_box` for B boxes at once: ``boxes`` (B, 3, n) -> (boxes, k (B, 3))."""
    A = np.abs(Q)
    b_v, k_v = _shrink(boxes[:, 0], A, limits.dq_max)

    tau_bound = np.minimum(limits.tau_max - n, n - limits.tau_min).min(axis=0)
    if not (tau_bound > 0).all():
        j = int(np.argmin(tau_bound))
        raise TorqueBoundsError(f"tau_max[{j}] - |n[{j}]| = {tau_bound[j]:g} Nm: gravity and Coriolis leave no "
                                f"braking torque at this configuration", code=-106, field="tau_max", index=j,
                                value=float(tau_bound[j]), bound=0.0)
    b_a, k_a = _shrink(boxes[:, 1], np.vstack([A * m, A]), np.concatenate([tau_bound, limits.ddq_max]))

    # Torque rate left for jerk, worst state: dtau_max - |Mdot Q| b_a, per box (B, n).
    rate_left = limits.dtau_max - np.einsum("sij,bj->bsi", np.abs(Mdot @ Q), b_a).max(axis=1)
    if not (rate_left > 0).all():
        j = int(np.argmin(rate_left.min(axis=0)))
        value = float(rate_left[:, j].min())
        raise InfeasibleLimitsError(f"dtau_max[{j}] - |Mdot Q| ddq_max_Q = {value:g} Nm/s: the Mdot ddq term uses "
                                    "the whole torque rate", code=-110, field="dtau_max", index=j, value=value,
                                    bound=0.0)
    c_j = np.hstack([rate_left, np.broadcast_to(limits.dddq_max, rate_left.shape)])
    b_j, k_j = _shrink(boxes[:, 2], np.vstack([A * m, A]), c_j)
    return np.stack([b_v, b_a, b_j], axis=1), np.stack([k_v, k_a, k_j], axis=1)


def feasible_modal_box(Q, m, limits: Limits, dq_max_Q, ddq_max_Q, dddq_max_Q, Mdot, n):
    """Symmetric modal boxes scaled down to hold at a configuration (docs/modal_limits.md).

    ``Q``, ``m``: the modal basis and eigenvalues of the actual M(q). Boxes: modal
    half-widths of velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3]. ``Mdot``
    (S, n, n) and ``n`` (S, n): the states the boxes must hold at. For a symmetric box
    the worst case of ``|sum_i A_ji b_i|`` is ``(|A| b)_j``, so each box is scaled by the
    largest ``k <= 1`` (closed form) with, at every state,

    - velocity ``|Q| b_v <= dq_max``;
    - acceleration ``|Q| (m b_a) <= min(tau_max - n, n - tau_min)`` and ``|Q| b_a <= ddq_max``;
    - jerk ``|Q| (m b_j) <= dtau_max - |Mdot Q| b_a`` and ``|Q| b_j <= dddq_max``.

    Returns ``(b_v, b_a, b_j, (k_v, k_a, k_j))``. Raises :class:`TorqueBoundsError` /
    :class:`InfeasibleLimitsError` where no box exists (gravity or ``Mdot ddq`` leave no
    torque or torque rate), naming the joint.
    """
    m = np.asarray(m, dtype=float)
    dofs = len(m)
    boxes = np.array([dq_max_Q, ddq_max_Q, dddq_max_Q], dtype=float).reshape(1, 3, dofs)
    out, k = _feasible_boxes(np.asarray(Q, dtype=float), m, limits, boxes,
                             np.asarray(Mdot, dtype=float).reshape(-1, dofs, dofs),
                             np.asarray(n, dtype=float).reshape(-1, dofs))
    return out[0, 0], out[0, 1], out[0, 2], tuple(float(x) for x in k[0])


# ---------------------------------------------------------------------------------------
# Building the map

@dataclass(frozen=True)
class _Job:
    """What a worker needs besides the configurations: plain values only (picklable)."""

    spec: RobotSpec
    speed: float
    dt: float
    methods: tuple


def column_names(moving_joints: Sequence[int], methods: Sequence[str]) -> list[str]:
    """The map's columns, in file order (see docs/braking_map.md)."""
    n = len(moving_joints)
    names = [f"q_j{j}" for j in moving_joints] + [f"m_{i}" for i in range(1, n + 1)]
    for method in LIMIT_METHODS:
        names += [f"{method}_{box}_{i}" for box in _BOXES for i in range(1, n + 1)]
    for method in methods:
        names += [f"{method}_{q}" for q in ("stopping_time", "path_length", "displacement")]
        names += [f"{method}_stopping_angle_j{j}" for j in moving_joints]
        names += [f"{method}_flags", f"{method}_worst_vertex"]
    return names + ["error"]


def _configuration(robot, planners: dict, job: _Job, q: np.ndarray) -> dict:
    """One row of the map: modal limits at the design states, worst-case stops over the vertices."""
    L = robot.limits
    dofs = robot.dofs
    row: dict = {f"q_j{j}": float(x) for j, x in zip(robot.moving_joints, q)}
    M = robot.mass_matrix(q)
    Q, m = modal_decomposition(M)
    row.update({f"m_{i + 1}": float(x) for i, x in enumerate(m)})
    Mdot_s, n_s = state_dynamics(robot, q, design_velocities(L.dq_max, job.speed))
    Mdot_w, n_w = _worst_state(L, Q, Mdot_s, n_s)
    for method in LIMIT_METHODS:
        lim = modal_limits(M, L, method, Mdot=Mdot_w, n=n_w)
        for box in _BOXES:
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
    robot, planners = _worker_context(job.spec, job.methods)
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


def build_map(spec: Optional[RobotSpec] = None, *, samples: int = 256, sampling: str = "halton",
              speed: float = 1.0, dt: float = 1e-2, seed: int = 0, methods: Sequence[str] = METHODS,
              configurations=None, chunk_size: Optional[int] = None, scheduler=None,
              workers: Optional[int] = None, progress: bool = True) -> "BrakingMap":
    """Samples and computes a braking map (see the module docstring).

    Args:
        spec: the robot (:class:`RobotSpec`); default the Panda, joints 1, 2, 4 moving,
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
    from .sweep import default_workers, map_jobs

    spec = RobotSpec.panda() if spec is None else spec
    if not isinstance(spec, RobotSpec):
        raise InvalidInputError(f"spec must be a RobotSpec, not {type(spec).__name__}", field="spec")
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
    robot = spec.build()
    if configurations is None:
        qs = sample_configurations(robot.limits, samples, sampling, seed)
    else:
        qs = _configurations(configurations, robot)
        sampling = "given"
    chunk = _chunk_size(chunk_size, len(qs), scheduler, workers, default_workers)
    job = _Job(spec, speed, dt, methods)
    chunks = [qs[i:i + chunk] for i in range(0, len(qs), chunk)]
    parts = map_jobs(partial(_map_chunk, job), chunks, scheduler=scheduler, workers=workers, progress=progress,
                     description=f"braking map ({len(qs)} configurations)")
    rows = [row for part in parts for row in part]
    info = _metadata(robot, spec, job, sampling, len(qs), seed, qs)
    return BrakingMap(_table(rows, column_names(robot.moving_joints, methods)), info, robot)


def _chunk_size(chunk_size, count, scheduler, workers, default_workers) -> int:
    """About 8 jobs per worker thread (load balance), at most 64 configurations per job."""
    if chunk_size is not None:
        return _positive_int(chunk_size, "chunk_size")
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


def _positive_int(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidInputError(f"{name} = {value!r} must be an integer >= 1", field=name)
    return int(value)


def _configurations(values, robot) -> np.ndarray:
    qs = np.atleast_2d(np.asarray(values, dtype=float))
    if qs.ndim != 2 or qs.shape[1] != robot.dofs or len(qs) == 0:
        raise InvalidInputError(f"configurations have shape {np.shape(values)}, expected (count, {robot.dofs})",
                                field="configurations")
    for q in qs:
        _check_q(q, robot)
    return qs


def _column_type(name: str) -> str:
    """The Arrow type of a map column: the refusal text, the integer flags and vertex, or a value."""
    if name == "error":
        return "string"
    if name.endswith(("_flags", "_worst_vertex")):
        return "int64"
    return "double"


def _table(rows: list[dict], names: list[str]):
    import pyarrow as pa

    return pa.table({name: pa.array([row[name] for row in rows], pa.type_for_alias(_column_type(name)))
                     for name in names})


def _metadata(robot, spec: RobotSpec, job: _Job, sampling: str, count: int, seed: int, qs) -> dict:
    from . import __version__

    per_axis = None
    if sampling == "grid":
        per_axis = [int(len(np.unique(qs[:, j]))) for j in range(robot.dofs)]
    L = robot.limits
    return {
        "format": FORMAT, "format_version": FORMAT_VERSION, "modalbrake_version": __version__,
        "robot": spec.to_dict(), "robot_name": robot.name, "joint_names": list(robot.joint_names),
        "moving_joints": list(robot.moving_joints), "locked_configuration": robot.q_locked.tolist(),
        "ee_frame": robot.ee_frame,
        "limits": {f: getattr(L, f).tolist() for f in _LIMIT_FIELDS},
        "speed": job.speed, "dq_vertex": (job.speed * L.dq_max).tolist(), "dt": job.dt,
        "sampling": sampling, "samples": count, "seed": seed, "grid_shape": per_axis,
        "methods": list(job.methods), "limit_methods": list(LIMIT_METHODS),
        "worst_case": "maximum, each quantity on its own, over the 2^n velocity vertices dq = s * speed * dq_max "
                      "(s in {-1, +1}^n), ddq = 0 at the trigger; worst_vertex k has s_j = +1 where bit j of k "
                      "is set (the vertex of the longest path)",
        "limit_states": "the modal limits hold at rest and at every velocity vertex (ddq = 0)",
        "units": {"q": "rad", "m": "kg m^2", "dq_max": "rad/s", "ddq_max": "rad/s^2", "dddq_max": "rad/s^3",
                  "stopping_time": "s", "path_length": "m", "displacement": "m", "stopping_angle": "rad"},
    }


# ---------------------------------------------------------------------------------------
# The file: Parquet with two SHA-256 hashes, checked on read, replaced atomically

def content_sha256(table, info_json: bytes) -> str:
    """SHA-256 (hex) of what defines a map, whatever Parquet encoding stores it.

    Hashed in this order, each part preceded by its length in bytes (8 bytes,
    little-endian): the metadata JSON (UTF-8, as stored); then the row count (8 bytes,
    little-endian); then per column in file order its name, its Arrow type (``double``,
    ``int64`` or ``string``) and its values: the 8-byte little-endian numbers of the
    column as one part, or each string's UTF-8 bytes as one part.
    """
    import pyarrow as pa

    digest = hashlib.sha256()

    def part(data: bytes) -> None:
        digest.update(len(data).to_bytes(8, "little"))
        digest.update(data)

    part(info_json)
    digest.update(table.num_rows.to_bytes(8, "little"))
    for name, column in zip(table.column_names, table.columns):
        part(name.encode())
        part(str(column.type).encode())
        if pa.types.is_string(column.type):
            for value in column.to_pylist():
                part(value.encode())
        else:
            values = column.to_numpy()
            part(values.astype(values.dtype.newbyteorder("<"), copy=False).tobytes())
    return digest.hexdigest()


def _file_bytes(table, info_json: bytes, content_hash: Optional[str] = None) -> bytes:
    """The map file: Parquet whose footer metadata holds ``info_json``, the content hash
    (default: that of ``table`` and ``info_json``) and the file's own SHA-256."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    content_hash = content_sha256(table, info_json) if content_hash is None else content_hash
    metadata = {_INFO_KEY: info_json, _CONTENT_HASH_KEY: content_hash.encode(), _FILE_HASH_KEY: _UNSET_FILE_HASH}
    sink = pa.BufferOutputStream()
    # The key occurs once in the bytes: the footer's other copy of the metadata (ARROW:schema) is base64.
    pq.write_table(table.replace_schema_metadata(metadata), sink)
    data = bytearray(sink.getvalue().to_pybytes())
    digits = _file_hash_digits(data)
    data[digits] = hashlib.sha256(data).hexdigest().encode()
    return bytes(data)


def _file_hash_digits(data) -> Optional[slice]:
    """Where the file hash is: the first 64 hex digits within 8 bytes after the last
    occurrence of its key (the footer's key-value metadata); None if there are none."""
    key = data.rfind(_FILE_HASH_KEY)
    if key < 0:
        return None
    start = key + len(_FILE_HASH_KEY)
    match = _HEX_SHA256.search(data, start, start + 8 + 64)
    return None if match is None or match.start() >= start + 8 else slice(*match.span())


def _read_verified(path) -> tuple:
    """(table, footer metadata) of a map file whose bytes match their recorded SHA-256.

    The check comes first, so Parquet parses only bytes exactly as :meth:`BrakingMap.save`
    wrote them: a flipped bit anywhere in the file is refused before anything is read.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = Path(path).read_bytes()
    digits = _file_hash_digits(data)
    if digits is None:
        raise CorruptMapError(f"{path} is not a braking map, or is damaged: it records no "
                              f"{_FILE_HASH_KEY.decode()} (the SHA-256 of the file)", field="file_sha256")
    recorded = data[digits].decode()
    actual = hashlib.sha256(data[:digits.start] + _UNSET_FILE_HASH + data[digits.stop:]).hexdigest()
    if actual != recorded:
        raise CorruptMapError(f"{path} is damaged: its SHA-256 {actual[:16]}... differs from the "
                              f"{recorded[:16]}... it records", field="file_sha256")
    try:
        parquet = pq.ParquetFile(pa.BufferReader(data))
        return parquet.read(), parquet.metadata.metadata or {}
    except Exception as error:  # whatever pyarrow raises on bytes that are not Parquet
        reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise CorruptMapError(f"{path} is not readable Parquet: {reason}", field="file") from error


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_str(value) -> bool:
    return isinstance(value, str)


def _is_list(value, item, length: Optional[int] = None) -> bool:
    return isinstance(value, list) and all(map(item, value)) and (length is None or len(value) == length)


def _optional(check):
    return lambda value: value is None or check(value)


def _check_entries(entries, rules: dict, prefix: str, path) -> None:
    """Refuses the first entry that is missing or breaks its rule (``rules``: name ->
    (check, what it must be)), naming it ``prefix + name``."""
    for name, (check, expected) in rules.items():
        field = prefix + name
        if name not in entries:
            raise CorruptMapError(f"{path}: metadata has no {field}", field=field)
        if not check(entries[name]):
            shown = json.dumps(entries[name])
            shown = shown if len(shown) <= 60 else shown[:57] + "..."
            raise CorruptMapError(f"{path}: metadata {field} = {shown} must be {expected}", field=field)


def _check_info(info, path) -> None:
    """Refuses metadata that is not a map's (:class:`CorruptMapError` naming the entry)."""
    if not isinstance(info, dict):
        raise CorruptMapError(f"{path}: metadata is not a JSON object", field="metadata")
    _check_entries(info, {
        "format": (lambda v: v == FORMAT, repr(FORMAT)),
        "format_version": (lambda v: v == FORMAT_VERSION, f"{FORMAT_VERSION} (this modalbrake's format)"),
        "moving_joints": (lambda v: _is_list(v, _is_int) and 0 < len(v) == len(set(v)),
                          "a non-empty list of distinct joint numbers"),
        "methods": (lambda v: _is_list(v, lambda m: m in METHODS) and 0 < len(v) == len(set(v)),
                    f"a non-empty list of distinct methods of {list(METHODS)}"),
    }, "", path)
    n = len(info["moving_joints"])
    numbers = (lambda v: _is_list(v, _is_number, n), f"a list of {n} finite numbers")
    _check_entries(info, {
        "modalbrake_version": (_is_str, "a string"),
        "robot": (lambda v: isinstance(v, dict), "an object (how to rebuild the robot)"),
        "robot_name": (_is_str, "a string"),
        "joint_names": (lambda v: _is_list(v, _is_str), "a list of strings"),
        "locked_configuration": (lambda v: _is_list(v, _is_number), "a list of finite numbers [rad]"),
        "ee_frame": (_is_str, "a string"),
        "limits": (lambda v: isinstance(v, dict), "an object of the limit fields"),
        "speed": (lambda v: _is_number(v) and 0 < v <= 1, "a number in (0, 1]"),
        "dq_vertex": numbers,
        "dt": (lambda v: _is_number(v) and v > 0, "a number > 0 [s]"),
        "sampling": (lambda v: v in SAMPLINGS + ("given",), f"one of {list(SAMPLINGS + ('given',))}"),
        "samples": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
        "seed": (_is_int, "an integer"),
        "grid_shape": (_optional(lambda v: _is_list(v, _is_int, n)), f"null or a list of {n} integers"),
        "limit_methods": (lambda v: v == list(LIMIT_METHODS), str(list(LIMIT_METHODS))),
        "worst_case": (_is_str, "a string"),
        "limit_states": (_is_str, "a string"),
        "units": (lambda v: isinstance(v, dict) and _is_list(list(v.values()), _is_str), "an object of unit names"),
    }, "", path)
    _check_entries(info["limits"], {f: numbers for f in _LIMIT_FIELDS}, "limits.", path)
    robot = info["robot"]
    _check_entries(robot, {
        "kind": (lambda v: v in ("panda", "urdf"), "'panda' or 'urdf'"),
        "moving_joints": (_optional(lambda v: _is_list(v, _is_int)), "null or a list of joint numbers"),
        "locked_configuration": (_optional(lambda v: _is_list(v, _is_number)), "null or a list of finite numbers"),
        "urdf": (lambda v: _is_str(v) if robot.get("kind") == "urdf" else v is None,
                 "the URDF path of a 'urdf' robot, else null"),
        "limits": (lambda v: (isinstance(v, dict) and all(_is_list(v.get(f), _is_number) for f in _LIMIT_FIELDS)
                              if robot.get("kind") == "urdf" else v is None),
                   f"an object of {list(_LIMIT_FIELDS)} for a 'urdf' robot, else null"),
        "ee_frame": (_optional(_is_str), "null or a frame name"),
        "name": (_optional(_is_str), "null or a string"),
        "payload": (_optional(lambda v: isinstance(v, list) and len(v) == 3 and _is_number(v[0])
                              and _is_list(v[1], _is_number, 3) and _is_list(v[2], _is_number, 9)),
                    "null or [mass, com (3), inertia (9)]"),
    }, "robot.", path)


def _check_schema(table, info: dict, path) -> None:
    """Refuses columns other than the metadata's map has (names in order, types, no nulls) and a
    row count other than ``samples`` (:class:`CorruptMapError` naming the column)."""
    expected = column_names(info["moving_joints"], info["methods"])
    names = table.column_names
    if names != expected:
        i = next((i for i, (a, b) in enumerate(zip(names, expected)) if a != b), min(len(names), len(expected)))
        got, want = (names[i] if i < len(names) else None), (expected[i] if i < len(expected) else None)
        raise CorruptMapError(f"{path}: column {i} is {got!r}, expected {want!r} (the columns of the metadata's "
                              f"moving_joints and methods)", field=want or got)
    for name, column in zip(names, table.columns):
        if str(column.type) != _column_type(name):
            raise CorruptMapError(f"{path}: column {name!r} has type {column.type}, expected {_column_type(name)}",
                                  field=name)
        if column.null_count:
            raise CorruptMapError(f"{path}: column {name!r} has {column.null_count} missing values", field=name)
    if table.num_rows != info["samples"]:
        raise CorruptMapError(f"{path}: {table.num_rows} rows, but the metadata says samples = {info['samples']}",
                              field="samples")


def _write_atomically(path: Path, data: bytes) -> None:
    """Writes ``data`` as ``path`` all at once: a reader sees the old file or the new one,
    never part of either, whatever happens to this process or other writers meanwhile.

    The bytes go to a new temporary file in the same directory (same file system, so the
    rename is atomic), are flushed to disk, and then replace ``path``.
    """
    temporary = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(8)}.tmp")
    fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the umask applies, as for open()
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    if hasattr(os, "O_DIRECTORY"):  # the rename itself survives a power loss once the directory is synced
        directory = os.open(path.parent, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(directory)
        finally:
            os.close(directory)


# ---------------------------------------------------------------------------------------
# The map and its queries

def _check_q(q, robot, name: str = "q") -> np.ndarray:
    x = np.asarray(q, dtype=float).reshape(-1) if np.ndim(q) <= 1 else np.asarray(q, dtype=float)
    if x.shape != (robot.dofs,):
        raise InvalidInputError(f"{name} has shape {np.shape(q)}, expected ({robot.dofs},) for the moving joints "
                                f"{list(robot.moving_joints)}", code=-101, field=name, value=float(x.size),
                                bound=float(robot.dofs))
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        j = int(bad[0])
        raise InvalidInputError(f"{name}[{j}] = {x[j]:g} must be finite", code=-100, field=name, index=j,
                                value=float(x[j]))
    if name == "q":
        L = robot.limits
        for j in range(robot.dofs):
            if not L.q_min[j] <= x[j] <= L.q_max[j]:
                bound = L.q_min[j] if x[j] < L.q_min[j] else L.q_max[j]
                raise InvalidInputError(
                    f"q[{j}] (joint {robot.moving_joints[j]}) = {x[j]:g} rad is outside [{L.q_min[j]:g}, "
                    f"{L.q_max[j]:g}] rad: the map covers the position limits only", code=-105, field="q",
                    index=j, value=float(x[j]), bound=float(bound))
    return x


@dataclass(frozen=True)
class MapQuery:
    """What :meth:`BrakingMap.query` found at ``q``.

    ``values``: the stored stopping columns (``{method}_stopping_time`` [s],
    ``_path_length`` [m], ``_displacement`` [m], ``_stopping_angle_j{J}`` [rad],
    ``_flags``) of the nearest sample, interpolated, or the cautious maximum over the
    neighbours. ``limits``: per stored method, the modal limits at ``q`` (the actual
    M(q) and modal basis), scaled by ``scale = (k_v, k_a, k_j)`` (1 = as stored) so that
    they hold at the checked states. ``neighbours``/``weights``: the rows used;
    ``distance``: distance to the nearest sample in joint ranges (0 = a sample).
    """

    q: np.ndarray
    mode: str
    neighbours: np.ndarray
    weights: np.ndarray
    distance: float
    values: dict
    limits: dict
    scale: dict

    def stopping_time(self, method: str) -> float:
        return self.values[f"{method}_stopping_time"]

    def path_length(self, method: str) -> float:
        return self.values[f"{method}_path_length"]

    def displacement(self, method: str) -> float:
        return self.values[f"{method}_displacement"]


class BrakingMap:
    """A braking map: a table (one row per configuration) and its metadata.

    ``BrakingMap.load(path)`` reads one written by ``modalbrake map`` or :meth:`save`;
    :func:`build_map` computes one. Queries use the robot's Pinocchio data: use one map
    object per thread.
    """

    def __init__(self, table, info: dict, robot=None):
        if info.get("format") != FORMAT:
            raise InvalidInputError(f"not a braking map: metadata format {info.get('format')!r}, expected {FORMAT!r}",
                                    field="format")
        if info.get("format_version") != FORMAT_VERSION:
            raise InvalidInputError(f"braking map format_version {info.get('format_version')!r} is not "
                                    f"{FORMAT_VERSION}", field="format_version")
        self.table = table
        self.info = info
        self.robot = RobotSpec.from_dict(info["robot"]).build() if robot is None else robot
        self._check_robot()
        self.methods = tuple(info["methods"])
        L = self.robot.limits
        self._design_dq = design_velocities(L.dq_max, info["speed"])
        self._span = L.q_max - L.q_min
        q = self.configurations
        self._x = (q - L.q_min) / self._span
        self._valid = np.flatnonzero(np.asarray(table.column("error").to_pylist()) == "")
        # Column groups as arrays, so that a query combines each group in one operation.
        names = table.column_names
        n = self.robot.dofs
        self._value_names = [c for c in names if c.startswith(tuple(f"{m}_" for m in self.methods))
                             and not c.endswith(("_flags", "_worst_vertex"))]
        self._flag_names = [f"{m}_flags" for m in self.methods]
        self._vertex_names = [f"{m}_worst_vertex" for m in self.methods]
        self._values = self._stack(self._value_names)
        self._flags = self._stack(self._flag_names)
        self._vertices = self._stack(self._vertex_names)
        self._boxes = {m: self._stack([f"{m}_{box}_{i}" for box in _BOXES for i in range(1, n + 1)])
                       for m in LIMIT_METHODS}

    # --- file -----------------------------------------------------------------------
    @classmethod
    def load(cls, path, robot=None) -> "BrakingMap":
        """Reads a map. ``robot``: the :class:`modalbrake.Robot` to check queries with
        (default rebuilt from the metadata); it must match the recorded one.

        Raises :class:`modalbrake.errors.CorruptMapError` (an ``InvalidInputError``) if
        the file is not a map, if its bytes or content differ from the SHA-256 it records,
        or if its metadata or columns are not a map's, naming the entry or column.
        """
        table, metadata = _read_verified(path)
        info_json = metadata.get(_INFO_KEY)
        if info_json is None:
            raise CorruptMapError(f"{path} is not a braking map: no {_INFO_KEY.decode()!r} metadata", field="metadata")
        try:
            info = json.loads(info_json)
        except ValueError as error:  # not UTF-8, or not JSON
            raise CorruptMapError(f"{path}: metadata is not JSON: {error}", field="metadata") from error
        _check_info(info, path)
        _check_schema(table, info, path)
        recorded = metadata.get(_CONTENT_HASH_KEY, b"").decode(errors="replace")
        if content_sha256(table, info_json) != recorded:
            raise CorruptMapError(f"{path}: its columns and metadata differ from the content SHA-256 it records",
                                  field="content_sha256")
        return cls(table.replace_schema_metadata(None), info, robot)

    def save(self, path) -> None:
        """Writes the map as Parquet, :attr:`info` and the two SHA-256 hashes in its
        metadata, atomically: ``path`` is replaced only by a complete file, and an
        interrupted or concurrent save never leaves a partial one under that name."""
        _write_atomically(Path(path), _file_bytes(self.table, self._info_json()))

    @property
    def content_sha256(self) -> str:
        """SHA-256 of the columns and metadata (:func:`content_sha256`), as a saved file records it."""
        return content_sha256(self.table, self._info_json())

    def _info_json(self) -> bytes:
        return json.dumps(self.info, sort_keys=True).encode()

    def _check_robot(self) -> None:
        info, robot = self.info, self.robot
        if list(robot.moving_joints) != info["moving_joints"]:
            raise InvalidInputError(f"robot moving joints {list(robot.moving_joints)} differ from the map's "
                                    f"{info['moving_joints']}", field="moving_joints")
        for f in _LIMIT_FIELDS:
            if not np.array_equal(getattr(robot.limits, f), np.asarray(info["limits"][f])):
                raise InvalidInputError(f"robot limits {f} = {getattr(robot.limits, f).tolist()} differ from the "
                                        f"map's {info['limits'][f]}", field=f)
        if (np.shape(info["locked_configuration"]) != robot.q_locked.shape
                or not np.allclose(robot.q_locked, info["locked_configuration"], rtol=0, atol=1e-12)):
            raise InvalidInputError("robot locked configuration differs from the map's", field="locked_configuration")
        recorded = RobotSpec.from_dict(info["robot"]).payload
        if _payload_tuple(getattr(robot, "payload", None)) != recorded:
            raise InvalidInputError(f"robot payload {getattr(robot, 'payload', None)} differs from the map's "
                                    f"(mass, com, inertia) = {recorded}", field="payload")

    # --- data -----------------------------------------------------------------------
    def __len__(self) -> int:
        return self.table.num_rows

    @property
    def configurations(self) -> np.ndarray:
        """The sampled configurations (rows) [rad]."""
        return np.column_stack([self.table.column(f"q_j{j}").to_numpy() for j in self.robot.moving_joints])

    def column(self, name: str) -> np.ndarray:
        return self.table.column(name).to_numpy()

    def _stack(self, names: list) -> np.ndarray:
        return np.column_stack([self.table.column(c).to_numpy() for c in names]) if names else np.zeros((len(self), 0))

    def stored_limits(self, row: int, method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stored (dq_max_Q, ddq_max_Q, dddq_max_Q) of ``row`` in its own modal basis."""
        n = self.robot.dofs
        b = self._boxes[method][row]
        return b[:n].copy(), b[n:2 * n].copy(), b[2 * n:].copy()

    def neighbours(self, qs, mode: str = "nearest", k: Optional[int] = None):
        """Rows and weights used for the configurations ``qs`` (m, n): ``(rows (m, k), weights (m, k),
        distance (m,))``, distance in joint ranges to the nearest valid sample."""
        if mode not in QUERY_MODES:
            raise InvalidInputError(f"mode = {mode!r} must be one of {QUERY_MODES}", field="mode")
        if self._valid.size == 0:
            raise InfeasibleLimitsError("the braking map has no valid sample", field="error")
        x = (np.atleast_2d(qs) - self.robot.limits.q_min) / self._span
        k = 1 if mode == "nearest" else min(_positive_int(self.robot.dofs + 1 if k is None else k, "k"),
                                            self._valid.size)
        candidates = self._x[self._valid]
        d2 = ((x[:, None, :] - candidates[None, :, :]) ** 2).sum(axis=2)
        if k == 1:
            order = d2.argmin(axis=1)[:, None]
            d2k = d2[np.arange(len(x))[:, None], order]
        else:
            order = np.argpartition(d2, k - 1, axis=1)[:, :k] if k < d2.shape[1] else np.tile(np.arange(k), (len(x), 1))
            d2k = np.take_along_axis(d2, order, axis=1)
            sort = np.argsort(d2k, axis=1, kind="stable")
            order, d2k = np.take_along_axis(order, sort, axis=1), np.take_along_axis(d2k, sort, axis=1)
        if mode == "interpolate":
            exact = d2k[:, :1] <= 1e-24  # at a sample: its values, exactly
            w = np.where(exact, (np.arange(k) == 0).astype(float), 1.0 / np.maximum(d2k, 1e-300))
        else:
            w = np.ones_like(d2k)
        w = w / w.sum(axis=1, keepdims=True)
        return self._valid[order], w, np.sqrt(d2k[:, 0])

    @staticmethod
    def _combine(array: np.ndarray, rows: np.ndarray, w: np.ndarray, mode: str, cautious) -> np.ndarray:
        """Values of ``array`` (rows, columns) at the neighbours: weighted, or ``cautious``
        (np.max for stopping values, np.min for limits) over them."""
        v = array[rows]  # (m, k, columns)
        if mode == "cautious":
            return cautious(v, axis=1)
        return np.einsum("mk,mkc->mc", w, v)

    def _stopping_values(self, rows: np.ndarray, w: np.ndarray, mode: str) -> dict:
        values = self._combine(self._values, rows, w, mode, np.max)
        out = {name: values[:, i] for i, name in enumerate(self._value_names)}
        used = (w > 0)[:, :, None]  # at a sample, interpolation uses that sample alone
        flags = np.bitwise_or.reduce(np.where(used, self._flags[rows], 0), axis=1)  # any flag of a neighbour used
        out.update({name: flags[:, i] for i, name in enumerate(self._flag_names)})
        out.update({name: self._vertices[rows[:, 0], i] for i, name in enumerate(self._vertex_names)})
        return out

    def lookup(self, qs, mode: str = "nearest", k: Optional[int] = None) -> dict:
        """Stored stopping values at many configurations (m, n), without the limit check
        (for figures): ``{column: array (m,)}``."""
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        parts = []
        for start in range(0, len(qs), 512):  # bounded memory for the distance matrix
            rows, w, _ = self.neighbours(qs[start:start + 512], mode, k)
            parts.append(self._stopping_values(rows, w, mode))
        return {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}

    def query(self, q, dq=None, mode: str = "nearest", k: Optional[int] = None) -> MapQuery:
        """Stored values near ``q`` [rad] and modal limits that hold at ``q``.

        mode: ``"nearest"`` sample; ``"interpolate"``: inverse-squared-distance weights of
        the ``k`` nearest samples (default n + 1); ``"cautious"``: the largest stopping
        values and the smallest limits of the ``k`` nearest. Distances are measured in
        joint ranges (q_max - q_min). The modal limits are checked against the actual
        M(q) at the map's design states (rest and the velocity vertices), or at the state
        (q, dq) if ``dq`` [rad/s] is given, and scaled down where needed
        (:func:`feasible_modal_box`).
        """
        robot = self.robot
        q = _check_q(q, robot)
        rows, w, distance = self.neighbours(q[None], mode, k)
        values = {name: v[0].item() for name, v in self._stopping_values(rows, w, mode).items()}
        M = robot.mass_matrix(q)
        Q, m = modal_decomposition(M)
        if dq is None:
            Mdot, nle = state_dynamics(robot, q, self._design_dq)
        else:
            dq = _check_q(dq, robot, "dq")
            Mdot, nle = robot.mass_matrix_dot(q, dq)[None], robot.nonlinear_effects(q, dq)[None]
        n = robot.dofs
        stored = np.stack([self._combine(self._boxes[method], rows, w, mode, np.min)[0].reshape(3, n)
                           for method in LIMIT_METHODS])
        boxes, factors = _feasible_boxes(Q, m, robot.limits, stored, Mdot, nle)
        limits, scale = {}, {}
        for method, (b_v, b_a, b_j), k in zip(LIMIT_METHODS, boxes, factors):
            limits[method] = ModalLimits(method=method, Q=Q, m=m, dq_max=b_v, ddq_min=-b_a, ddq_max=b_a,
                                         dddq_max=b_j, tau_min=-m * b_a, tau_max=m * b_a, iterations=0)
            scale[method] = tuple(k.tolist())
        return MapQuery(q=q, mode=mode, neighbours=rows[0], weights=w[0], distance=float(distance[0]),
                        values=values, limits=limits, scale=scale)

    def __repr__(self) -> str:
        return (f"BrakingMap({self.info['robot_name']}, moving joints {self.info['moving_joints']}, "
                f"{len(self)} configurations, speed {self.info['speed']:g})")
