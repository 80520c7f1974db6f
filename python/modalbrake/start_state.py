"""The one policy for the state at the trigger, in every command and the Python API.

* **Refused** (:class:`~modalbrake.errors.InvalidInputError`, the CLI's exit code 2) is a
  state that is not a state: a wrong size, NaN or infinity, or a magnitude beyond the
  core's ranges (include/modalbrake/input_check.hpp: |q| <= 1e3 rad, |dq| <= 1e3 rad/s,
  |ddq| <= 1e5 rad/s^2), which no arm reaches.
* **Planned and flagged** is a state beyond a limit of the robot: |dq| > dq_max,
  |ddq| > ddq_max, q outside [q_min, q_max], a nonlinear torque n = C dq + g at the
  trigger outside [tau_min, tau_max], or, with n inside, the trigger's own torque
  (M ddq + n, or M ddq where the limits bound the compensated torque) outside them: the
  brake starts from a torque the limits do not allow. A robot in such a state must still
  stop: it gets the safest stop the planner has, and the plan's flags (:data:`START_FLAGS`)
  say which limit the start breaks, so the stop is not taken for one that holds the limits. An n
  beyond the torque bounds is planned under n taken inside them (:func:`torque_inside`),
  with the frozen model: no plan holds torques the actuators cannot give.

:func:`admit` refuses, :func:`excesses` finds what is flagged; both name the joint as
users number them (from 1), the value and the bound.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from ._core import Result
from .errors import InvalidInputError
from .validation import finite_vector

#: The core's range of each state quantity (include/modalbrake/input_check.hpp), and its unit.
CORE_RANGES = {"q": (1e3, "rad"), "dq": (1e3, "rad/s"), "ddq": (1e5, "rad/s^2"), "n": (1e6, "Nm")}

#: The flags of a start beyond a limit, by the quantity that breaks it, and how a warning names it.
START_FLAGS = {
    "q": ("start_outside_position_limits", "start outside the position limits"),
    "dq": ("start_above_velocity_limit", "start above the velocity limit"),
    "ddq": ("start_above_acceleration_limit", "start above the acceleration limit"),
    "n": ("start_above_torque_limit", "torque at the start beyond the torque limit"),
    "tau": ("start_above_torque_limit", "torque at the start beyond the torque limit"),
}

#: How far inside its torque bounds an n beyond them is taken, as a share of tau_max - tau_min.
TORQUE_INSIDE_SHARE = 0.1

#: What a warning adds: the plan is still a stop, not a refusal.
CONSEQUENCE = "the stop is the safest the planner has"


@dataclass(frozen=True)
class Excess:
    """One joint's start beyond one limit: ``quantity`` (q, dq, ddq, n, or tau: the torque the
    limits bound at the trigger), ``joint`` (as users number it),
    its ``value`` and the ``bound`` it passes, in ``unit``."""

    quantity: str
    joint: int
    value: float
    bound: float
    unit: str

    @property
    def flag(self) -> str:
        return START_FLAGS[self.quantity][0]

    def __str__(self) -> str:
        relation = "<" if self.value < self.bound else ">"
        return f"joint {self.joint}: {self.quantity} = {self.value:.4g} {relation} {self.bound:.4g} {self.unit}"


def admit(q, dq, ddq, dofs: int, joints: Optional[Sequence[int]] = None) -> tuple:
    """(q, dq, ddq) as float vectors of ``dofs`` entries, or the InvalidInputError of the
    first that is refused: a wrong size, a non-finite entry, a magnitude beyond :data:`CORE_RANGES`.
    ``joints``: the number users give each entry (a robot's moving joints; default 1 to dofs)."""
    joints = range(1, dofs + 1) if joints is None else list(joints)
    return tuple(_within_range(value, name, dofs, joints) for name, value in (("q", q), ("dq", dq), ("ddq", ddq)))


def admit_torque(n, dofs: int, joints: Optional[Sequence[int]] = None) -> np.ndarray:
    """n = C dq + g [Nm] as :func:`admit` takes q, dq and ddq: refused if it is not a torque
    (wrong size, not finite, beyond 1e6 Nm); beyond the torque bounds it is flagged, not refused."""
    return _within_range(n, "n", dofs, range(1, dofs + 1) if joints is None else list(joints))


def _within_range(value, name: str, dofs: int, joints) -> np.ndarray:
    x = finite_vector(value, name, dofs)
    bound, unit = CORE_RANGES[name]
    if np.abs(x).max() > bound:
        j = int(np.flatnonzero(np.abs(x) > bound)[0])
        raise InvalidInputError(f"{name} of joint {joints[j]} = {x[j]:g} {unit} is out of range: the planners "
                                f"take |{name}| <= {bound:g} {unit}, beyond any robot arm's state",
                                code=Result.ErrorOutOfRange.value, field=name, index=j, value=float(x[j]),
                                bound=bound)
    return x


def excesses(limits, q, dq, ddq, n: Optional[np.ndarray] = None, joints: Optional[Sequence[int]] = None,
             M: Optional[np.ndarray] = None) -> list:
    """Every :class:`Excess` of the start (q, dq, ddq) and, if given, of n = C dq + g, against
    ``limits``; with the mass matrix ``M`` also of the trigger's torque (quantity "tau", with
    n or, without it, n = 0 as the planners take it; where n is beyond, n already says so).
    ``joints`` numbers the entries as :func:`admit`'s does."""
    L = limits
    q, dq, ddq = (np.asarray(x, dtype=float).reshape(-1) for x in (q, dq, ddq))
    joints = range(1, L.dofs + 1) if joints is None else list(joints)
    # (quantity, value, beyond, bound, unit), one vector operation each, the bound only where
    # a joint is beyond: the check runs on every plan, and nearly every start is inside.
    checks = [("q", q, (q < L.q_min) | (q > L.q_max), lambda: np.where(q < L.q_min, L.q_min, L.q_max), "rad"),
              ("dq", np.abs(dq), np.abs(dq) > L.dq_max, lambda: L.dq_max, "rad/s"),
              ("ddq", np.abs(ddq), np.abs(ddq) > L.ddq_max, lambda: L.ddq_max, "rad/s^2")]
    n_beyond = np.zeros(L.dofs, dtype=bool)
    if n is not None:
        n = np.asarray(n, dtype=float).reshape(-1)
        n_beyond = ~_inside_torque_bounds(L, n)
        checks.append(("n", n, n_beyond, lambda: _torque_bound(L, n), "Nm"))
    if M is not None and np.shape(M) == (L.dofs, L.dofs):  # another size: the core refuses it
        # without n, the planners take n = 0: the torque they bound is M ddq
        n_or_zero = np.zeros(L.dofs) if n is None else n
        tau = L.bounded_torque(np.asarray(M, dtype=float) @ ddq + n_or_zero, n_or_zero)
        checks.append(("tau", tau, ~n_beyond & ~_inside_torque_bounds(L, tau), lambda: _torque_bound(L, tau), "Nm"))
    found = []
    for quantity, value, beyond, bound_of, unit in checks:
        if beyond.any():
            bound = bound_of()
            found += [Excess(quantity, joints[j], float(value[j]), float(bound[j]), unit)
                      for j in np.flatnonzero(beyond)]
    return found


def n_beyond_torque_bounds(limits, n) -> bool:
    """Whether n = C dq + g leaves [tau_min, tau_max] at a joint: the actuators cannot hold
    the start's torque, and the stop is planned under :func:`torque_inside` with the frozen model."""
    return n is not None and not bool(np.all(_inside_torque_bounds(limits, np.asarray(n, dtype=float))))


def _inside_torque_bounds(limits, tau: np.ndarray) -> np.ndarray:
    return (limits.tau_min < tau) & (tau < limits.tau_max)


def _torque_bound(limits, tau: np.ndarray) -> np.ndarray:
    return np.where(tau <= limits.tau_min, limits.tau_min, limits.tau_max)


def torque_inside(limits, n: np.ndarray) -> np.ndarray:
    """``n`` with every entry beyond [tau_min, tau_max] taken :data:`TORQUE_INSIDE_SHARE` of
    the span inside the bound it passes. The planners bound M ddq by [tau_min - n, tau_max - n],
    empty for such an n: the actuators cannot hold the start's torque, and the stop planned
    under the n taken inside keeps braking torque of both signs."""
    inside = _inside_torque_bounds(limits, n)
    if inside.all():
        return n
    margin = TORQUE_INSIDE_SHARE * (limits.tau_max - limits.tau_min)
    return np.where(inside, n, np.clip(n, limits.tau_min + margin, limits.tau_max - margin))


def flags(found: list) -> frozenset:
    """The start flags of :func:`excesses`' list."""
    return frozenset(e.flag for e in found)


def warnings(found: list) -> list:
    """One line per limit the start breaks, each joint with its value and bound, e.g.
    'start above the acceleration limit (joint 1: ddq = 100 > 15 rad/s^2): the stop is the
    safest the planner has'."""
    lines = []
    for quantity, (flag, _) in START_FLAGS.items():
        joints = [str(e) for e in found if e.quantity == quantity]
        if joints:
            lines.append(warning(flag, "; ".join(joints)))
    return lines


def warning(flag: str, detail: str) -> str:
    """The warning line of one start flag, ``detail`` saying where and by how much."""
    text = next(text for name, text in START_FLAGS.values() if name == flag)
    return f"{text} ({detail}): {CONSEQUENCE}"
