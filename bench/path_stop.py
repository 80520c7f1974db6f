#!/usr/bin/env python3
"""Benchmark of the stop on the path (n = 7, the Panda) beside TOPP-RA on the same segment.

One command (see bench/README.md)::

    PYTHONPATH=python python -m bench.path_stop [--paths 1000] [--repeats 5] [--seed 0]

Seeded random paths (the natural cubic spline through five joint waypoints around the
ready pose, mb.Path) and trigger points (a third to a half along it, at 60-100 % of the
largest speed its velocity limits and half its acceleration limits allow). For each:
the path stop timed in C++ (PathStopPlanner<Dynamic>::plan into a plan allocated before,
the median of --repeats calls) and through the binding (PathStopPlanner.plan_from), its
duration and peak ratio to the limits; then TOPP-RA
(PyPI toppra) on the same segment, from the trigger's path speed to rest at the path
stop's rest point, with the same velocity, acceleration and torque limits (it has no
jerk or torque-rate limit): its computation time, its duration and its torque-rate
ratio on a 5 kHz grid; and, for the first --optimal paths, the time-optimal stop on the
path with every limit of the path stop (modalbrake.optimal.path_stop): T_opt / T.
Nothing asserts on time.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from .common import machine_context


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--paths", type=int, default=1000, help="random paths and trigger points")
    p.add_argument("--repeats", type=int, default=5, help="timed path-stop calls per trigger")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-toppra", action="store_true", help="leave TOPP-RA out")
    p.add_argument("--optimal", type=int, default=50,
                   help="of the paths, how many (the first) also get the time-optimal stop (IPOPT, ~1 s each)")
    args = p.parse_args()
    if min(args.paths, args.repeats) < 1:
        p.error("counts must be positive")
    return args


def random_path(mb, robot, rng):
    waypoints = robot.neutral() + rng.uniform(-0.4, 0.4, (5, robot.dofs))
    L = robot.limits
    waypoints = np.clip(waypoints, L.q_min + 0.1, L.q_max - 0.1)
    return mb.Path.from_waypoints(robot, waypoints)


def toppra_stop(robot, path, s0, ds0, s_stop):
    """TOPP-RA from (s0, ds0) to rest at s_stop: (computation time [s], duration [s], torque-rate ratio)."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    L = robot.limits
    ss = np.linspace(s0, s_stop, 60)
    qs = np.array([path.evaluate(s)[0] for s in ss])
    started = time.perf_counter()
    spline = ta.SplineInterpolator(ss - s0, qs)
    velocity = constraint.JointVelocityConstraint(np.column_stack([-L.dq_max, L.dq_max]))
    acceleration = constraint.JointAccelerationConstraint(np.column_stack([-L.ddq_max, L.ddq_max]))
    torque = constraint.JointTorqueConstraint(lambda q, dq, ddq: robot.inverse_dynamics(q, dq, ddq),
                                              np.column_stack([L.tau_min, L.tau_max]), np.zeros(robot.dofs))
    instance = algo.TOPPRA([velocity, acceleration, torque], spline, gridpoints=np.linspace(0, s_stop - s0, 101))
    trajectory = instance.compute_trajectory(sd_start=ds0, sd_end=0.0)
    wall = time.perf_counter() - started
    if trajectory is None:
        return wall, float("nan"), float("nan")
    T = trajectory.duration
    ts = np.arange(0.0, T, 2e-4)
    q, dq, ddq = trajectory(ts), trajectory(ts, 1), trajectory(ts, 2)
    tau = np.array([robot.inverse_dynamics(a, b, c) for a, b, c in zip(q, dq, ddq)])
    rate = np.abs(np.diff(tau, axis=0)) / 2e-4
    return wall, float(T), float((rate / L.dtau_max).max())


