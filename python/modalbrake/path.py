"""A joint-space path q(s) that a robot follows, for the stop that stays on it.

The path parameter s is the joint-space arc length of the waypoints' polygon [rad] (or
the time of a sampled trajectory [s]). Between waypoints q(s) is the natural cubic
spline through them; the core holds it as up to :data:`MAX_SAMPLES` samples of q, q'
and q'' (every waypoint among them), quintic in between, which reproduces the spline,
and precomputes the robot's torque terms along it with the robot model
(include/modalbrake/path/path_dynamics.hpp).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Tuple

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from .errors import InvalidInputError

if TYPE_CHECKING:
    from .robot import Robot

#: Most samples of a path in the core.
MAX_SAMPLES = int(_core.MAX_PATH_SAMPLES)


def natural_cubic_spline(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Second derivatives (len(x), dofs) at the knots x of the natural cubic spline through y."""
    m = len(x) - 1
    h = np.diff(x)
    A = np.zeros((m + 1, m + 1))
    rhs = np.zeros((m + 1, y.shape[1]))
    A[0, 0] = A[m, m] = 1.0
    for i in range(1, m):
        A[i, i - 1], A[i, i], A[i, i + 1] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
        rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1])
    return np.linalg.solve(A, rhs)


def spline_samples(x: np.ndarray, y: np.ndarray, count: int) -> Tuple[np.ndarray, ...]:
    """(s, q, q', q'') at ``count`` points of the natural cubic spline through (x, y): every
    knot, and the rest spread over the pieces by their length."""
    m = len(x) - 1
    curvature = natural_cubic_spline(x, y)
    length = x[-1] - x[0]
    extra = count - 1 - m  # points inside the pieces
    inner = np.floor(extra * np.diff(x) / length).astype(int)
    for i in np.argsort(-(extra * np.diff(x) / length - inner))[: extra - int(inner.sum())]:
        inner[i] += 1
    s = np.concatenate([x[i] + (x[i + 1] - x[i]) * np.arange(inner[i] + 1) / (inner[i] + 1) for i in range(m)]
                       + [x[-1:]])
    piece = np.clip(np.searchsorted(x, s, side="right") - 1, 0, m - 1)
    h = (x[piece + 1] - x[piece])[:, None]
    a, b = (x[piece + 1][:, None] - s[:, None]) / h, (s[:, None] - x[piece][:, None]) / h
    c0, c1 = curvature[piece], curvature[piece + 1]
    y0, y1 = y[piece], y[piece + 1]
    q = a * y0 + b * y1 + ((a ** 3 - a) * c0 + (b ** 3 - b) * c1) * h ** 2 / 6.0
    dq = (y1 - y0) / h + ((1.0 - 3.0 * a ** 2) * c0 + (3.0 * b ** 2 - 1.0) * c1) * h / 6.0
    ddq = a * c0 + b * c1
    return s, q, dq, ddq


