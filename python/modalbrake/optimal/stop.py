"""The time-optimal stop: an NLP solution that speaks the stop protocol (STOP_PROTOCOL.md).

``robot.predict(stop)``, the closed-loop simulation and the attainment T_optimal / T_method
take an :class:`OptimalStop` wherever they take a real-time ``BrakePlan``. A stop whose
NLP failed keeps IPOPT's status and refuses to be sampled: it is never replaced by a guess.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from .._core import Result
from ..errors import NumericalError
from ..planner import Sample
from .trajectory import JerkTrajectory
from .verification import Verification


class OptimalSolveError(NumericalError):
    """The braking NLP was not solved: the stop has no trajectory."""


class OptimalStop:
    """A minimum-time stop from one trigger state (or the record of a failed solve).

    Attributes:
        success: IPOPT converged (``status`` in "Solve_Succeeded",
            "Solved_To_Acceptable_Level"; "At_Rest" for a state already at rest).
        status: IPOPT's return status.
        iterations: IPOPT iterations.
        solve_time: wall time of the IPOPT call [s].
        total_time: wall time of the whole ``solve`` (warm start, IPOPT, verification) [s].
        verification: a :class:`~.verification.Verification` of the integrated control
            on the fine grid (None if the solve failed).
        flags: frozenset of names: a start beyond a limit (``start_above_*``), a verified
            limit exceeded beyond the tolerance (``*_limit_exceeded``,
            ``position_limit_crossed``), ``not_at_rest``; empty for a clean solution.
        method: ``"optimal"``.
    """

    method = "optimal"

    def __init__(self, trajectory: Optional[JerkTrajectory], status: str, success: bool, iterations: int,
                 solve_time: float, verification: Optional[Verification], flags: frozenset, tau_function=None,
                 total_time: float = float("nan"), q0=None):
        self._trajectory = trajectory
        self.status = status
        self.success = bool(success)
        self.iterations = int(iterations)
        self.solve_time = float(solve_time)
        self.total_time = float(total_time)
        self.verification = verification
        self.flags = frozenset(flags)
        self._tau_function = tau_function
        self._q0 = np.array(trajectory.q0 if trajectory is not None else q0, dtype=float)
        self._q0.setflags(write=False)

    @classmethod
    def failed(cls, status: str, iterations: int, solve_time: float, q0, flags, total_time: float) -> "OptimalStop":
        """The record of a solve IPOPT did not finish: status and effort, no trajectory."""
        return cls(None, status, False, iterations, solve_time, None, frozenset(flags), total_time=total_time, q0=q0)

    # -- the stop protocol ------------------------------------------------------------------

    @property
    def duration(self) -> float:
        """Minimum stopping time T_optimal [s] (NaN for a failed solve)."""
        return self._trajectory.duration if self._trajectory is not None else float("nan")

    @property
    def q0(self) -> np.ndarray:
        return self._q0

    @property
    def stop_positions(self) -> np.ndarray:
        """Rest position of every joint [rad]."""
        return np.array(self._require().q_nodes[-1])

    @property
    def stopping_angles(self) -> np.ndarray:
        """Joint angle travelled from trigger to rest, signed [rad]."""
        return self.stop_positions - self._q0

    def sample(self, t: float) -> Sample:
        """The state t [s] after the trigger (t clamped at 0; rest after ``duration``)."""
        s = self.sample_many([float(t)])
        return Sample(*(x[0] for x in s))

    def sample_many(self, ts) -> Sample:
        """:meth:`sample` at every time of ``ts``: arrays of shape (len(ts), dofs).
        ``tau`` is the compensated torque M(q(t)) ddq(t) of the model [Nm]."""
        trajectory = self._require()
        q, dq, ddq, dddq = trajectory.evaluate(ts)
        tau = np.asarray(self._tau_function.map(q.shape[0])(q.T, ddq.T)).T.reshape(q.shape)
        return Sample(q=q, dq=dq, ddq=ddq, dddq=dddq, tau=tau)

    # -- the solution -------------------------------------------------------------------------

    @property
    def trajectory(self) -> JerkTrajectory:
        """The interval jerks and node states (raises for a failed solve)."""
        return self._require()

    def _require(self) -> JerkTrajectory:
        if self._trajectory is None:
            raise OptimalSolveError(f"the braking NLP was not solved (IPOPT status {self.status!r} after "
                                    f"{self.iterations} iterations): this stop has no trajectory to sample",
                                    code=Result.ErrorNumerical.value, field="status")
        return self._trajectory

    def __repr__(self) -> str:
        flags = ", ".join(sorted(self.flags)) or "none"
        if not self.success:
            return f"OptimalStop(failed, status={self.status!r}, iterations={self.iterations}, flags: {flags})"
        return (f"OptimalStop(duration={self.duration:.4f} s, status={self.status!r}, iterations={self.iterations}, "
                f"solve_time={self.solve_time:.3f} s, flags: {flags})")
