"""Modal decomposition and modal limits, checked against the rows they must satisfy.

Each random test draws ``--count`` seeded cases (conftest.py) from three sources: the
7-DoF and the 3-DoF Panda at random configurations within the position limits (M, Mdot,
n from the robot at a random dq within the velocity limits), and random SPD matrices,
n = 1..10, with mixed limits (torques 87 and 12 Nm, asymmetric tau_min). The rows are
those of include/modalbrake/modal_limits.hpp and docs/modal_limits.md; the references they are
compared with (vertex enumeration, SciPy SLSQP, numpy.linalg.eigh) share no code with
the core.

Tolerances: rows held to 1e-12 relative; "conservative" equal to the vertex enumeration
to 1e-12 relative; "optimized" equal to SLSQP to 1e-8 in log-volume; decomposition to
1e-12 relative.
"""

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pytest
from scipy.optimize import minimize

import modalbrake as mb
from modalbrake import Limits

ROW_TOL = 1e-12  # relative, on every row of every returned box
BRUTE_TOL = 1e-12  # relative, conservative vs vertex enumeration
SLSQP_TOL = 1e-8  # absolute, in log-volume (sum log b)
GAP_TOL = 1e-11  # log-volume the interior point may lie below a box it must beat (its gap: 1e-12)

SOURCES = ("panda7", "panda3", "spd")


# --- cases ---------------------------------------------------------------------------------------

@dataclass
class Case:
    M: np.ndarray
    limits: Limits
    Mdot: Optional[np.ndarray]
    dq: Optional[np.ndarray]
    ddq: Optional[np.ndarray]
    n: Optional[np.ndarray]

    def state(self, **override) -> dict:
        state = dict(Mdot=self.Mdot, dq=self.dq, ddq=self.ddq, n=self.n)
        state.update(override)
        return state


def random_orthogonal(rng, n: int) -> np.ndarray:
    Q, R = np.linalg.qr(rng.standard_normal((n, n)))
    return Q * np.sign(np.diag(R))


def random_spd(rng, n: int) -> np.ndarray:
    """SPD matrix with eigenvalues log-uniform in [1e-2, 1e1] kg m^2 (Panda-like spread)."""
    R = random_orthogonal(rng, n)
    M = (R * np.exp(rng.uniform(np.log(1e-2), np.log(1e1), n))) @ R.T
    return 0.5 * (M + M.T)


def random_limits(rng, n: int) -> Limits:
    """Mixed limits: torques 87 or 12 Nm as on the Panda, asymmetric tau_min in [-1.5, -0.5] tau_max."""
    u = lambda: rng.uniform(size=n)  # noqa: E731
    ddq_max = 5.0 + 15.0 * u()
    tau_max = np.where(u() < 0.5, 87.0, 12.0)
    return Limits(q_min=-1.0 - 2.0 * u(), q_max=1.0 + 2.0 * u(), dq_max=1.0 + 2.0 * u(), ddq_max=ddq_max,
                  dddq_max=500.0 * ddq_max * (0.5 + u()), tau_max=tau_max, tau_min=-tau_max * (0.5 + u()),
                  dtau_max=200.0 + 1000.0 * u())


def small_admissible_ddq(rng, M, limits: Limits, n) -> np.ndarray:
    """A random ddq whose modal components, taken as a box, use at most 30 % of every
    compensated torque bound and every acceleration limit (so every orthant box exists)."""
    m, Q = np.linalg.eigh(M)
    ddq = rng.uniform(-1.0, 1.0, M.shape[0]) * limits.ddq_max
    a = np.abs(Q.T @ ddq)
    room = np.minimum(limits.tau_max - n, n - limits.tau_min)
    k = min(np.min(room / (np.abs(Q) @ (m * a))), np.min(limits.ddq_max / (np.abs(Q) @ a)))
    return 0.3 * min(k, 1.0) * ddq


def draw_case(source: str, robots: dict, rng) -> Case:
    if source == "spd":
        dofs = int(rng.integers(1, 11))
        M, limits = random_spd(rng, dofs), random_limits(rng, dofs)
        dq = rng.uniform(-limits.dq_max, limits.dq_max)
        n = rng.uniform(0.5 * limits.tau_min, 0.5 * limits.tau_max)
        Mdot = rng.normal(0.0, 0.3, (dofs, dofs))
        Mdot = 0.5 * (Mdot + Mdot.T)
    else:
        robot = robots[source]
        limits = robot.limits
        q = rng.uniform(limits.q_min, limits.q_max)
        dq = rng.uniform(-limits.dq_max, limits.dq_max)
        M, Mdot, n = robot.mass_matrix(q), robot.mass_matrix_dot(q, dq), robot.nonlinear_effects(q, dq)
    return Case(M=M, limits=limits, Mdot=Mdot, dq=dq, ddq=small_admissible_ddq(rng, M, limits, n), n=n)


