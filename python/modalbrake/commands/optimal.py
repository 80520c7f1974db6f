"""``modalbrake optimal``: the time-optimal stop from a state, and every method's attainment."""

from __future__ import annotations

import json

import numpy as np

from .arguments import (add_state_arguments, announce, methods, grid_intervals, nonnegative_float, print_warnings,
                        robot_and_state, start_warnings)

#: The start flags for which the NLP has no solution: it holds the position limits from the
#: trigger on, and its torque bounds less n must contain zero (a start above the velocity or
#: acceleration limit widens that bound instead, flagged).
UNSOLVABLE = ("start_outside_position_limits", "start_above_torque_limit")

#: Why such a start has no time-optimal reference.
NO_REFERENCE = ("no time-optimal reference: the NLP holds the position limits and needs braking torque at the "
                "trigger, which this start does not leave; the methods' stops are planned and flagged")


def add_parser(sub) -> None:
    p = sub.add_parser("optimal", help="solve the time-optimal braking NLP for a state",
                       description="Solves the minimum-time braking NLP (paper eqs. 5-7, CasADi + IPOPT) from a "
                                   "state of the embedded Panda, a catalogue robot or your URDF, verifies the solution on a fine grid and prints "
                                   "T_optimal, the verified limit ratios and the minimum-time attainment "
                                   "T_optimal / T_method of every real-time method (or --method).")
    add_state_arguments(p, method=True)
    p.add_argument("--intervals", type=grid_intervals, default=100, help="grid intervals N >= 2 (100)")
    p.add_argument("--tie-break", type=nonnegative_float, default=1e-3,
                   help="weight of the integrated squared torque that makes the stop unique (1e-3)")
    p.add_argument("--torque-bounds", choices=("trigger", "along"), default="trigger",
                   help="'trigger': tau~ = M ddq and its rate bounded with n frozen at the trigger (paper "
                        "Assumption 1, default); 'along': the actuator torque M ddq + n(q, dq) and its rate")
    p.add_argument("--no-progress", action="store_true", help="no progress line before the NLP build")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..optimal import OptimalBraking
    from ..planner import BrakePlanner

    robot, q, dq, ddq = robot_and_state(args)
    start = start_warnings(robot, q, dq, ddq)
    state = robot.state(q, dq, ddq)
    if set(UNSOLVABLE) & set(start["start_flags"]):
        return beyond_limits(args, robot, state, start)
    announce(args, f"building the NLP ({args.intervals} intervals, {robot.dofs} joints; CasADi takes seconds)")
    solver = OptimalBraking(robot, args.intervals, tie_break=args.tie_break, torque_bounds=args.torque_bounds)
    stop = solver.solve(state)
    rows = []
    for method in methods(args):
        plan = robot.plan(BrakePlanner(robot.limits, method), state)
        rows.append(dict(method=method, duration=plan.duration, flags=sorted(plan.flags),
                            attainment=stop.duration / plan.duration if stop.success else None))
    result = dict(success=stop.success, status=stop.status, iterations=stop.iterations, intervals=args.intervals,
                  torque_bounds=args.torque_bounds,
                  build_time=solver.build_time, solve_time=stop.solve_time, flags=sorted(stop.flags),
                  methods=rows, **start)
    if stop.success:
        result.update(T_optimal=stop.duration, stopping_angles=stop.stopping_angles.tolist(),
                      stop_positions=stop.stop_positions.tolist(),
                      verification=dict(vars(stop.verification)))
    if args.json:
        print(json.dumps(result, indent=2))
        return 0 if stop.success else 1

    print(f"robot {robot.name}, moving joints {list(robot.moving_joints)}, dq = {np.round(dq, 4).tolist()} rad/s, "
          f"ddq = {np.round(ddq, 4).tolist()} rad/s^2")
    print_warnings(start["warnings"])
    print(f"NLP: N = {args.intervals}, built in {solver.build_time:.2f} s, solved in {stop.solve_time:.3f} s, "
          f"{stop.iterations} IPOPT iterations, status {stop.status}")
    if not stop.success:
        print("  no solution: IPOPT did not converge (no trajectory is reported)")
        return 1
    v = stop.verification
    print(f"  T_optimal = {stop.duration:.5f} s; stopping angles [rad] "
          + " ".join(f"{a:7.4f}" for a in stop.stopping_angles))
    print(f"  verified ({v.points} points), largest ratio to the limit: q {v.q:.4f}, dq {v.dq:.6f}, "
          f"ddq {v.ddq:.6f}, dddq {v.dddq:.4f}, tau~ {v.tau:.4f}, dtau~ {v.dtau:.6f}, tau_J {v.tau_J:.4f}, "
          f"dtau_J {v.dtau_J:.6f} (imposed: {', '.join(v.imposed())})")
    print(f"  at rest: |dq(T)| = {v.final_dq:.1e} rad/s, |ddq(T)| = {v.final_ddq:.1e} rad/s^2; "
          f"flags: {', '.join(sorted(stop.flags)) or 'none'}")
    print(f"  {'method':<13}{'T [s]':>9}{'T_opt/T':>9}  flags")
    for m in rows:
        print(f"  {m['method']:<13}{m['duration']:9.4f}{m['attainment']:9.3f}  {', '.join(m['flags']) or '-'}")
    return 0


def beyond_limits(args, robot, state, start) -> int:
    """A start the NLP cannot solve from (:data:`UNSOLVABLE`): the methods' flagged stops, no NLP."""
    from ..planner import BrakePlanner

    rows = []
    for method in methods(args):
        plan = robot.plan(BrakePlanner(robot.limits, method), state)
        rows.append(dict(method=method, duration=plan.duration, flags=sorted(plan.flags), attainment=None))
    if args.json:
        print(json.dumps(dict(success=False, status="not solved: start beyond a limit", reason=NO_REFERENCE,
                              intervals=args.intervals, torque_bounds=args.torque_bounds, methods=rows, **start),
                         indent=2))
        return 0
    print(f"robot {robot.name}, moving joints {list(robot.moving_joints)}, dq = {np.round(state.dq, 4).tolist()} "
          f"rad/s, ddq = {np.round(state.ddq, 4).tolist()} rad/s^2")
    print_warnings(start["warnings"] + [NO_REFERENCE])
    print(f"  {'method':<13}{'T [s]':>9}  flags")
    for m in rows:
        print(f"  {m['method']:<13}{m['duration']:9.4f}  {', '.join(m['flags'])}")
    return 0
