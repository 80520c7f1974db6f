"""Property tests of the public API (hypothesis): what every accepted input must give, and
that every refused input is refused the one way the docs promise.

Valid inputs (property_strategies.py): limits in physical ranges, SPD mass matrices of
condition at most 1e3, states inside the limits. Every method's plan then has a finite
duration >= 0, no NaN in any sample, rest at and after T, velocity and position
continuous (across each ramp end or knot, and as the integral of the acceleration on a
fine grid), stop positions = sample(T).q; with M frozen (planner.plan without a model)
the acceleration, jerk and compensated torque limits hold on the grid, and the torque
rate d(M ddq)/dt = M dddq + Mdot ddq within dtau_max (docs/methods/*.md: every method,
the modal ones unless flagged "modal_box_exceeded").

Robot.plan (the model pass of direct and critical) gives valid plans too, Robot.predict
finite distances, and an unflagged critical stop keeps the full torque rate
d/dt (M(q) ddq + n) within the 1.0004 of dtau_max docs/methods/critical.md reports.

Invalid inputs: NaN or inf anywhere, wrong sizes, non-positive limits, inverted bounds,
asymmetric, indefinite or singular-to-working-precision M, huge finite values (1e300)
raise a ModalbrakeError (never another type, never a plan) whose ``field`` names the input
and ``index`` its joint, through the planners and through Robot.plan; a velocity below the
rest threshold on one joint is rest: the plan of that joint at rest.

Examples per test scale with ``--count`` (conftest.py; 300 by default gives the counts
below), seeded by ``--seed``. Tolerances: limits 1e-9 relative; rest |dq|, |ddq| <= 1e-9
of dq_max, ddq_max; stop position 1e-12 of the travel range; continuity as stated where used.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, seed as hypothesis_seed, settings
from hypothesis import strategies as st

import modalbrake as mb
from property_strategies import DOFS, Case, cases, mass_matrices, robot_states, unit

LIMIT_TOL = 1e-9
REST_TOL = 1e-9
STOP_TOL = 1e-12
GRID = 2001

#: The state's vectors and matrices, and the limit fields, by name.
VECTORS = ("q", "dq", "ddq", "n")
MATRICES = ("M", "Mdot")
LIMIT_FIELDS = ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_min", "tau_max", "dtau_max")
HALF_WIDTHS = ("dq_max", "ddq_max", "dddq_max", "tau_max", "dtau_max")


def run(test, count: int, seed: int, examples: int):
    """Runs the hypothesis ``test`` with ``examples`` x count / 300 examples (at least 5)."""
    n = max(5, examples * count // 300)
    configured = settings(max_examples=n, deadline=None, database=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])(test)
    hypothesis_seed(seed)(configured)()


def limit_values(L: mb.Limits) -> dict:
    return {name: np.array(getattr(L, name), dtype=float) for name in LIMIT_FIELDS}


def state_values(s: mb.BrakeState) -> dict:
    return {name: np.array(getattr(s, name), dtype=float) for name in VECTORS + MATRICES}


def describe(case: Case, method: str) -> str:
    s, L = case.state, case.limits
    return (f"{method}: q={s.q.tolist()} dq={s.dq.tolist()} ddq={s.ddq.tolist()} n={s.n.tolist()} "
            f"M={np.asarray(s.M).tolist()} Mdot={np.asarray(s.Mdot).tolist()} limits={limit_values(L)}")


# --- what every plan keeps -----------------------------------------------------------------------

def transitions(plan: mb.BrakePlan) -> np.ndarray:
    """The instants where a joint-space plan's jerk may jump: ramp ends or knots (none for
    the modal plans, whose blends are checked by the grid)."""
    core = plan.core
    if hasattr(core, "knot_times"):
        return np.asarray(core.knot_times, dtype=float)
    if hasattr(core, "r1"):
        t = [core.r1, core.r1 + core.h, plan.duration]
        if core.groups == 2:
            r1, h, _ = core.split_ramps
            t += [r1, r1 + h]
        return np.asarray(t, dtype=float)
    return np.asarray([plan.duration])


def assert_valid_plan(plan: mb.BrakePlan, state: mb.BrakeState, L: mb.Limits, what: str) -> mb.Sample:
    """Finite duration >= 0, no NaN, exact start, rest at and after T, continuity, stop
    positions; returns the grid's samples."""
    T = plan.duration
    assert math.isfinite(T) and T >= 0.0, f"{what}: duration {T}"
    np.testing.assert_array_equal(plan.q0, state.q, err_msg=what)
    start = plan.sample(0.0)
    for got, want, name, scale in ((start.q, state.q, "q", 1.0), (start.dq, state.dq, "dq", L.dq_max),
                                   (start.ddq, state.ddq, "ddq", L.ddq_max)):
        assert np.all(np.abs(got - want) <= 1e-12 * scale), f"{what}: sample(0).{name} = {got}, not {want}"

    travel = L.q_max - L.q_min
    for t in (T, T * (1 + 1e-12) + 1e-12, 1.5 * T + 0.1):
        end = plan.sample(t)
        for name in end._fields:
            assert np.all(np.isfinite(getattr(end, name))), f"{what}: {name} at t = {t} not finite"
        assert np.all(np.abs(end.dq) <= REST_TOL * L.dq_max), f"{what}: dq = {end.dq} at t = {t} (T = {T})"
        assert np.all(np.abs(end.ddq) <= REST_TOL * L.ddq_max), f"{what}: ddq = {end.ddq} at t = {t} (T = {T})"
        assert np.all(np.abs(end.q - plan.stop_positions) <= STOP_TOL * travel), \
            f"{what}: q = {end.q} at t = {t}, stop_positions = {plan.stop_positions}"
    np.testing.assert_allclose(plan.stopping_angles, plan.stop_positions - state.q, rtol=0, atol=1e-15,
                               err_msg=what)

    ts = np.linspace(0.0, T, GRID)
    g = plan.sample_many(ts)
    for name in g._fields:
        assert np.all(np.isfinite(getattr(g, name))), f"{what}: {name} not finite on the grid"
    if T == 0.0:
        return g

    # Velocity across each transition: sampled just before and at it, it moves by no more
    # than the acceleration allows in between.
    eps = 1e-9 * T
    a_bound = np.maximum(np.max(np.abs(g.ddq), axis=0), L.ddq_max)
    for t in transitions(plan):
        if t <= eps:
            continue
        before, at = plan.sample(t - eps), plan.sample(t)
        jump = np.abs(at.dq - before.dq)
        assert np.all(jump <= 2.0 * eps * a_bound + 1e-12 * L.dq_max), \
            f"{what}: velocity jumps by {jump} at t = {t} (T = {T})"

    # Velocity and position are the integrals of the acceleration and velocity on the grid:
    # the trapezoid rule is exact to L h^2 / 4 for an integrand with Lipschitz constant L.
    h = ts[1] - ts[0]
    jerk = 2.0 * np.maximum(np.max(np.abs(g.dddq), axis=0), L.dddq_max)
    dv = np.abs(np.diff(g.dq, axis=0) - 0.5 * h * (g.ddq[1:] + g.ddq[:-1]))
    assert np.all(dv <= jerk * h * h / 4 + 1e-12 * L.dq_max), \
        f"{what}: velocity not the integral of ddq, off by {np.max(dv, axis=0)} (T = {T})"
    dx = np.abs(np.diff(g.q, axis=0) - 0.5 * h * (g.dq[1:] + g.dq[:-1]))
    assert np.all(dx <= a_bound * h * h / 4 + 1e-12 * travel), \
        f"{what}: position not the integral of dq, off by {np.max(dx, axis=0)} (T = {T})"
    return g


