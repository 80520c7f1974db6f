#!/usr/bin/env python3
"""Benchmark of the model-checked critical-joint stop: C++ ModelPass beside robot.plan from
Python, the reference model pass in Python and Ruckig's stop, in one run.

One command (see bench/README.md)::

    PYTHONPATH=python python -m bench.model_stop [--states 1000] [--repeats 20] [--python-repeats 3]

Steps: draw seeded random Panda states (7-DoF, and the study's 3-DoF robot with joints 1,
2, 4 moving; bench/common.py), write them to a text file, build and run
``bench_model_stop`` (ModelPass::plan of the critical stop with the C++ Pinocchio model at
every instant of every pass, timed per call in C++, with planners of the robot's fixed
joint count and with the Eigen::Dynamic ones the binding uses). Then, in the
same process and on the same states: ``robot.plan(planner, state)`` (the dynamic-size C++
call through the binding, argument conversion included), the model pass written in Python on
pin (bench/prototypes/python_model_pass.py, the policy Robot.plan had in Python), and Ruckig's
velocity-interface stop (``otg.calculate`` from Python) as the yardstick that absolute
times on different machines are divided by (the C++ run, Ruckig's calls and robot.plan's
take turns, --rounds times, and each ratio is the median of the rounds' own). The model's
share of the stop is printed too: bench_model_stop counts the model evaluations of each
stop and times one evaluation side by side with the stops. Nothing asserts on time.
"""

from __future__ import annotations

import argparse
import csv
import io
import subprocess
import sys
import time

import numpy as np

from .common import (begin, draw_blocks, over_rounds, print_header, ratio_over_rounds, round_medians_us, round_share,
                     states_and_executable, timing_arguments)
from .prototypes import python_model_pass
from .ruckig_peer import ruckig_input, ruckig_version


def parse_args() -> argparse.Namespace:
    p, parse = timing_arguments(__doc__, "bench_model_stop", "--python-repeats", 3,
                                "timed robot.plan and Ruckig calls per state")
    p.add_argument("--reference-states", type=int, default=200,
                   help="states on which the Python reference model pass is timed (it takes ~10 ms a call)")
    return parse("reference_states")


def pin_dynamics(robot):
    """(M, Mdot, n, dn/dq dq, dn/d(dq)) from the Python model on pin, as robot.plan took them before."""
    def dynamics(q, dq):
        dn_dq, dn_dv = robot.nonlinear_effects_derivatives(q, dq)
        return robot.mass_matrix(q), robot.mass_matrix_dot(q, dq), None, dn_dq @ dq, dn_dv  # n: not needed
    return dynamics


def stats(seconds: np.ndarray) -> dict:
    """median and worst state (its median over the repeats) [us] of calls[state, repeat]."""
    us = 1e6 * seconds
    return dict(median=float(np.median(us)), worst=float(np.max(np.median(us, axis=1))))


def time_calls(call, items, repeats: int) -> np.ndarray:
    for item in items:  # warm-up
        call(item)
    times = np.empty((len(items), repeats))
    for r in range(repeats):
        for i, item in enumerate(items):
            t0 = time.perf_counter()
            call(item)
            times[i, r] = time.perf_counter() - t0
    return times