class Path:
    """A joint path of ``robot`` with its dynamics precomputed; build it with
    :meth:`from_waypoints`, :meth:`from_trajectory` or :meth:`from_samples`."""

    def __init__(self, robot: "Robot", s: ArrayLike, q: ArrayLike, dq_ds: ArrayLike, ddq_ds2: ArrayLike):
        if robot.core_model is None:
            raise ValueError("a Path needs the robot's URDF model: build the robot with Robot.from_urdf, "
                             "Robot.panda or modalbrake.robots.load")
        self.robot = robot
        self.s = np.ascontiguousarray(s, dtype=float).reshape(-1)
        self.q, self.dq_ds, self.ddq_ds2 = (np.ascontiguousarray(a, dtype=float) for a in (q, dq_ds, ddq_ds2))
        self._check()
        self.core = _core.CorePathDynamics(robot.dofs)
        self.core.assign(self.s, self.q, self.dq_ds, self.ddq_ds2, robot.core_model)

    def _check(self) -> None:
        k, dofs = self.s.size, self.robot.dofs
        if not 2 <= k <= MAX_SAMPLES:
            raise InvalidInputError(f"a path has {k} samples, expected 2 to {MAX_SAMPLES}", code=-101, field="path_s",
                                    value=float(k), bound=float(MAX_SAMPLES))
        for name, a in (("path_q", self.q), ("path_dq_ds", self.dq_ds), ("path_ddq_ds2", self.ddq_ds2)):
            if a.shape != (k, dofs):
                raise InvalidInputError(f"{name} has shape {a.shape}, expected ({k}, {dofs})", code=-101, field=name)
            bad = np.argwhere(~np.isfinite(a))
            if bad.size:
                i, j = bad[0]
                raise InvalidInputError(f"{name}[{i}] of joint {j + 1} = {a[i, j]:g} must be finite", code=-100,
                                        field=name, index=int(j), value=float(a[i, j]))
        steps = np.diff(self.s)
        if not np.all(np.isfinite(self.s)) or np.any(steps <= 0):
            i = int(np.flatnonzero(~(steps > 0))[0]) if np.any(~(steps > 0)) else 0
            raise InvalidInputError(f"path_s[{i + 1}] = {self.s[i + 1]:g} must be above path_s[{i}] = {self.s[i]:g}",
                                    code=-105, field="path_s", index=i, value=float(self.s[i + 1]),
                                    bound=float(self.s[i]))

    @classmethod
    def from_waypoints(cls, robot: "Robot", waypoints: ArrayLike, samples: int = MAX_SAMPLES) -> "Path":
        """The natural cubic spline through joint ``waypoints`` (k >= 2, dofs) [rad], s the
        joint-space length of their polygon [rad]."""
        y = np.asarray(waypoints, dtype=float)
        if y.ndim != 2 or y.shape[0] < 2 or y.shape[1] != robot.dofs:
            raise InvalidInputError(f"waypoints has shape {y.shape}, expected (k >= 2, {robot.dofs})", code=-101,
                                    field="waypoints")
        if y.shape[0] > samples:
            raise InvalidInputError(f"{y.shape[0]} waypoints, at most samples = {samples}", code=-101,
                                    field="waypoints", value=float(y.shape[0]), bound=float(samples))
        chords = np.linalg.norm(np.diff(y, axis=0), axis=1)
        if np.any(chords <= 0):
            i = int(np.flatnonzero(chords <= 0)[0])
            raise InvalidInputError(f"waypoints {i + 1} and {i + 2} are equal", code=-105, field="waypoints", index=i)
        x = np.concatenate([[0.0], np.cumsum(chords)])
        return cls(robot, *spline_samples(x, y, samples))

    @classmethod
    def from_trajectory(cls, robot: "Robot", t: ArrayLike, q: ArrayLike, samples: int = MAX_SAMPLES) -> "Path":
        """The path of a sampled trajectory: the natural cubic spline through q(t) (k, dofs)
        at times t (k,) [s], s = t (so ds/dt = 1 along the trajectory itself). Up to
        ``samples`` of its points are kept (evenly picked, the ends always)."""
        t, q = np.asarray(t, dtype=float).reshape(-1), np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape != (t.size, robot.dofs):
            raise InvalidInputError(f"q has shape {q.shape}, expected ({t.size}, {robot.dofs})", code=-101, field="q")
        if t.size > samples:
            keep = np.unique(np.round(np.linspace(0, t.size - 1, samples)).astype(int))
            t, q = t[keep], q[keep]
        return cls(robot, *spline_samples(t, q, samples))

    @property
    def begin(self) -> float:
        return float(self.s[0])

    @property
    def end(self) -> float:
        return float(self.s[-1])

    def evaluate(self, s: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, q', q'', q''') of the path at s, as the core holds it."""
        return self.core.evaluate(float(s))

    def state(self, s: float, ds: float, dds: float = 0.0) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint (q, dq, ddq) on the path at s moving at ds/dt = ds, d2s/dt2 = dds."""
        q, d1, d2, _ = self.evaluate(s)
        return q, d1 * ds, d1 * dds + d2 * ds * ds

    def locate(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> Tuple[float, float, float]:
        """(s, ds/dt, d2s/dt2) of the joint state nearest to the path: s by Newton from the
        nearest sample, then the speeds that best match dq and ddq (least squares)."""
        q, dq, ddq = (np.asarray(x, dtype=float) for x in (q, dq, ddq))
        s = float(self.s[int(np.argmin(np.linalg.norm(self.q - q, axis=1)))])
        for _ in range(8):
            p, d1, d2, _ = self.evaluate(s)
            step = -((p - q) @ d1) / max(d1 @ d1 + (p - q) @ d2, 1e-12)
            s = float(np.clip(s + step, self.begin, self.end))
            if abs(step) < 1e-12:
                break
        _, d1, d2, _ = self.evaluate(s)
        ds = max(float(d1 @ dq / (d1 @ d1)), 0.0)
        dds = float(d1 @ (ddq - d2 * ds * ds) / (d1 @ d1))
        return s, ds, dds

    def __repr__(self) -> str:
        return f"Path(samples={self.s.size}, s=[{self.begin:g}, {self.end:g}], dofs={self.robot.dofs})"
