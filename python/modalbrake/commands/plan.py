"""``modalbrake plan``: plan the stop of every method from a state and predict it."""

from __future__ import annotations

import json

import numpy as np

from .arguments import (add_state_arguments, methods, output_file, positive_float, print_warnings,
                        robot_and_state, start_warnings)


def add_parser(sub) -> None:
    p = sub.add_parser("plan", help="plan the stop from a state and predict it",
                       description="Plans the stop of every method (or --method) from a state of the embedded "
                                   "Panda, a catalogue robot or your URDF, each through Robot.plan, and prints "
                                   "its prediction: stopping time, stopping angles, end-effector path length "
                                   "and displacement. A start beyond a limit is planned, flagged and warned "
                                   "about (docs/api.md#states-beyond-the-limits).")
    add_state_arguments(p, method=True)
    p.add_argument("--dt", type=positive_float, default=1e-3, help="prediction grid [s] (1e-3)")
    p.add_argument("--plot", type=output_file, metavar="FILE.png",
                   help="also draw the planned stops to this PNG: joint speeds, accelerations, torques and torque "
                        "rates (on the robot's model along each stop) against the limits, the end-effector path "
                        "and speed; needs the [study] extra")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..planner import BrakePlanner

    if args.plot is not None:
        from ..extras import require

        require(["study"], "modalbrake plan --plot")
    robot, q, dq, ddq = robot_and_state(args)
    start = start_warnings(robot, q, dq, ddq)
    state = robot.state(q, dq, ddq)
    plans, rows = [], []
    for method in methods(args):
        plan = robot.plan(BrakePlanner(robot.limits, method), state)
        pred = robot.predict(plan, args.dt)
        plans.append((method, plan, pred))
        rows.append(dict(method=plan.method, requested=method, stopping_time=pred.stopping_time,
                         path_length=pred.path_length, displacement=pred.displacement,
                         stopping_angles=pred.stopping_angles.tolist(), stop_positions=plan.stop_positions.tolist(),
                         flags=sorted(plan.flags), warnings=start["warnings"]))
    if args.plot is not None:
        from ..plan_figure import draw_plans

        draw_plans(robot, plans, args.plot)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"robot {robot.name}, moving joints {list(robot.moving_joints)}, dq = {np.round(dq, 4).tolist()} rad/s")
    print_warnings(start["warnings"])
    print(f"  {'method':<13}{'stop [s]':>9}{'EE path [m]':>13}{'EE disp. [m]':>13}  stopping angles [rad]   flags")
    for r in rows:
        angles = " ".join(f"{a:7.4f}" for a in r["stopping_angles"])
        print(f"  {r['requested']:<13}{r['stopping_time']:9.4f}{r['path_length']:13.4f}{r['displacement']:13.4f}"
              f"  {angles}   {', '.join(r['flags']) or '-'}")
    if args.plot is not None:
        print(f"wrote {args.plot}")
    return 0
