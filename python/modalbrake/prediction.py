"""Prediction of the stopping trajectory (paper Sec. 3.6, eq. 18) in joint and Cartesian space."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .planner import BrakePlan
    from .robot import Robot


@dataclass(frozen=True)
class Prediction:
    """What a plan predicts, before braking. Arrays are sampled on the grid ``t``.

    ``path_length`` (the end effector's travelled arc, an upper bound on any distance)
    and ``displacement`` (start to rest, straight line) are both given: the paper does
    not say which one its "stopping distance" is.
    """

    t: np.ndarray              # (k,) [s], from 0 to stopping_time
    q: np.ndarray              # (k, n) [rad]
    dq: np.ndarray             # (k, n) [rad/s]
    ee_position: np.ndarray    # (k, 3) [m], p(q_b(t))
    ee_velocity: np.ndarray    # (k, 3) [m/s], J_v(q_b(t)) dq_b(t)
    stopping_time: float       # [s]
    path_length: float         # [m]
    displacement: float        # [m]
    stopping_angles: np.ndarray  # (n,) [rad], signed


def predict(robot: Robot, plan: BrakePlan, dt: float = 1e-3) -> Prediction:
    """Samples ``plan`` every ``dt`` [s] (and at its end) and maps it through the forward
    kinematics and translational Jacobian of ``robot`` (eq. 18)."""
    if not dt > 0:
        raise ValueError(f"dt = {dt} must be > 0 [s]")
    T = plan.duration
    t = np.append(np.arange(0.0, T, dt), T) if T > 0 else np.zeros(1)
    s = plan.sample_many(t)
    p, v = robot.ee_trajectory(s.q, s.dq)
    return Prediction(t=t, q=s.q, dq=s.dq, ee_position=p, ee_velocity=v, stopping_time=T,
                      path_length=float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))),
                      displacement=float(np.linalg.norm(p[-1] - p[0])), stopping_angles=plan.stopping_angles)
