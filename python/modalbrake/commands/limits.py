"""``modalbrake limits``: the modal decomposition and modal limits at a state."""

from __future__ import annotations

import json

from .arguments import add_state_arguments, print_warnings, robot_and_state, start_warnings


def add_parser(sub) -> None:
    p = sub.add_parser(
        "limits",
        help="modal decomposition and modal limits of a robot at a state",
        description="Prints M = Q diag(m) Q^T and the modal limits of every method at a state of "
                    "the Panda (example-robot-data, Franka FCI limits; or --robot, --urdf), with the braking time each "
                    "implies (paper eq. 13). Default: the paper's robot (joints 1, 2, 4 moving, the "
                    "others locked at the ready pose) at 50 %% of the velocity limit (S1, docs/reference_states.md).")
    add_state_arguments(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from ..limits_report import limits_report, render_limits_report

    robot, q, dq, ddq = robot_and_state(args)
    start = start_warnings(robot, q, dq, ddq)
    report = limits_report(robot, q, dq, ddq)
    if args.json:
        print(json.dumps(report | start, indent=2))
        return 0
    print_warnings(start["warnings"])
    print(render_limits_report(report))
    return 0
