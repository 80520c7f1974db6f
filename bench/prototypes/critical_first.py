"""A prototype stop that reaches the frozen-M optimum: the critical joint first (bench only).

On 99 % of the random states the direct stop's plateau is set by one joint's acceleration
limit: the critical joint c = argmax |dq_j| / ddq_max_j. The time-optimal stop holds that
joint at -sign(dq_c) ddq_max_c from a few ms after the trigger to a few ms before rest,
and spends the other joints' slack on making those two ramps short (docs/lower_bounds.md,
docs/results.md, "Attainment against the time-optimal stop"). This prototype builds exactly that structure, with M,
Mdot and n frozen at the trigger, in three phases of piecewise-linear acceleration:

1. entry, [0, t_in]: constant jerk that brings ddq_c from ddq0_c to its limit. The jerk of
   the others is free: t_in is the shortest ramp for which some jerk keeps the torque
   rate M dddq + Mdot ddq (at both ends), the jerk, and the acceleration and torque at
   its end within the limits (bisection on t_in, an LP in n variables per step). Of the
   jerks that do, the one whose end acceleration is closest (L1) to the straight-line
   plateau is taken (an LP).
2. exit, [T - t_out, T]: constant jerk from a pre-exit acceleration a_pre (a_pre_c at the
   limit) to rest, with the shortest t_out and the a_pre closest to the plateau (LPs as
   for the entry).
3. middle: joint c holds its limit, so its area fixes T in closed form:
   T = t_in + t_out + (-dq_c - (ddq0_c + a_c) t_in / 2 - a_c t_out / 2) / a_c. The others
   go from the entry's end to a_pre with the area each still needs (rest at T), as a
   piecewise-constant jerk on equal intervals with zero jerk for c: one feasibility LP
   (10 intervals: 10 n variables) over acceleration, torque, jerk and torque rate.

With MARGIN < 1, every joint whose |dq_j| / ddq_max_j is within that factor of c's is
pinned too: it reaches its own plateau in the entry and leaves it in the exit (plateaus
from their areas, a short fixed point). On the 7-DoF Panda two joints are often nearly
critical; one pinned joint then leaves the other no room.

If a phase finds nothing, the entry and exit are lengthened (factors 1.2 to 3) to leave the
others more room, then joint c is held below its limit (0.97 to 0.7 of it); if still
nothing is found the state counts as not planned (a planner would keep direct). Every
plan is checked at its knots, where the piecewise-linear acceleration, torque and torque
rate peak, and for rest at T. Speed and position limits are not checked (the direct
stop's are). The LPs are SciPy's HiGHS: this measures the structure, not a real-time
implementation (about 0.4 s per state on average in Python, most of it HiGHS set-up for
the ~80 small LPs of the bisections).

The middle can also be built without an LP (``middle="constructive"``: one plateau per
joint between two shared ramps, a fixed point like the direct stop's), which is what a
real-time version would try first. ``python -m bench.prototypes.critical_first`` compares both
against the frozen-M LP; ``attainment.py --critical-first`` adds the LP middle beside the
planner's methods and the NLP.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

MIDDLE_INTERVALS = 10
LENGTHENING = (1.0, 1.2, 1.5, 2.0, 3.0)  # entry and exit factors tried in turn
LEVELS = (1.0, 0.97, 0.93, 0.85, 0.7)     # fractions of ddq_max_c held in the middle, tried in turn
BISECTIONS = 40
MARGIN = 1.0  # joints with |dq_j| / ddq_max_j >= MARGIN times c's are pinned with c (1: c alone)
LEVEL_ITERATIONS = 4  # fixed-point steps for the plateaus of the pinned joints besides c


def _lp(cost, A_ub, b_ub, bounds, A_eq=None, b_eq=None):
    result = linprog(cost, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
    return result.x if result.status == 0 else None


def _closest(A_ub, b_ub, bounds, rows, target, A_eq=None, b_eq=None):
    """x within the constraints minimising sum |rows x - target| (slack variables e)."""
    n, m = A_ub.shape[1], rows.shape[0]
    A = np.block([[A_ub, np.zeros((A_ub.shape[0], m))], [rows, -np.eye(m)], [-rows, -np.eye(m)]])
    eq = None if A_eq is None else np.hstack([A_eq, np.zeros((A_eq.shape[0], m))])
    x = _lp(np.concatenate([np.zeros(n), np.ones(m)]), A, np.concatenate([b_ub, target, -target]),
            list(bounds) + [(0, None)] * m, eq, b_eq)
    return None if x is None else x[:n]


def _shortest(feasible, upper: float = 1.0):
    """Smallest t in (0, upper] with feasible(t) (monotone), or None."""
    if not feasible(upper):
        return None
    lo, hi = 0.0, upper
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


class _Frozen:
    """The trigger state, the limits and the rows every phase shares."""

    def __init__(self, state, limits, level: float = 1.0, margin: float = MARGIN):
        self.s, self.L = state, limits
        self.n = state.dq.size
        self.M, self.Md = np.asarray(state.M), np.asarray(state.Mdot)
        self.hi, self.lo = limits.tau_max - state.n, limits.tau_min - state.n
        self.c = int(np.argmax(np.abs(state.dq) / limits.ddq_max))
        self.a_c = -np.sign(state.dq[self.c]) * level * limits.ddq_max[self.c]
        # The straight-line plateau with joint c at a_c: what the others aim at.
        self.target = state.dq * (self.a_c / state.dq[self.c])
        ratio = np.abs(state.dq) / limits.ddq_max
        self.C = [self.c] + [k for k in np.argsort(-ratio) if k != self.c and ratio[k] >= margin * ratio[self.c]]
        self.level = self.target.copy()  # the plateau of each joint of C (c: a_c)
        self.free = np.array([j for j in range(self.n) if j not in self.C])  # the others

    def entry_rows(self, t):
        """(A_ub, b_ub) in the entry jerk j for an entry of duration t."""
        M, Md, ddq0, L = self.M, self.Md, self.s.ddq, self.L
        end_rate = M + Md * t  # torque rate at the entry's end: (M + Mdot t) j + Mdot ddq0
        m0 = Md @ ddq0
        I = np.eye(self.n)
        A = np.vstack([M, -M, end_rate, -end_rate, M * t, -M * t, I * t, -I * t])
        b = np.concatenate([L.dtau_max - m0, L.dtau_max + m0, L.dtau_max - m0, L.dtau_max + m0,
                            self.hi - M @ ddq0, M @ ddq0 - self.lo, L.ddq_max - ddq0, L.ddq_max + ddq0])
        return A, b

    def exit_rows(self, t):
        """(A_ub, b_ub, bounds, reachable) in a_pre for an exit of duration t (jerk
        -a_pre / t); reachable: whether the jerk limits of C allow the exit at all."""
        M, Md, L = self.M, self.Md, self.L
        start_rate = Md - M / t
        A = np.vstack([M / t, -M / t, start_rate, -start_rate, M, -M])
        b = np.concatenate([L.dtau_max] * 4 + [self.hi, -self.lo])
        reach = np.minimum(L.ddq_max, L.dddq_max * t)
        bounds = [(-x, x) for x in reach]
        for k in self.C:
            bounds[k] = (self.level[k], self.level[k])
        return A, b, bounds, all(abs(self.level[k]) <= reach[k] * (1 + 1e-12) for k in self.C)


def _entry(f: _Frozen, lengthen: float):
    """(t_in, jerk) of the entry, or None."""
    dA = f.level[f.C] - f.s.ddq[f.C]
    if np.all(dA == 0.0):
        return 0.0, np.zeros(f.n)
    jerk_bounds = [(-x, x) for x in f.L.dddq_max]
    pin = np.eye(f.n)[f.C]

    def jerk(t, closest):
        A, b = f.entry_rows(t)
        if closest and f.free.size:
            rows = np.eye(f.n)[f.free] * t  # the others' acceleration change over the entry
            return _closest(A, b, jerk_bounds, rows, (f.target - f.s.ddq)[f.free], pin, dA / t)
        return _lp(np.zeros(f.n), A, b, jerk_bounds, pin, dA / t)

    return _ramp(jerk, lengthen)


def _exit(f: _Frozen, lengthen: float):
    """(t_out, a_pre) of the exit, or None."""
    def a_pre(t, closest):
        A, b, bounds, reachable = f.exit_rows(t)
        if not reachable:
            return None
        if closest and f.free.size:
            return _closest(A, b, bounds, np.eye(f.n)[f.free], f.target[f.free])
        return _lp(np.zeros(f.n), A, b, bounds)

    return _ramp(a_pre, lengthen)


def _ramp(solve, lengthen: float):
    """(t, x) of a ramp: ``lengthen`` times the shortest t with ``solve(t, False)``, and the
    point ``solve(t, True)`` closest to the plateau there; None if there is none."""
    t = _shortest(lambda t: solve(t, False) is not None)
    if t is None:
        return None
    t *= lengthen
    x = solve(t, True)
    return None if x is None else (t, x)


def _middle(f: _Frozen, t_in, a_in, t_out, a_pre, length):
    """Knots and accelerations of the middle (MIDDLE_INTERVALS equal intervals), or None
    (a feasibility LP)."""
    n, K, h, L, M, Md = f.n, MIDDLE_INTERVALS, length / MIDDLE_INTERVALS, f.L, f.M, f.Md
    I = np.eye(n)
    area = -f.s.dq - (f.s.ddq + a_in) * t_in / 2 - a_pre * t_out / 2  # what the middle must cover
    to_node = np.kron(h * np.tril(np.ones((K + 1, K)), -1), I)       # jerks -> acceleration - a_in
    rows, bounds = [], []
    for k in range(1, K):  # acceleration and torque at the inner knots
        A = to_node[k * n:(k + 1) * n]
        rows += [A, -A, M @ A, -M @ A]
        bounds += [L.ddq_max - a_in, L.ddq_max + a_in, f.hi - M @ a_in, M @ a_in - f.lo]
    for k in range(K):  # torque rate at both ends of each interval
        pick = np.kron(np.eye(K)[k][None], I)  # interval k's jerk
        for node in (k, k + 1):
            G = M @ pick + Md @ to_node[node * n:(node + 1) * n]
            rows += [G, -G]
            bounds += [L.dtau_max - Md @ a_in, L.dtau_max + Md @ a_in]
    area_weights = np.kron(h * h * (K - np.arange(K) - 0.5)[None], I)
    A_eq = np.vstack([to_node[K * n:], area_weights, np.kron(np.ones((1, K)), I[f.c][None])])
    b_eq = np.concatenate([a_pre - a_in, area - length * a_in, [0.0]])
    u = _lp(np.zeros(K * n), np.vstack(rows), np.concatenate(bounds),
            [(-x, x) for x in np.tile(L.dddq_max, K)], A_eq, b_eq)
    if u is None:
        return None
    knots = t_in + np.linspace(0.0, length, K + 1)
    return knots, a_in + np.vstack([np.zeros(n), np.cumsum(u.reshape(K, n) * h, axis=0)])


def _middle_constructive(f: _Frozen, t_in, a_in, t_out, a_pre, length):
    """The middle without an LP: every other joint ramps from a_in to one plateau b and on
    to a_pre, all in the same two windows u1, u2, each as short as the jerk and the torque
    rate (with Mdot at both ends) of all of them together allow; b keeps each joint's area.
    u1, u2 and b depend on each other weakly: a fixed-point iteration settles them (as the
    direct stop's r1). Knots and accelerations, or None; within_limits checks the rest."""
    L, M, Md = f.L, f.M, f.Md
    area = -f.s.dq - (f.s.ddq + a_in) * t_in / 2 - a_pre * t_out / 2

    def shortest(change, ends):
        rate_room = [np.maximum(L.dtau_max - np.abs(Md @ e), 1e-12) for e in ends]
        return max(np.max(np.abs(change) / L.dddq_max), *(np.max(np.abs(M @ change) / r) for r in rate_room))

    u1 = u2 = 0.05 * length
    for _ in range(60):
        b = (area - a_in * u1 / 2 - a_pre * u2 / 2) / (length - u1 / 2 - u2 / 2)
        b[f.c] = f.a_c
        n1, n2 = shortest(b - a_in, (a_in, b)), shortest(a_pre - b, (b, a_pre))
        if n1 + n2 > length:
            return None
        if abs(n1 - u1) + abs(n2 - u2) < 1e-12 * length:
            break
        u1, u2 = max(n1, 1e-12), max(n2, 1e-12)
    knots = np.array([t_in, t_in + u1, t_in + length - u2, t_in + length])
    return knots, np.array([a_in, b, b, a_pre])


MIDDLES = {"lp": _middle, "constructive": _middle_constructive}


def plan(state, limits, middle: str = "lp", margin: float = MARGIN):
    """(T, knots, accelerations at the knots) of the critical-joint-first stop, or None.
    ``middle``: "lp" (the feasibility LP) or "constructive" (_middle_constructive);
    ``margin``: MARGIN."""
    for level in LEVELS:
        found = _plan_at(_Frozen(state, limits, level, margin), MIDDLES[middle])
        if found is not None:
            return found
    return None


def _plan_at(f: _Frozen, middle_of):
    """plan() with joint c held at f.a_c and the middle from ``middle_of``."""
    state, limits = f.s, f.L
    if state.dq[f.c] == 0.0:
        return None
    for lengthen in LENGTHENING:
        ramps = _ramps(f, lengthen)
        if ramps is None:
            continue
        t_in, j_in, t_out, a_pre, length = ramps
        a_in = state.ddq + j_in * t_in
        if length <= 0.0:
            continue
        middle = middle_of(f, t_in, a_in, t_out, a_pre, length)
        if middle is None:
            continue
        T = t_in + length + t_out
        knots = np.concatenate([[0.0], middle[0], [T]])
        accs = np.vstack([state.ddq, middle[1], np.zeros(f.n)])
        if within_limits(state, limits, knots, accs):
            return T, knots, accs
    return None


def _ramps(f: _Frozen, lengthen: float):
    """(t_in, entry jerk, t_out, a_pre, middle length) with the plateaus of C settled, or
    None. The middle's length is what joint c's area leaves at a_c; each other joint of C
    then holds the plateau its own area needs with those ramps (a short fixed point)."""
    state, L = f.s, f.L
    f.level = f.target.copy()
    for _ in range(LEVEL_ITERATIONS if len(f.C) > 1 else 1):
        entry, exit_ = _entry(f, lengthen), _exit(f, lengthen)
        if entry is None or exit_ is None:
            return None
        (t_in, j_in), (t_out, a_pre) = entry, exit_
        length = (-state.dq[f.c] - (state.ddq[f.c] + f.a_c) * t_in / 2 - f.a_c * t_out / 2) / f.a_c
        level = (-state.dq - state.ddq * t_in / 2) / (t_in / 2 + length + t_out / 2)
        level[f.c] = f.a_c
        f.level[f.C] = np.clip(level[f.C], -L.ddq_max[f.C], L.ddq_max[f.C])
    return t_in, j_in, t_out, a_pre, length


def within_limits(state, limits, knots, accs, tol: float = 1e-9) -> bool:
    """Acceleration, torque, jerk and torque rate (M dddq + Mdot ddq) at the knots of a
    piecewise-linear acceleration, and rest at the last knot."""
    M, Md = np.asarray(state.M), np.asarray(state.Mdot)
    hi, lo = limits.tau_max - state.n, limits.tau_min - state.n
    worst = 0.0
    for k, a in enumerate(accs):
        tau = M @ a
        worst = max(worst, np.max(np.abs(a) / limits.ddq_max), np.max(np.where(tau > 0, tau / hi, tau / lo)))
        if k + 1 < len(knots) and knots[k + 1] > knots[k]:
            jerk = (accs[k + 1] - a) / (knots[k + 1] - knots[k])
            worst = max(worst, np.max(np.abs(jerk) / limits.dddq_max),
                        *(np.max(np.abs(M @ jerk + Md @ e) / limits.dtau_max) for e in (a, accs[k + 1])))
    speed = state.dq + np.sum((accs[1:] + accs[:-1]) / 2 * np.diff(knots)[:, None], axis=0)
    return worst <= 1 + tol and np.max(np.abs(speed)) <= 1e-9 * (1 + np.max(np.abs(state.dq)))


def stop_time(state, limits, middle: str = "lp", margin: float = MARGIN) -> float:
    """T of the critical-joint-first stop, NaN where none was found."""
    p = plan(state, limits, middle, margin)
    return float("nan") if p is None else p[0]


def stop_time_job(job) -> float:
    """``stop_time(*job)`` for ``modalbrake.sweep.map_jobs`` (module level: picklable)."""
    return stop_time(*job)


def main() -> int:
    """Both middles against the frozen-M LP bound (K = 40) on seeded 3-DoF states."""
    import argparse

    import modalbrake as mb
    from modalbrake.sweep import map_jobs

    from ..common import attainment_states
    from .frozen_lp import min_stop_time_job

    p = argparse.ArgumentParser(description=main.__doc__)
    p.add_argument("--states", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--dofs", type=int, choices=(3, 7), default=3, help="the paper's 3-DoF robot or the 7-DoF arm")
    p.add_argument("--margin", type=float, default=MARGIN, help="MARGIN (1: the critical joint alone)")
    args = p.parse_args()
    robot = mb.Robot.panda(moving_joints=[1, 2, 4]) if args.dofs == 3 else mb.Robot.panda()
    L = robot.limits
    states = attainment_states(robot, args.states, args.seed, "along")
    T_40 = np.array(map_jobs(min_stop_time_job, [(s, L, 40, None) for s in states], workers=args.workers,
                             description="frozen-M LP (K=40)"))
    direct = mb.BrakePlanner(L, "direct")
    T_direct = np.array([direct.plan(s).duration for s in states])
    print(f"\n{args.states} seeded {args.dofs}-DoF states (seed {args.seed}), margin {args.margin:g}; "
          "attainment T_40 / T against the frozen-M LP")
    print(f"{'method':<36} {'median':>7} {'p5':>7} {'>= 97 %':>8} {'found':>7}")
    a = T_40 / T_direct
    print(f"{'direct':<36} {np.median(a):7.3f} {np.percentile(a, 5):7.3f} {np.mean(a >= 0.97):8.1%}")
    for middle in MIDDLES:
        T = np.array(map_jobs(stop_time_job, [(s, L, middle, args.margin) for s in states], workers=args.workers,
                              description=f"critical first, {middle} middle"))
        a = T_40 / np.fmin(T, T_direct)
        print(f"{'critical first, ' + middle + ' middle':<36} {np.median(a):7.3f} {np.percentile(a, 5):7.3f} "
              f"{np.mean(a >= 0.97):8.1%} {np.mean(np.isfinite(T)):7.1%}")
    print("(critical first: the shorter of it and direct per state, as a planner would pick)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
