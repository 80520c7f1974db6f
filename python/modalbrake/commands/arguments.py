"""Argument types and the state options that several subcommands share."""

from __future__ import annotations

import numpy as np


def floats(text: str) -> list[float]:
    """'0.1, 0.2 0.3' -> [0.1, 0.2, 0.3]"""
    return [float(x) for x in text.replace(",", " ").split()]


def ints(text: str) -> list[int]:
    """'1,2,4' -> [1, 2, 4]"""
    return [int(x) for x in text.replace(",", " ").split()]


def add_state_arguments(p) -> None:
    """The robot-state options: which joints move and the state at the trigger."""
    p.add_argument("--moving-joints", type=ints, default=[1, 2, 4],
                   help="1-based joints that move, e.g. '1,2,4' (default) or '1,2,3,4,5,6,7'")
    p.add_argument("--q", type=floats, help="joint positions of the moving joints [rad] (default: ready pose)")
    p.add_argument("--dq", type=floats, help="joint velocities [rad/s] (default: --speed x dq_max)")
    p.add_argument("--ddq", type=floats, help="joint accelerations [rad/s^2] (default: 0)")
    p.add_argument("--speed", type=float, default=0.5, help="fraction of dq_max for the default dq (0.5)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")


def robot_and_state(args):
    """The embedded Panda and (q, dq, ddq) from the state options."""
    from ..robot import Robot

    robot = Robot.panda(moving_joints=args.moving_joints)
    q = np.array(args.q) if args.q is not None else robot.neutral()
    dq = np.array(args.dq) if args.dq is not None else args.speed * robot.limits.dq_max
    ddq = np.array(args.ddq) if args.ddq is not None else np.zeros(robot.dofs)
    return robot, q, dq, ddq
