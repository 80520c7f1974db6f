#!/usr/bin/env python3
"""Benchmark of the modal decomposition and modal limits: C++ core, Python binding, SciPy SLSQP.

One command (see bench/README.md)::

    PYTHONPATH=python python -m bench.modal_limits [--states 1000] [--repeats 20] [--slsqp-states 50]

Steps: draw seeded random Panda states (7-DoF, and the paper's 3-DoF robot with joints
1, 2, 4 moving): q uniform within the position limits, dq uniform within 80 % of the
velocity limits, M, Mdot and n = C dq + g from the robot model. Write them to a text
file, configure and build the C++ benchmark with CMake, run it, then time SciPy SLSQP on
the acceleration-box program of the "optimized" method for the first states,

    max sum_i log b_i   s.t.   [|Q| diag(m); |Q|] b <= [min(tau_max - n, n - tau_min); ddq_max],

check that SLSQP and the core agree on its optimum, time the binding call
``mb.modal_limits``, and print everything side by side. Nothing asserts on time.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from .common import (METHODS, add_build_args, begin, by_operation, draw_blocks, print_header, progress, run_cpp,
                     states_and_executable, warn_failures)


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--states", type=int, default=1000, help="random states per robot (C++ part)")
    p.add_argument("--repeats", type=int, default=20, help="timed calls per state (C++ part)")
    p.add_argument("--slsqp-states", type=int, default=50, help="states per robot solved by SLSQP")
    p.add_argument("--slsqp-ftol", type=float, default=1e-9, help="SLSQP ftol (SciPy default 1e-6)")
    p.add_argument("--binding-states", type=int, default=200, help="states per robot for the binding timing")
    p.add_argument("--binding-repeats", type=int, default=5, help="timed binding calls per state")
    p.add_argument("--ddq-fraction", type=float, default=0.0,
                   help="ddq uniform within this fraction of ddq_max (enters the orthant method only)")
    add_build_args(p, "bench_modal_limits")
    args = p.parse_args()
    if min(args.states, args.repeats, args.binding_states, args.binding_repeats) < 1 or args.slsqp_states < 0:
        p.error("counts must be positive")
    return args


def check_limits(robot):
    """Refuses a state on which a method of ``mb.modal_limits`` fails."""
    import modalbrake as mb
    L = robot.limits

    def check(s: dict) -> None:
        for method in METHODS:
            mb.modal_limits(s["M"], L, method, Mdot=s["Mdot"], dq=s["dq"], ddq=s["ddq"], n=s["n"])

    return check


# ---------------------------------------------------------------------------------------
# SciPy SLSQP and the binding

def acceleration_program(state: dict, limits) -> tuple[np.ndarray, np.ndarray]:
    """A, c of the optimized method's acceleration box, with the core's decomposition."""
    import modalbrake as mb
    Q, m = mb.modal_decomposition(state["M"])
    absQ = np.abs(Q)
    A = np.vstack([absQ * m, absQ])
    c = np.concatenate([np.minimum(limits.tau_max - state["n"], state["n"] - limits.tau_min), limits.ddq_max])
    return A, c


def slsqp(A: np.ndarray, c: np.ndarray, ftol: float) -> tuple[np.ndarray, float, int]:
    """max sum log b s.t. A b <= c with SciPy SLSQP, analytic gradients, feasible start.

    Rows are divided by c (the same feasible set; SLSQP's constraint tolerance is then
    relative). Returns b, the wall time of ``minimize`` [s] and its iteration count.
    """
    from scipy.optimize import minimize
    An = A / c[:, None]
    n = A.shape[1]
    x0 = np.full(n, 0.5 / An.sum(axis=1).max())  # strictly inside, as the core starts
    constraint = {"type": "ineq", "fun": lambda b: 1.0 - An @ b, "jac": lambda b: -An}
    t0 = time.perf_counter()
    res = minimize(lambda b: -np.sum(np.log(b)), x0, jac=lambda b: -1.0 / b, method="SLSQP",
                   constraints=[constraint], bounds=[(1e-12, None)] * n, options={"ftol": ftol, "maxiter": 500})
    elapsed = time.perf_counter() - t0
    if not res.success:
        raise RuntimeError(f"SLSQP failed: {res.message}")
    return res.x, elapsed, int(res.nit)


def time_binding(robot, states: list[dict], repeats: int) -> dict[str, float]:
    """Median wall time [us] of ``mb.modal_limits`` per method (decomposition included)."""
    import modalbrake as mb
    L = robot.limits
    medians = {}
    for method in METHODS:
        samples = []
        for _ in range(repeats):
            for s in states:
                t0 = time.perf_counter()
                mb.modal_limits(s["M"], L, method, Mdot=s["Mdot"], dq=s["dq"], ddq=s["ddq"], n=s["n"])
                samples.append(time.perf_counter() - t0)
        medians[method] = 1e6 * float(np.median(samples))
    return medians


# ---------------------------------------------------------------------------------------

def main() -> None:
    args = parse_args()
    import scipy

    phase = begin("modal-limits", f"SciPy {scipy.__version__}",
                  f"states per robot {args.states} (seed {args.seed}), {args.repeats} C++ repeats per state; "
                  f"SLSQP on the first {args.slsqp_states} (ftol {args.slsqp_ftol:g}); binding on the first "
                  f"{min(args.binding_states, args.states)} x {args.binding_repeats}; ddq within "
                  f"{100 * args.ddq_fraction:g} % of ddq_max")
    phase("drawing states")
    blocks = draw_blocks(args.states, args.seed, args.ddq_fraction, check_limits)

    states_file, exe = states_and_executable(args, phase, blocks, "states.txt", "bench_modal_limits")

    print("\n-- C++ (bench_modal_limits) --")
    cpp_rows, cpp_states = run_cpp(exe, states_file, args.repeats, args.build_dir / "cpp_summary.csv",
                                   args.build_dir / "cpp_per_state.csv")
    cpp = by_operation(cpp_rows)
    core_logvol = {}
    for r in cpp_states:
        core_logvol.setdefault(int(r["dofs"]), []).append(float(r["logvol_optimized"]))

    slsqp_median, slsqp_iters, agreement, binding = {}, {}, {}, {}
    for robot, states in blocks:
        phase(f"SLSQP, {robot.dofs}-DoF")
        dofs = robot.dofs
        times, iters, diffs = [], [], []
        subset = states[:args.slsqp_states]
        for i, s in progress(enumerate(subset), len(subset), f"SLSQP {dofs}-DoF"):
            A, c = acceleration_program(s, robot.limits)
            b, elapsed, nit = slsqp(A, c, args.slsqp_ftol)
            violation = max(0.0, float(np.max(A @ b / c - 1.0)))
            times.append(elapsed)
            iters.append(nit)
            diffs.append((float(np.sum(np.log(b))) - core_logvol[dofs][i], violation))
        if times:
            slsqp_median[dofs] = 1e6 * float(np.median(times))
            slsqp_iters[dofs] = (float(np.mean(iters)), max(iters))
            agreement[dofs] = (max(abs(d) for d, _ in diffs), max(v for _, v in diffs))
        phase(f"timing the binding, {dofs}-DoF")
        binding[dofs] = time_binding(robot, states[:args.binding_states], args.binding_repeats)

    phase("done")
    print("\n-- Side by side (times in us; C++ fixed-size instantiation, per call) --")
    print("C++ rows: decomposition alone, or decomposition + all three limit boxes (velocity, "
          "acceleration, jerk).\n'accel box only' is the one program SLSQP solves (box fill + "
          "interior point, decomposition not included).")
    header = (f"{'n':>2} {'operation':<22} {'C++ median':>10} {'p99':>8} {'worst':>8} {'dyn. median':>11} "
              f"{'binding':>8} {'SLSQP':>8} {'SLSQP/C++':>10}")
    print_header(header)
    for robot, _ in blocks:
        dofs = robot.dofs
        for op, label, method in (("decomposition", "decomposition", None),
                                  ("decomp+conservative", "+ conservative", "conservative"),
                                  ("decomp+optimized", "+ optimized", "optimized"),
                                  ("decomp+orthant", "+ orthant", "orthant"),
                                  ("accel-box-only", "accel box only (opt.)", None)):
            r = cpp[(dofs, "fixed", op)]
            d = cpp[(dofs, "dynamic", op)]
            median = float(r["median_us"])
            bind = f"{binding[dofs][method]:8.1f}" if method else f"{'-':>8}"
            compare = op in ("decomp+optimized", "accel-box-only") and dofs in slsqp_median
            sl = f"{slsqp_median[dofs]:8.0f}" if compare else f"{'-':>8}"
            ratio = f"{slsqp_median[dofs] / median:9.0f}x" if compare else f"{'-':>10}"
            print(f"{dofs:>2} {label:<22} {median:10.2f} {float(r['p99_us']):8.2f} "
                  f"{float(r['worst_state_us']):8.2f} {float(d['median_us']):11.2f} {bind} {sl} {ratio}")
    print("p99 over all calls; worst = slowest state (its median over the repeats); dyn. = "
          "Eigen::Dynamic instantiation;\nbinding = mb.modal_limits from Python (numpy in, "
          "dataclass out, decomposition included); SLSQP = scipy.optimize.minimize wall time.")

    print()
    for dofs in sorted(slsqp_median, reverse=True):
        it_mean, it_max = slsqp_iters[dofs]
        r = cpp[(dofs, "fixed", "accel-box-only")]
        print(f"{dofs}-DoF: SLSQP vs core log-volume sum log b, max |difference| {agreement[dofs][0]:.1e} over "
              f"{min(args.slsqp_states, args.states)} states (SLSQP max constraint violation "
              f"{agreement[dofs][1]:.1e}); iterations SLSQP {it_mean:.1f} (<= {it_max}), core "
              f"{float(r['iterations_mean']):.1f} (<= {r['iterations_max']})")
    r7 = cpp.get((7, "fixed", "decomp+optimized"))
    if r7:
        median = float(r7["median_us"])
        line = f"Target: optimized limits n = 7 median {median:.1f} us (target <= 50 us)"
        if 7 in slsqp_median:
            line += (f"; SLSQP / core {slsqp_median[7] / median:.0f}x for the full call, "
                     f"{slsqp_median[7] / float(cpp[(7, 'fixed', 'accel-box-only')]['median_us']):.0f}x "
                     f"for the same program (target >= 500x)")
        print(line)
    warn_failures(cpp_rows)


if __name__ == "__main__":
    main()
