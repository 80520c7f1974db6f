#!/usr/bin/env python3
"""Benchmark of the modal decomposition and modal limits: C++ core, Python binding, SciPy SLSQP.

One command (see bench/README.md)::

    PYTHONPATH=python python bench/modal_limits.py [--states 1000] [--repeats 20] [--slsqp-states 50]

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
import csv
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("conservative", "optimized", "orthant")
ROBOTS = ((7, None), (3, [1, 2, 4]))  # (dofs, moving joints of the Panda)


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
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--build-dir", type=Path, default=ROOT / "build" / "bench")
    p.add_argument("--no-build", action="store_true", help="use the bench_modal_limits already built")
    args = p.parse_args()
    if min(args.states, args.repeats, args.binding_states, args.binding_repeats) < 1 or args.slsqp_states < 0:
        p.error("counts must be positive")
    return args


def machine_context() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import scipy

    import modalbrake as mb
    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return (f"CPU: {cpu}; {os.cpu_count()} logical cores ({affinity} usable); load average {load}\n"
            f"{platform.system()} {platform.release()}; Python {platform.python_version()}, "
            f"NumPy {np.__version__}, SciPy {scipy.__version__}, modalbrake {mb.__version__}")


# ---------------------------------------------------------------------------------------
# States

def draw_states(robot, count: int, rng: np.random.Generator, ddq_fraction: float) -> tuple[list[dict], int]:
    """``count`` states for which every method succeeds; returns them and the number redrawn."""
    import modalbrake as mb
    L = robot.limits
    states, redrawn = [], 0
    while len(states) < count:
        q = rng.uniform(L.q_min, L.q_max)
        dq = rng.uniform(-0.8, 0.8, robot.dofs) * L.dq_max
        ddq = rng.uniform(-ddq_fraction, ddq_fraction, robot.dofs) * L.ddq_max
        s = dict(q=q, dq=dq, ddq=ddq, n=robot.nonlinear_effects(q, dq), M=robot.mass_matrix(q),
                 Mdot=robot.mass_matrix_dot(q, dq))
        try:
            for method in METHODS:
                mb.modal_limits(s["M"], L, method, Mdot=s["Mdot"], dq=dq, ddq=ddq, n=s["n"])
        except mb.ModalbrakeError:
            redrawn += 1
            continue
        states.append(s)
    return states, redrawn


def write_states(path: Path, blocks: list[tuple[object, list[dict]]]) -> None:
    """Text format read by bench_modal_limits.cpp: labelled rows, matrices row-major, %.17g."""
    def row(label, values):
        return label + " " + " ".join(f"{v:.17g}" for v in np.ravel(values)) + "\n"

    with open(path, "w") as f:
        f.write("modalbrake-bench-states 1\n")
        for robot, states in blocks:
            L = robot.limits
            f.write(f"block dofs {robot.dofs} states {len(states)}\n")
            for name in ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_min", "tau_max", "dtau_max"):
                f.write(row(name, getattr(L, name)))
            for i, s in enumerate(states):
                f.write(f"state {i}\n")
                for name in ("q", "dq", "ddq", "n", "M", "Mdot"):
                    f.write(row(name, s[name]))


# ---------------------------------------------------------------------------------------
# C++ part

def build(build_dir: Path) -> Path:
    def run(cmd):
        print("$ " + " ".join(cmd), file=sys.stderr, flush=True)
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            sys.stderr.write(done.stdout + done.stderr)
            sys.exit(f"command failed ({done.returncode}): {' '.join(cmd)}")

    # Same Python as this script, so the top-level CMakeLists finds Eigen from cmeel-eigen
    # in the same environment when the system has no libeigen3-dev.
    run(["cmake", "-S", str(ROOT), "-B", str(build_dir), "-DMODALBRAKE_BUILD_BENCHMARKS=ON",
         "-DCMAKE_BUILD_TYPE=Release", f"-DPython_EXECUTABLE={sys.executable}"])
    run(["cmake", "--build", str(build_dir), "--target", "bench_modal_limits", "--parallel"])
    return build_dir / "bench" / "bench_modal_limits"


def run_cpp(exe: Path, states_file: Path, repeats: int, work: Path) -> tuple[list[dict], list[dict]]:
    summary, per_state = work / "cpp_summary.csv", work / "cpp_per_state.csv"
    cmd = [str(exe), str(states_file), "--repeats", str(repeats), "--csv", str(summary),
           "--per-state", str(per_state)]
    print("$ " + " ".join(cmd), file=sys.stderr, flush=True)
    done = subprocess.run(cmd, capture_output=True, text=True)
    sys.stderr.write(done.stderr)
    if done.returncode != 0:
        sys.exit(f"bench_modal_limits failed ({done.returncode})")
    print(done.stdout.rstrip())
    with open(summary) as f:
        rows = list(csv.DictReader(f))
    with open(per_state) as f:
        states = list(csv.DictReader(f))
    return rows, states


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


def progress(iterable, total: int, desc: str):
    try:
        from tqdm import tqdm
        return tqdm(iterable, total=total, desc=desc, file=sys.stderr, leave=False)
    except ImportError:
        def counter():
            for i, x in enumerate(iterable, 1):
                print(f"\r{desc}: {i}/{total}", end="", file=sys.stderr, flush=True)
                yield x
            print(file=sys.stderr)
        return counter()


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
    sys.path.insert(0, str(ROOT / "python"))
    import modalbrake as mb

    print("== modalbrake modal-limits benchmark ==")
    print(machine_context())
    print(f"states per robot {args.states} (seed {args.seed}), {args.repeats} C++ repeats per state; "
          f"SLSQP on the first {args.slsqp_states} (ftol {args.slsqp_ftol:g}); binding on the first "
          f"{min(args.binding_states, args.states)} x {args.binding_repeats}; ddq within "
          f"{100 * args.ddq_fraction:g} % of ddq_max")

    started = time.perf_counter()

    def phase(what: str) -> None:
        print(f"[{time.perf_counter() - started:6.1f} s] {what}", file=sys.stderr, flush=True)

    phase("drawing states")
    rng = np.random.default_rng(args.seed)
    blocks = []
    for dofs, moving in ROBOTS:
        robot = mb.Robot.panda(moving_joints=moving)
        states, redrawn = draw_states(robot, args.states, rng, args.ddq_fraction)
        if redrawn:
            print(f"{dofs}-DoF: {redrawn} states redrawn (a method refused them)")
        blocks.append((robot, states))

    args.build_dir.mkdir(parents=True, exist_ok=True)
    states_file = args.build_dir / "states.txt"
    write_states(states_file, blocks)
    phase("building bench_modal_limits (a clean build compiles the core: a few minutes)")
    exe = args.build_dir / "bench" / "bench_modal_limits" if args.no_build else build(args.build_dir)
    phase("running bench_modal_limits")

    print("\n-- C++ (bench_modal_limits) --")
    cpp_rows, cpp_states = run_cpp(exe, states_file, args.repeats, args.build_dir)
    cpp = {(int(r["dofs"]), r["size"], r["operation"]): r for r in cpp_rows}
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
    print(header)
    print("-" * len(header))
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
        line = f"Target (issue): optimized limits n = 7 median {median:.1f} us (target <= 50 us)"
        if 7 in slsqp_median:
            line += (f"; SLSQP / core {slsqp_median[7] / median:.0f}x for the full call, "
                     f"{slsqp_median[7] / float(cpp[(7, 'fixed', 'accel-box-only')]['median_us']):.0f}x "
                     f"for the same program (target >= 500x)")
        print(line)
    failures = sum(int(r["failures"]) for r in cpp_rows)
    if failures:
        print(f"WARNING: {failures} failed C++ calls (see the C++ table)")


if __name__ == "__main__":
    main()
