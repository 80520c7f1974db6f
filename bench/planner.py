#!/usr/bin/env python3
"""Benchmark of the whole braking plan: C++ ModalPlanner beside Ruckig's velocity-interface stop.

One command (see bench/README.md)::

    PYTHONPATH=python python -m bench.planner [--states 1000] [--repeats 20] [--ruckig-repeats 5]

Steps: draw seeded random Panda states (7-DoF, and the paper's 3-DoF robot with joints
1, 2, 4 moving): q uniform within the position limits, dq uniform within 80 % of the
velocity limits, ddq = 0 (or uniform within ``--ddq-fraction`` of ddq_max), M, Mdot and
n = C dq + g from the robot model. Write them to a text file, configure and build the C++
benchmark ``bench_planner`` with CMake and run it (ModalPlanner<N>::plan per call for
N = 3 / 7 and Eigen::Dynamic, every method, and BrakePlan::sample). Then, in the same run,
plan the same stops with Ruckig (velocity interface, target velocity and acceleration 0,
the robot's velocity, acceleration and jerk limits, time synchronisation), time
``otg.calculate`` from Python, and check Ruckig's trajectory against the torque-rate
limit, max |M(q0) dddq(t)| / dtau_max sampled every 1 ms with M frozen (Ruckig knows no
dynamics). The C++ run and Ruckig's calls take turns, --rounds times, and each ratio to
Ruckig is the median of the rounds' own (bench/README.md). Print everything side by side.
Nothing asserts on time.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from .common import (PLAN_METHODS as METHODS, begin, by_operation, draw_blocks, over_rounds, print_header, progress,
                     ratio_over_rounds, round_medians_us, round_share, run_cpp, states_and_executable, timing_arguments,
                     warn_failures)
from .ruckig_peer import CHECK_STEP, ruckig_stop_inputs, ruckig_version, torque_rate_use



def parse_args() -> argparse.Namespace:
    p, parse = timing_arguments(__doc__, "bench_planner", "--ruckig-repeats", 5,
                                "timed Ruckig calls per state (from Python)")
    p.add_argument("--ddq-fraction", type=float, default=0.0,
                   help="ddq uniform within this fraction of ddq_max (default 0: braking from constant velocity)")
    args = parse()
    if not 0.0 <= args.ddq_fraction < 1.0:
        p.error("--ddq-fraction must be in [0, 1)")
    return args




def check_plans(robot):
    """Refuses a state that a method's ``BrakePlanner`` does not plan."""
    import modalbrake as mb
    planners = [mb.BrakePlanner(robot.limits, method) for method in METHODS]

    def check(s: dict) -> None:
        state = mb.BrakeState(**s)
        for planner in planners:
            planner.plan(state)

    return check


# ---------------------------------------------------------------------------------------
# Ruckig

def ruckig_calls(robot, states: list[dict], repeats: int) -> tuple[np.ndarray, int]:
    """Times ``otg.calculate`` per call from Python: seconds [state, repeat], and the
    count of failed calls."""
    import ruckig
    n = robot.dofs
    inputs, ok = ruckig_stop_inputs(robot.limits, states)
    otg, trajectory = ruckig.Ruckig(n), ruckig.Trajectory(n)
    for inp in inputs:  # warm-up
        otg.calculate(inp, trajectory)
    calls = np.empty((len(states), repeats))
    failures = 0
    for r in progress(range(repeats), repeats, f"Ruckig calculate {n}-DoF, repeats"):
        for i, inp in enumerate(inputs):
            t0 = time.perf_counter()
            result = otg.calculate(inp, trajectory)
            calls[i, r] = time.perf_counter() - t0
            failures += result not in ok
    return calls, failures


def run_ruckig(robot, states: list[dict], calls: np.ndarray, failures: int) -> dict:
    """The statistics of Ruckig's ``calls`` [state, repeat] (ruckig_calls), Ruckig's own C++
    calculation time via ``update``, and the check of every stop: duration, torque-rate use."""
    import ruckig
    L = robot.limits
    n = robot.dofs
    repeats = calls.shape[1]
    inputs, ok = ruckig_stop_inputs(L, states)
    otg = ruckig.Ruckig(n)
    count = len(states)

    # Ruckig's own measurement (std::chrono inside the C++ update(), no Python call overhead).
    own = []
    otg_update, output = ruckig.Ruckig(n, CHECK_STEP), ruckig.OutputParameter(n)
    for r in range(repeats):
        for inp in inputs:
            otg_update.update(inp, output)  # the inputs alternate, so every call recalculates
            if output.new_calculation:
                own.append(output.calculation_duration)

    durations, use = np.empty(count), np.empty(count)
    for i, (inp, s) in progress(enumerate(zip(inputs, states)), count, f"Ruckig stops {n}-DoF, torque-rate check"):
        tr = ruckig.Trajectory(n)
        if otg.calculate(inp, tr) not in ok:
            durations[i] = use[i] = np.nan
            continue
        durations[i] = tr.duration
        use[i] = torque_rate_use(tr, s["M"], L.dtau_max)

    us = 1e6 * calls
    return dict(median=float(np.median(us)), p99=float(np.percentile(us, 99, method="inverted_cdf")),
                worst_state=float(np.max(np.median(us, axis=1))), max_call=float(np.max(us)),
                own_median=float(np.median(own)) if own else float("nan"), own_max=max(own, default=float("nan")),
                failures=failures, durations=durations, torque_rate=use)


