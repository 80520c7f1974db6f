"""Minimum-time attainment T_optimal / T_method on seeded random states of the catalogue robots.

    PYTHONPATH=python python -m bench.attainment [--states 200] [--intervals 100] [--ddq along|free|zero]
                                              [--robot NAME [--moving-joints 1,2,4] [--payload KG] | --sweep]
                                              [--torque-bounds trigger|along] [--frozen-lp 40]
                                              [--critical-first] [--losses] [--nlp-cache FILE.npz]

Without --robot or --sweep: the 3-DoF Panda study (joints 1, 2, 4, no payload), against the
NLP with n frozen at the trigger unless --torque-bounds along. With --robot NAME (a
modalbrake.catalogue name; the Panda takes --moving-joints) and --payload KG, or --sweep
(every catalogue arm at 0 and 3 kg, bench/attainment_settings.py), the NLP holds what
robot.plan's direct and critical stops hold: the actuator torque along the stop, in the
robot's torque interface, and its rate (--torque-bounds along, the default there).

For every robot and payload: the time-optimal stop (modalbrake.optimal, IPOPT, solve_many
with progress), every planner method of mb.METHODS (through robot.plan, so "direct" and
"critical" hold their limits under the model's M along the stop), and Ruckig's
velocity-interface stop on the same state, whose torque-rate use max |M(q0) dddq| /
dtau_max is checked as in bench/planner.py. Prints per method the median, the 5th
percentile and the minimum attainment, and the share of states at or above 97 %. A state
whose NLP fails is counted and left out (never replaced by a guess). For direct and
critical also: the plans flagged, those flagged where the NLP found a stop within every
limit, and the largest ratio over the states of the bounded torque (Limits.bounded_torque)
and of the rate of the rate-limited torque (Robot.torque_rate) to their limits, with the
robot's model on a 5 kHz grid of each plan (modalbrake.plan_torques). --sweep ends with a
markdown table of these and the worst states, by index in the seeded sequence.

States: q uniform in the middle half of the position range, dq uniform within dq_max, and
ddq: "along" (default) a uniform fraction in [-0.5, 0.5] of ddq_max_j / |dq|_inf along dq
(the robot tracking a straight joint-space motion, as in the study), "free" uniform within
0.3 ddq_max in any direction, or "zero"; a state whose n = C dq + g or whose torque at the
trigger (M ddq + n, in the robot's torque interface) lies beyond the torque bounds is drawn
again (the start policy flags it: no stop from it holds its torque limits at t = 0) and the
count is printed. --nlp-cache keeps the NLP's result per state, by its index in the seeded
sequence, so a run that changes the states solves only the new ones.

--frozen-lp and --critical-first add frozen-M rows (M, Mdot, n at the trigger, as the
planner without the model): the LP bound (prototypes/frozen_lp.py) and the critical-joint-first
prototype (prototypes/critical_first.py; the shorter of it and direct, as a planner would choose).
--losses adds `critical` planned with M frozen and lists the states where `critical` through
robot.plan stays below 97 %, with its entry's share of the stop and each frozen-M row there:
whether the loss is the model's along the stop or the critical-joint structure's (a frozen
LP at or above 97 % where the frozen critical stop is below).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Optional

import numpy as np

from modalbrake.optimal.nlp import TORQUE_BOUNDS

from .attainment_report import (MODEL_METHODS, TARGET, MethodRow, SettingResult, print_losses, print_setting,
                                print_summary)
from .attainment_settings import Setting, admitted_states, setting, sweep
from .common import progress
from .ruckig_peer import ruckig_input, torque_rate_use

GRID_STEP = 2e-4        # [s]: the 5 kHz grid on which the model checks each plan
DEFAULT_SETTING = ("panda", (1, 2, 4))
FROZEN_CRITICAL = "crit., frozen"  # --losses: critical planned with M, Mdot, n at the trigger


def ruckig_stop(robot, state) -> tuple:
    """(duration, torque-rate use) of Ruckig's stop from ``state``."""
    import ruckig
    otg, trajectory = ruckig.Ruckig(robot.dofs), ruckig.Trajectory(robot.dofs)
    inp = ruckig_input(robot.limits, dict(q=state.q, dq=state.dq, ddq=state.ddq))
    otg.calculate(inp, trajectory)
    return trajectory.duration, torque_rate_use(trajectory, state.M, robot.limits.dtau_max)