def main() -> None:
    args = parse_args()
    import modalbrake as mb
    from modalbrake.urdf_source import example_robot_data_file
    import ruckig

    phase = begin("model-checked stop", f"Ruckig {ruckig_version()}",
                  f"states per robot {args.states} (seed {args.seed}), {args.repeats} C++ repeats per state, "
                  f"{args.python_repeats} Python repeats per state, the Python reference on {args.reference_states} "
                  "states")
    phase("drawing states")
    blocks = draw_blocks(args.states, args.seed, 0.0, lambda robot: (lambda s: None))
    states_file, exe = states_and_executable(args, phase, blocks, "model_stop_states.txt", "bench_model_stop",
                                             "the core and the Pinocchio model: minutes")
    urdf = example_robot_data_file("panda_description/urdf/panda.urdf")

    def run_cpp_once(repeats: int) -> list[dict]:
        done = subprocess.run([str(exe), str(states_file), str(urdf), "--repeats", str(repeats)],
                              capture_output=True, text=True)
        sys.stderr.write(done.stderr)
        if done.returncode != 0:
            sys.exit(f"bench_model_stop failed ({done.returncode})")
        return list(csv.DictReader(io.StringIO(done.stdout)))

    planners = {robot.dofs: mb.BrakePlanner(robot.limits, "critical") for robot, _ in blocks}
    brake_states = {robot.dofs: [mb.BrakeState(**s) for s in states] for robot, states in blocks}
    # The C++ timing, Ruckig's and robot.plan's in turn: a slow spell of the machine slows all three.
    rounds_cpp = []
    rounds_ruckig, rounds_binding = ({robot.dofs: [] for robot, _ in blocks} for _ in range(2))
    python_share = round_share(args.python_repeats, args.rounds)
    for k in range(args.rounds):
        phase(f"round {k + 1} of {args.rounds}: bench_model_stop")
        rounds_cpp.append(run_cpp_once(round_share(args.repeats, args.rounds)))
        for robot, states in blocks:
            n = robot.dofs
            phase(f"round {k + 1} of {args.rounds}: Ruckig calculate and robot.plan, {n}-DoF")
            otg, trajectory = ruckig.Ruckig(n), ruckig.Trajectory(n)
            inputs = [ruckig_input(robot.limits, s) for s in states]
            rounds_ruckig[n].append(time_calls(lambda inp: otg.calculate(inp, trajectory), inputs, python_share))
            rounds_binding[n].append(time_calls(lambda s: robot.plan(planners[n], s), brake_states[n], python_share))
    cpp = {(int(r["dofs"]), r["size"]): r for r in over_rounds(rounds_cpp)}
    per_round = [{(int(r["dofs"]), r["size"]): r for r in rows} for rows in rounds_cpp]

    rows = {}
    for robot, states in blocks:
        n = robot.dofs
        phase(f"Python reference model pass, {n}-DoF")
        python = stats(time_calls(lambda s: python_model_pass.plan(pin_dynamics(robot), planners[n], s),
                                  brake_states[n][:args.reference_states], 1))
        ruck = stats(np.hstack(rounds_ruckig[n]))
        ruck["round_medians"] = round_medians_us(rounds_ruckig[n])
        rows[n] = dict(binding=stats(np.hstack(rounds_binding[n])), python=python, ruckig=ruck)
    phase("done")

    def x_ruckig(n: int, column: str) -> float:
        """The median over the rounds of the C++ stop's ``column`` over Ruckig's median call."""
        return ratio_over_rounds([float(r[n, "fixed"][column]) for r in per_round], rows[n]["ruckig"]["round_medians"])

    print("\n-- Model-checked critical stop (times in us, the median over the rounds; x = the median's and the slowest "
          "state's ratio to Ruckig's median calculate, each round's in turn, the median over the rounds) --")
    header = (f"{'n':>2} {'C++ med':>8} {'worst':>8} {'x med':>6} {'x worst':>7} {'calls':>5} {'dynamic':>8} "
              f"{'worst':>8} {'robot.plan':>10} {'worst':>8} {'Python ref':>10} {'worst':>8} {'Py/C++':>6} "
              f"{'Ruckig':>7} {'worst':>7}")
    print_header(header)
    for n in sorted(rows, reverse=True):
        c, d, r = cpp[n, "fixed"], cpp[n, "dynamic"], rows[n]
        med, worst = float(c["median_us"]), float(c["worst_state_us"])
        R = r["ruckig"]
        print(f"{n:>2} {med:8.1f} {worst:8.1f} {x_ruckig(n, 'median_us'):6.1f} {x_ruckig(n, 'worst_state_us'):7.1f} "
              f"{float(c['calls_mean']):5.2f} {float(d['median_us']):8.1f} {float(d['worst_state_us']):8.1f} "
              f"{r['binding']['median']:10.1f} {r['binding']['worst']:8.1f} "
              f"{r['python']['median']:10.0f} {r['python']['worst']:8.0f} {r['python']['median'] / med:6.0f} "
              f"{R['median']:7.2f} {R['worst']:7.2f}")
    print("C++ = ModelPass<N>::plan with CriticalPlanner<N> of the robot's joint count N in bench_model_stop "
          "(median over calls, worst = slowest state's median);\ncalls = planner calls per stop (mean); "
          "dynamic = the same with N = Eigen::Dynamic, as the binding plans; robot.plan = that from Python through "
          "the binding;\nPython ref = the model pass in Python on pin (prototypes/python_model_pass.py), median over "
          "its states; Py/C++ = its median over the C++ median;\nRuckig = otg.calculate from Python (velocity "
          "interface).")
    for n in sorted(rows, reverse=True):
        c, R = cpp[n, "fixed"], rows[n]["ruckig"]
        evaluations, one = float(c["evaluations_mean"]), float(c["evaluation_us"])
        print(f"Model, n = {n}: {evaluations:.1f} evaluations per stop (mean; at most {c['evaluations_max']}) x "
              f"{one:.2f} us each (median, at the states) = {evaluations * one:.0f} us, "
              f"about {evaluations * one / float(c['median_us']):.0%} of the median stop; "
              f"{evaluations * one / R['median']:.0f}x Ruckig alone")
    c7 = cpp.get((7, "fixed"))
    if c7:
        R = rows[7]["ruckig"]
        print(f"Target, n = 7: median <= 25x Ruckig (measured {x_ruckig(7, 'median_us'):.1f}x), "
              f"slowest state <= 75x (measured {x_ruckig(7, 'worst_state_us'):.1f}x), >= 20x faster "
              f"than the Python path (measured {rows[7]['python']['median'] / float(c7['median_us']):.0f}x)")


if __name__ == "__main__":
    main()