def frozen_grid(plan: mb.BrakePlan) -> np.ndarray:
    """A fine grid plus each transition and the instants just inside it."""
    T = plan.duration
    t = transitions(plan)
    eps = 1e-9 * T
    return np.clip(np.concatenate([np.linspace(0.0, T, GRID), t, t - eps, t + eps]), 0.0, T)


def assert_frozen_limits(plan: mb.BrakePlan, state: mb.BrakeState, L: mb.Limits, what: str) -> None:
    """With M and Mdot frozen at the trigger: |ddq| <= ddq_max, |dddq| <= dddq_max,
    M ddq in [tau_min - n, tau_max - n], |M dddq + Mdot ddq| <= dtau_max (1e-9 relative)."""
    if plan.duration == 0.0:
        return
    s = plan.sample_many(frozen_grid(plan))
    M, Mdot, n = np.asarray(state.M), np.asarray(state.Mdot), np.asarray(state.n)
    ratio = {
        "ddq": np.max(np.abs(s.ddq) / L.ddq_max),
        "dddq": np.max(np.abs(s.dddq) / L.dddq_max),
        "tau": np.max(np.where(s.tau > 0, s.tau / (L.tau_max - n), s.tau / (L.tau_min - n))),
        "dtau": np.max(np.abs(s.dddq @ M.T + s.ddq @ Mdot.T) / L.dtau_max),
    }
    np.testing.assert_allclose(s.tau, s.ddq @ M.T, rtol=0, atol=1e-12 * np.max(L.tau_max), err_msg=what)
    assert max(ratio.values()) <= 1.0 + LIMIT_TOL, f"{what}: ratios to the limits {ratio}"


