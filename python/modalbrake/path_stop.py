"""The stop that stays on the robot's path (include/modalbrake/path/path_stop.hpp).

``plan_on_path(state, path)`` gives a :class:`~modalbrake.BrakePlan` like every other
method (``method == "path"``): sampled in joint space, predicted by ``robot.predict``,
with q(t) = q(s(t)) on the path. Where the path ends before the robot can stop on it
within its limits, the plan ends at the path's end (flag ``path_ends_before_rest``) and
``direct_fallback`` gives the direct stop the caller may take instead.
"""

from __future__ import annotations

from typing import Optional

from . import _core
from .limits import Limits
from .path import Path
from .planner import BrakePlan, BrakePlanner, BrakeState

class PathStopPlanner:
    """Plans stops on a path for fixed limits, in their torque interface
    (``limits.torque_interface``, docs/limits.md#torque-interface), or in
    ``torque_interface`` where given: ``"actuator"``, ``"without_gravity"`` (the Panda's)
    or ``"compensated"``."""

    method = "path"

    def __init__(self, limits: Limits, torque_interface: Optional[str] = None) -> None:
        if torque_interface is not None:
            limits = limits.with_torque_interface(torque_interface)
        self.limits = limits
        self.torque_interface = limits.torque_interface
        self._core = _core.CorePathStopPlanner(limits.core, limits.core.torque_interface)

    def plan_from(self, path: Path, s: float, ds: float, dds: float = 0.0) -> BrakePlan:
        """The stop from path parameter s moving at ds/dt = ds, d2s/dt2 = dds."""
        if path.robot.dofs != self.limits.dofs:
            raise ValueError(f"the path has {path.robot.dofs} joints, the limits {self.limits.dofs}")
        return BrakePlan(self._core.plan(path.core, float(s), float(ds), float(dds)))

    def plan(self, state: BrakeState, path: Path) -> BrakePlan:
        """The stop from ``state`` (its q, dq, ddq located on the path, :meth:`Path.locate`)."""
        return self.plan_from(path, *path.locate(state.q, state.dq, state.ddq))


def plan_on_path(state: BrakeState, path: Path, limits: Optional[Limits] = None,
                 torque_interface: Optional[str] = None) -> BrakePlan:
    """The stop on ``path`` from ``state`` within ``limits`` (default the path's robot's)."""
    return PathStopPlanner(limits or path.robot.limits, torque_interface).plan(state, path)


def direct_fallback(robot, state: BrakeState) -> BrakePlan:
    """The direct stop from ``state`` with the robot model: what a caller may take where
    the path ends before the robot can stop on it."""
    return robot.plan(BrakePlanner(robot.limits, method="direct"), state)