def model_ratios(robot, plan) -> tuple:
    """(largest bounded torque / its bound, largest |rate of the rate-limited torque| / dtau_max)
    of ``plan`` with the robot's model on the GRID_STEP grid, rest included."""
    from modalbrake.plan_torques import plan_torques

    L = robot.limits
    torques = plan_torques(robot, plan, np.append(np.arange(0.0, plan.duration, GRID_STEP), plan.duration))
    b = torques.bounded
    return (float(np.max(np.where(b >= 0, b / L.tau_max, b / L.tau_min))),
            float(np.max(np.abs(torques.rate) / L.dtau_max)))


def optimal_stops(robot, states, indices, args, torque_bounds: str, key: str, cache: Optional[Path]) -> tuple:
    """(T, clean): the NLP's duration per state (NaN where it failed) and whether its stop
    has no flag. ``cache`` keeps them by each state's index in the seeded sequence under
    ``key`` (the setting, seed, ddq mode, intervals and torque bounds): the states it
    holds are read from it, the others solved and added."""
    from modalbrake.optimal import solve_many

    known = {}
    if cache is not None and cache.exists():
        cached = np.load(cache)
        if "indices" in cached and str(cached["key"]) == key:
            known = {int(i): (float(T), bool(c)) for i, T, c in zip(cached["indices"], cached["T"], cached["clean"])}
    missing = [k for k, i in enumerate(indices) if i not in known]
    print(f"NLP: {len(indices) - len(missing)} of {len(indices)} states from {cache}" if cache is not None and known
          else f"NLP: {len(missing)} states to solve", flush=True)
    if missing:
        started = time.perf_counter()
        stops = solve_many(robot, [states[k] for k in missing], args.intervals, workers=args.workers,
                           torque_bounds=torque_bounds, ipopt_options={"max_wall_time": args.nlp_seconds})
        for k, stop in zip(missing, stops):
            known[indices[k]] = (stop.duration if stop.success else np.nan, stop.success and not stop.flags)
        flags = sorted({f for stop in stops for f in stop.flags})
        solved = [stop for stop in stops if stop.success]
        print(f"NLP batch {time.perf_counter() - started:.1f} s wall; {len(solved)} of {len(stops)} solved; "
              f"{sum(bool(stop.flags) for stop in solved)} solved stops flagged ({', '.join(flags) or 'none'})",
              flush=True)
        if cache is not None:
            order = sorted(known)
            cache.parent.mkdir(parents=True, exist_ok=True)
            np.savez(cache, key=np.array(key), indices=np.array(order), T=np.array([known[i][0] for i in order]),
                     clean=np.array([known[i][1] for i in order]))
    T = np.array([known[i][0] for i in indices])
    return T, np.array([known[i][1] for i in indices])


