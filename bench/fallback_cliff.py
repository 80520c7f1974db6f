#!/usr/bin/env python3
"""One state of the fallback cliff, read against the time-optimal stop: where gravity
leaves a joint almost no braking torque, `direct` and `critical` take many times the
NLP's time. This prints the state, both stops and the NLP's trajectory, so that the
structure of the optimum can be read off; and the momentum bound under the trigger's
dynamics (docs/lower_bounds.md) beside the frozen-M LP (prototypes/frozen_lp.py) with M,
Mdot and n taken along the NLP's path: whether the dynamics frozen at the trigger, or the
planner's structure, set the stop.

One command (see bench/README.md)::

    PYTHONPATH=python python -m bench.fallback_cliff [--robot panda] [--payload 3] [--index 1] [--instants 11]

The state is ``--index`` of the attainment benchmark's seeded sequence (bench/attainment.py,
seed 0, ddq along the motion). The starved joint is the one whose braking torque, the
torque bound against its motion less n, is the smallest share of its bound. The NLP is
modalbrake.optimal with the torque bounds along the stop (about a minute); the LP has
LP_INTERVALS jerk intervals (HiGHS, a few seconds).
"""

from __future__ import annotations

import argparse

import numpy as np

from modalbrake.lower_bounds import momentum_bound
from modalbrake.start_state import torque_inside

from .attainment_settings import admitted_states, setting
from .common import begin
from .prototypes.frozen_lp import min_stop_time, path_terms, stop_is_feasible

LP_INTERVALS = 40


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default="panda", help="a modalbrake.catalogue name")
    p.add_argument("--payload", type=float, default=3.0, help="[kg]")
    p.add_argument("--index", type=int, default=1, help="the state's index in the seeded sequence")
    p.add_argument("--instants", type=int, default=11, help="instants of the NLP's trajectory printed")
    args = p.parse_args()
    if args.index < 0 or args.instants < 2:
        p.error("--index must be >= 0 and --instants >= 2")
    return args


def starved_joint(limits, dq: np.ndarray, n: np.ndarray) -> tuple:
    """(joint, share): of the moving joints, the one whose braking torque (the bound
    against its motion, less n) is the smallest share of that bound, and the share."""
    against = np.where(dq > 0, limits.tau_min, limits.tau_max)
    share = np.where(dq != 0, (against - n) / against, np.inf)
    j = int(np.argmin(share))
    return j, float(share[j])


def print_bounds(robot, state, stop, direct_duration: float) -> None:
    """The momentum bound with M and n frozen at the trigger (no stop under the trigger's
    dynamics is shorter), and the shortest stop of the frozen-M LP with M, Mdot and n taken
    along ``stop``'s path instead, with LP_INTERVALS jerk intervals."""
    L = robot.limits
    frozen = momentum_bound(state.M, state.dq, torque_inside(L, state.n), L)
    along = path_terms(robot, stop, LP_INTERVALS)
    on_path = min_stop_time(state, L, LP_INTERVALS, upper=1.05 * direct_duration,
                            feasible=lambda T, K, s, limits: stop_is_feasible(T, K, s, limits, along))
    for label, T in (("momentum bound, M and n frozen at the trigger", frozen),
                     (f"LP ({LP_INTERVALS} jerk intervals), M, Mdot, n along the NLP's path", on_path)):
        print(f"{label + ':':<58} {T:.4f} s (T_opt / T = {stop.duration / T:.3f})")


def main() -> int:
    args = parse_args()
    import modalbrake as mb
    from modalbrake.optimal import OptimalBraking
    from modalbrake.plan_torques import plan_torques

    s = setting(args.robot, None, args.payload, args.index + 1)
    robot = s.build()
    phase = begin("fallback cliff", "CasADi/IPOPT (modalbrake.optimal)",
                  f"{s.label}, {s.payload_label}, state #{args.index} of the attainment sequence (seed 0, ddq along)")
    states, indices = admitted_states(robot, args.index + 1, 0, "along")
    if args.index not in indices:
        raise SystemExit(f"state #{args.index} is not admitted (its n or trigger torque is beyond the bounds)")
    state, L = states[indices.index(args.index)], robot.limits
    np.set_printoptions(precision=3, suppress=True, linewidth=160)
    j, share = starved_joint(L, state.dq, state.n)
    print(f"dq / dq_max   {state.dq / L.dq_max}\nddq / ddq_max {state.ddq / L.ddq_max}\nn [Nm]        {state.n}")
    print(f"starved joint {j + 1}: braking torque {share:.1%} of its bound ({L.tau_max[j]:g} Nm)")
    plans = {method: robot.plan(mb.BrakePlanner(L, method), state) for method in ("direct", "critical")}
    for method, plan in plans.items():
        print(f"{method:>8}: {plan.duration:.4f} s, flags {sorted(plan.flags) or 'none'}")
    phase("solving the NLP")
    stop = OptimalBraking(robot, intervals=100, torque_bounds="along").solve(state)
    print(f"     NLP: {stop.duration:.4f} s, success {stop.success}")
    if not stop.success:
        return 1
    print_bounds(robot, state, stop, direct_duration=plans["direct"].duration)
    t = np.linspace(0.0, stop.duration, args.instants)
    x = stop.sample_many(t)
    bounded = plan_torques(robot, stop, t).bounded
    ratio = np.where(bounded >= 0, bounded / L.tau_max, bounded / L.tau_min)
    print(f"\nthe NLP's stop at {args.instants} instants (t / T in the first column):")
    for name, rows in (("dq / dq_max", x.dq / L.dq_max), ("ddq / ddq_max", x.ddq / L.ddq_max),
                       ("bounded torque / its bound", ratio)):
        print(f"{name}:")
        print(np.column_stack([t / stop.duration, rows]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
