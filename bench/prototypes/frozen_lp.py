"""The shortest stop any frozen-M method can plan: a linear program (bench only).

With M and Mdot frozen at the trigger (the paper's Assumption 1, which every real-time
method here uses), the joint accelerations are linear in the jerk, and so are the torque
M ddq and the torque rate M dddq + Mdot ddq. With the jerk piecewise constant on K equal
intervals of a given duration T, "can the robot be at rest at T within every limit?" is
an LP feasibility problem; bisection on T gives the minimum. The limits are held where
they are exact for this control: acceleration, torque and speed at the nodes (acceleration
and torque are piecewise linear, speed is checked at the nodes only), jerk on each
interval (bounds of the variables), torque rate at both ends of each interval (it is
linear in between). Solved with SciPy's HiGHS.

What it answers: how close a planner that only knows the frozen-M model can come to the
NLP's optimum on the full dynamics. It is a bound, not a planner: K = 40 takes about a
second per state.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.optimize import linprog


LP_SECONDS = 30.0  # HiGHS's time limit per LP [s]


def _integrators(K: int, h: float, n: int):
    """Sparse maps from the jerks u (K n, interval-major) to ddq and dq at nodes 1..K:
    ddq_k = ddq0 + h sum_{i<k} u_i,  dq_k = dq0 + k h ddq0 + h^2 sum_{i<k} (k - i - 1/2) u_i."""
    k = np.arange(1, K + 1)[:, None]
    i = np.arange(K)[None, :]
    below = (i < k).astype(float)
    A_ddq = sparse.kron(sparse.csr_matrix(h * below), sparse.eye(n))
    A_dq = sparse.kron(sparse.csr_matrix(h * h * (k - i - 0.5) * below), sparse.eye(n))
    return A_ddq.tocsr(), A_dq.tocsr()


def lp_rows(T: float, K: int, state, limits, along=None) -> dict:
    """The LP of a stop at rest at T (M, Mdot and n frozen at the trigger), in the jerks u
    (K n, interval-major): two-sided rows ``lo <= G u <= hi``, equalities ``A_eq u = b_eq``
    (rest at T) and the jerk bound ``|u| <= u_max``. Sparse G and A_eq.

    ``along``: instead of the trigger's, node k's own (M, Mdot, n), k = 1..K, as a dict of
    arrays ``M`` and ``Mdot`` (K, n, n) and ``n`` (K, n), taken along a known path at the
    fractions k / K of the stop (:func:`path_terms`): the rows of a planner that knew the
    dynamics along the path it ends up on. Each interval's torque-rate rows take the
    matrices of the node they are held at (the trigger's at the first interval's start)."""
    n = state.dq.size
    h = T / K
    A_ddq, A_dq = _integrators(K, h, n)
    ddq_0 = np.tile(state.ddq, K)                                   # ddq0 at nodes 1..K
    dq_0 = np.concatenate([state.dq + k * h * state.ddq for k in range(1, K + 1)])
    inner = slice(0, (K - 1) * n)                                   # nodes 1..K-1 (K is rest)
    M0, Mdot0 = np.asarray(state.M), np.asarray(state.Mdot)
    Ms = [M0] * K if along is None else list(along["M"])
    Mdots = [Mdot0] * K if along is None else list(along["Mdot"])
    n_nodes = np.tile(state.n, K) if along is None else np.concatenate(along["n"])
    MK, MdotK = _block_diagonal(Ms), _block_diagonal(Mdots)         # node k's, k = 1..K
    M_start, Mdot_start = _block_diagonal([M0] + Ms[:-1]), _block_diagonal([Mdot0] + Mdots[:-1])
    tau_lo, tau_hi = np.tile(limits.tau_min, K) - n_nodes, np.tile(limits.tau_max, K) - n_nodes
    speed = np.tile(np.maximum(limits.dq_max, np.abs(state.dq)), K)
    rows, lower, upper = [], [], []

    def box(A, offset, lo, hi):  # lo <= A u + offset <= hi
        rows.append(A)
        lower.append(lo - offset)
        upper.append(hi - offset)

    acc = np.tile(limits.ddq_max, K)
    box(A_ddq[inner], ddq_0[inner], -acc[inner], acc[inner])
    box((MK @ A_ddq).tocsr()[inner], (MK @ ddq_0)[inner], tau_lo[inner], tau_hi[inner])
    box(A_dq[inner], dq_0[inner], -speed[inner], speed[inner])
    # Torque rate on interval k: M u_k + Mdot ddq at its start (node k, k = 0 is ddq0) and end.
    rate = np.tile(limits.dtau_max, K)
    shift = sparse.vstack([sparse.csr_matrix((n, K * n)), A_ddq[:-n]]).tocsr()  # ddq at node k, minus ddq0
    box(M_start + Mdot_start @ shift, Mdot_start @ ddq_0, -rate, rate)
    box(MK + MdotK @ A_ddq, MdotK @ ddq_0, -rate, rate)
    return dict(G=sparse.vstack(rows).tocsr(), lo=np.concatenate(lower), hi=np.concatenate(upper),
                A_eq=sparse.vstack([A_ddq[-n:], A_dq[-n:]]).tocsr(),
                b_eq=-np.concatenate([ddq_0[-n:], dq_0[-n:]]), u_max=np.tile(limits.dddq_max, K))


def _block_diagonal(blocks) -> sparse.csr_matrix:
    return sparse.block_diag([sparse.csr_matrix(b) for b in blocks]).tocsr()


def path_terms(robot, stop, K: int) -> dict:
    """``along`` for :func:`lp_rows`: M, Mdot and n of ``robot`` at the nodes k / K of
    ``stop`` (anything with ``duration`` and ``sample_many``, such as an optimal stop)."""
    x = stop.sample_many(np.arange(1, K + 1) / K * stop.duration)
    return dict(M=np.array([robot.mass_matrix(q) for q in x.q]),
                Mdot=np.array([robot.mass_matrix_dot(q, dq) for q, dq in zip(x.q, x.dq)]),
                n=np.array([robot.nonlinear_effects(q, dq) for q, dq in zip(x.q, x.dq)]))


def stop_is_feasible(T: float, K: int, state, limits, along=None) -> bool:
    """Whether a piecewise-constant jerk on K intervals of T / K brings ``state`` to rest
    at T within every limit (M, Mdot and n frozen at the trigger, or node k's from
    ``along``: :func:`lp_rows`), by SciPy's HiGHS. An LP that HiGHS has not solved within
    LP_SECONDS (its dual simplex can stall for minutes on a degenerate one) counts as
    infeasible: the bisection then keeps a longer T, still one with a stop found."""
    lp = lp_rows(T, K, state, limits, along)
    G = lp["G"]
    result = linprog(np.zeros(G.shape[1]), A_ub=sparse.vstack([G, -G]).tocsr(),
                     b_ub=np.concatenate([lp["hi"], -lp["lo"]]), A_eq=lp["A_eq"], b_eq=lp["b_eq"],
                     bounds=np.column_stack([-lp["u_max"], lp["u_max"]]), method="highs",
                     options={"time_limit": LP_SECONDS})
    return result.status == 0


def min_stop_time(state, limits, K: int = 40, upper: float = None, rel_tol: float = 1e-3,
                  feasible=stop_is_feasible) -> float:
    """Shortest T (to ``rel_tol``) with ``feasible(T, K, state, limits)`` (default
    :func:`stop_is_feasible`), by bisection between the kinematic bound max_j |dq_j| / ddq_max_j
    and ``upper`` (default: doubled until feasible). NaN if even 10 s is infeasible."""
    lower = float(np.max(np.abs(state.dq) / limits.ddq_max))
    upper = upper if upper is not None else max(2.0 * lower, 1e-3)
    while not feasible(upper, K, state, limits):
        lower, upper = upper, 2.0 * upper
        if upper > 10.0:
            return float("nan")
    while upper - lower > rel_tol * upper:
        middle = 0.5 * (lower + upper)
        if feasible(middle, K, state, limits):
            upper = middle
        else:
            lower = middle
    return upper


def min_stop_time_job(job) -> float:
    """``min_stop_time(*job)`` for ``modalbrake.sweep.map_jobs`` (module level: picklable)."""
    state, limits, K, upper = job
    return min_stop_time(state, limits, K, upper)
