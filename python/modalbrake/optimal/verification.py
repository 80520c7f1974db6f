"""Fine-grid verification of an NLP solution: what the trajectory really reaches.

IPOPT's status says the NLP converged on its grid; it does not say what happens between
the nodes (torque and torque rate are imposed only at the nodes, dq can peak inside an
interval) nor what the control produces when integrated from the trigger state. This
module integrates the solution's jerk from the initial state (trajectory.py), samples it
``points`` times per interval (both ends included, the torque rate on both sides of
every jump of the jerk) and evaluates every limit of eq. (5) with the Pinocchio model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Verified quantity -> the flag a stop gets when its ratio exceeds 1 + tolerance.
LIMIT_FLAGS = {
    "q": "position_limit_crossed",
    "dq": "velocity_limit_exceeded",
    "ddq": "acceleration_limit_exceeded",
    "dddq": "jerk_limit_exceeded",
    "tau": "torque_limit_exceeded",
    "dtau": "torque_rate_limit_exceeded",
    "tau_J": "torque_limit_exceeded",
    "dtau_J": "torque_rate_limit_exceeded",
}

#: The torque quantities each ``torque_bounds`` mode of the NLP imposes.
IMPOSED_TORQUES = {"trigger": ("tau", "dtau"), "along": ("tau_J", "dtau_J")}


@dataclass(frozen=True)
class Verification:
    """Largest ratio to its limit reached on the fine grid (1 = at the limit), per quantity.

    q: position, |q - centre| / half-range of [q_min, q_max]
    dq, ddq, dddq: |dq| / dq_max, |ddq| / ddq_max, |dddq| / dddq_max
    tau: compensated torque tau~ = M(q) ddq against [tau_min - n, tau_max - n] with n at
        the trigger (the bound the NLP imposes, Assumption 1)
    tau_J: actuator torque tau_J = M(q) ddq + n(q, dq) (RNEA) against [tau_min, tau_max],
        n evaluated along the stop: shows what Assumption 1 neglects
    dtau: |d(M(q) ddq)/dt| / dtau_max, with d/dt (M ddq) = Mdot ddq + M dddq
    dtau_J: |d tau_J/dt| / dtau_max (RNEA derivatives), n along the stop; for limits
        whose torque interface is "without_gravity", of the command tau_J - g
    final_dq, final_ddq: max_j |dq_j(T)| [rad/s], |ddq_j(T)| [rad/s^2] of the integrated control
    points: number of grid points evaluated
    torque_bounds: which torque pair the NLP imposed ("trigger": tau, dtau; "along": tau_J, dtau_J)
    """

    q: float
    dq: float
    ddq: float
    dddq: float
    tau: float
    tau_J: float
    dtau: float
    dtau_J: float
    final_dq: float
    final_ddq: float
    points: int
    torque_bounds: str = "trigger"

    def ratios(self) -> dict:
        """The limit ratios by quantity (without the final state)."""
        return {name: getattr(self, name) for name in ("q", "dq", "ddq", "dddq", "tau", "tau_J", "dtau", "dtau_J")}

    def imposed(self) -> tuple:
        """Names of the ratios of the limits the NLP imposed."""
        return ("q", "dq", "ddq", "dddq") + IMPOSED_TORQUES[self.torque_bounds]

    @property
    def max_ratio(self) -> float:
        """The largest ratio of the limits the NLP imposed (see :meth:`imposed`)."""
        return max(getattr(self, name) for name in self.imposed())

    def flags(self, limit_tolerance: float, rest_tolerance: float) -> set:
        """Names of the imposed limits exceeded by more than ``limit_tolerance`` (relative),
        and ``not_at_rest`` if the final |dq| or |ddq| exceeds ``rest_tolerance``."""
        out = {LIMIT_FLAGS[name] for name in self.imposed() if getattr(self, name) > 1 + limit_tolerance}
        if self.final_dq > rest_tolerance or self.final_ddq > rest_tolerance:
            out.add("not_at_rest")
        return out


def verify(robot, trajectory, n0, points: int = 10, torque_bounds: str = "trigger") -> Verification:
    """Evaluates ``trajectory`` (a :class:`~.trajectory.JerkTrajectory`) of ``robot`` on a
    grid of ``points`` per interval; ``n0`` is the Coriolis and gravity torque at the
    trigger that shifts the compensated torque bounds."""
    import pinocchio as pin

    lim = robot.limits
    N, h = trajectory.intervals, trajectory.h
    if N == 0 or h == 0:
        return Verification(*(0.0,) * 10, points=0, torque_bounds=torque_bounds)
    # Every interval sampled on its own polynomial, both ends included: jerk jumps at the nodes.
    local = np.linspace(0.0, 1.0, points)
    k = np.repeat(np.arange(N), points)
    q, dq, ddq, dddq = trajectory.in_interval(k, np.tile(local, N) * h)

    centre, half = (lim.q_max + lim.q_min) / 2, (lim.q_max - lim.q_min) / 2
    tau_lo, tau_hi = lim.tau_min - n0, lim.tau_max - n0
    tau = np.empty_like(q)
    dtau = np.empty_like(q)
    tau_J = np.empty_like(q)
    dtau_J = np.empty_like(q)
    for i in range(k.size):
        M = robot.mass_matrix(q[i])
        tau[i] = M @ ddq[i]
        dtau[i] = robot.mass_matrix_dot(q[i], dq[i]) @ ddq[i] + M @ dddq[i]
        tau_J[i] = robot.inverse_dynamics(q[i], dq[i], ddq[i])
        # d tau_J/dt = dtau/dq dq + dtau/d(dq) ddq + M dddq (Pinocchio's RNEA derivatives).
        dtau_dq, dtau_dv, _ = pin.computeRNEADerivatives(robot.model, robot.data, q[i], dq[i], ddq[i])
        dtau_J[i] = dtau_dq @ dq[i] + dtau_dv @ ddq[i] + M @ dddq[i]
        if lim.torque_interface == "without_gravity":  # the rate of the command tau_J - g
            dtau_J[i] -= robot.gravity_derivative(q[i]) @ dq[i]
    final = trajectory.in_interval([N - 1], [h])
    return Verification(
        q=float(np.max(np.abs(q - centre) / half)),
        dq=float(np.max(np.abs(dq) / lim.dq_max)),
        ddq=float(np.max(np.abs(ddq) / lim.ddq_max)),
        dddq=float(np.max(np.abs(dddq) / lim.dddq_max)),
        tau=float(np.max(np.where(tau >= 0, tau / tau_hi, tau / tau_lo))),
        tau_J=float(np.max(np.where(tau_J >= 0, tau_J / lim.tau_max, tau_J / lim.tau_min))),
        dtau=float(np.max(np.abs(dtau) / lim.dtau_max)),
        dtau_J=float(np.max(np.abs(dtau_J) / lim.dtau_max)),
        final_dq=float(np.max(np.abs(final[1]))),
        final_ddq=float(np.max(np.abs(final[2]))),
        points=int(k.size),
        torque_bounds=torque_bounds,
    )