@pytest.mark.parametrize("method", mb.METHODS)
def test_valid_inputs_give_valid_plans(method, count, seed):
    """Every method, random valid inputs: a valid plan holding its limits with M frozen."""
    @given(cases())
    def check(case):
        what = describe(case, method)
        plan = mb.BrakePlanner(case.limits, method).plan(case.state)
        assert not {"start_above_velocity_limit", "start_above_acceleration_limit"} & plan.flags, what
        assert_valid_plan(plan, case.state, case.limits, what)
        if method in mb.planner.JOINT_SPACE_METHODS or "modal_box_exceeded" not in plan.flags:
            assert_frozen_limits(plan, case.state, case.limits, what)

    run(check, count, seed, 100)


@pytest.mark.parametrize("method", mb.METHODS)
def test_a_state_at_rest_plans_a_stop_of_zero_duration(method, count, seed):
    @given(cases())
    def check(case):
        s = case.state
        rest = mb.BrakeState(q=s.q, dq=np.zeros(case.dofs), ddq=np.zeros(case.dofs), M=s.M, Mdot=s.Mdot, n=s.n)
        plan = mb.BrakePlanner(case.limits, method).plan(rest)
        assert plan.duration == 0.0, describe(case, method)
        np.testing.assert_array_equal(plan.stop_positions, s.q)
        assert_valid_plan(plan, rest, case.limits, describe(case, method))

    run(check, count, seed, 15)


def test_plan_sample_many_equals_sample(count, seed):
    """sample_many at any times equals sample at each, every method (exactly)."""
    @given(cases(), st.sampled_from(mb.METHODS), st.lists(st.floats(-0.1, 2.0), min_size=1, max_size=8))
    def check(case, method, fractions):
        plan = mb.BrakePlanner(case.limits, method).plan(case.state)
        ts = np.array(fractions) * plan.duration
        many = plan.sample_many(ts)
        for k, t in enumerate(ts):
            one = plan.sample(t)
            for name in one._fields:
                np.testing.assert_array_equal(getattr(many, name)[k], getattr(one, name))

    run(check, count, seed, 30)


# --- modal decomposition and modal limits --------------------------------------------------------

def test_modal_decomposition_of_valid_mass_matrices(count, seed):
    """M = Q diag(m) Q^T with Q orthogonal and m ascending and positive, to 1e-12 relative."""
    @given(DOFS.flatmap(mass_matrices))
    def check(M):
        Q, m = mb.modal_decomposition(M)
        scale = np.max(np.abs(M))
        assert np.all(np.isfinite(Q)) and np.all(np.isfinite(m))
        assert np.all(m > 0) and np.all(np.diff(m) >= 0), m
        np.testing.assert_allclose(Q.T @ Q, np.eye(M.shape[0]), rtol=0, atol=1e-12)
        np.testing.assert_allclose((Q * m) @ Q.T, M, rtol=0, atol=1e-12 * scale)

    run(check, count, seed, 40)


