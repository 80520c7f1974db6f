"""What the benchmarks share (see bench/README.md).

Their arguments, machine context, seeded random Panda states and the states file that
bench_common.hpp reads, the CMake configure and build of the C++ benchmarks, running one
of them, and a few printing helpers. ``modalbrake`` is imported lazily, so that ``--help``
answers before the package is imported.
"""

from __future__ import annotations

import argparse
import csv
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("conservative", "optimized", "orthant")  # modal limits
PLAN_METHODS = METHODS + ("direct", "critical")  # planner methods (bench_planner.cpp times each)
ROBOTS = ((7, None), (3, [1, 2, 4]))  # (dofs, moving joints of the Panda)


def add_build_args(p: argparse.ArgumentParser, target: str) -> None:
    """--seed, --build-dir and --no-build (use the ``target`` already built)."""
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--build-dir", type=Path, default=ROOT / "build" / "bench")
    p.add_argument("--no-build", action="store_true", help=f"use the {target} already built")


def timing_arguments(doc: str, target: str, peer_repeats: str, peer_default: int, peer_help: str):
    """The arguments of a C++ timing beside a peer timed from Python: --states, --repeats,
    ``peer_repeats`` and those of :func:`add_build_args`. Returns the parser, for more
    arguments, and ``parse(*counts)``, which parses and refuses a count (these and the
    arguments named ``counts``) below 1."""
    p = argparse.ArgumentParser(description=doc.split("\n")[0])
    p.add_argument("--states", type=int, default=1000, help="random states per robot")
    p.add_argument("--repeats", type=int, default=20, help="timed C++ calls per state")
    p.add_argument(peer_repeats, type=int, default=peer_default, help=peer_help)
    p.add_argument("--rounds", type=int, default=5,
                   help="the C++ calls and the peer's timed in turn this many times, each round with its share "
                        "of the repeats: both see the same load, and each ratio is the median of the rounds'")
    add_build_args(p, target)

    def parse(*counts: str) -> argparse.Namespace:
        args = p.parse_args()
        names = ("states", "repeats", "rounds", peer_repeats.lstrip("-").replace("-", "_")) + counts
        if min(getattr(args, name) for name in names) < 1:
            p.error("counts must be positive")
        return args

    return p, parse


def machine_context(versions: str) -> str:
    """CPU, cores, load, OS and versions: Python, NumPy, ``versions``, modalbrake."""
    import modalbrake as mb
    from modalbrake.machine import described, machine

    return (f"{described(machine())}\n"
            f"{platform.system()} {platform.release()}; Python {platform.python_version()}, "
            f"NumPy {np.__version__}, {versions}, modalbrake {mb.__version__}")


def begin(title: str, versions: str, settings: str) -> Callable[[str], None]:
    """Prints the benchmark's title, the machine (:func:`machine_context`) and its settings;
    returns the :func:`phase_timer` of the run."""
    print(f"== modalbrake {title} benchmark ==")
    print(machine_context(versions))
    print(settings)
    return phase_timer()


def phase_timer() -> Callable[[str], None]:
    """``phase(what)`` prints ``what`` on stderr with the seconds since this call."""
    started = time.perf_counter()

    def phase(what: str) -> None:
        print(f"[{time.perf_counter() - started:6.1f} s] {what}", file=sys.stderr, flush=True)

    return phase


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


# ---------------------------------------------------------------------------------------
# Rounds: the C++ timing and its peer's in turn

