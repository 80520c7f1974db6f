"""``modalbrake limits``: the modal decomposition and modal limits at a state."""

from __future__ import annotations

import json

from .arguments import add_state_arguments, robot_and_state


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

    report = limits_report(*robot_and_state(args))
    print(json.dumps(report, indent=2) if args.json else render_limits_report(report))
    return 0
