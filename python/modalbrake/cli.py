"""The ``modalbrake`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Optional, Sequence

import numpy as np

from .errors import ModalbrakeError


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.replace(",", " ").split()]


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.replace(",", " ").split()]


def _state_arguments(p) -> None:
    """The state options shared by the subcommands."""
    p.add_argument("--moving-joints", type=_ints, default=[1, 2, 4],
                   help="1-based joints that move, e.g. '1,2,4' (default) or '1,2,3,4,5,6,7'")
    p.add_argument("--q", type=_floats, help="joint positions of the moving joints [rad] (default: ready pose)")
    p.add_argument("--dq", type=_floats, help="joint velocities [rad/s] (default: --speed x dq_max)")
    p.add_argument("--ddq", type=_floats, help="joint accelerations [rad/s^2] (default: 0)")
    p.add_argument("--speed", type=float, default=0.5, help="fraction of dq_max for the default dq (0.5)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")


def _robot_and_state(args):
    from .robot import Robot

    robot = Robot.panda(moving_joints=args.moving_joints)
    q = np.array(args.q) if args.q is not None else robot.neutral()
    dq = np.array(args.dq) if args.dq is not None else args.speed * robot.limits.dq_max
    ddq = np.array(args.ddq) if args.ddq is not None else np.zeros(robot.dofs)
    return robot, q, dq, ddq


def _limits_parser(sub) -> None:
    p = sub.add_parser(
        "limits",
        help="modal decomposition and modal limits of the embedded Panda at a state",
        description="Prints M = Q diag(m) Q^T and the modal limits of every method at a state of "
                    "the Panda (example-robot-data, Franka FCI limits), with the braking time each "
                    "implies (paper eq. 13). Default: the paper's robot (joints 1, 2, 4 moving, the "
                    "others locked at the ready pose) at 50 %% of the velocity limit (NOTES.md §7, S1).")
    _state_arguments(p)
    p.set_defaults(run=_run_limits)


def _run_limits(args) -> int:
    from .limits_report import limits_report, render_limits_report

    report = limits_report(*_robot_and_state(args))
    print(json.dumps(report, indent=2) if args.json else render_limits_report(report))
    return 0


def _plan_parser(sub) -> None:
    p = sub.add_parser("plan", help="plan the stop from a state and predict it",
                       description="Plans the synchronised modal stop of every method from a state of the "
                                   "embedded Panda and prints its prediction: stopping time, stopping "
                                   "angles, end-effector path length and displacement.")
    _state_arguments(p)
    p.add_argument("--dt", type=float, default=1e-3, help="prediction grid [s] (1e-3)")
    p.set_defaults(run=_run_plan)


def _run_plan(args) -> int:
    from .modal_limits import METHODS
    from .planner import BrakePlanner

    robot, q, dq, ddq = _robot_and_state(args)
    state = robot.state(q, dq, ddq)
    rows = []
    for method in METHODS:
        plan = BrakePlanner(robot.limits, method).plan(state)
        pred = robot.predict(plan, args.dt)
        rows.append(dict(method=plan.method, requested=method, stopping_time=pred.stopping_time,
                         path_length=pred.path_length, displacement=pred.displacement,
                         stopping_angles=pred.stopping_angles.tolist(), stop_positions=plan.stop_positions.tolist(),
                         flags=sorted(plan.flags)))
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"robot {robot.name}, moving joints {list(robot.moving_joints)}, dq = {np.round(dq, 4).tolist()} rad/s")
    print(f"  {'method':<13}{'stop [s]':>9}{'EE path [m]':>13}{'EE disp. [m]':>13}  stopping angles [rad]   flags")
    for r in rows:
        angles = " ".join(f"{a:7.4f}" for a in r["stopping_angles"])
        print(f"  {r['requested']:<13}{r['stopping_time']:9.4f}{r['path_length']:13.4f}{r['displacement']:13.4f}"
              f"  {angles}   {', '.join(r['flags']) or '-'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(prog="modalbrake", description=__doc__)
    parser.add_argument("--version", action="version", version=f"modalbrake {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    _limits_parser(sub)
    _plan_parser(sub)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except ModalbrakeError as error:  # a refused input: say why, no traceback
        print(f"modalbrake: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
