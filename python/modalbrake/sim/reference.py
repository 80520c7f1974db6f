"""Trapezoidal joint-velocity reference motions (paper Sec. 4, Fig. 5).

A :class:`TrapezoidalMotion` moves every joint from ``q_start`` with a trapezoidal
velocity profile: an acceleration phase up to the cruise velocity ``dq_cruise``, a
cruise phase at it, and a deceleration phase back to rest, all joints on the same time
grid. The corners of the trapezoid are rounded by constant-jerk ramps of length
``t_ramp`` (the acceleration is itself a trapezoid): with ``t_ramp = 0`` the acceleration
jumps at every corner, so a computed-torque controller would command torque steps far
beyond the 1000 Nm/s torque-rate limit of the Panda, and the torque at a trigger would
not be one a real robot could have produced.

:func:`paper_motions` gives the study's two motions of joints 1, 2 and 4.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Tuple

import numpy as np

from .._core import Result
from ..errors import InvalidInputError
from ..validation import check_finite

#: The three phases of a trapezoidal motion, in order.
PHASES = ("acc", "cruise", "dec")


@dataclass(frozen=True)
class TrapezoidalMotion:
    """Trapezoidal joint-velocity motion, all joints synchronised.

    Attributes:
        q_start: joint positions at t = 0 [rad] (size dofs).
        dq_cruise: signed cruise velocity per joint [rad/s] (size dofs).
        t_acc: duration of the acceleration phase [s], > 0.
        t_cruise: duration of the cruise phase [s], >= 0.
        t_dec: duration of the deceleration phase [s], > 0.
        t_ramp: duration of each constant-jerk ramp at a corner [s], 0 <= t_ramp <= half of
            t_acc and of t_dec. The acceleration ramps from 0 to its plateau and back
            within each of the two phases, so the phases keep their durations.
        t_start: time at which the motion starts [s]; the joints rest at q_start before.
        name: label for reports and figures.
    """

    q_start: np.ndarray
    dq_cruise: np.ndarray
    t_acc: float
    t_cruise: float
    t_dec: float
    t_ramp: float = 0.0
    t_start: float = 0.0
    name: str = "motion"
    _a: np.ndarray = field(init=False, repr=False, compare=False)
    _d: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        q_start = _vector(self.q_start, "q_start")
        dq_cruise = _vector(self.dq_cruise, "dq_cruise", size=q_start.size)
        for name, lower, strict in (("t_acc", 0.0, True), ("t_dec", 0.0, True), ("t_cruise", 0.0, False),
                                    ("t_ramp", 0.0, False)):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value < lower or (strict and value == lower):
                relation = ">" if strict else ">="
                raise InvalidInputError(f"{name} = {value:g} must be finite and {relation} {lower:g} [s]",
                                        field=name, value=value, bound=lower)
            object.__setattr__(self, name, value)
        bound = 0.5 * min(self.t_acc, self.t_dec)
        if self.t_ramp > bound:
            raise InvalidInputError(f"t_ramp = {self.t_ramp:g} must be <= {bound:g} [s] (half the shorter of "
                                    "t_acc and t_dec)", field="t_ramp", value=self.t_ramp, bound=bound)
        if not np.isfinite(self.t_start):
            raise InvalidInputError(f"t_start = {self.t_start:g} must be finite [s]", field="t_start",
                                    value=float(self.t_start))
        object.__setattr__(self, "t_start", float(self.t_start))
        object.__setattr__(self, "q_start", q_start)
        object.__setattr__(self, "dq_cruise", dq_cruise)
        # Plateau accelerations of the two phases: a trapezoidal acceleration of duration
        # T and ramp r changes the velocity by a (T - r).
        object.__setattr__(self, "_a", dq_cruise / (self.t_acc - self.t_ramp))
        object.__setattr__(self, "_d", -dq_cruise / (self.t_dec - self.t_ramp))

    @property
    def dofs(self) -> int:
        return int(self.q_start.size)

    @property
    def duration(self) -> float:
        """Start to rest [s]."""
        return self.t_acc + self.t_cruise + self.t_dec

    @property
    def t_end(self) -> float:
        """Time at which the motion is at rest again [s]."""
        return self.t_start + self.duration

    @property
    def ddq_plateau(self) -> Tuple[np.ndarray, np.ndarray]:
        """Plateau accelerations of the acceleration and deceleration phases [rad/s^2]."""
        return self._a.copy(), self._d.copy()

    @property
    def jerk_peak(self) -> np.ndarray:
        """Largest |jerk| per joint [rad/s^3] (inf without ramps)."""
        if self.t_ramp == 0.0:
            return np.full(self.dofs, np.inf)
        return np.maximum(np.abs(self._a), np.abs(self._d)) / self.t_ramp

    @property
    def q_end(self) -> np.ndarray:
        """Joint positions at rest after the motion [rad]."""
        # Each acceleration trapezoid is symmetric in time, so the mean velocity of the
        # acceleration and deceleration phases is dq_cruise / 2.
        return self.q_start + self.dq_cruise * (0.5 * self.t_acc + self.t_cruise + 0.5 * self.t_dec)

    def phase_interval(self, phase: str) -> Tuple[float, float]:
        """Start and end time [s] of ``phase`` ("acc", "cruise" or "dec")."""
        edges = self.t_start + np.cumsum([0.0, self.t_acc, self.t_cruise, self.t_dec])
        if phase not in PHASES:
            raise ValueError(f"phase must be one of {PHASES}, not {phase!r}")
        i = PHASES.index(phase)
        return float(edges[i]), float(edges[i + 1])

    def phase_at(self, t: float) -> str:
        """The phase at time ``t`` [s]: one of :data:`PHASES`, or "rest" before and after."""
        for phase in PHASES:
            t0, t1 = self.phase_interval(phase)
            if t0 <= t < t1:
                return phase
        return "rest"

    def sample(self, t: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference (q [rad], dq [rad/s], ddq [rad/s^2]) at time ``t`` [s], each size dofs."""
        tau = float(t) - self.t_start
        T1 = self.t_acc
        T2 = T1 + self.t_cruise
        T3 = T2 + self.t_dec
        q, v = self.q_start.copy(), np.zeros(self.dofs)
        if tau <= 0.0:
            return q, v, np.zeros(self.dofs)
        # Integrate phase by phase: position and velocity at the end of each completed phase.
        s, ds, dds = _trapezoid(min(tau, T1), T1, self.t_ramp)
        q = q + self._a * s
        v = self._a * ds
        a = self._a * dds
        if tau <= T1:
            return q, v, a
        dt = min(tau, T2) - T1
        q = q + self.dq_cruise * dt
        v, a = self.dq_cruise.copy(), np.zeros(self.dofs)
        if tau <= T2:
            return q, v, a
        s, ds, dds = _trapezoid(min(tau, T3) - T2, self.t_dec, self.t_ramp)
        q = q + self.dq_cruise * (min(tau, T3) - T2) + self._d * s
        v = self.dq_cruise + self._d * ds
        a = self._d * dds
        if tau < T3:
            return q, v, a
        return self.q_end.copy(), np.zeros(self.dofs), np.zeros(self.dofs)

    def sample_many(self, ts) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`sample` at every time of ``ts``: arrays of shape (len(ts), dofs)."""
        rows = [self.sample(t) for t in np.asarray(ts, dtype=float).reshape(-1)]
        return tuple(np.array([r[i] for r in rows]).reshape(-1, self.dofs) for i in range(3))

    def as_dict(self) -> dict:
        """The parameters, JSON-ready."""
        return dict(name=self.name, q_start=self.q_start.tolist(), dq_cruise=self.dq_cruise.tolist(),
                    t_acc=self.t_acc, t_cruise=self.t_cruise, t_dec=self.t_dec, t_ramp=self.t_ramp,
                    t_start=self.t_start, q_end=self.q_end.tolist(),
                    ddq_acc=self._a.tolist(), ddq_dec=self._d.tolist())


def _trapezoid(t: float, T: float, r: float) -> Tuple[float, float, float]:
    """Integrals of the unit trapezoidal acceleration u(t) = min(t/r, 1, (T-t)/r) on [0, T].

    Returns (s, ds, dds) at t: the double integral, the integral and u itself.
    With r = 0 the acceleration is the unit step on [0, T].
    """
    if r == 0.0:
        return 0.5 * t * t, t, 1.0

    def rising(x):  # integrals of u on [0, x] for x <= r
        return x ** 3 / (6 * r), x * x / (2 * r), x / r

    if t <= r:
        return rising(t)
    s_r, v_r, _ = rising(r)
    if t <= T - r:
        x = t - r
        return s_r + v_r * x + 0.5 * x * x, v_r + x, 1.0
    x_c = T - 2 * r  # plateau length
    s_c = s_r + v_r * x_c + 0.5 * x_c * x_c
    v_c = v_r + x_c
    x = t - (T - r)  # into the falling ramp: u = 1 - x / r
    return s_c + v_c * x + 0.5 * x * x - x ** 3 / (6 * r), v_c + x - x * x / (2 * r), 1.0 - x / r


def _vector(value, name: str, size: int = 0) -> np.ndarray:
    """``value`` flattened to a read-only float vector of finite entries (of ``size`` unless 0)."""
    x = np.array(value, dtype=float).reshape(-1)
    if size and x.size != size:
        raise InvalidInputError(f"{name} has size {x.size}, expected {size}", code=Result.ErrorWrongSize.value,
                                field=name, value=float(x.size), bound=float(size))
    check_finite(x, name)
    x.setflags(write=False)
    return x


#: Parameters of the study's two motions (see :func:`paper_motions`): cruise velocity as a
#: fraction of dq_max, durations of the acceleration, cruise and deceleration phases [s].
PAPER_MOTIONS = (
    dict(name="motion 1 (intermediate)", speed=0.5, t_acc=0.4, t_cruise=0.4, t_dec=0.4),
    dict(name="motion 2 (velocity limit)", speed=0.99, t_acc=0.5, t_cruise=0.3, t_dec=0.5),
)

#: Constant-jerk ramp at every corner of the study's motions [s].
PAPER_RAMP = 0.05


def paper_motions(robot, t_start: float = 0.1, ramp: float = PAPER_RAMP) -> Tuple[TrapezoidalMotion, ...]:
    """The study's two reference motions of the moving joints (paper Fig. 5).

    The paper gives only their character: one at an intermediate velocity, one reaching
    the joint velocity limits ("~2 m/s": the Panda's 2.175 rad/s). The choices here:

    - every moving joint moves in the positive direction (the (+,+,+) reference states,
      docs/reference_states.md) at the same fraction of its dq_max: 50 % (motion 1) and 99 %
      (motion 2): at 100 % the 1 kHz computed-torque controller overshoots the limit
      by up to 2e-4 rad/s while tracking, and every stop from the cruise would start
      above the limit (flagged ``start_above_velocity_limit``) through no fault of the brake;
    - phases of 0.4 / 0.4 / 0.4 s (motion 1) and 0.5 / 0.3 / 0.5 s (motion 2): the plateau
      accelerations are 3.1 and 4.8 rad/s^2 for a 2.175 rad/s limit, 41 % and 64 % of
      joint 2's ddq_max of 7.5 rad/s^2 (the smallest of joints 1, 2, 4), so the task itself
      is feasible with margin and braking during acceleration starts from a sizeable
      acceleration along the motion;
    - 50 ms constant-jerk ramps at the corners (peak jerk 62 and 96 rad/s^3, far below
      dddq_max), so the task's torques are continuous;
    - the motion is centred on the middle of each joint's position range where the
      joint has room (joints 2 and 4 of the Panda: [-1.76, 1.76] and [-3.07, -0.07] rad),
      so that even the slowest stop from the cruise of motion 2 stays inside the limits;
      the motions start at ``t_start`` after a short rest.
    """
    limits = robot.limits
    centre = 0.5 * (limits.q_min + limits.q_max)
    motions = []
    for p in PAPER_MOTIONS:
        dq_cruise = p["speed"] * limits.dq_max
        travel = dq_cruise * (0.5 * p["t_acc"] + p["t_cruise"] + 0.5 * p["t_dec"])
        motions.append(TrapezoidalMotion(q_start=centre - 0.5 * travel, dq_cruise=dq_cruise, t_acc=p["t_acc"],
                                         t_cruise=p["t_cruise"], t_dec=p["t_dec"], t_ramp=ramp,
                                         t_start=t_start, name=p["name"]))
    return tuple(motions)
