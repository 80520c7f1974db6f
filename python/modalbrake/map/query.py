"""A braking map in memory and its queries: stored values near a configuration and
modal limits that hold there (see :mod:`modalbrake.map`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .._core import Result
from ..errors import InfeasibleLimitsError, InvalidInputError
from ..modal_limits import ModalLimits, modal_decomposition
from ..validation import check_finite, positive_int
from .boxes import SYMMETRIC_METHODS, feasible_modal_box
from .columns import BOXES
from .file import FORMAT, FORMAT_VERSION, content_sha256, info_json, read_map, write_map
from .recipe import LIMIT_FIELDS, RobotRecipe, payload_tuple
from .sampling import design_velocities, state_dynamics

QUERY_MODES = ("nearest", "interpolate", "cautious")


def checked_configuration(q, robot, name: str = "q") -> np.ndarray:
    """``q`` (or ``dq``, by ``name``) of the robot's moving joints as a finite vector; a ``q``
    inside the position limits, which the map covers. Else InvalidInputError naming the entry."""
    x = np.asarray(q, dtype=float).reshape(-1) if np.ndim(q) <= 1 else np.asarray(q, dtype=float)
    if x.shape != (robot.dofs,):
        raise InvalidInputError(f"{name} has shape {np.shape(q)}, expected ({robot.dofs},) for the moving joints "
                                f"{list(robot.moving_joints)}", code=Result.ErrorWrongSize.value, field=name,
                                value=float(x.size), bound=float(robot.dofs))
    check_finite(x, name)
    if name == "q":
        L = robot.limits
        for j in range(robot.dofs):
            if not L.q_min[j] <= x[j] <= L.q_max[j]:
                bound = L.q_min[j] if x[j] < L.q_min[j] else L.q_max[j]
                raise InvalidInputError(
                    f"q[{j}] (joint {robot.moving_joints[j]}) = {x[j]:g} rad is outside [{L.q_min[j]:g}, "
                    f"{L.q_max[j]:g}] rad: the map covers the position limits only",
                    code=Result.ErrorInvertedBounds.value, field="q", index=j, value=float(x[j]), bound=float(bound))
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
        self.robot = RobotRecipe.from_dict(info["robot"]).build() if robot is None else robot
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
        self._boxes = {m: self._stack([f"{m}_{box}_{i}" for box in BOXES for i in range(1, n + 1)])
                       for m in SYMMETRIC_METHODS}

    @classmethod
    def load(cls, path, robot=None) -> "BrakingMap":
        """Reads a map. ``robot``: the :class:`modalbrake.Robot` to check queries with
        (default rebuilt from the metadata); it must match the recorded one.

        Raises :class:`modalbrake.errors.CorruptMapError` (an ``InvalidInputError``) if
        the file is not a map, if its bytes or content differ from the SHA-256 it records,
        or if its metadata or columns are not a map's, naming the entry or column.
        """
        table, info = read_map(path)
        return cls(table, info, robot)

    def save(self, path) -> None:
        """Writes the map as Parquet, :attr:`info` and the two SHA-256 hashes in its
        metadata, atomically: ``path`` is replaced only by a complete file, and an
        interrupted or concurrent save never leaves a partial one under that name."""
        write_map(path, self.table, self.info)

    @property
    def content_sha256(self) -> str:
        """SHA-256 of the columns and metadata (:func:`content_sha256`), as a saved file records it."""
        return content_sha256(self.table, info_json(self.info))

    def _check_robot(self) -> None:
        info, robot = self.info, self.robot
        if list(robot.moving_joints) != info["moving_joints"]:
            raise InvalidInputError(f"robot moving joints {list(robot.moving_joints)} differ from the map's "
                                    f"{info['moving_joints']}", field="moving_joints")
        for f in LIMIT_FIELDS:
            if not np.array_equal(getattr(robot.limits, f), np.asarray(info["limits"][f])):
                raise InvalidInputError(f"robot limits {f} = {getattr(robot.limits, f).tolist()} differ from the "
                                        f"map's {info['limits'][f]}", field=f)
        if (np.shape(info["locked_configuration"]) != robot.q_locked.shape
                or not np.allclose(robot.q_locked, info["locked_configuration"], rtol=0, atol=1e-12)):
            raise InvalidInputError("robot locked configuration differs from the map's", field="locked_configuration")
        recorded = RobotRecipe.from_dict(info["robot"]).payload
        if payload_tuple(getattr(robot, "payload", None)) != recorded:
            raise InvalidInputError(f"robot payload {getattr(robot, 'payload', None)} differs from the map's "
                                    f"(mass, com, inertia) = {recorded}", field="payload")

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
        k = 1 if mode == "nearest" else min(positive_int(self.robot.dofs + 1 if k is None else k, "k"),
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
        q = checked_configuration(q, robot)
        rows, w, distance = self.neighbours(q[None], mode, k)
        values = {name: v[0].item() for name, v in self._stopping_values(rows, w, mode).items()}
        M = robot.mass_matrix(q)
        Q, m = modal_decomposition(M)
        if dq is None:
            Mdot, nle = state_dynamics(robot, q, self._design_dq)
        else:
            dq = checked_configuration(dq, robot, "dq")
            Mdot, nle = robot.mass_matrix_dot(q, dq)[None], robot.nonlinear_effects(q, dq)[None]
        n = robot.dofs
        limits, scale = {}, {}
        for method in SYMMETRIC_METHODS:
            stored = self._combine(self._boxes[method], rows, w, mode, np.min)[0].reshape(3, n)
            b_v, b_a, b_j, k = feasible_modal_box(M, robot.limits, *stored, Mdot, nle)
            limits[method] = ModalLimits(method=method, Q=Q, m=m, dq_max=b_v, ddq_min=-b_a, ddq_max=b_a,
                                         dddq_max=b_j, tau_min=-m * b_a, tau_max=m * b_a, iterations=0)
            scale[method] = k
        return MapQuery(q=q, mode=mode, neighbours=rows[0], weights=w[0], distance=float(distance[0]),
                        values=values, limits=limits, scale=scale)

    def __repr__(self) -> str:
        return (f"BrakingMap({self.info['robot_name']}, moving joints {self.info['moving_joints']}, "
                f"{len(self)} configurations, speed {self.info['speed']:g})")