def measure(s: Setting, args, torque_bounds: str, cache: Optional[Path]) -> SettingResult:
    """Every method's attainment (and, for MODEL_METHODS, flags and model ratios) on setting ``s``."""
    import modalbrake as mb

    robot = s.build()
    states, indices = admitted_states(robot, s.states, args.seed, args.ddq)
    redrawn = indices[-1] + 1 - len(indices)
    print(f"\n== {s.label}, payload {s.payload_label}: {robot.dofs} joints, torque interface "
          f"{robot.limits.torque_interface!r}; {s.states} seeded states (seed {args.seed}, ddq {args.ddq}; "
          f"{redrawn} redrawn: n or the trigger torque beyond the torque bounds), NLP N = {args.intervals}, "
          f"torque bounds {torque_bounds!r}", flush=True)
    key = f"{s.robot}|{s.moving_joints}|{s.payload}|{args.seed}|{args.ddq}|{args.intervals}|{torque_bounds}"
    T_all, clean_all = optimal_stops(robot, states, indices, args, torque_bounds, key, cache)
    solved = [i for i in range(len(states)) if np.isfinite(T_all[i])]
    T_opt, clean = T_all[solved], clean_all[solved]

    rows = []
    for method in mb.METHODS:
        planner = mb.BrakePlanner(robot.limits, method)
        plans = [robot.plan(planner, states[i]) for i in solved]
        row = MethodRow(method, T_opt / np.array([p.duration for p in plans]))
        if method in MODEL_METHODS:
            critical = [getattr(p.core, "critical", False) for p in plans]  # a direct plan's core has none
            row.entry_share = np.array([p.core.knot_times[1] / p.duration if c else np.nan
                                        for p, c in zip(plans, critical)])
            row.flagged = np.array([bool(p.flags) for p in plans])
            row.flagged_clean = int(np.count_nonzero(row.flagged & clean))
            ratios = np.array([model_ratios(robot, p) for p in progress(plans, len(plans), f"{method} on the model")])
            row.torque_ratio, row.rate_ratio = ratios[:, 0], ratios[:, 1]
            flags = sorted({f for p in plans for f in p.flags})
            if flags:
                print(f"{method}: flags {', '.join(flags)}")
        rows.append(row)
    rows += frozen_rows(states, solved, T_opt, robot, args)
    ruck = [ruckig_stop(robot, states[i]) for i in solved]
    rows.append(MethodRow("Ruckig", T_opt / np.array([d for d, _ in ruck]), rate_use=np.array([u for _, u in ruck])))
    result = SettingResult(s, robot.dofs, robot.limits.torque_interface, np.array(indices)[solved], redrawn,
                           len(states) - len(solved), int(np.count_nonzero(~clean)), rows)
    print_setting(result)
    if args.losses:
        print_losses(result, "critical")
    return result


def frozen_rows(states, solved, T_opt, robot, args) -> list:
    """The --frozen-lp and --critical-first rows (frozen M, n at the trigger)."""
    import modalbrake as mb
    from modalbrake.sweep import map_jobs

    rows = []
    if args.losses:
        critical = mb.BrakePlanner(robot.limits, "critical")
        rows.append(MethodRow(FROZEN_CRITICAL, T_opt / np.array([critical.plan(states[i]).duration for i in solved]),
                              frozen=True))
    if args.frozen_lp > 0:
        from .prototypes.frozen_lp import min_stop_time_job
        direct = mb.BrakePlanner(robot.limits, "direct")
        jobs = [(states[i], robot.limits, args.frozen_lp, 1.05 * direct.plan(states[i]).duration) for i in solved]
        T_lp = np.array(map_jobs(min_stop_time_job, jobs, workers=args.workers,
                                 description=f"frozen-M LP (K={args.frozen_lp})"))
        rows.append(MethodRow(f"frozen LP {args.frozen_lp}", T_opt / T_lp, frozen=True))
    if args.critical_first:
        from .prototypes.critical_first import stop_time_job
        T_cf = np.array(map_jobs(stop_time_job, [(states[i], robot.limits) for i in solved], workers=args.workers,
                                 description="critical-first prototype"))
        direct = mb.BrakePlanner(robot.limits, "direct")
        T_direct = np.array([direct.plan(states[i]).duration for i in solved])
        print(f"critical-first prototype: a stop found for {np.mean(np.isfinite(T_cf)):.1%} of the states; "
              f"shorter than direct (frozen M) on {np.mean(T_cf < T_direct):.1%}")
        rows.append(MethodRow("crit.-first", T_opt / np.fmin(T_cf, T_direct), frozen=True))
    return rows


