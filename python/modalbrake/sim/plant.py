"""The simulated robot: forward dynamics of its reduced Pinocchio model, integrated by RK4
with the motor torque held over each control period (zero-order hold)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError


class Plant:
    """Forward dynamics of ``robot.model`` with RK4 and a torque held over each step."""

    def __init__(self, robot, substeps: int = 4):
        if int(substeps) < 1:
            raise InvalidInputError(f"substeps = {substeps} must be >= 1", field="substeps", value=float(substeps),
                                    bound=1.0)
        self.model = robot.model
        self.data = robot.model.createData()  # own data: the robot's queries stay independent
        self.substeps = int(substeps)

    def acceleration(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ddq = M(q)^-1 (tau - C(q, dq) dq - g(q)) by the articulated-body algorithm."""
        return np.array(pin.aba(self.model, self.data, q, dq, tau))

    def step(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, dt: float):
        """State after ``dt`` [s] with ``tau`` [Nm] held (revolute joints: q is a plain vector)."""
        h = dt / self.substeps
        f = self.acceleration
        for _ in range(self.substeps):
            a1 = f(q, dq, tau)
            q2, v2 = q + 0.5 * h * dq, dq + 0.5 * h * a1
            a2 = f(q2, v2, tau)
            q3, v3 = q + 0.5 * h * v2, dq + 0.5 * h * a2
            a3 = f(q3, v3, tau)
            q4, v4 = q + h * v3, dq + h * a3
            a4 = f(q4, v4, tau)
            q = q + h / 6.0 * (dq + 2.0 * v2 + 2.0 * v3 + v4)
            dq = dq + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return q, dq