def image_range(Q: np.ndarray, low: np.ndarray, high: np.ndarray) -> tuple:
    """The joint range of y = Q x over the modal box low <= x <= high, per row."""
    return np.minimum(Q * low, Q * high).sum(axis=1), np.maximum(Q * low, Q * high).sum(axis=1)


@pytest.mark.parametrize("method", mb.MODAL_METHODS)
def test_modal_limits_of_valid_inputs_map_inside_the_joint_limits(method, count, seed):
    """Finite boxes of positive width whose images lie inside the joint velocity,
    acceleration, jerk and compensated torque limits (1e-12 relative)."""
    @given(cases())
    def check(case):
        s, L = case.state, case.limits
        ml = mb.modal_limits(s.M, L, method, Mdot=s.Mdot, dq=s.dq, ddq=s.ddq, n=s.n)
        for name in ("dq_max", "ddq_min", "ddq_max", "dddq_max", "tau_min", "tau_max"):
            assert np.all(np.isfinite(getattr(ml, name))), f"{name} = {getattr(ml, name)}"
        assert np.all(ml.dq_max > 0) and np.all(ml.dddq_max > 0), (ml.dq_max, ml.dddq_max)
        assert np.all(ml.ddq_min <= 0) and np.all(ml.ddq_max >= 0) and np.all(ml.ddq_min < ml.ddq_max)
        tol = 1 + 1e-12
        for low, high, bound in ((-ml.dq_max, ml.dq_max, L.dq_max), (ml.ddq_min, ml.ddq_max, L.ddq_max),
                                 (-ml.dddq_max, ml.dddq_max, L.dddq_max)):
            lo, hi = image_range(ml.Q, low, high)
            assert np.all(hi <= bound * tol) and np.all(lo >= -bound * tol), (lo, hi, bound)
        lo, hi = image_range(ml.Q * ml.m, ml.ddq_min, ml.ddq_max)
        assert np.all(hi <= (L.tau_max - s.n) + 1e-12 * L.tau_max), (hi, L.tau_max - s.n)
        assert np.all(lo >= (L.tau_min - s.n) - 1e-12 * L.tau_max), (lo, L.tau_min - s.n)

    run(check, count, seed, 30)


# --- the robot -----------------------------------------------------------------------------------

def torque_box_holds_zero(robot: mb.Robot, state: mb.BrakeState) -> bool:
    L = robot.limits
    return bool(np.all(L.tau_max - state.n > 0) and np.all(L.tau_min - state.n < 0))


@pytest.mark.parametrize("method", mb.METHODS)
def test_robot_plan_and_predict(panda3, method, count, seed):
    """Robot.plan (with the model pass for direct, critical) gives a valid plan; predict
    stops at its duration with finite distances, path length >= displacement."""
    planner = mb.BrakePlanner(panda3.limits, method)

    @given(robot_states(panda3))
    def check(state):
        assume(torque_box_holds_zero(panda3, state))
        what = f"{method}: q={state.q.tolist()} dq={state.dq.tolist()} ddq={state.ddq.tolist()}"
        plan = panda3.plan(planner, state)
        assert_valid_plan(plan, state, panda3.limits, what)
        pred = panda3.predict(plan, dt=1e-2)
        assert pred.stopping_time == plan.duration, what
        for name in ("displacement", "path_length"):
            value = getattr(pred, name)
            assert math.isfinite(value) and value >= 0.0, f"{what}: {name} = {value}"
        assert pred.path_length >= pred.displacement - 1e-12, what
        for name in ("q", "dq", "ee_position", "ee_velocity", "t"):
            assert np.all(np.isfinite(getattr(pred, name))), f"{what}: {name} not finite"

    run(check, count, seed, 40)


