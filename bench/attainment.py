"""Minimum-time attainment T_optimal / T_method on seeded random Panda states.

    PYTHONPATH=python python -m bench.attainment [--states 1000] [--intervals 100] [--ddq along|free|zero]
                                              [--torque-bounds trigger|along] [--frozen-lp 40]
                                              [--critical-first] [--nlp-cache FILE.npz]

For every state: the time-optimal stop (modalbrake.optimal, IPOPT, solve_many with progress),
every planner method of mb.METHODS (through robot.plan, so "direct" and "critical" hold their
limits under the model's M along the stop), and Ruckig's velocity-interface stop on the same state, whose
torque-rate use max |M(q0) dddq| / dtau_max is checked as in bench/planner.py. Prints per
method the median, the 5th percentile and the minimum attainment, and the share of states at
or above 97 %. A state whose NLP fails is counted and left out (never replaced by a guess).

States (3-DoF paper robot, joints 1, 2, 4): q uniform in the middle half of the position
range, dq uniform within dq_max, and ddq: "along" (default) a uniform fraction in [-0.5, 0.5]
of ddq_max_j / |dq|_inf along dq (the robot tracking a straight joint-space motion, as in
the study), "free" uniform within 0.3 ddq_max in any direction, or "zero".

--frozen-lp and --critical-first add frozen-M rows (M, Mdot, n at the trigger, as the
planner without the model): the LP bound (prototypes/frozen_lp.py) and the critical-joint-first
prototype (prototypes/critical_first.py; the shorter of it and direct, as a planner would choose).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from modalbrake.optimal.nlp import TORQUE_BOUNDS

from .common import attainment_states
from .ruckig_peer import ruckig_input, torque_rate_use

TARGET = 0.97


def ruckig_stop(robot, state) -> tuple:
    """(duration, torque-rate use) of Ruckig's stop from ``state``."""
    import ruckig
    otg, trajectory = ruckig.Ruckig(robot.dofs), ruckig.Trajectory(robot.dofs)
    inp = ruckig_input(robot.limits, dict(q=state.q, dq=state.dq, ddq=state.ddq))
    otg.calculate(inp, trajectory)
    return trajectory.duration, torque_rate_use(trajectory, state.M, robot.limits.dtau_max)


def optimal_durations(robot, states, args, solve_many) -> np.ndarray:
    """The NLP's duration per state (NaN where it failed), from ``args.nlp_cache`` when it
    holds these states (same count, seed, ddq mode, intervals and torque bounds), else solved (and saved)."""
    key = np.array([len(states), args.seed, args.intervals, ("along", "free", "zero").index(args.ddq),
                    TORQUE_BOUNDS.index(args.torque_bounds)])
    if args.nlp_cache is not None and args.nlp_cache.exists():
        cached = np.load(args.nlp_cache)
        if np.array_equal(cached["key"], key):
            print(f"NLP durations from {args.nlp_cache}: {np.count_nonzero(np.isfinite(cached['T']))} of "
                  f"{len(states)} solved")
            return cached["T"]
    started = time.perf_counter()
    stops = solve_many(robot, states, args.intervals, workers=args.workers, torque_bounds=args.torque_bounds)
    T = np.array([s.duration if s.success else np.nan for s in stops])
    print(f"NLP batch {time.perf_counter() - started:.1f} s wall; {np.count_nonzero(np.isfinite(T))} of "
          f"{len(stops)} solved")
    if args.nlp_cache is not None:
        np.savez(args.nlp_cache, key=key, T=T)
    return T


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--states", type=int, default=200)
    p.add_argument("--intervals", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--ddq", choices=("along", "free", "zero"), default="along")
    p.add_argument("--torque-bounds", choices=TORQUE_BOUNDS, default="trigger",
                   help="the NLP's torque limits: 'trigger' (n frozen at the trigger, the rate of M ddq: what "
                        "the planners hold without a model) or 'along' (the actuator torque M ddq + n along the "
                        "stop and its full rate: what robot.plan's direct and critical stops hold)")
    p.add_argument("--frozen-lp", type=int, default=0, metavar="K",
                   help="also the frozen-M LP bound with K jerk intervals (0: off)")
    p.add_argument("--critical-first", action="store_true",
                   help="also the critical-joint-first prototype (critical_first.py), the shorter of it and direct")
    p.add_argument("--nlp-cache", type=Path, default=None, metavar="FILE.npz",
                   help="keep the NLP's durations here and reuse them while the states are the same "
                        "(comparing planner changes then takes seconds, not minutes)")
    args = p.parse_args()

    import modalbrake as mb
    from modalbrake.optimal import solve_many

    robot = mb.Robot.panda(moving_joints=[1, 2, 4])
    states = attainment_states(robot, args.states, args.seed, args.ddq)
    print(f"{args.states} seeded states (seed {args.seed}, ddq {args.ddq}), 3-DoF Panda, NLP N = {args.intervals}, "
          f"torque bounds {args.torque_bounds!r}")
    T_all = optimal_durations(robot, states, args, solve_many)
    solved = [i for i in range(len(states)) if np.isfinite(T_all[i])]
    T_opt = T_all[solved]

    rows = []
    for method in mb.METHODS:
        planner = mb.BrakePlanner(robot.limits, method)
        T = np.array([robot.plan(planner, states[i]).duration for i in solved])
        rows.append((method, T_opt / T, None))
    if args.frozen_lp > 0:
        from .prototypes.frozen_lp import min_stop_time_job
        from modalbrake.sweep import map_jobs
        direct = mb.BrakePlanner(robot.limits, "direct")
        jobs = [(states[i], robot.limits, args.frozen_lp, 1.05 * direct.plan(states[i]).duration) for i in solved]
        T_lp = np.array(map_jobs(min_stop_time_job, jobs, workers=args.workers,
                                 description=f"frozen-M LP (K={args.frozen_lp})"))
        rows.append((f"frozen LP {args.frozen_lp}", T_opt / T_lp, None))
    if args.critical_first:
        from .prototypes.critical_first import stop_time_job
        from modalbrake.sweep import map_jobs
        T_cf = np.array(map_jobs(stop_time_job, [(states[i], robot.limits) for i in solved], workers=args.workers,
                                 description="critical-first prototype"))
        direct = mb.BrakePlanner(robot.limits, "direct")
        T_direct = np.array([direct.plan(states[i]).duration for i in solved])
        print(f"critical-first prototype: a stop found for {np.mean(np.isfinite(T_cf)):.1%} of the states; "
              f"shorter than direct (frozen M) on {np.mean(T_cf < T_direct):.1%}")
        rows.append(("crit.-first", T_opt / np.fmin(T_cf, T_direct), None))
    ruck = [ruckig_stop(robot, states[i]) for i in solved]
    rows.append(("Ruckig", T_opt / np.array([d for d, _ in ruck]), np.array([u for _, u in ruck])))

    print(f"\n{'method':<13} {'median':>7} {'p5':>7} {'min':>7} {'>= 97 %':>8}  torque-rate use (median / max)")
    for name, a, use in rows:
        extra = f"{np.median(use):.2f} / {np.max(use):.2f}" if use is not None else "<= 1 by construction"
        print(f"{name:<13} {np.median(a):7.3f} {np.percentile(a, 5):7.3f} {np.min(a):7.3f} "
              f"{np.mean(a >= TARGET):8.1%}  {extra}")
    print("attainment = T_optimal / T_method over the solved states; above 1 means shorter than the optimum "
          "(possible only by breaking a limit the NLP keeps).")
    print(f"Target: >= {TARGET:.0%} on >= 95 % of the states (the 5th percentile >= {TARGET:.2f}).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