@pytest.fixture(params=SOURCES)
def draw(request, rng):
    """``draw()`` returns the next seeded case of the parametrised source."""
    robots = {} if request.param == "spd" else {request.param: request.getfixturevalue(request.param)}
    return lambda: draw_case(request.param, robots, rng)


def compute(case: Case, method: str, **override) -> mb.ModalLimits:
    return mb.modal_limits(case.M, case.limits, method, **case.state(**override))


# --- rows ----------------------------------------------------------------------------------------

def split(A):
    return np.maximum(A, 0.0), np.maximum(-A, 0.0)


def assert_rows(lhs, rhs, scale, what):
    """lhs <= rhs to ROW_TOL relative to `scale` (the size of the row's terms)."""
    excess = (np.asarray(lhs) - np.asarray(rhs)) / np.asarray(scale)
    assert np.all(excess <= ROW_TOL), f"{what}: row {int(np.argmax(excess))} exceeded by {excess.max():.3g} (relative)"


def assert_feasible(ml: mb.ModalLimits, case: Case):
    """Every row of include/modalbrake/modal_limits.hpp, for the returned boxes and ml.Q, ml.m."""
    L, Q, m = case.limits, ml.Q, ml.m
    dofs = len(m)
    n = np.zeros(dofs) if case.n is None else case.n
    Mdot = np.zeros((dofs, dofs)) if case.Mdot is None else case.Mdot
    for name in ("dq_max", "ddq_min", "ddq_max", "dddq_max", "tau_min", "tau_max"):
        value = getattr(ml, name)
        assert value.shape == (dofs,) and np.all(np.isfinite(value)), name
    assert np.all(ml.dq_max > 0) and np.all(ml.dddq_max > 0)
    assert np.all(ml.ddq_min <= 0) and np.all(ml.ddq_max >= 0) and np.all(ml.ddq_max - ml.ddq_min > 0)
    np.testing.assert_array_equal(ml.tau_min, m * ml.ddq_min)
    np.testing.assert_array_equal(ml.tau_max, m * ml.ddq_max)
    if ml.method != "orthant":
        np.testing.assert_array_equal(ml.ddq_min, -ml.ddq_max)
    absQ = np.abs(Q)
    # velocity: |Q| b_v <= dq_max
    assert_rows(absQ @ ml.dq_max, L.dq_max, L.dq_max, "velocity")
    # acceleration box [l, u]: joint range [Q+ l - Q- u, Q+ u - Q- l] (docs/modal_limits.md); for a
    # symmetric box this is |Q| b <= min(hi, -lo).
    l, u = ml.ddq_min, ml.ddq_max
    hi, lo = L.tau_max - n, L.tau_min - n
    scale = np.maximum(np.abs(L.tau_max), np.abs(L.tau_min)) + np.abs(n)
    for P, upper, lower, sc, what in ((Q * m, hi, lo, scale, "torque"),
                                      (Q, L.ddq_max, -L.ddq_max, L.ddq_max, "acceleration")):
        Pp, Pm = split(P)
        assert_rows(Pp @ u - Pm @ l, upper, sc, f"{what} (upper)")
        assert_rows(lower, Pp @ l - Pm @ u, sc, f"{what} (lower)")
    # jerk: |Q| diag(m) b_j <= dtau_max - |Mdot Q| max(|l|, |u|),  |Q| b_j <= dddq_max
    worst_mdot_ddq = np.abs(Mdot @ Q) @ np.maximum(np.abs(l), np.abs(u))
    assert_rows(absQ @ (m * ml.dddq_max) + worst_mdot_ddq, L.dtau_max, L.dtau_max, "torque rate")
    assert_rows(absQ @ ml.dddq_max, L.dddq_max, L.dddq_max, "jerk")


# --- every box is feasible -----------------------------------------------------------------------