def main() -> int:
    args = parse_args()
    import modalbrake as mb
    from modalbrake.optimal.path_stop import solve_optimal_path_stop
    from modalbrake.sim.path_demo import largest_path_speed

    robot = mb.Robot.panda()
    planner = mb.PathStopPlanner(robot.limits)
    rng = np.random.default_rng(args.seed)
    rows = []
    for k in range(args.paths):
        path = random_path(mb, robot, rng)
        s0 = path.begin + rng.uniform(1 / 3, 1 / 2) * (path.end - path.begin)
        ds0 = rng.uniform(0.6, 1.0) * largest_path_speed(path, robot)
        times = []
        for _ in range(args.repeats):
            started = time.perf_counter()
            plan = planner.plan_from(path, s0, ds0)
            times.append(time.perf_counter() - started)
        core = planner._core.time_plans(path.core, s0, ds0, 0.0, args.repeats)
        row = dict(plan_us=1e6 * float(np.median(times)), core_us=1e6 * float(np.median(core)), T=plan.duration,
                   peak=plan.core.peak_ratio, flags=sorted(plan.flags))
        if k < args.optimal:
            best = solve_optimal_path_stop(path, robot, s0, ds0, warm=plan)
            row.update(optimal_ratio=best.duration / plan.duration if best.success else float("nan"),
                       optimal_check=max(best.verification.values()))
        if not args.no_toppra:
            wall, T_toppra, rate = toppra_stop(robot, path, s0, ds0, plan.core.s_stop)
            row.update(toppra_ms=1e3 * wall, T_toppra=T_toppra, toppra_dtau_ratio=rate)
        rows.append(row)
        print(f"\r{k + 1}/{args.paths}", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)

    from importlib.metadata import version

    versions = "toppra " + (version("toppra") if not args.no_toppra else "not run")
    print(machine_context(versions))
    print(f"{args.paths} seeded paths and trigger points (seed {args.seed}), Panda n = 7, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    us = np.array([r["plan_us"] for r in rows])
    flagged = sum(1 for r in rows if r["flags"])
    core = np.array([r["core_us"] for r in rows])
    print(f"path stop plan time in C++ (PathStopPlanner<Dynamic>::plan, median of {args.repeats} calls each): "
          f"median {np.median(core):.1f} us, p95 {np.percentile(core, 95):.1f} us, worst {core.max():.1f} us")
    print(f"path stop plan time through the binding (its plan allocated per call): "
          f"median {np.median(us):.1f} us, p95 {np.percentile(us, 95):.1f} us, worst {us.max():.1f} us")
    peak = np.array([r["peak"] for r in rows])
    print(f"path stop peak ratio to its limits (speed, acceleration, jerk, torque, torque rate along s(t)): "
          f"median {np.median(peak):.5f}, worst {peak.max():.5f}; flagged plans {flagged}")
    optimal = np.array([r["optimal_ratio"] for r in rows if "optimal_ratio" in r])
    if optimal.size:
        ok = np.isfinite(optimal)
        check = max(r["optimal_check"] for r in rows if "optimal_check" in r)
        print(f"T_opt / T_path on {optimal.size} of them (the time-optimal stop on the path with the same limits, "
              f"CasADi + IPOPT, {int((~ok).sum())} unsolved): median {np.median(optimal[ok]):.4f}, "
              f"p5 {np.percentile(optimal[ok], 5):.4f}, min {optimal[ok].min():.4f}; "
              f"its largest ratio to a limit on a 5 kHz grid {check:.4f}")
    if not args.no_toppra:
        ms = np.array([r["toppra_ms"] for r in rows])
        ratio = np.array([r["T_toppra"] / r["T"] for r in rows])
        rate = np.array([r["toppra_dtau_ratio"] for r in rows])
        ok = np.isfinite(ratio)
        print(f"TOPP-RA (velocity, acceleration, torque; same segment to the same rest point): "
              f"median {np.median(ms):.2f} ms, worst {ms.max():.2f} ms; failed {int((~ok).sum())}")
        print(f"T_TOPP-RA / T_path: median {np.median(ratio[ok]):.4f}, p5 {np.percentile(ratio[ok], 5):.4f}, "
              f"min {ratio[ok].min():.4f} (TOPP-RA has no jerk or torque-rate limit: a lower bound)")
        print(f"TOPP-RA torque-rate ratio: median {np.median(rate[ok]):.2f}, worst {rate[ok].max():.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
