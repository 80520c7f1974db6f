"""Could the frozen-M LP itself be the real-time planner? Its attainment and solve time
against the targets (>= 97 % of the NLP's time on >= 95 % of the states, 20 us for 7 DoF).

    PYTHONPATH=python python -m bench.prototypes.realtime_lp [--states 30] [--intervals 8 12 16 20]

frozen_lp.py shows that the frozen-M model is good enough (its LP with 40 jerk intervals
reaches 99.4 % of the NLP's time at the median). This bench asks what that LP costs
when solved the way a controller would: by DAQP, a dual active-set QP solver in C for
embedded MPC (no allocation after setup), on the same rows, for fewer intervals K. Per K:

- attainment T_40 / T_K, against the LP with 40 intervals (HiGHS) on seeded 3-DoF states
  (bench.common.attainment_states, ddq along the motion), beside the direct stop's T_40 / T_direct
  (M frozen, as the LP);
- DAQP's own solve time (its C timer, not the Python call) per LP and per stop (one stop is
  a bisection on T: about 11 LPs), for the 3-DoF and the 7-DoF Panda. Each LP is solved
  cold, as the bisection's changing T changes every row.

DAQP solves min 1e-6 |u|^2 over the LP's rows (a strictly convex QP: its feasibility is the
LP's). Its T is checked against HiGHS's at the same K. Nothing asserts on time.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from ..common import attainment_states
from .frozen_lp import lp_rows, min_stop_time

EQUALITY = 5  # DAQP's sense flag of an equality row


class DaqpFeasibility:
    """``feasible(T, K, state, limits)`` for frozen_lp.min_stop_time, by DAQP; keeps the
    solve time [s] of every LP in ``times``."""

    def __init__(self):
        self.times = []

    def __call__(self, T, K, state, limits) -> bool:
        import daqp

        lp = lp_rows(T, K, state, limits)
        A = np.vstack([lp["G"].toarray(), lp["A_eq"].toarray()])
        upper = np.concatenate([lp["u_max"], lp["hi"], lp["b_eq"]])  # the first K n: bounds of u
        lower = np.concatenate([-lp["u_max"], lp["lo"], lp["b_eq"]])
        sense = np.zeros(upper.size, dtype=np.int32)
        sense[-lp["b_eq"].size:] = EQUALITY
        size = A.shape[1]
        _, _, flag, info = daqp.solve(1e-6 * np.eye(size), np.zeros(size), A, upper, lower, sense)
        self.times.append(info["solve_time"])
        return flag > 0


def stop_costs(states, limits, K: int) -> tuple:
    """(T per state, DAQP time per stop [s], DAQP time per LP [s]) with K intervals."""
    T, per_stop, per_lp = [], [], []
    for state in states:
        daqp_feasible = DaqpFeasibility()
        T.append(min_stop_time(state, limits, K, feasible=daqp_feasible))
        per_stop.append(sum(daqp_feasible.times))
        per_lp.extend(daqp_feasible.times)
    return np.array(T), np.array(per_stop), np.array(per_lp)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--states", type=int, default=30)
    p.add_argument("--intervals", type=int, nargs="+", default=[8, 12, 16, 20])
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    from importlib.metadata import version

    import modalbrake as mb

    robots = {3: mb.Robot.panda(moving_joints=[1, 2, 4]), 7: mb.Robot.panda()}
    states = {n: attainment_states(r, args.states, args.seed, "along") for n, r in robots.items()}
    L3 = robots[3].limits
    print(f"{args.states} seeded states per robot (seed {args.seed}), DAQP {version('daqp')}")
    started = time.perf_counter()
    T_40 = np.array([min_stop_time(s, L3, 40) for s in states[3]])
    print(f"[{time.perf_counter() - started:5.1f} s] frozen LP, K = 40 (HiGHS): the reference T_40")
    direct = mb.BrakePlanner(L3, "direct")
    a_direct = T_40 / np.array([direct.plan(s).duration for s in states[3]])
    print(f"\n{'':9} {'T_40 / T (3 DoF)':^22}  {'DAQP per stop [us], 3 DoF':^25}  {'7 DoF':^15}  {'per LP, 7 DoF':>13}")
    print(f"{'':9} {'median':>7} {'p5':>6} {'>=97%':>7}  {'median':>12} {'worst':>12}  {'median':>7} {'worst':>7}  {'median':>13}")
    print(f"{'direct':<9} {np.median(a_direct):7.3f} {np.percentile(a_direct, 5):6.3f} {np.mean(a_direct >= 0.97):7.1%}"
          f"  {'(C++ plan: bench/planner.py, under 1 us for 7 DoF)':>44}")
    for K in args.intervals:
        T3, stop3, _ = stop_costs(states[3], L3, K)
        _, stop7, lp7 = stop_costs(states[7], robots[7].limits, K)
        highs = np.array([min_stop_time(s, L3, K) for s in states[3][:5]])
        agree = np.max(np.abs(T3[:5] / highs - 1.0))
        a = T_40 / T3
        print(f"{'LP K=' + str(K):<9} {np.median(a):7.3f} {np.percentile(a, 5):6.3f} {np.mean(a >= 0.97):7.1%}"
              f"  {1e6 * np.median(stop3):12.0f} {1e6 * np.max(stop3):12.0f}"
              f"  {1e6 * np.median(stop7):7.0f} {1e6 * np.max(stop7):7.0f}  {1e6 * np.median(lp7):13.0f}"
              f"   (T vs HiGHS: {agree:.1e})")
        sys.stdout.flush()
    print("T_40 / T: attainment against the 40-interval LP (itself 99.4 % of the NLP at the median, "
          "frozen_lp.py); the targets: >= 97 % on >= 95 % of the states within 20 us for 7 DoF.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
