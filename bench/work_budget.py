#!/usr/bin/env python3
"""The critical stop's work budget: a search for the slowest states beside random ones.

    PYTHONPATH=python python -m bench.work_budget [--random 1000] [--search 400] [--repeats 30] [--rounds 5]
                                                  [--budget LPS PIVOTS]

The critical-joint stop spends its time in the ramp LPs, so its work is counted in LP
solves and simplex pivots (include/modalbrake/critical_budget.hpp); the counts are
deterministic, unlike a time. Steps, for the 7-joint Panda:

1. ``--random`` seeded random states (bench/common.py draw_states, ddq within 30 % of
   ddq_max), planned without a budget: the distribution of their work.
2. An adversarial search for more work: states of the families that took milliseconds
   before the budget existed (two joints almost equally critical, |dq_i| / ddq_max_i =
   |dq_k| / ddq_max_k (1 + 10^-u), u in [1, 7]; near the velocity limits; accelerating
   along the motion), each family drawn ``--search`` times, then the slowest few
   perturbed and kept where the work grows (a random local search).
3. The slowest states of each kind (by pivots without a budget) timed from Python, with
   the budget and without one, beside Ruckig's stop on the same states in the
   same run (``otg.calculate``), in ``--rounds`` rounds that take turns: medians and the
   slowest state, and each as the median of the rounds' ratios to Ruckig. Also: how
   many states of each set the budget (the core's, or ``--budget``) cuts (flagged
   work_budget_exhausted), and the attainment it keeps there (duration without the
   budget / with it).

Nothing asserts on time.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from .common import begin, draw_states, print_header, ratio_over_rounds, round_share
from .ruckig_peer import ruckig_input, ruckig_version

UNLIMITED = (10 ** 6, 10 ** 8)  # LP solves, pivots: more than any plan spends


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--random", type=int, default=1000, help="random states")
    p.add_argument("--search", type=int, default=400, help="draws per adversarial family")
    p.add_argument("--refine", type=int, default=200, help="local-search steps on the slowest states")
    p.add_argument("--timed", type=int, default=20, help="slowest states of each kind that are timed")
    p.add_argument("--repeats", type=int, default=30, help="timed calls per state")
    p.add_argument("--rounds", type=int, default=5,
                   help="the planners and Ruckig timed in turn, each round with its share of the repeats")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--budget", type=int, nargs=2, metavar=("LP_SOLVES", "PIVOTS"),
                   help="the budget measured beside none (default: the core's, CRITICAL_BUDGET)")
    args = p.parse_args()
    if min(args.random, args.search, args.timed, args.repeats, args.rounds) < 1 or args.refine < 0:
        p.error("counts must be positive")
    return args


def work(planner, s: dict) -> tuple:
    """(LP solves, pivots, duration [s], flags) of the critical stop of ``s``, M frozen."""
    plan = planner.plan(s["q"], s["dq"], s["ddq"], s["M"], s["Mdot"], s["n"])
    return planner.last_lp_solves, planner.last_pivots, plan.duration, plan.flags


def with_dynamics(robot, q, dq, ddq) -> dict:
    return dict(q=q, dq=dq, ddq=ddq, n=robot.nonlinear_effects(q, dq), M=robot.mass_matrix(q),
                Mdot=robot.mass_matrix_dot(q, dq))


def family_state(robot, rng: np.random.Generator, family: str) -> dict:
    """One state of an adversarial family (the module docstring)."""
    L = robot.limits
    q = rng.uniform(L.q_min, L.q_max)
    dq = rng.uniform(-0.8, 0.8, robot.dofs) * L.dq_max
    ddq = rng.uniform(-0.3, 0.3, robot.dofs) * L.ddq_max
    if family == "two critical":
        i, k = rng.choice(robot.dofs, 2, replace=False)
        level = abs(dq[i]) / L.ddq_max[i] * (1.0 + 10.0 ** -rng.uniform(1.0, 7.0))
        dq[k] = np.sign(dq[k]) * min(level * L.ddq_max[k], L.dq_max[k])
    elif family == "velocity limit":
        dq = rng.choice([-1.0, 1.0], robot.dofs) * rng.uniform(0.9, 1.0, robot.dofs) * L.dq_max
    elif family == "accelerating":
        ddq = np.sign(dq) * rng.uniform(0.3, 1.0, robot.dofs) * L.ddq_max
    return with_dynamics(robot, q, dq, ddq)


def perturbed(robot, rng: np.random.Generator, s: dict) -> dict:
    """``s`` moved a little in q, dq and ddq, inside the velocity and acceleration limits."""
    L = robot.limits
    q = np.clip(s["q"] + rng.normal(0, 0.02, robot.dofs), L.q_min, L.q_max)
    dq = np.clip(s["dq"] * (1 + rng.normal(0, 1e-3, robot.dofs)), -L.dq_max, L.dq_max)
    ddq = np.clip(s["ddq"] + rng.normal(0, 0.01, robot.dofs) * L.ddq_max, -L.ddq_max, L.ddq_max)
    return with_dynamics(robot, q, dq, ddq)


def cost_of_budget(default, unlimited, states: list) -> str:
    """How many of ``states`` the default budget cuts, and the attainment it keeps there
    (duration without the budget / with it)."""
    import modalbrake as mb
    kept = []
    for s in states:
        _, _, duration, flags = work(default, s)
        if flags & mb.FLAGS["work_budget_exhausted"]:
            kept.append(work(unlimited, s)[2] / duration)
    return f"cuts {len(kept)} of {len(states)}" + (f", keeping {min(kept):.4f}-{max(kept):.4f} of the attainment"
                                                  if kept else "")


def timed_calls(call, states: list, repeats: int) -> np.ndarray:
    """Per state, the median over ``repeats`` calls [us]."""
    medians = np.empty(len(states))
    for i, s in enumerate(states):
        call(s)  # warm-up
        t = np.empty(repeats)
        for r in range(repeats):
            t0 = time.perf_counter()
            call(s)
            t[r] = time.perf_counter() - t0
        medians[i] = 1e6 * np.median(t)
    return medians


def main() -> None:
    args = parse_args()
    import modalbrake as mb
    import ruckig
    from modalbrake import _core

    phase = begin("critical stop work budget", f"Ruckig {ruckig_version()}",
                  f"7-DoF Panda, {args.random} random states, {args.search} draws per family, {args.refine} "
                  f"local-search steps, the {args.timed} slowest of each kind timed {args.repeats} times in "
                  f"{args.rounds} rounds (seed {args.seed})")
    robot = mb.Robot.panda()
    L = robot.limits
    budget = tuple(args.budget) if args.budget else _core.CRITICAL_BUDGET
    default, unlimited = _core.CoreCriticalPlanner(L.core, *budget), _core.CoreCriticalPlanner(L.core, *UNLIMITED)
    rng = np.random.default_rng(args.seed)

    phase("random states")
    random_states, _ = draw_states(robot, args.random, rng, 0.3, lambda s: None)
    random_work = np.array([work(unlimited, s)[:3] for s in random_states])

    phase("adversarial search")
    found = []
    for family in ("two critical", "velocity limit", "accelerating"):
        for _ in range(args.search):
            s = family_state(robot, rng, family)
            try:
                found.append((work(unlimited, s)[1], s))
            except mb.ModalbrakeError:
                continue
    found.sort(key=lambda x: -x[0])
    top = found[:args.timed]
    for _ in range(args.refine):
        k = int(rng.integers(len(top)))
        candidate = perturbed(robot, rng, top[k][1])
        try:
            pivots = work(unlimited, candidate)[1]
        except mb.ModalbrakeError:
            continue
        if pivots > top[k][0]:
            top[k] = (pivots, candidate)
    adversarial = [s for _, s in sorted(top, key=lambda x: -x[0])]
    slow_random = [random_states[i] for i in np.argsort(-random_work[:, 1])[:args.timed]]

    phase("timing")
    otg, trajectory = ruckig.Ruckig(robot.dofs), ruckig.Trajectory(robot.dofs)

    def plan_with(planner):
        return lambda s: planner.plan(s["q"], s["dq"], s["ddq"], s["M"], s["Mdot"], s["n"])

    def ruckig_call(s):
        otg.calculate(ruckig_input(L, s), trajectory)

    planners = ((f"budget {budget[0]}/{budget[1]}", default), ("no budget", unlimited))
    share = round_share(args.repeats, args.rounds)
    rows = []
    for kind, states in (("random (slowest by work)", slow_random), ("adversarial search", adversarial)):
        # Per round, the per-state medians of Ruckig and of each planner, timed in turn:
        # the ratios are each round's own, so a change of the machine's speed between rounds cancels.
        rounds = [[timed_calls(call, states, share) for call in [ruckig_call] + [plan_with(p) for _, p in planners]]
                  for _ in range(args.rounds)]
        ruck = np.array([r[0] for r in rounds])
        for k, (name, planner) in enumerate(planners, start=1):
            us = np.array([r[k] for r in rounds])
            w = np.array([work(planner, s)[:2] for s in states])
            rows.append((kind, name, float(np.median(np.median(us, axis=0))), float(np.max(np.median(us, axis=0))),
                         float(np.median(ruck)), ratio_over_rounds(np.median(us, axis=1), np.median(ruck, axis=1)),
                         ratio_over_rounds(np.max(us, axis=1), np.median(ruck, axis=1)),
                         int(w[:, 0].max()), int(w[:, 1].max())))

    print(f"\nWork of the critical stop without a budget, {args.random} random states: LP solves median "
          f"{np.median(random_work[:, 0]):.0f}, max {random_work[:, 0].max():.0f}; pivots median "
          f"{np.median(random_work[:, 1]):.0f}, max {random_work[:, 1].max():.0f}")
    print(f"Adversarial search: most pivots {adversarial and work(unlimited, adversarial[0])[1]}, "
          f"LP solves {adversarial and work(unlimited, adversarial[0])[0]}")
    for kind, states in ((f"{args.random} random states", random_states), ("the adversarial set", adversarial)):
        print(f"Budget (LP solves, pivots) {budget} on {kind}: {cost_of_budget(default, unlimited, states)}")
    print("\n-- Side by side (Python calls, us; ratio to Ruckig's calculate on the same states) --")
    print_header(f"{'states':<26} {'critical stop':<17} {'median':>8} {'slowest':>8} {'Ruckig':>7} "
                 f"{'med/R':>6} {'slow/R':>7} {'LPs':>5} {'pivots':>7}")
    for kind, name, med, slow, ruck, med_ratio, slow_ratio, lps, piv in rows:
        print(f"{kind:<26} {name:<17} {med:8.1f} {slow:8.1f} {ruck:7.1f} {med_ratio:6.1f} {slow_ratio:7.1f} "
              f"{lps:5d} {piv:7d}")
    print(f"Times: per state the median over {args.rounds} rounds of its calls' median; med/R, slow/R: the median "
          "over the rounds of each round's ratio to Ruckig's median call in that round.")
    print("LPs, pivots: the most one state of the set spent. Python call overhead is in every time.")


if __name__ == "__main__":
    main()