def cache_path(base: Optional[Path], s: Setting, many: bool) -> Optional[Path]:
    """``base``, or for more than one setting one file per setting beside it."""
    if base is None or not many:
        return base
    joints = "" if s.moving_joints is None else "-" + "".join(map(str, s.moving_joints))
    return base.with_name(f"{base.stem}-{s.robot}{joints}-{s.payload:g}kg{base.suffix}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--states", type=int, default=200, help="states per robot and payload")
    p.add_argument("--panda-3dof-states", type=int, default=200, help="with --sweep: states of the 3-DoF Panda")
    p.add_argument("--intervals", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--ddq", choices=("along", "free", "zero"), default="along")
    p.add_argument("--robot", default=None, help="a modalbrake.catalogue name (default: the 3-DoF Panda study)")
    p.add_argument("--moving-joints", default=None, metavar="1,2,4",
                   help="with --robot: the moving joints (default every arm joint)")
    p.add_argument("--payload", type=float, default=0.0, metavar="KG", help="with --robot: payload mass [kg]")
    p.add_argument("--sweep", action="store_true",
                   help="every catalogue arm (the Panda on joints 1, 2, 4 and on all 7) at 0 and 3 kg")
    p.add_argument("--torque-bounds", choices=TORQUE_BOUNDS, default=None,
                   help="the NLP's torque limits: 'trigger' (n frozen at the trigger, the rate of M ddq: what "
                        "the planners hold without a model; the default of the 3-DoF study) or 'along' (the "
                        "actuator torque M ddq + n along the stop and its rate in the robot's torque interface: "
                        "what robot.plan's direct and critical stops hold; the default with --robot or --sweep)")
    p.add_argument("--frozen-lp", type=int, default=0, metavar="K",
                   help="also the frozen-M LP bound with K jerk intervals (0: off)")
    p.add_argument("--critical-first", action="store_true",
                   help="also the critical-joint-first prototype (critical_first.py), the shorter of it and direct")
    p.add_argument("--losses", action="store_true",
                   help="add critical with M frozen and list the states below 97 %% with every frozen-M row")
    p.add_argument("--nlp-seconds", type=float, default=60.0,
                   help="IPOPT's wall-time limit per state [s]: a state it does not solve by then counts as failed")
    p.add_argument("--nlp-cache", type=Path, default=None, metavar="FILE.npz",
                   help="keep the NLP's durations here (with --sweep: one file per setting beside it) and reuse "
                        "them while the states are the same (comparing planner changes then takes seconds)")
    args = p.parse_args()
    if args.sweep and args.robot is not None:
        p.error("--sweep runs every robot: give --robot or --sweep, not both")
    if args.robot is None and (args.moving_joints is not None or args.payload != 0.0):
        p.error("--moving-joints and --payload go with --robot")
    if min(args.states, args.panda_3dof_states) < 1:
        p.error("state counts must be positive")

    if args.sweep:
        settings = sweep(args.states, args.panda_3dof_states)
    elif args.robot is not None:
        joints = None if args.moving_joints is None else [int(j) for j in args.moving_joints.split(",")]
        try:
            settings = [setting(args.robot, joints, args.payload, args.states)]
        except ValueError as error:
            p.error(str(error))
    else:
        settings = [setting(*DEFAULT_SETTING, 0.0, args.states)]
    torque_bounds = args.torque_bounds or ("along" if args.sweep or args.robot is not None else "trigger")

    started = time.perf_counter()
    results = []
    for k, s in enumerate(settings, 1):
        print(f"\n[{time.perf_counter() - started:7.1f} s] setting {k} of {len(settings)}", flush=True)
        results.append(measure(s, args, torque_bounds, cache_path(args.nlp_cache, s, len(settings) > 1)))
    print("\nattainment = T_optimal / T_method over the solved states; above 1 means shorter than the optimum "
          "(possible only by breaking a limit the NLP keeps).")
    print(f"Target: >= {TARGET:.0%} on >= 95 % of the states (the 5th percentile >= {TARGET:.2f}).")
    if len(results) > 1 or args.robot is not None:
        print_summary(results)
    print(f"\n{time.perf_counter() - started:.0f} s in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