#: The largest rate of the rate-limited torque / dtau_max (Robot.torque_rate: the Panda's
#: command M ddq + C dq) along a critical stop of robot.plan that docs/methods/critical.md
#: reports (900 random states).
CRITICAL_MODEL_RATE = 1.0004


def model_torque_rate(robot: mb.Robot, plan: mb.BrakePlan) -> float:
    """The largest |Robot.torque_rate| / dtau_max on a grid and just inside every knot."""
    T = plan.duration
    t = np.asarray(plan.core.knot_times, dtype=float)
    eps = 1e-9 * T
    ts = np.clip(np.concatenate([np.linspace(0.0, T, 201), t[:-1] + eps, t[1:] - eps]), 0.0, T)
    s = plan.sample_many(ts)
    rates = [robot.torque_rate(q, dq, ddq, dddq) for q, dq, ddq, dddq in zip(s.q, s.dq, s.ddq, s.dddq)]
    return float(np.max(np.abs(rates) / robot.limits.dtau_max))


def test_robot_plan_critical_keeps_the_torque_rate_with_the_model(panda3, count, seed):
    """An unflagged critical stop of robot.plan keeps the rated torque rate with the model
    within the documented 1.0004 of dtau_max (what it cannot keep it must flag)."""
    planner = mb.BrakePlanner(panda3.limits, "critical")

    @given(robot_states(panda3))
    def check(state):
        assume(torque_box_holds_zero(panda3, state))
        plan = panda3.plan(planner, state)
        assume(plan.duration > 0.0 and not plan.flags)
        rate = model_torque_rate(panda3, plan)
        assert rate <= CRITICAL_MODEL_RATE, \
            f"q={state.q.tolist()} dq={state.dq.tolist()} ddq={state.ddq.tolist()}: torque rate {rate} of dtau_max"

    run(check, count, seed, 20)


@pytest.mark.parametrize("name", ("q", "dq", "ddq"))
def test_robot_refuses_non_finite_and_huge_states_naming_the_entry(panda3, name, count, seed):
    """robot.state and robot.plan: NaN, inf or 1e300 in q, dq or ddq raise a ModalbrakeError
    naming the vector and joint."""
    planner = mb.BrakePlanner(panda3.limits, "critical")

    @given(st.data(), robot_states(panda3), st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300]))
    def check(data, state, value):
        j = data.draw(st.integers(0, panda3.dofs - 1))
        values = {k: np.array(getattr(state, k), dtype=float) for k in ("q", "dq", "ddq")}
        values[name][j] = value
        e = refusal(lambda: panda3.plan(planner, panda3.state(**values)))
        assert_names(e, name, {(j, -1)})

    run(check, count, seed, 20)


# --- refused inputs ------------------------------------------------------------------------------

def refusal(call) -> mb.ModalbrakeError:
    """Calls ``call``, which must raise a ModalbrakeError (never return, never another type)."""
    try:
        result = call()
    except mb.ModalbrakeError as e:
        return e
    except Exception as e:  # noqa: BLE001 - any other type is the failure under test
        raise AssertionError(f"{type(e).__name__} instead of a ModalbrakeError: {e}") from e
    duration = getattr(result, "duration", None)
    raise AssertionError(f"accepted, returned {result!r}" + ("" if duration is None else f", duration {duration}"))


def plan_or_refuse_limits(values: dict, state: dict, method: str):
    """Builds the limits and plans from ``state``: the first refusal is the one reported."""
    L = mb.Limits(**values)
    return mb.BrakePlanner(L, method).plan(mb.BrakeState(**state))


def assert_names(e: mb.ModalbrakeError, field: str, entries) -> None:
    """The error names ``field`` and, where ``entries`` (allowed (index, column) pairs) is
    given, the entry."""
    assert e.field == field, f"field {e.field!r}, expected {field!r}: {e}"
    if entries is not None:
        assert (e.index, e.column) in entries, f"(index, column) = ({e.index}, {e.column}), expected {entries}: {e}"