@pytest.mark.parametrize("method", mb.MODAL_METHODS)
def test_every_box_is_feasible(draw, count, method):
    """All rows to 1e-12 relative, boxes finite and positive, for `count` cases per source."""
    for _ in range(count):
        case = draw()
        ml = compute(case, method)
        assert_feasible(ml, case)
        assert (ml.iterations == 0) == (method == "conservative")
        assert ml.converged  # every interior-point solve ended on its certified gap


@pytest.mark.parametrize("box", ["dq_max", "ddq_max", "dddq_max"])
def test_row_check_catches_a_box_slightly_too_large(draw, box):
    """The check above is sharp: the volume-maximal box touches its rows, so the same box
    1e-9 larger fails it (20 cases per source)."""
    for _ in range(20):
        case = draw()
        ml = compute(case, "optimized")
        grown = dataclasses.replace(ml, **{box: getattr(ml, box) * (1 + 1e-9)})
        if box == "ddq_max":
            grown = dataclasses.replace(grown, ddq_min=-grown.ddq_max, tau_min=-grown.m * grown.ddq_max,
                                        tau_max=grown.m * grown.ddq_max)
        with pytest.raises(AssertionError, match="exceeded by"):
            assert_feasible(grown, case)


def test_default_state_is_the_zero_state(draw):
    """Omitted Mdot, dq, ddq, n mean zero: the results are identical."""
    for _ in range(20):
        case = draw()
        dofs = case.M.shape[0]
        zero = dict(Mdot=np.zeros((dofs, dofs)), dq=np.zeros(dofs), ddq=np.zeros(dofs), n=np.zeros(dofs))
        for method in mb.MODAL_METHODS:
            a, b = mb.modal_limits(case.M, case.limits, method), mb.modal_limits(case.M, case.limits, method, **zero)
            for name in ("dq_max", "ddq_min", "ddq_max", "dddq_max"):
                np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=f"{method} {name}")


# --- conservative = vertex enumeration -----------------------------------------------------------

def vertex_scale(images, L, vertices):
    """Largest k <= 1 such that every vertex of the box k L maps inside every joint box:
    images = [(R, c)], the joint image of a modal vector v being R v, bounded by |R v| <= c."""
    V = vertices * L
    k = 1.0
    for R, c in images:
        reach = np.abs(V @ R.T).max(axis=0)
        k = min(k, float(np.min(c / reach)))
    return k


def test_conservative_equals_vertex_enumeration(draw, count):
    """The closed form equals the paper's Alg. 1 done by brute force over all 2^n vertices
    of the uniformly scaled box, n <= 10 (velocity; acceleration with torque rows; jerk with
    torque-rate rows, less the worst Mdot ddq over the acceleration box's vertices), 1e-12 relative."""
    for _ in range(count):
        case = draw()
        ml = compute(case, "conservative")
        L, Q, m = case.limits, ml.Q, ml.m
        vertices = np.array(list(itertools.product((-1.0, 1.0), repeat=len(m))))
        k_v = vertex_scale([(Q, L.dq_max)], L.dq_max, vertices)
        torque = np.minimum(L.tau_max - case.n, case.n - L.tau_min)
        k_a = vertex_scale([(Q * m, torque), (Q, L.ddq_max)], L.ddq_max, vertices)
        worst_mdot_ddq = np.abs((vertices * (k_a * L.ddq_max)) @ (case.Mdot @ Q).T).max(axis=0)
        k_j = vertex_scale([(Q * m, L.dtau_max - worst_mdot_ddq), (Q, L.dddq_max)], L.dddq_max, vertices)
        np.testing.assert_allclose(ml.dq_max, k_v * L.dq_max, rtol=BRUTE_TOL, atol=0)
        np.testing.assert_allclose(ml.ddq_max, k_a * L.ddq_max, rtol=BRUTE_TOL, atol=0)
        np.testing.assert_allclose(ml.dddq_max, k_j * L.dddq_max, rtol=BRUTE_TOL, atol=0)


# --- optimized: beats conservative, equals SLSQP -------------------------------------------------

def log_volume(b) -> float:
    return float(np.sum(np.log(b)))


