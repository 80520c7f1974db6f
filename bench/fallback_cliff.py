#!/usr/bin/env python3
"""One state of the fallback cliff, read against the time-optimal stop: where gravity
leaves a joint almost no braking torque, `direct` and `critical` take many times the
NLP's time. This prints the state, both stops and the NLP's trajectory, so that the
structure of the optimum can be read off.

One command (see bench/README.md)::

    PYTHONPATH=python python -m bench.fallback_cliff [--robot panda] [--payload 3] [--index 1] [--instants 11]

The state is ``--index`` of the attainment benchmark's seeded sequence (bench/attainment.py,
seed 0, ddq along the motion). The starved joint is the one whose braking torque, the
torque bound against its motion less n, is the smallest share of its bound. The NLP is
modalbrake.optimal with the torque bounds along the stop (about a minute).
"""

from __future__ import annotations

import argparse

import numpy as np

from .attainment_settings import admitted_states, setting
from .common import begin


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
    for method in ("direct", "critical"):
        plan = robot.plan(mb.BrakePlanner(L, method), state)
        print(f"{method:>8}: {plan.duration:.4f} s, flags {sorted(plan.flags) or 'none'}")
    phase("solving the NLP")
    stop = OptimalBraking(robot, intervals=100, torque_bounds="along").solve(state)
    print(f"     NLP: {stop.duration:.4f} s, success {stop.success}")
    if not stop.success:
        return 1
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