@st.composite
def entries(draw, case: Case, names) -> tuple:
    """A field of the case among ``names``, and one of its entries: (name, (row, column))
    with column -1 for vectors."""
    name = draw(st.sampled_from(names))
    i = draw(st.integers(0, case.dofs - 1))
    j = draw(st.integers(0, case.dofs - 1)) if name in MATRICES else -1
    return name, (i, j)


def with_entry(case: Case, name: str, entry: tuple, value: float) -> tuple:
    """(limits values, state values) of the case with one entry set (a matrix entry and its
    mirror, so that only ``value`` is wrong)."""
    lv, sv = limit_values(case.limits), state_values(case.state)
    i, j = entry
    if name in LIMIT_FIELDS:
        lv[name][i] = value
    elif name in MATRICES:
        sv[name][i, j] = sv[name][j, i] = value
    else:
        sv[name][i] = value
    return lv, sv


def allowed(name: str, entry: tuple) -> set:
    i, j = entry
    return {(i, j), (j, i)} if name in MATRICES else {(i, -1)}


@pytest.mark.parametrize("method", mb.METHODS)
def test_non_finite_entries_are_refused_naming_the_entry(method, count, seed):
    @given(st.data(), cases(), st.sampled_from([math.nan, math.inf, -math.inf]))
    def check(data, case, value):
        name, entry = data.draw(entries(case, VECTORS + MATRICES + LIMIT_FIELDS))
        lv, sv = with_entry(case, name, entry, value)
        e = refusal(lambda: plan_or_refuse_limits(lv, sv, method))
        assert_names(e, name, allowed(name, entry))

    run(check, count, seed, 60)


@pytest.mark.parametrize("method", mb.METHODS)
def test_huge_finite_entries_are_refused_naming_the_entry(method, count, seed):
    """1e300-like magnitudes are outside every quantity's range: refused, never planned."""
    @given(st.data(), cases(), st.floats(1e200, 1e308), st.sampled_from([1.0, -1.0]))
    def check(data, case, magnitude, sign):
        name, entry = data.draw(entries(case, VECTORS + MATRICES + LIMIT_FIELDS))
        if name in HALF_WIDTHS or name == "q_max":
            sign = 1.0  # a non-positive limit is a refusal of its own
        elif name == "q_min" or name == "tau_min":
            sign = -1.0
        lv, sv = with_entry(case, name, entry, sign * magnitude)
        e = refusal(lambda: plan_or_refuse_limits(lv, sv, method))
        assert_names(e, name, allowed(name, entry) if name != "M" else None)

    run(check, count, seed, 60)


@pytest.mark.parametrize("method", mb.METHODS)
def test_wrong_sizes_are_refused_naming_the_input(method, count, seed):
    # dq_max sets the number of joints of the limits: the other fields are checked against it.
    names = VECTORS + MATRICES + tuple(f for f in LIMIT_FIELDS if f != "dq_max")

    @given(cases(), st.sampled_from(names), st.sampled_from([-1, 1]), st.booleans())
    def check(case, name, change, square):
        lv, sv = limit_values(case.limits), state_values(case.state)
        size = case.dofs + change
        assume(size >= 1)
        if name in MATRICES:
            sv[name] = np.eye(size) if square else np.ones((case.dofs, size))
        elif name in LIMIT_FIELDS:
            lv[name] = np.resize(lv[name], size)
        else:
            sv[name] = np.resize(sv[name], size)
        e = refusal(lambda: plan_or_refuse_limits(lv, sv, method))
        assert_names(e, name, None)

    run(check, count, seed, 20)


def test_non_positive_limits_are_refused_naming_the_joint(count, seed):
    @given(st.data(), cases(), st.sampled_from(HALF_WIDTHS), st.floats(-1e3, 0.0))
    def check(data, case, name, value):
        j = data.draw(st.integers(0, case.dofs - 1))
        lv, _ = with_entry(case, name, (j, -1), value)
        e = refusal(lambda: mb.Limits(**lv))
        assert_names(e, name, {(j, -1)})

    run(check, count, seed, 30)