@pytest.mark.parametrize("method", ["optimized", "orthant"])
def test_optimized_beats_conservative(draw, count, method):
    """log-volume of the velocity and acceleration boxes >= conservative's (minus the certified
    gap): the conservative box is a feasible point of the same program ("orthant", a relaxation
    of it, with ddq = 0 on its braking half-box)."""
    for _ in range(count):
        case = draw()
        cons = compute(case, "conservative", ddq=None)
        opt = compute(case, method, ddq=None)
        assert log_volume(opt.dq_max) >= log_volume(cons.dq_max) - GAP_TOL
        assert opt.log_volume >= cons.log_volume - GAP_TOL - (len(cons.m) * np.log(2) if method == "orthant" else 0)


def slsqp_log_volume(A, c) -> Optional[float]:
    """max sum log b s.t. A b <= c by SciPy SLSQP in log variables, rows scaled to c = 1 and
    columns to unit maximum (the optimum of sum log b moves by the known log-scales), ftol
    1e-12, from two feasible starts in turn. None if neither run reports success with a
    feasible point (to 1e-10)."""
    A = A / c[:, None]
    d = A.max(axis=0)
    A = A / d
    constraint = dict(type="ineq", fun=lambda y: 1.0 - A @ np.exp(y), jac=lambda y: -A * np.exp(y))
    for b0 in (np.full(A.shape[1], 0.9 / A.sum(axis=1).max()), 0.9 / (A.shape[1] * A.sum(axis=0))):
        res = minimize(lambda y: -np.sum(y), np.log(b0), jac=lambda y: -np.ones_like(y), method="SLSQP",
                       constraints=[constraint], options=dict(ftol=1e-12, maxiter=1000))
        if res.success and np.max(A @ np.exp(res.x)) <= 1.0 + 1e-10:
            return float(np.sum(res.x) - np.sum(np.log(d)))
    return None


def programs(ml: mb.ModalLimits, case: Case):
    """(name, A, c, b): each box of `ml` with the convex program it solves (modal_limits.hpp)."""
    L, Q, m = case.limits, ml.Q, ml.m
    absQ = np.abs(Q)
    yield "velocity", absQ, L.dq_max, ml.dq_max
    hi, lo = L.tau_max - case.n, L.tau_min - case.n
    if ml.method == "orthant":
        # rotated coordinates x = sigma ddq_Q in [-keep, b]: P+ b <= hi - P- keep, P- b <= -lo - P+ keep
        dq_Q, ddq_Q = Q.T @ case.dq, Q.T @ case.ddq
        sigma = np.where(np.where(dq_Q != 0, dq_Q, ddq_Q) > 0, -1.0, 1.0)
        keep = np.maximum(0.0, -sigma * ddq_Q)
        A, c = [], []
        for P, upper, lower in ((Q * sigma * m, hi, lo), (Q * sigma, L.ddq_max, -L.ddq_max)):
            Pp, Pm = split(P)
            A += [Pp, Pm]
            c += [upper - Pm @ keep, -lower - Pp @ keep]
        yield "acceleration", np.vstack(A), np.concatenate(c), np.where(sigma > 0, ml.ddq_max, -ml.ddq_min)
    else:
        yield "acceleration", np.vstack([absQ * m, absQ]), np.r_[np.minimum(hi, -lo), L.ddq_max], ml.ddq_max
    b_a = np.maximum(ml.ddq_max, -ml.ddq_min)
    yield ("jerk", np.vstack([absQ * m, absQ]), np.r_[L.dtau_max - np.abs(case.Mdot @ Q) @ b_a, L.dddq_max],
           ml.dddq_max)