# ---------------------------------------------------------------------------------------

def main() -> None:
    args = parse_args()
    import modalbrake as mb

    phase = begin("planner", f"Ruckig {ruckig_version()}",
                  f"states per robot {args.states} (seed {args.seed}), {args.repeats} C++ repeats per state, "
                  f"{args.ruckig_repeats} Ruckig repeats per state; ddq within {100 * args.ddq_fraction:g} % of ddq_max")
    phase("drawing states")
    blocks = draw_blocks(args.states, args.seed, args.ddq_fraction, check_plans)

    states_file, exe = states_and_executable(args, phase, blocks, "planner_states.txt", "bench_planner")

    # The C++ timing and Ruckig's in turn, so that a slow spell of the machine slows both.
    print(f"\n-- C++ (bench_planner), the first of {args.rounds} rounds --")
    rounds_cpp, rounds_ruckig = [], {robot.dofs: [] for robot, _ in blocks}
    for k in range(args.rounds):
        phase(f"round {k + 1} of {args.rounds}: bench_planner")
        cpp_rows, cpp_states = run_cpp(exe, states_file, round_share(args.repeats, args.rounds),
                                       args.build_dir / "planner_summary.csv",
                                       args.build_dir / "planner_per_state.csv", echo=k == 0)
        rounds_cpp.append(cpp_rows)
        for robot, states in blocks:
            phase(f"round {k + 1} of {args.rounds}: Ruckig, {robot.dofs}-DoF")
            rounds_ruckig[robot.dofs].append(ruckig_calls(robot, states, round_share(args.ruckig_repeats,
                                                                                    args.rounds)))
    cpp_rows = over_rounds(rounds_cpp)
    cpp = by_operation(cpp_rows)
    per_round = [by_operation(rows) for rows in rounds_cpp]
    per = {}  # (dofs, method) -> dict of arrays over states
    for r in cpp_states:
        d = per.setdefault((int(r["dofs"]), r["method"]), dict(duration=[], dtau=[], flags=[], used=[], code=[]))
        d["duration"].append(float(r["duration"]))
        d["dtau"].append(float(r["dtau_ratio"]))
        d["flags"].append(int(r["flags"]))
        d["used"].append(r["method_used"])
        d["code"].append(int(r["code"]))
    per = {k: {name: np.array(v) for name, v in d.items()} for k, d in per.items()}

    ruck = {}
    for robot, states in blocks:
        phase(f"Ruckig, {robot.dofs}-DoF: its own time and its stops")
        rounds = rounds_ruckig[robot.dofs]
        ruck[robot.dofs] = run_ruckig(robot, states, np.hstack([c for c, _ in rounds]), sum(f for _, f in rounds))
        ruck[robot.dofs]["round_medians"] = round_medians_us(c for c, _ in rounds)
    phase("done")

    def per_round_us(dofs: int, method: str, column: str) -> list[float]:
        """The C++ plan's ``column`` in each round."""
        return [float(r[(dofs, "fixed", f"plan/{method}")][column]) for r in per_round]

    def x_ruckig(dofs: int, method: str, column: str) -> float:
        """The median over the rounds of the C++ plan's ``column`` over Ruckig's median call."""
        return ratio_over_rounds(per_round_us(dofs, method, column), ruck[dofs]["round_medians"])

    print("\n-- Side by side (C++ fixed-size instantiation; times in us, stop durations in ms) --")
    print("plan = ModalPlanner<N>::plan, the whole plan (validation, decomposition, limits, profiles, "
          "synchronisation).\nRuckig = otg.calculate from Python (velocity interface, target velocity 0), "
          "Python call overhead included.\ndtau use = max_t max_j |M(q0) dddq(t)|_j / dtau_max_j, sampled "
          "every 1 ms, median over states (> 1: the torque-rate limit is broken).\n"
          f"Times: the median over {args.rounds} rounds; x R = the C++ median's and slowest state's ratio to Ruckig's "
          "median call, each round's in turn, the median over the rounds.")
    header = (f"{'n':>2} {'method':<13} {'median':>7} {'p99':>7} {'worst':>7} {'T med':>7} "
              f"{'Ruckig':>7} {'T_R med':>7} {'T_R/T':>6} {'dtau use':>8} {'Ruckig':>7} {'x R':>6} {'x R':>6}")
    print(f"{'':16} {'--- C++ plan [us] ---':^23} {'[ms]':>7} {'[us]':>7} {'[ms]':>7} {'med':>6} "
          f"{'method':>8} {'dtau':>7} {'med':>6} {'worst':>6}")
    print_header(header)
    for robot, _ in blocks:
        dofs = robot.dofs
        R = ruck[dofs]
        for method in METHODS:
            r = cpp[(dofs, "fixed", f"plan/{method}")]
            d = per[(dofs, method)]
            ratio = R["durations"] / d["duration"]
            print(f"{dofs:>2} {method:<13} {float(r['median_us']):7.2f} {float(r['p99_us']):7.2f} "
                  f"{float(r['worst_state_us']):7.2f} {1e3 * np.nanmedian(d['duration']):7.1f} "
                  f"{R['median']:7.2f} {1e3 * np.nanmedian(R['durations']):7.1f} {np.nanmedian(ratio):6.3f} "
                  f"{np.nanmedian(d['dtau']):8.3f} {np.nanmedian(R['torque_rate']):7.2f} "
                  f"{x_ruckig(dofs, method, 'median_us'):6.2f} {x_ruckig(dofs, method, 'worst_state_us'):6.2f}")
    print("worst = slowest state (its median over the repeats); T med = median planned stop duration; "
          "T_R/T med = median over states of T_ruckig / T_method.")
    for robot, _ in blocks:
        peer = ruck[robot.dofs]["round_medians"]
        medians = ", ".join(f"{m:.2f}" for m in peer)
        ratios = ", ".join(f"{c / m:.1f}" for c, m in zip(per_round_us(robot.dofs, "critical", "median_us"), peer))
        print(f"{robot.dofs}-DoF rounds: Ruckig's median call {medians} us; critical / Ruckig {ratios}")

    print("\n-- Details --")
    header = (f"{'n':>2} {'operation':<18} {'median':>7} {'p99':>7} {'worst':>7} {'max-call':>8} "
              f"{'dyn.med':>7} {'dyn.worst':>9} {'T max':>7} {'dtau max':>8} {'flagged':>7}")
    print_header(header)
    for robot, states in blocks:
        dofs = robot.dofs
        for method in (*METHODS, None):
            op = f"plan/{method}" if method else "sample"
            r, dyn = cpp[(dofs, "fixed", op)], cpp[(dofs, "dynamic", op)]
            if method:
                d = per[(dofs, method)]
                extra = (f"{1e3 * np.nanmax(d['duration']):7.1f} {np.nanmax(d['dtau']):8.3f} "
                         f"{np.count_nonzero(d['flags']):7d}")
            else:
                extra = f"{'-':>7} {'-':>8} {'-':>7}"
            print(f"{dofs:>2} {op:<18} {float(r['median_us']):7.2f} {float(r['p99_us']):7.2f} "
                  f"{float(r['worst_state_us']):7.2f} {float(r['max_call_us']):8.2f} {float(dyn['median_us']):7.2f} "
                  f"{float(dyn['worst_state_us']):9.2f} {extra}")
        R = ruck[dofs]
        print(f"{dofs:>2} {'Ruckig (Python)':<18} {R['median']:7.2f} {R['p99']:7.2f} {R['worst_state']:7.2f} "
              f"{R['max_call']:8.2f} {'-':>7} {'-':>9} {1e3 * np.nanmax(R['durations']):7.1f} "
              f"{np.nanmax(R['torque_rate']):8.2f} {'-':>7}")
    print("max-call = slowest single call (OS jitter included); dyn. = Eigen::Dynamic instantiation; "
          "T max = longest planned stop [ms];\ndtau max = largest torque-rate use over the states; flagged = "
          "plans with any PlanFlag set (see below). sample = BrakePlan::sample(t), t spread over the stop.")

    print()
    for robot, states in blocks:
        dofs = robot.dofs
        R = ruck[dofs]
        above = np.count_nonzero(R["torque_rate"] > 1.0)
        q = np.nanpercentile(R["torque_rate"], [5, 50, 95])
        print(f"{dofs}-DoF Ruckig: C++ calculation time (Ruckig's own OutputParameter.calculation_duration "
              f"via update) median {R['own_median']:.2f} us, max {R['own_max']:.2f} us; torque-rate use "
              f"p5/median/p95 {q[0]:.2f}/{q[1]:.2f}/{q[2]:.2f}, above the limit in {above}/{len(states)} "
              f"states; {R['failures']} failed calls")
        for method in METHODS:
            d = per[(dofs, method)]
            counts = {name: int(np.count_nonzero(d["flags"] & bit)) for name, bit in mb.FLAGS.items()}
            flags = ", ".join(f"{name} {c}" for name, c in counts.items() if c) or "none"
            refused = int(np.count_nonzero(d["code"] != 0))
            print(f"{dofs}-DoF {method}: flags: {flags}; refused {refused}")
    r7 = [(m, cpp.get((7, "fixed", f"plan/{m}"))) for m in METHODS]
    if all(r for _, r in r7):
        parts = [f"{m} {float(r['median_us']):.1f} / {float(r['worst_state_us']):.1f} / {float(r['max_call_us']):.1f}"
                 for m, r in r7]
        print("Target: n = 7 plan median <= 20 us, worst case <= 100 us. Measured median / worst state / "
              "max call [us]: " + "; ".join(parts))
    warn_failures(cpp_rows)


if __name__ == "__main__":
    main()