def test_inverted_bounds_are_refused_naming_the_joint(count, seed):
    """q_min >= q_max on a joint, and tau_min >= 0 (no braking torque below zero)."""
    @given(st.data(), cases(), st.floats(0.0, 3.0), st.booleans())
    def check(data, case, excess, torque):
        j = data.draw(st.integers(0, case.dofs - 1))
        lv = limit_values(case.limits)
        if torque:
            lv["tau_min"][j] = excess
            fields = {"tau_min"}
        else:
            lv["q_min"][j] = lv["q_max"][j] + excess
            fields = {"q_min", "q_max"}
        e = refusal(lambda: mb.Limits(**lv))
        assert e.field in fields and e.index == j, str(e)

    run(check, count, seed, 30)


def call_with_mass_matrix(M: np.ndarray, case: Case, call: str):
    """``call`` ("modal_decomposition" or a planner method) of M, as a function of nothing."""
    s = case.state
    if call == "modal_decomposition":
        return lambda: mb.modal_decomposition(M)
    return lambda: mb.BrakePlanner(case.limits, call).plan(
        mb.BrakeState(q=s.q, dq=s.dq, ddq=s.ddq, M=M, Mdot=s.Mdot, n=s.n))


MASS_MATRIX_CALLS = ("modal_decomposition",) + mb.METHODS


@pytest.mark.parametrize("call", MASS_MATRIX_CALLS)
def test_asymmetric_mass_matrices_are_refused_naming_the_entry(call, count, seed):
    @given(st.data(), cases(), st.floats(1e-6, 1.0))
    def check(data, case, share):
        assume(case.dofs >= 2)
        i = data.draw(st.integers(0, case.dofs - 2))
        j = data.draw(st.integers(i + 1, case.dofs - 1))
        M = np.array(case.state.M, dtype=float)
        M[i, j] += share * max(1.0, np.max(np.abs(M)))
        e = refusal(call_with_mass_matrix(M, case, call))
        assert isinstance(e, mb.NotSymmetricError), f"{type(e).__name__}: {e}"
        assert_names(e, "M", {(i, j), (j, i)})

    run(check, count, seed, 15)


def eigenvalue_sets(low: float, high: float):
    """Eigenvalues in [1, 10] kg m^2 except one, in [low, high] times the largest."""
    @st.composite
    def draw_set(draw, dofs):
        m = 1.0 + 9.0 * draw(unit(dofs))
        k = draw(st.integers(0, dofs - 1))
        m[k] = draw(st.floats(low, high)) * np.max(m)
        return m
    return draw_set


@pytest.mark.parametrize("call", MASS_MATRIX_CALLS)
def test_indefinite_mass_matrices_are_refused(call, count, seed):
    @given(st.data(), cases())
    def check(data, case):
        m = eigenvalue_sets(-10.0, -1e-6)
        M = data.draw(mass_matrices(case.dofs, eigenvalues=m(case.dofs)))
        e = refusal(call_with_mass_matrix(M, case, call))
        assert e.field == "M", str(e)

    run(check, count, seed, 15)


@pytest.mark.parametrize("call", MASS_MATRIX_CALLS)
def test_mass_matrices_singular_to_working_precision_are_refused_by_every_method(call, count, seed):
    """Smallest eigenvalue at most 1e-13 of the largest (down to slightly negative): the
    same refusal for every method as for the modal decomposition (m_min > 1e-12 m_max).
    A single joint's 1 x 1 matrix has one eigenvalue, its own largest: it cannot be
    singular relative to itself, so the cases have two joints or more."""
    @given(st.data(), cases())
    def check(data, case):
        assume(case.dofs > 1)
        m = eigenvalue_sets(-1e-16, 1e-13)
        M = data.draw(mass_matrices(case.dofs, eigenvalues=m(case.dofs)))
        e = refusal(call_with_mass_matrix(M, case, call))
        assert e.field == "M", str(e)

    run(check, count, seed, 15)


