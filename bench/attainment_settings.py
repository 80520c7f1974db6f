"""Which robots, payloads and states bench/attainment.py measures.

A :class:`Setting` is one catalogue robot (modalbrake.catalogue) with its moving joints
and a payload; :func:`sweep` is the set of every catalogue arm at no payload and at 3 kg
(a robot rated below 3 kg carries its rated payload instead, and the setting says so).
:func:`admitted_states` draws the seeded attainment states of a setting and keeps those
whose Coriolis and gravity torque n at the trigger, and the trigger's own torque M ddq + n
(in the robot's torque interface), lie inside the torque bounds: a start beyond them is
flagged (modalbrake/start_state.py), and no stop from it holds its torque limits at t = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

from .common import attainment_states

#: The payload [kg] of the sweep's loaded settings.
SWEEP_PAYLOAD = 3.0

#: The sweep's robots: catalogue name and moving joints (None: every arm joint).
SWEEP_ROBOTS = (("panda", (1, 2, 4)), ("panda", None), ("ur5", None), ("ur10", None), ("xarm7", None))

#: How many seeded states are drawn at most per state wanted (the others are redrawn).
DRAWS_PER_STATE = 4


@dataclass(frozen=True)
class Setting:
    """One robot and payload of the benchmark.

    Attributes:
        robot: catalogue name.
        moving_joints: 1-based moving joints, None for every arm joint.
        payload: payload mass carried [kg] (a 10 cm cube 5 cm beyond the TCP, as the
            catalogue rates it; 0: none).
        requested: the payload mass asked for [kg]; above ``payload`` where the robot's
            rated payload is smaller.
        states: number of states.
    """

    robot: str
    moving_joints: Optional[Tuple[int, ...]]
    payload: float
    requested: float
    states: int

    @property
    def label(self) -> str:
        """E.g. "panda (1, 2, 4)", "ur5"."""
        return self.robot if self.moving_joints is None else f"{self.robot} {tuple(self.moving_joints)}"

    @property
    def payload_label(self) -> str:
        """E.g. "3 kg", "3.5 kg (rated; 5 kg asked)"."""
        text = f"{self.payload:g} kg"
        return text if self.payload == self.requested else f"{text} (rated; {self.requested:g} kg asked)"

    def build(self):
        """The :class:`modalbrake.Robot` of this setting (catalogue limits and torque interface)."""
        from modalbrake import catalogue

        spec = catalogue.spec(self.robot)
        payload = spec.rated().scaled(self.payload / spec.rated_payload) if self.payload > 0 else None
        return spec.robot(self.moving_joints, payload=payload)


def setting(robot: str, moving_joints, payload: float, states: int) -> Setting:
    """The :class:`Setting` of ``robot`` (catalogue name) carrying ``payload`` [kg], capped at its rated payload."""
    from modalbrake import catalogue

    if payload < 0:
        raise ValueError(f"payload = {payload:g} kg must be >= 0")
    rated = catalogue.spec(robot).rated_payload
    joints = None if moving_joints is None else tuple(int(j) for j in moving_joints)
    return Setting(robot, joints, min(float(payload), rated), float(payload), int(states))


def sweep(states: int, panda_3dof_states: int) -> list:
    """Every robot of :data:`SWEEP_ROBOTS` at 0 kg and at :data:`SWEEP_PAYLOAD`, ``states``
    states each, ``panda_3dof_states`` for the 3-DoF Panda (the paper's robot)."""
    return [setting(robot, joints, payload, panda_3dof_states if joints == (1, 2, 4) else states)
            for robot, joints in SWEEP_ROBOTS for payload in (0.0, SWEEP_PAYLOAD)]


def admitted_states(robot, count: int, seed: int, ddq_mode: str) -> Tuple[list, list]:
    """(states, indices): the first ``count`` of the seeded attainment states
    (bench.common.attainment_states) whose n and trigger torque lie inside the torque
    bounds (no start_above_torque_limit), and their
    indices in that seeded sequence (``attainment_states(robot, k, seed, ddq_mode)[index]``
    for any k > index reproduces one). Raises RuntimeError if fewer than ``count`` of
    :data:`DRAWS_PER_STATE` x ``count`` draws are admitted."""
    from modalbrake.start_state import excesses

    drawn = attainment_states(robot, DRAWS_PER_STATE * count, seed, ddq_mode)
    L = robot.limits
    indices = [i for i, s in enumerate(drawn)
               if not any(e.quantity in ("n", "tau") for e in excesses(L, s.q, s.dq, s.ddq, s.n, M=s.M))][:count]
    if len(indices) < count:
        raise RuntimeError(f"only {len(indices)} of {len(drawn)} seeded states of {robot!r} have n and the "
                           f"trigger torque inside the torque bounds; {count} asked")
    return [drawn[i] for i in indices], indices