def round_share(repeats: int, rounds: int) -> int:
    """Repeats per round: ``repeats`` over ``rounds``, at least one."""
    return max(1, -(-repeats // rounds))


def over_rounds(rows_per_round: list[list[dict]]) -> list[dict]:
    """One C++ summary from each round's (the same rows in the same order): a ``*_us`` field
    is the median over the rounds, ``max_call_us`` the largest; the rest the first round's."""
    combined = []
    for rows in zip(*rows_per_round):
        row = dict(rows[0])
        for name in row:
            if name.endswith("_us"):
                values = [float(r[name]) for r in rows]
                row[name] = str(max(values) if name == "max_call_us" else float(np.median(values)))
        combined.append(row)
    return combined


def round_medians_us(calls_per_round) -> list[float]:
    """Each round's median call [us], from its calls' times [s]."""
    return [1e6 * float(np.median(calls)) for calls in calls_per_round]


def ratio_over_rounds(cpp_us: list[float], peer_us: list[float]) -> float:
    """The median over the rounds of each round's C++ time over the peer's in that round."""
    return float(np.median(np.asarray(cpp_us, dtype=float) / np.asarray(peer_us, dtype=float)))


# ---------------------------------------------------------------------------------------
# States

def draw_states(robot, count: int, rng: np.random.Generator, ddq_fraction: float,
                check: Callable[[dict], None]) -> tuple[list[dict], int]:
    """``count`` states that ``check`` accepts; returns them and the number redrawn.

    q uniform within the position limits, dq within 80 % of the velocity limits, ddq
    within ``ddq_fraction`` of ddq_max, M, Mdot and n = C dq + g from the robot model.
    ``check(state)`` refuses a state by raising ``mb.ModalbrakeError``.
    """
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
            check(s)
        except mb.ModalbrakeError:
            redrawn += 1
            continue
        states.append(s)
    return states, redrawn


def attainment_states(robot, count: int, seed: int, ddq_mode: str) -> list:
    """``count`` seeded BrakeStates of the attainment study (bench/attainment.py's docstring):
    q in the middle half of the position range, dq within dq_max, ddq by ``ddq_mode``."""
    L, rng = robot.limits, np.random.default_rng(seed)
    lo, hi = 0.75 * L.q_min + 0.25 * L.q_max, 0.25 * L.q_min + 0.75 * L.q_max
    states = []
    for _ in range(count):
        q = rng.uniform(lo, hi)
        dq = rng.uniform(-1, 1, robot.dofs) * L.dq_max
        if ddq_mode == "along":
            ddq = rng.uniform(-0.5, 0.5) * np.min(L.ddq_max / np.maximum(np.abs(dq), 1e-9)) * dq
        elif ddq_mode == "free":
            ddq = rng.uniform(-0.3, 0.3, robot.dofs) * L.ddq_max
        else:
            ddq = np.zeros(robot.dofs)
        states.append(robot.state(q, dq, ddq))
    return states


def draw_blocks(count: int, seed: int, ddq_fraction: float,
                make_check: Callable[[object], Callable[[dict], None]]) -> list[tuple[object, list[dict]]]:
    """(robot, states) per entry of ROBOTS, one seeded generator for all; ``make_check(robot)``
    gives the state check of draw_states. Says on stdout how many states were redrawn."""
    import modalbrake as mb
    rng = np.random.default_rng(seed)
    blocks = []
    for dofs, moving in ROBOTS:
        robot = mb.Robot.panda(moving_joints=moving)
        states, redrawn = draw_states(robot, count, rng, ddq_fraction, make_check(robot))
        if redrawn:
            print(f"{dofs}-DoF: {redrawn} states redrawn (a method refused them)")
        blocks.append((robot, states))
    return blocks


def write_states(path: Path, blocks: list[tuple[object, list[dict]]]) -> None:
    """Text format read by bench_common.hpp: labelled rows, matrices row-major, %.17g; each
    block's limits with their torque interface (which torque the robot takes: limits.py)."""
    def row(label, values):
        return label + " " + " ".join(f"{v:.17g}" for v in np.ravel(values)) + "\n"

    with open(path, "w") as f:
        f.write("modalbrake-bench-states 2\n")
        for robot, states in blocks:
            L = robot.limits
            f.write(f"block dofs {robot.dofs} states {len(states)}\n")
            for name in ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_min", "tau_max", "dtau_max"):
                f.write(row(name, getattr(L, name)))
            f.write(f"torque_interface {L.torque_interface}\n")
            for i, s in enumerate(states):
                f.write(f"state {i}\n")
                for name in ("q", "dq", "ddq", "n", "M", "Mdot"):
                    f.write(row(name, s[name]))


# ---------------------------------------------------------------------------------------
# C++ part

def build(build_dir: Path, target: str) -> Path:
    """Configures ``build_dir`` with the benchmarks on and builds ``target``; its path."""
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
    run(["cmake", "--build", str(build_dir), "--target", target, "--parallel"])
    return build_dir / "bench" / target


def states_and_executable(args, phase: Callable[[str], None], blocks, states_name: str, target: str,
                          builds: str = "the core: a few minutes") -> tuple[Path, Path]:
    """Writes ``blocks`` as ``args.build_dir / states_name`` and builds ``target`` (unless
    --no-build); returns the states file and the executable."""
    args.build_dir.mkdir(parents=True, exist_ok=True)
    states_file = args.build_dir / states_name
    write_states(states_file, blocks)
    phase(f"building {target} (a clean build compiles {builds})")
    exe = executable(args, target)
    phase(f"running {target}")
    return states_file, exe


def executable(args: argparse.Namespace, target: str) -> Path:
    """``target`` built in args.build_dir (or only looked up there with --no-build)."""
    exe = args.build_dir / "bench" / target if args.no_build else build(args.build_dir, target)
    if not exe.is_file():
        sys.exit(f"{exe} not found: run without --no-build (or give the --build-dir it was built in)")
    return exe


def run_cpp(exe: Path, states_file: Path, repeats: int, summary: Path,
            per_state: Path, echo: bool = True) -> tuple[list[dict], list[dict]]:
    """Runs a C++ benchmark, echoes its stdout (with ``echo``), returns its summary and
    per-state CSV rows."""
    cmd = [str(exe), str(states_file), "--repeats", str(repeats), "--csv", str(summary),
           "--per-state", str(per_state)]
    print("$ " + " ".join(cmd), file=sys.stderr, flush=True)
    done = subprocess.run(cmd, capture_output=True, text=True)
    sys.stderr.write(done.stderr)
    if done.returncode != 0:
        sys.exit(f"{exe.name} failed ({done.returncode})")
    if echo:
        print(done.stdout.rstrip())
    with open(summary) as f:
        rows = list(csv.DictReader(f))
    with open(per_state) as f:
        states = list(csv.DictReader(f))
    return rows, states


def by_operation(rows: list[dict]) -> dict[tuple[int, str, str], dict]:
    """The C++ summary rows by (dofs, size, operation)."""
    return {(int(r["dofs"]), r["size"], r["operation"]): r for r in rows}


# ---------------------------------------------------------------------------------------
# Printing

def print_header(header: str) -> None:
    """A table's header line and a rule as long."""
    print(header)
    print("-" * len(header))


def warn_failures(rows: list[dict]) -> None:
    failures = sum(int(r["failures"]) for r in rows)
    if failures:
        print(f"WARNING: {failures} failed C++ calls (see the C++ table)")