@pytest.mark.parametrize("call", MASS_MATRIX_CALLS)
def test_mass_matrices_below_the_smallest_inertia_are_refused_by_every_method(call, count, seed):
    """Well conditioned, one joint or more, but an eigenvalue below 1e-9 kg m^2 (no joint has
    so little inertia): refused naming M, as a singular matrix is."""
    @given(st.data(), cases(), st.floats(1e-300, 0.99e-9))
    def check(data, case, smallest):
        m = 1.0 + 9.0 * data.draw(unit(case.dofs))
        M = np.diag(m / np.max(m) * smallest)
        e = refusal(call_with_mass_matrix(M, case, call))
        assert e.field == "M", str(e)

    run(check, count, seed, 15)


# --- a velocity below the rest threshold ---------------------------------------------------------

@pytest.mark.parametrize("method", mb.METHODS)
def test_a_tiny_velocity_on_one_joint_is_rest(method, count, seed):
    """|dq_j| in [5e-324, 1e-13] (the tail of a velocity filter): the plan is the plan with
    dq_j = 0, valid and holding its limits; a refusal may only name dq[j]."""
    @given(st.data(), cases(), st.floats(5e-324, 1e-13), st.sampled_from([1.0, -1.0]), st.booleans())
    def check(data, case, tiny, sign, others_at_rest):
        j = data.draw(st.integers(0, case.dofs - 1))
        s = case.state
        dq = np.zeros(case.dofs) if others_at_rest else np.array(s.dq, dtype=float)
        ddq = np.zeros(case.dofs) if others_at_rest else np.array(s.ddq, dtype=float)
        dq[j] = 0.0
        rest = mb.BrakeState(q=s.q, dq=dq.copy(), ddq=ddq, M=s.M, Mdot=s.Mdot, n=s.n)
        dq[j] = sign * tiny
        tiny_state = mb.BrakeState(q=s.q, dq=dq, ddq=ddq, M=s.M, Mdot=s.Mdot, n=s.n)
        planner = mb.BrakePlanner(case.limits, method)
        reference = planner.plan(rest)
        what = describe(Case(case.limits, tiny_state), method)
        try:
            plan = planner.plan(tiny_state)
        except mb.ModalbrakeError as e:
            assert_names(e, "dq", {(j, -1)})
            return
        assert_valid_plan(plan, tiny_state, case.limits, what)
        assert plan.duration == pytest.approx(reference.duration, rel=1e-9, abs=1e-12), \
            f"{what}: duration {plan.duration}, {reference.duration} with dq[{j}] = 0"
        if method in mb.planner.JOINT_SPACE_METHODS or "modal_box_exceeded" not in plan.flags:
            assert_frozen_limits(plan, tiny_state, case.limits, what)

    run(check, count, seed, 40)


@pytest.mark.parametrize("method", mb.planner.JOINT_SPACE_METHODS)
def test_robot_plan_with_a_tiny_velocity_names_only_what_was_passed(panda3, method, count, seed):
    """Robot.plan from dq with one entry below the rest threshold: a valid plan, or a
    refusal naming dq[j], never an input the caller did not pass."""
    planner = mb.BrakePlanner(panda3.limits, method)

    @given(st.data(), robot_states(panda3), st.floats(5e-324, 1e-13))
    def check(data, state, tiny):
        j = data.draw(st.integers(0, panda3.dofs - 1))
        dq = np.array(state.dq, dtype=float)
        dq[j] = tiny
        tiny_state = panda3.state(state.q, dq, state.ddq)
        assume(torque_box_holds_zero(panda3, tiny_state))
        try:
            plan = panda3.plan(planner, tiny_state)
        except mb.ModalbrakeError as e:
            assert_names(e, "dq", {(j, -1)})
            return
        assert_valid_plan(plan, tiny_state, panda3.limits, f"{method}: q={state.q.tolist()} dq={dq.tolist()}")

    run(check, count, seed, 10)
