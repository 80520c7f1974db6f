"""Piecewise-constant-jerk joint trajectories: the NLP's control, integrated exactly.

A braking trajectory of the NLP is the initial state (q0, dq0, ddq0) and one constant
jerk per interval of length h. The joint motion is then a triple integrator, so q, dq
and ddq are exact cubic, quadratic and linear polynomials inside each interval: this
module evaluates them, and integrates the jerk from the initial state (rather than
trusting the NLP's node values), so the final velocity it reports is what the control
really produces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class JerkTrajectory:
    """Initial state and interval jerks; rest at ``q_nodes[-1]`` after ``duration``.

    q0, dq0, ddq0: (dofs,) initial state [rad, rad/s, rad/s^2]
    jerk: (N, dofs) constant jerk of each interval [rad/s^3]
    h: interval length [s] (``duration = N h``)
    """

    q0: np.ndarray
    dq0: np.ndarray
    ddq0: np.ndarray
    jerk: np.ndarray
    h: float

    def __post_init__(self):
        q, dq, ddq = integrate(self.q0, self.dq0, self.ddq0, self.jerk, self.h)
        for name, value in (("q_nodes", q), ("dq_nodes", dq), ("ddq_nodes", ddq)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def intervals(self) -> int:
        return int(self.jerk.shape[0])

    @property
    def duration(self) -> float:
        return float(self.intervals * self.h)

    def evaluate(self, ts):
        """(q, dq, ddq, dddq) at the times ``ts`` [s], arrays (len(ts), dofs).

        Times are clamped to [0, duration]; at and after the end the motion is rest at the
        final node position (dq = ddq = dddq = 0). At a node the jerk of the following
        interval is used.
        """
        ts = np.asarray(ts, dtype=float).reshape(-1)
        if not np.all(np.isfinite(ts)):
            raise ValueError("sample times must be finite [s]")
        N, h = self.intervals, self.h
        if not h > 0:  # an empty stop (the state was at rest): rest at q0 at every time
            rest = np.repeat(self.q_nodes[-1][None, :], ts.size, axis=0)
            zeros = np.zeros_like(rest)
            return rest, zeros, zeros.copy(), zeros.copy()
        t = np.clip(ts, 0.0, self.duration)
        k = np.clip(np.floor(t / h).astype(int), 0, N - 1)
        q, dq, ddq, u = self.in_interval(k, t - k * h)
        rest = ts >= self.duration
        q = np.where(rest[:, None], self.q_nodes[-1], q)
        dq, ddq, u = (np.where(rest[:, None], 0.0, x) for x in (dq, ddq, u))
        return q, dq, ddq, u

    def in_interval(self, k, s):
        """(q, dq, ddq, dddq) at time ``s`` [s] into interval ``k`` (arrays of the same
        length), on that interval's polynomials: what the verification samples."""
        k = np.asarray(k, dtype=int)
        s = np.asarray(s, dtype=float)[:, None]
        u = self.jerk[k]
        q0, dq0, ddq0 = self.q_nodes[k], self.dq_nodes[k], self.ddq_nodes[k]
        ddq = ddq0 + s * u
        dq = dq0 + s * ddq0 + s ** 2 / 2 * u
        q = q0 + s * dq0 + s ** 2 / 2 * ddq0 + s ** 3 / 6 * u
        return q, dq, ddq, u


def integrate(q0, dq0, ddq0, jerk, h: float):
    """Node states (N+1, dofs) of the triple integrator driven by piecewise-constant ``jerk``."""
    N = jerk.shape[0]
    q = np.empty((N + 1, q0.size))
    dq = np.empty_like(q)
    ddq = np.empty_like(q)
    q[0], dq[0], ddq[0] = q0, dq0, ddq0
    for k in range(N):
        u = jerk[k]
        q[k + 1] = q[k] + h * dq[k] + h ** 2 / 2 * ddq[k] + h ** 3 / 6 * u
        dq[k + 1] = dq[k] + h * ddq[k] + h ** 2 / 2 * u
        ddq[k + 1] = ddq[k] + h * u
    return q, dq, ddq
