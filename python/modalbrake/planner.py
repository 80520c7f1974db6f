"""The braking planner (paper Sec. 3): on a trigger, plan the synchronised modal stop.

The work is done by the real-time C++ core; this module gives it a Pythonic face.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import FrozenSet, NamedTuple, Optional, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from .errors import InvalidInputError
from .limits import Limits
from .modal_limits import MODAL_METHODS
from .stop_model import StopModel
from .start_state import admit, admit_torque, excesses, flags, torque_inside
from .validation import float_vector as _float_vector, matrix as _matrix
from .validation import positive_int as _positive_int

#: Every planner method: the modal stops (one per way of choosing modal limits), the
#: direct joint-space stop and the critical-joint stop (near time-optimal).
METHODS = MODAL_METHODS + ("direct", "critical")

#: The joint-space methods: they take what a robot model adds (a StopModel).
JOINT_SPACE_METHODS = ("direct", "critical")

#: Plan flags by name: the core's PlanFlag bits, then the bits of the start policy's own
#: flags (modalbrake/start_state.py), which the core does not set.
FLAGS = {
    "start_above_velocity_limit": 1 << 0,
    "start_above_acceleration_limit": 1 << 1,
    "modal_box_exceeded": 1 << 2,
    "position_limit_crossed": 1 << 3,
    "orthant_fallback": 1 << 4,
    "velocity_limit_exceeded": 1 << 5,
    "path_ends_before_rest": 1 << 6,  # the stop on a path (modalbrake.path_stop)
    "path_limit_exceeded": 1 << 7,
    "model_limit_exceeded": 1 << 8,
    "work_budget_exhausted": 1 << 11,
    "start_outside_position_limits": 1 << 9,
    "start_above_torque_limit": 1 << 10,
}


def _budget(work_budget) -> Tuple[int, int]:
    """``work_budget`` as (LP solves, pivots), each an integer >= 1."""
    try:
        lp_solves, pivots = work_budget
    except (TypeError, ValueError):
        raise InvalidInputError(f"work_budget = {work_budget!r} must be (LP solves, simplex pivots)",
                                field="work_budget") from None
    return (_positive_int(lp_solves, "work_budget[0] (LP solves)"),
            _positive_int(pivots, "work_budget[1] (simplex pivots)"))


@dataclass(frozen=True)
class BrakeState:
    """The state at the brake trigger: ``q`` [rad], ``dq`` [rad/s], ``ddq`` [rad/s^2],
    the mass matrix ``M`` = M(q) [kg m^2], optionally ``Mdot`` [kg m^2/s] (torque-rate
    rows) and ``n`` = C dq + g [Nm] (shifts the torque bounds). ``robot.state(q, dq, ddq)``
    fills M, Mdot and n from the model.

    A controller that measures the joint torque at the trigger can give ``tau`` [Nm]
    instead of ``n``: the state then holds ``n = tau - M ddq`` (eq. 2 solved for n)."""

    q: ArrayLike
    dq: ArrayLike
    ddq: ArrayLike
    M: ArrayLike
    Mdot: Optional[ArrayLike] = None
    n: Optional[ArrayLike] = None
    tau: Optional[ArrayLike] = None

    def __post_init__(self) -> None:
        if self.tau is None:
            return
        from .validation import finite_vector as _vector  # the size and finiteness checks of every state vector
        if self.n is not None:
            raise InvalidInputError("give n (= C dq + g) or tau (the joint torque), not both", code=-101, field="tau")
        ddq = _float_vector(self.ddq)
        M = _matrix(self.M, "M")
        if M.shape != (ddq.size, ddq.size):
            raise InvalidInputError(f"M has shape {M.shape}, expected ({ddq.size}, {ddq.size}) like ddq", code=-101,
                                    field="M")
        object.__setattr__(self, "n", _vector(self.tau, "tau", ddq.size) - M @ ddq)


class Sample(NamedTuple):
    """Joint-space samples of a plan; arrays of shape (dofs,) or (len(ts), dofs)."""

    q: np.ndarray     # [rad]
    dq: np.ndarray    # [rad/s]
    ddq: np.ndarray   # [rad/s^2]
    dddq: np.ndarray  # [rad/s^3]
    tau: np.ndarray   # compensated torque M(q0) ddq [Nm]


#: The C++ plan of each kind of planner.
CorePlan = Union[_core.CoreBrakePlan, _core.CoreDirectPlan, _core.CoreKnotPlan]


class BrakePlan:
    """A planned stop: every joint at rest after ``duration``, predicted before braking."""

    def __init__(self, core: CorePlan, start_flags: FrozenSet[str] = frozenset()):
        self._core = core
        self._start_flags = frozenset(start_flags)

    @property
    def duration(self) -> float:
        """Trigger to rest [s]."""
        return float(self._core.duration)

    @property
    def method(self) -> str:
        """The method used ("orthant" falls back to "optimized" where infeasible)."""
        return self._core.method

    @property
    def flags(self) -> FrozenSet[str]:
        """What the plan predicts beyond the limits, by name (see :data:`FLAGS`): the core's
        flags and the limits the start breaks (modalbrake/start_state.py)."""
        return frozenset(name for name, bit in FLAGS.items() if self._core.flags & bit) | self._start_flags

    @property
    def q0(self) -> np.ndarray:
        return self._core.q0

    @property
    def stop_positions(self) -> np.ndarray:
        """Predicted rest position of every joint [rad]."""
        return self._core.q_stop

    @property
    def stopping_angles(self) -> np.ndarray:
        """Joint angle travelled from trigger to rest, signed [rad]."""
        return self._core.q_stop - self._core.q0

    @property
    def core(self) -> CorePlan:
        """The C++ plan: a CoreBrakePlan (modal data: Q, m, dq_Q0, ddq_Q0, braking_slopes);
        for "direct", a CoreDirectPlan (r1, h, r2, ddq_p); for "critical", a CoreKnotPlan
        (critical, critical_joint, knot_times, knot_accelerations)."""
        return self._core

    def sample(self, t: float) -> Sample:
        """The planned state t [s] after the trigger (exact at 0; rest after duration)."""
        return Sample(*self._core.sample(float(t)))

    def sample_many(self, ts: ArrayLike) -> Sample:
        """:meth:`sample` at every time of ``ts``: arrays of shape (len(ts), dofs)."""
        return Sample(*self._core.sample_many(np.asarray(ts, dtype=float).reshape(-1)))

    def __repr__(self) -> str:
        flags = ", ".join(sorted(self.flags)) or "none"
        return f"BrakePlan(method={self.method!r}, duration={self.duration:.4f} s, flags: {flags})"


#: A state as the core's planners take it: (q, dq, ddq, M, Mdot, n).
CoreState = Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


class BrakePlanner:
    """Plans synchronised modal stops for fixed joint limits.

    ``method``: the modal stops of the paper, ``"conservative"`` (paper Alg. 1),
    ``"optimized"`` (volume-maximal modal boxes) or ``"orthant"`` (volume-maximal box
    of the braking orthant); ``"direct"``, one joint-space acceleration trapezoid
    against the motion, within 1-3 % of the time-optimal stop (include/modalbrake/direct_stop.hpp);
    or ``"critical"``, the critical joint held at its acceleration limit while the others
    shorten its ramps, closer still, with the direct stop as its fallback
    (include/modalbrake/critical_stop.hpp). ``work_budget`` (critical only): (LP solves,
    simplex pivots) each plan may spend, default the core's (include/modalbrake/critical_budget.hpp);
    a plan that spends it is the best found by then and carries ``work_budget_exhausted``.
    """

    def __init__(self, limits: Limits, method: str = "conservative",
                 work_budget: Optional[Tuple[int, int]] = None) -> None:
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, not {method!r}")
        if work_budget is not None and method != "critical":
            raise ValueError(f"work_budget is the critical stop's (its LP search), not {method!r}'s")
        self.limits = limits
        self.method = method
        self._core: Union[_core.CoreModalPlanner, _core.CoreDirectPlanner, _core.CoreCriticalPlanner]
        if method == "direct":
            self._core = _core.CoreDirectPlanner(limits.core)
        elif method == "critical":
            self._core = (_core.CoreCriticalPlanner(limits.core) if work_budget is None
                          else _core.CoreCriticalPlanner(limits.core, *_budget(work_budget)))
        else:
            self._core = _core.CoreModalPlanner(limits.core, method)

    def core_state(self, state: BrakeState) -> CoreState:
        """``state`` as the core's planners take it: (q, dq, ddq, M, Mdot, n), Mdot and n
        zero where not given; a state that is not one is refused here (start_state.admit),
        and an n beyond the torque bounds is taken inside them (start_state.torque_inside)."""
        return self.admitted(state)[0]

    def start_flags(self, state: BrakeState) -> FrozenSet[str]:
        """The limits the start of ``state`` breaks, as plan flags (modalbrake/start_state.py)."""
        return self.admitted(state)[1]

    def admitted(self, state: BrakeState) -> Tuple[CoreState, FrozenSet[str]]:
        """(:meth:`core_state`, :meth:`start_flags`) of ``state``, checked once."""
        dofs = self.limits.dofs
        q, dq, ddq = admit(state.q, state.dq, state.ddq, dofs)
        n = None if state.n is None else admit_torque(state.n, dofs)
        Mdot = np.zeros((dofs, dofs)) if state.Mdot is None else _matrix(state.Mdot, "Mdot")
        held = np.zeros(dofs) if n is None else torque_inside(self.limits, n)
        M = _matrix(state.M, "M")
        return (q, dq, ddq, M, Mdot, held), flags(excesses(self.limits, q, dq, ddq, n, M=M))

    @property
    def core(self):
        """The core planner (_core.CoreModalPlanner, CoreDirectPlanner or CoreCriticalPlanner)."""
        return self._core

    def plan(self, state: BrakeState, model: Optional[StopModel] = None) -> BrakePlan:
        """The stop from ``state``. Raises a :class:`modalbrake.ModalbrakeError` naming the
        refused field; a state above a limit still gets a plan, flagged.

        ``model`` (methods ``"direct"`` and ``"critical"`` only): what a robot model adds
        to M frozen at the trigger, a :class:`modalbrake.StopModel` of instants under which
        the torque and torque-rate limits are held too (modalbrake/stop_model.py).
        ``robot.plan(planner, state)`` computes it from the model and plans until it settles."""
        if model is not None and self.method not in JOINT_SPACE_METHODS:
            raise ValueError(f"a StopModel is used by methods {JOINT_SPACE_METHODS} only, not {self.method!r}")
        args, start = self.admitted(state)
        if isinstance(self._core, _core.CoreModalPlanner):  # the modal methods
            return BrakePlan(self._core.plan(*args), start)
        _, _, _, _, Mdot, held = args  # the core's n: taken inside the torque bounds
        core_model = None if model is None else model.core(self.limits.dofs, Mdot, held)
        return BrakePlan(self._core.plan(*args, core_model), start)