@pytest.mark.parametrize("method", ["optimized", "orthant"])
def test_optimized_equals_slsqp(draw, count, method):
    """Each volume-maximal box equals SLSQP on the same convex program to 1e-8 in log-volume,
    on max(8, count // 25) cases per source (SLSQP is slow). A case where SLSQP fails is
    skipped; at least 80 % must succeed."""
    cases = max(8, count // 25)
    solved = 0
    for _ in range(cases):
        case = draw()
        ml = compute(case, method)
        results = [(name, log_volume(b), slsqp_log_volume(A, c)) for name, A, c, b in programs(ml, case)]
        if any(reference is None for _, _, reference in results):
            continue
        solved += 1
        for name, ours, reference in results:
            assert ours == pytest.approx(reference, rel=0, abs=SLSQP_TOL), name
    assert solved >= 0.8 * cases, f"SLSQP converged on {solved} of {cases} cases"


# --- orthant -------------------------------------------------------------------------------------

def braking_half_box(ml: mb.ModalLimits, sigma) -> np.ndarray:
    return np.where(sigma > 0, ml.ddq_max, -ml.ddq_min)


def test_orthant_beats_optimized_half_box(draw, count):
    """With ddq = 0, the braking half-box of "orthant" has log-volume >= "optimized"'s
    half-box (which is a feasible point of the orthant program), minus the certified gap."""
    for _ in range(count):
        case = draw()
        opt = compute(case, "optimized", ddq=None)
        orth = compute(case, "orthant", ddq=None)
        sigma = -np.sign(orth.Q.T @ case.dq)
        assert log_volume(braking_half_box(orth, sigma)) >= log_volume(opt.ddq_max) - GAP_TOL


@pytest.mark.parametrize("with_ddq", [False, True], ids=["ddq=0", "ddq"])
def test_orthant_sign_pattern(draw, count, with_ddq):
    """Mode i brakes against its velocity: for dq_Q,i > 0 the box reaches down (ddq_min < 0)
    and its upper bound is the part of the current ddq_Q,i pointing away from braking,
    max(0, ddq_Q,i) (0 for ddq = 0); mirrored for dq_Q,i < 0 (1e-12 relative to |ddq_Q|)."""
    for _ in range(count):
        case = draw()
        ml = compute(case, "orthant", ddq=case.ddq if with_ddq else None)
        dq_Q = ml.Q.T @ case.dq
        ddq_Q = ml.Q.T @ case.ddq if with_ddq else np.zeros_like(dq_Q)
        clear = np.abs(dq_Q) > 1e-12 * np.linalg.norm(case.dq)  # no sign ambiguity from rounding
        tol = 1e-12 * (np.linalg.norm(ddq_Q) + 1e-300)
        up, down = clear & (dq_Q > 0), clear & (dq_Q < 0)
        assert np.all(ml.ddq_min[up] < 0) and np.all(ml.ddq_max[down] > 0)
        np.testing.assert_allclose(ml.ddq_max[up], np.maximum(0.0, ddq_Q[up]), rtol=0, atol=tol)
        np.testing.assert_allclose(ml.ddq_min[down], np.minimum(0.0, ddq_Q[down]), rtol=0, atol=tol)
        if not with_ddq:
            assert np.all(ml.ddq_max[up] == 0) and np.all(ml.ddq_min[down] == 0)


# --- decomposition -------------------------------------------------------------------------------

@pytest.mark.parametrize("M", [np.eye(1) * 0.3, np.eye(4), np.diag([2.0, 1.0, 1.0]), np.diag([1.0, 5.0, 5.0, 5.0])],
                         ids=["1x1", "identity", "double", "triple"])
def test_decomposition_with_repeated_eigenvalues(M):
    """Repeated modal masses: Q still orthogonal and Q diag(m) Q^T = M, both to 1e-14 (exact data)."""
    Q, m = mb.modal_decomposition(M)
    np.testing.assert_allclose(m, np.sort(np.diag(M)), rtol=0, atol=1e-14)
    np.testing.assert_allclose(Q.T @ Q, np.eye(len(m)), rtol=0, atol=1e-14)
    np.testing.assert_allclose((Q * m) @ Q.T, M, rtol=0, atol=1e-14)


def test_decomposition(draw, count):
    """Q orthogonal and Q diag(m) Q^T = M (1e-12 relative to max |M|), m ascending and equal to
    numpy.linalg.eigh's eigenvalues (1e-12 relative to max m), largest entry of each column
    positive; modal_limits reports the same Q and m."""
    for _ in range(count):
        case = draw()
        M = case.M
        Q, m = mb.modal_decomposition(M)
        dofs = M.shape[0]
        assert Q.shape == (dofs, dofs) and m.shape == (dofs,)
        scale = np.abs(M).max()
        np.testing.assert_allclose(Q.T @ Q, np.eye(dofs), rtol=0, atol=1e-12)
        np.testing.assert_allclose((Q * m) @ Q.T, M, rtol=0, atol=1e-12 * scale)
        assert np.all(np.diff(m) >= 0) and m[0] > 0
        np.testing.assert_allclose(m, np.linalg.eigh(M)[0], rtol=0, atol=1e-12 * m[-1])
        largest = Q[np.argmax(np.abs(Q), axis=0), np.arange(dofs)]
        assert np.all(largest > 0)
        ml = compute(case, "conservative")
        np.testing.assert_array_equal(ml.Q, Q)
        np.testing.assert_array_equal(ml.m, m)
