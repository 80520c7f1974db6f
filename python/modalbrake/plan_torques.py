"""The torques of a planned stop on the robot model, as the robot's limits bound them
(docs/limits.md#torque-interface)."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from .planner import BrakePlan
    from .robot import Robot


class PlanTorques(NamedTuple):
    """The torques of a plan at the times ``t``; arrays of shape (len(t), dofs)."""

    t: np.ndarray        # (k,) [s] after the trigger
    bounded: np.ndarray  # [Nm], the torque tau_min/tau_max bound (Limits.bounded_torque)
    rate: np.ndarray     # [Nm/s], the rate of the torque dtau_max bounds (Robot.torque_rate)


def plan_torques(robot: "Robot", plan: "BrakePlan", t: ArrayLike) -> PlanTorques:
    """The bounded torque and the rate of the rate-limited torque of ``plan`` at the times
    ``t`` [s], from the robot's model at each planned state: M(q), C(q, dq) and g(q) move
    along the stop, so the planner's frozen M(q0) ddq says less than these do."""
    t = np.asarray(t, dtype=float).reshape(-1)
    s = plan.sample_many(t)
    tau_J = np.array([robot.inverse_dynamics(q, dq, ddq) for q, dq, ddq in zip(s.q, s.dq, s.ddq)])
    n = np.array([robot.nonlinear_effects(q, dq) for q, dq in zip(s.q, s.dq)])
    rate = np.array([robot.torque_rate(*x) for x in zip(s.q, s.dq, s.ddq, s.dddq)])
    return PlanTorques(t=t, bounded=robot.limits.bounded_torque(tau_J, n), rate=rate)
