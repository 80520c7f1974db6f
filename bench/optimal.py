"""Benchmark of the time-optimal braking NLP (modalbrake.optimal) beside a straightforward one.

    PYTHONPATH=python python -m bench.optimal [--intervals 100] [--repeats 5] [--dofs 3,7] [--quick]

For the four reference states of docs/reference_states.md (the paper's 3-DoF Panda; with --dofs 7 also
the 7-DoF arm, every joint moving, the same speeds) it prints, side by side from the same
run:

- modalbrake.optimal: one OptimalBraking built per robot (build time printed), then per
  state the first solve on the fresh solver and the median of --repeats further solves
  (wall time of the IPOPT call), iterations, T_optimal and the verified limit ratios;
- the straightforward formulation: the same NLP written the usual way -- casadi.Opti
  (MX), unscaled variables (q, dq, ddq, jerk, T), RK4 steps, the full symbolic M(q) and
  Mdot = dM/dq dq in every constraint, a cold start (x0 held, jerk 0, T = 1 s) and the
  solver rebuilt for every state; its time is build + solve, its T must agree;
- the choices behind the fast formulation (not with --quick): IPOPT's limited-memory
  Hessian instead of the exact one, and a cold start instead of the real-time plan.

Nothing asserts on time; the targets are printed with the measured values.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from .common import machine_context, print_header


def reference_states(robot):
    """docs/reference_states.md: ready pose; S1 50 % of dq_max (+,+,+), S2 100 %, S3 100 % with the last
    moving joint (joint 4 of the 3-DoF robot, joint 7 of the 7-DoF one) reversed, S4 80 %
    while accelerating at 30 % of ddq_max along the motion."""
    lim, q = robot.limits, robot.neutral()
    up = np.ones(robot.dofs)
    s3 = up.copy()
    s3[-1] = -1
    return {"S1": robot.state(q, 0.5 * lim.dq_max * up), "S2": robot.state(q, lim.dq_max * up),
            "S3": robot.state(q, lim.dq_max * s3),
            "S4": robot.state(q, 0.8 * lim.dq_max * up, 0.3 * lim.ddq_max * up)}


class Straightforward:
    """The same NLP as modalbrake.optimal, written without its choices (see the module doc)."""

    def __init__(self, robot, intervals: int, tie_break: float, max_iter: int = 3000):
        self.robot, self.N, self.w, self.max_iter = robot, intervals, tie_break, max_iter

    def solve(self, state) -> dict:
        import casadi as ca

        from modalbrake.optimal import SymbolicDynamics

        started = time.perf_counter()
        robot, N, lim, n = self.robot, self.N, self.robot.limits, self.robot.dofs
        dyn = SymbolicDynamics(robot.model)
        qs = ca.SX.sym("q", n)
        dqs = ca.SX.sym("dq", n)
        M_sx = dyn.mass_matrix(qs)
        M = ca.Function("M", [qs], [M_sx])
        Mdot = ca.Function("Mdot", [qs, dqs], [ca.reshape(ca.mtimes(ca.jacobian(ca.vec(M_sx), qs), dqs), n, n)])

        opti = ca.Opti()
        X = opti.variable(3 * n, N + 1)     # q, dq, ddq
        U = opti.variable(n, N)             # jerk
        T = opti.variable()
        h = T / N
        f = lambda x, u: ca.vertcat(x[n:2 * n], x[2 * n:], u)  # noqa: E731  triple integrator
        x0 = np.concatenate([state.q, state.dq, state.ddq])
        opti.subject_to(X[:, 0] == x0)
        effort = 0
        nle = state.n if state.n is not None else np.zeros(n)
        for k in range(N):
            x, u = X[:, k], U[:, k]
            k1 = f(x, u)
            k2 = f(x + h / 2 * k1, u)
            k3 = f(x + h / 2 * k2, u)
            k4 = f(x + h * k3, u)
            opti.subject_to(X[:, k + 1] == x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
            opti.subject_to(opti.bounded(-lim.dddq_max, u, lim.dddq_max))
            opti.subject_to(opti.bounded(-lim.dq_max, x[n:2 * n] + h / 2 * x[2 * n:], lim.dq_max))
            for xe in (x, X[:, k + 1]):  # torque rate on both sides of the interval
                dtau = ca.mtimes(Mdot(xe[:n], xe[n:2 * n]), xe[2 * n:]) + ca.mtimes(M(xe[:n]), u)
                opti.subject_to(opti.bounded(-lim.dtau_max, dtau, lim.dtau_max))
            tau = ca.mtimes(M(x[:n]), x[2 * n:])
            effort += (0.5 if k == 0 else 1.0) * h * ca.sumsqr(tau / np.maximum(np.abs(lim.tau_max),
                                                                                np.abs(lim.tau_min)))
            if k > 0:
                opti.subject_to(opti.bounded(lim.tau_min - nle, tau, lim.tau_max - nle))
                opti.subject_to(opti.bounded(lim.q_min, x[:n], lim.q_max))
                opti.subject_to(opti.bounded(-lim.dq_max, x[n:2 * n], lim.dq_max))
                opti.subject_to(opti.bounded(-lim.ddq_max, x[2 * n:], lim.ddq_max))
        opti.subject_to(opti.bounded(lim.q_min, X[:n, N], lim.q_max))
        opti.subject_to(X[n:, N] == 0)
        opti.subject_to(T >= 0)
        opti.minimize(T + self.w * effort)
        opti.set_initial(X, np.repeat(x0[:, None], N + 1, axis=1))
        opti.set_initial(U, 0)
        opti.set_initial(T, 1.0)
        opti.solver("ipopt", {"print_time": False},
                    {"print_level": 0, "sb": "yes", "linear_solver": "mumps", "max_iter": self.max_iter,
                     "tol": 1e-10})
        built = time.perf_counter()
        try:
            solution = opti.solve()
            T_value = float(solution.value(T))
        except RuntimeError:
            T_value = float("nan")
        stats = opti.stats()
        done = time.perf_counter()
        return dict(status=stats["return_status"], T=T_value, iterations=stats["iter_count"],
                    build=built - started, solve=done - built, total=done - started)


def ours(robot, states, intervals, repeats, **options):
    """Per state: the first solve on a fresh solver, then the median of ``repeats`` more."""
    from modalbrake.optimal import OptimalBraking

    solver = OptimalBraking(robot, intervals, **options)
    rows = {}
    for name, state in states.items():
        first = solver.solve(state)
        times = [first.solve_time] if repeats == 0 else [solver.solve(state).solve_time for _ in range(repeats)]
        rows[name] = dict(stop=first, first=first.solve_time, median=statistics.median(times),
                          worst=max(times))
    return solver, rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--intervals", type=int, default=100, help="grid intervals N (100, as docs/reference_states.md)")
    p.add_argument("--repeats", type=int, default=5, help="timed solves per state after the first (5)")
    p.add_argument("--dofs", default="3", help="robots: '3' (paper, default), '7' or '3,7'")
    p.add_argument("--random", type=int, default=40,
                   help="seeded random 3-DoF states solved as one batch by solve_many (40; 0 skips)")
    p.add_argument("--workers", type=int, default=None, help="processes of the random batch (default: one per core)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random states (0)")
    p.add_argument("--quick", action="store_true",
                   help="N = 40, 1 repeat, 3-DoF only, no choice table, 8 random states")
    args = p.parse_args(argv)
    if args.quick:
        args.intervals, args.repeats, args.dofs, args.random = 40, 1, "3", min(args.random, 8)
    import casadi

    import modalbrake as mb

    print(machine_context(f"CasADi {casadi.__version__} (IPOPT, MUMPS)"))
    print(f"N = {args.intervals} intervals, {args.repeats} timed repeats per state after the first solve")
    print()
    targets = []
    for dofs in (int(d) for d in args.dofs.split(",")):
        robot = mb.Robot.panda(moving_joints=[1, 2, 4] if dofs == 3 else None)
        states = reference_states(robot)
        solver, rows = ours(robot, states, args.intervals, args.repeats)
        straight = {}
        for name, state in states.items():
            print(f"[{dofs}-DoF {name}] straightforward formulation ...", file=sys.stderr, flush=True)
            straight[name] = Straightforward(robot, args.intervals, solver.tie_break).solve(state)

        print(f"== {dofs}-DoF Panda (moving joints {list(robot.moving_joints)}): OptimalBraking built once in "
              f"{solver.build_time:.2f} s ({solver.variables} variables, {solver.constraints} constraints) ==")
        header = (f"{'state':<6}{'T_opt [s]':>10}{'it':>4}{'first [s]':>10}{'median':>8}{'worst':>7}"
                  f"{'status':>10} | {'T_sf [s]':>9}{'it':>5}{'build':>7}{'solve':>7}{'total':>7}{'status':>10}"
                  f" | {'sf/ours':>7}")
        print_header(header)
        for name in states:
            r, s = rows[name], straight[name]
            stop = r["stop"]
            speedup = s["total"] / r["median"]
            print(f"{name:<6}{stop.duration:10.5f}{stop.iterations:4d}{r['first']:10.3f}{r['median']:8.3f}"
                  f"{r['worst']:7.3f}{_short(stop.status):>10} | {s['T']:9.5f}{s['iterations']:5d}{s['build']:7.2f}"
                  f"{s['solve']:7.2f}{s['total']:7.2f}{_short(s['status']):>10} | {speedup:6.1f}x")
            targets.append((dofs, name, stop, r, s, speedup))
        print("first = first solve on the fresh solver; median/worst over the repeats (IPOPT wall time);")
        print("sf = straightforward (Opti, MX, unscaled, RK4, full M(q), cold start, rebuilt per state): "
              "total = build + solve; sf/ours = sf total / ours median.")
        print()
        print("Verified on the fine grid (10 points per interval), largest ratio to the limit:")
        vh = (f"{'state':<6}{'q':>8}{'dq':>10}{'ddq':>12}{'dddq':>8}{'tau~':>8}{'dtau~':>12}{'tau_J':>8}{'dtau_J':>8}"
              f"{'|dq(T)|':>10}{'|ddq(T)|':>10}  flags")
        print_header(vh)
        for name in states:
            v = rows[name]["stop"].verification
            print(f"{name:<6}{v.q:8.4f}{v.dq:10.7f}{v.ddq:12.9f}{v.dddq:8.4f}{v.tau:8.4f}{v.dtau:12.9f}{v.tau_J:8.4f}"
                  f"{v.dtau_J:8.4f}"
                  f"{v.final_dq:10.1e}{v.final_ddq:10.1e}  {', '.join(sorted(rows[name]['stop'].flags)) or '-'}")
        print("tau~ = M(q) ddq against [tau_min - n0, tau_max - n0] (n0 at the trigger) and its rate: imposed;")
        print("tau_J = M ddq + n(q, dq) against [tau_min, tau_max] and its rate, n along the stop: not imposed "
              "(Assumption 1; torque_bounds='along' imposes them).")
        print()
        attainment = {m: [] for m in mb.METHODS}
        for name, state in states.items():
            for m in mb.METHODS:
                plan = mb.BrakePlanner(robot.limits, m).plan(state)
                attainment[m].append(rows[name]["stop"].duration / plan.duration)
        print("Minimum-time attainment T_opt / T_method: " + "; ".join(
            f"{m} {' '.join(f'{a:.3f}' for a in values)}" for m, values in attainment.items()))
        print()

        if not args.quick:
            print("Choices (per state: iterations / IPOPT wall time [s] / status):")
            lbfgs_solver, lbfgs = ours(robot, states, args.intervals, 0, hessian="limited-memory", max_iter=500)
            ch = f"{'state':<6}{'exact, plan warm start':>26}{'exact, cold start':>26}{'limited-memory, plan':>26}"
            print_header(ch)
            for name, state in states.items():
                cold = solver.solve(state, warm_start="cold")
                cells = [(rows[name]["stop"], rows[name]["median"]), (cold, cold.solve_time),
                         (lbfgs[name]["stop"], lbfgs[name]["first"])]
                print(f"{name:<6}" + "".join(f"{f'{s.iterations} / {t:.3f} / {_short(s.status)}':>26}"
                                             for s, t in cells))
            print("(limited-memory run with max_iter = 500.)")
            print()
            tie_break_table(robot, states, args.intervals, solver, rows)
            along_table(robot, states, args.intervals, rows)

    batch = random_batch(mb, args) if args.random else []

    print("Targets:")
    solved = sum(t[2].success for t in targets) + sum(s.success for s in batch)
    total = len(targets) + len(batch)
    print(f"  every solve succeeds: {'yes' if solved == total else 'NO'} ({solved}/{total}: the reference "
          f"states and the random batch)")
    for dofs in sorted({t[0] for t in targets}):
        medians = [t[3]["median"] for t in targets if t[0] == dofs]
        speedups = [t[5] for t in targets if t[0] == dofs]
        print(f"  {dofs}-DoF: median solve per state <= 2 s: worst state {max(medians):.3f} s "
              f"({'met' if max(medians) <= 2 else 'NOT met'}); >= 3x faster than straightforward: "
              f"{min(speedups):.1f}x-{max(speedups):.1f}x ({'met' if min(speedups) >= 3 else 'NOT met'})")
    return 0


def tie_break_table(robot, states, intervals, solver, rows) -> None:
    """T and stopping angles against the tie-break weight w, and warm/cold reproducibility."""
    from modalbrake.optimal import OptimalBraking

    default = {name: rows[name]["stop"] for name in states}
    print(f"Tie-break w (default {solver.tie_break:g}): T_opt [s] and max_j |stopping angle - default's| [rad]")
    th = f"{'w':>8}" + "".join(f"{name:>22}" for name in states)
    print_header(th)
    for w in (0.0, 1e-4, solver.tie_break, 1e-2):
        stops = default if w == solver.tie_break else {
            name: OptimalBraking(robot, intervals, tie_break=w).solve(state) for name, state in states.items()}
        print(f"{w:8g}" + "".join(_tie_break_cell(stops[n], default[n]) for n in states))
    cold = {name: solver.solve(state, warm_start="cold") for name, state in states.items()}
    print(f"{'cold':>8}" + "".join(_tie_break_cell(cold[n], default[n]) for n in states))
    print("(cold = default w from the cold start instead of the real-time plan: the reproducibility of the angles.)")
    print()


def _tie_break_cell(stop, default) -> str:
    angle = np.max(np.abs(stop.stopping_angles - default.stopping_angles))
    return f"{f'{stop.duration:.7f} {angle:.1e}':>22}"


def along_table(robot, states, intervals, rows) -> None:
    """torque_bounds="along": the actuator torque and its rate bounded with n(q, dq) along the stop."""
    _, along = ours(robot, states, intervals, 0, torque_bounds="along")
    print("torque_bounds='along' (tau_J = M ddq + n(q, dq) and d tau_J/dt bounded along the stop):")
    ah = (f"{'state':<6}{'T_along [s]':>12}{'vs trigger':>12}{'it':>4}{'solve [s]':>10}{'tau_J':>8}{'dtau_J':>12}"
          f"{'dtau~':>8}")
    print_header(ah)
    for name in states:
        stop, base = along[name]["stop"], rows[name]["stop"]
        v = stop.verification
        print(f"{name:<6}{stop.duration:12.5f}{stop.duration / base.duration - 1:+12.2e}{stop.iterations:4d}"
              f"{stop.solve_time:10.3f}{v.tau_J:8.4f}{v.dtau_J:12.9f}{v.dtau:8.4f}")
    print()


def random_batch(mb, args) -> list:
    """--random seeded 3-DoF states (q in the middle half of the position range, |dq| up to
    dq_max, |ddq| up to ddq_max / 2) through solve_many: success count, statuses, times."""
    from collections import Counter

    from modalbrake.optimal import solve_many

    robot = mb.Robot.panda(moving_joints=[1, 2, 4])
    lim, rng = robot.limits, np.random.default_rng(args.seed)
    lo, hi = 0.75 * lim.q_min + 0.25 * lim.q_max, 0.25 * lim.q_min + 0.75 * lim.q_max
    states = [robot.state(rng.uniform(lo, hi), rng.uniform(-1, 1, 3) * lim.dq_max,
                          rng.uniform(-0.5, 0.5, 3) * lim.ddq_max) for _ in range(args.random)]
    started = time.perf_counter()
    stops = solve_many(robot, states, args.intervals, workers=args.workers)
    wall = time.perf_counter() - started
    solved = [s for s in stops if s.success]
    times = sorted(s.solve_time for s in stops)
    print(f"Random batch: {len(states)} seeded 3-DoF states (seed {args.seed}), N = {args.intervals}, "
          f"solve_many wall time {wall:.1f} s (solver built once per worker)")
    print(f"  solved {len(solved)}/{len(stops)}; statuses {dict(Counter(s.status for s in stops))}; "
          f"iterations median {statistics.median(s.iterations for s in stops):.0f}, "
          f"max {max(s.iterations for s in stops)}")
    print(f"  IPOPT wall time per state: median {statistics.median(times):.3f} s, worst {times[-1]:.3f} s")
    if solved:
        worst = max(solved, key=lambda s: s.verification.max_ratio)
        print(f"  largest verified limit ratio {worst.verification.max_ratio:.9f}; largest final |dq| "
              f"{max(s.verification.final_dq for s in solved):.1e} rad/s; "
              f"flagged {sum(bool(s.flags) for s in solved)}")
    print()
    return stops


def _short(status: str) -> str:
    return {"Solve_Succeeded": "ok", "Solved_To_Acceptable_Level": "acceptable",
            "Maximum_Iterations_Exceeded": "max_iter", "Infeasible_Problem_Detected": "infeasible"}.get(status,
                                                                                                      status[:10])


if __name__ == "__main__":
    sys.exit(main())
