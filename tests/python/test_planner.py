"""The braking planner and its prediction, checked against the invariants a stop must keep.

Random cases (``--count`` per robot, seeded by ``--seed``, conftest.py): the 7-DoF and the
3-DoF Panda at q uniform in the position limits shrunk by 10 % about their centre, dq
uniform in the velocity limits, and a small ddq (uniform within 5 % of ddq_max, scaled
so that the compensated torque M ddq uses at most half of [tau_min - n, tau_max - n]).
Every method plans every case. A draw whose compensated torque box excludes zero (the
core refuses it with TorqueBoundsError, a legitimate refusal) is redrawn; none occurred
at the default seed, and the test asserts redraws stay below 1 %.

Tolerances (stated where used, collected here):

- sample(0) equals the trigger state (q, dq, ddq): 1e-12 absolute.
- rest at and after the duration: |dq|, |ddq| <= 1e-9; q equals stop_positions to 1e-12.
- limits on a dense grid, unless the plan is flagged "modal_box_exceeded":
  |ddq_j| <= ddq_max_j (1 + 1e-9), |dddq_j| <= dddq_max_j (1 + 1e-9), the compensated
  torque M(q0) ddq in [tau_min - n, tau_max - n] to 1e-9 tau_max_j.
- velocity: the largest |dq_j(t)| / dq_max_j along the plan is printed (run with ``-s`` or
  ``-rP`` to see it) and asserted <= max(1, |dq0_j| / dq_max_j) * 1.05 per joint.
- central finite differences (h = 1e-6) of sample_many against dq, ddq, dddq:
  1e-8 dq_max_j, 1e-5 ddq_max_j, 1e-3 dddq_max_j, at times whose window [t - h, t + h]
  lies inside one polynomial piece of every modal profile (the pieces' ends are rebuilt
  from the modal limits) and not in a blend shorter than 1e-4 s. Why these: in a blend of
  duration T_b with peak jerk J_i the truncation errors of the three differences are at
  most h^2 J_i / 6, h^2 J_i / (1.5 T_b) and h^2 J_i / (0.75 T_b^2) per modal coordinate,
  and sum |Q_ji| J_i <= dddq_max_j; with T_b >= 1e-4 s that is 1.7e-13, 6.7e-9 and
  1.3e-4 times dddq_max_j (Panda: dddq_max / ddq_max = 500), plus rounding ~1e-9.
- prediction: stopping_time == duration exactly; ee state at t = 0 to 1e-12; rest speed
  1e-9; path_length >= displacement - 1e-12; path_length equal to the trapezoid integral
  of |ee_velocity| to 1e-3 relative.
- the paper's reference states S1-S4 (docs/reference_states.md): duration >= kinematic bound - 1e-9 and
  >= NLP optimum - 2e-3 s; durations and attainment T_opt / T are printed.
"""

from dataclasses import dataclass

import numpy as np
import pytest

import modalbrake as mb
from modalbrake.robot import PANDA_READY

ROBOTS = {"panda7": None, "panda3": [1, 2, 4]}

START_TOL = 1e-12   # absolute, sample(0) against the trigger state
REST_TOL = 1e-9     # absolute, |dq| and |ddq| at and after the duration
STOP_TOL = 1e-12    # absolute [rad], sample(T).q against stop_positions
LIMIT_TOL = 1e-9    # relative, ddq, dddq and compensated torque on the grid
VELOCITY_SLACK = 1.05  # factor on max(1, |dq0_j| / dq_max_j)
GRID = 401          # dense grid points over [0, duration]

FD_H = 1e-6                                      # [s], central difference step
FD_TOL = {"dq": 1e-8, "ddq": 1e-5, "dddq": 1e-3}  # relative to dq_max, ddq_max, dddq_max
FD_MIN_BLEND = 1e-4                              # [s], shorter blends are skipped

PATH_RTOL = 1e-3    # path_length against the trapezoid integral of |ee_velocity|

# docs/reference_states.md: (speed fraction of 2.175 rad/s, signs on (j1, j2, j4), ddq0 fraction of
# ddq_max along the motion, kinematic bound [s], time-optimal NLP [s]).
REFERENCE = {
    "S1": (0.5, (1, 1, 1), 0.0, 0.1450, 0.1494),
    "S2": (1.0, (1, 1, 1), 0.0, 0.2900, 0.2947),
    "S3": (1.0, (1, 1, -1), 0.0, 0.2900, 0.2978),
    "S4": (0.8, (1, 1, 1), 0.3, 0.2320, 0.2381),
}
KINEMATIC_TOL = 1e-9  # [s]
NLP_TOL = 2e-3        # [s]


@pytest.fixture(scope="module")
def robots(panda7, panda3):
    """The conftest robots by name; ROBOTS gives their moving joints."""
    assert panda7.moving_joints == tuple(range(1, 8)) and list(panda3.moving_joints) == ROBOTS["panda3"]
    return {"panda7": panda7, "panda3": panda3}


# --- cases ---------------------------------------------------------------------------------------

@dataclass
class Case:
    robot: mb.Robot
    state: mb.BrakeState


def small_ddq(rng, robot: mb.Robot, M, n) -> np.ndarray:
    """Uniform within 5 % of ddq_max, scaled so that M ddq stays in half of [tau_min - n, tau_max - n]."""
    L = robot.limits
    ddq = rng.uniform(-0.05, 0.05, robot.dofs) * L.ddq_max
    tau = M @ ddq
    room = np.where(tau > 0, 0.5 * (L.tau_max - n), 0.5 * (L.tau_min - n))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(tau != 0, room / tau, np.inf)
    return min(1.0, float(np.min(ratio))) * ddq


def draw_cases(robot: mb.Robot, rng, count: int) -> list:
    """``count`` seeded random cases of ``robot`` (module docstring); redraws are counted."""
    L = robot.limits
    centre, half = 0.5 * (L.q_max + L.q_min), 0.45 * (L.q_max - L.q_min)
    cases, redraws = [], 0
    while len(cases) < count:
        q = rng.uniform(centre - half, centre + half)
        dq = rng.uniform(-L.dq_max, L.dq_max)
        n = robot.nonlinear_effects(q, dq)
        if np.any(L.tau_max - n <= 0) or np.any(L.tau_min - n >= 0):
            redraws += 1  # no braking torque left: refused by the core, by design
            continue
        ddq = small_ddq(rng, robot, robot.mass_matrix(q), n)
        cases.append(Case(robot, robot.state(q, dq, ddq)))
    assert redraws <= 0.01 * count + 1, f"{redraws} redraws for {count} cases"
    return cases


def all_plans(robots, rng, count, methods=mb.METHODS):
    """Yields (robot name, case, method, plan) for every robot, case and method."""
    for name in ROBOTS:
        for case in draw_cases(robots[name], rng, count):
            for method in methods:
                yield name, case, method, mb.BrakePlanner(case.robot.limits, method).plan(case.state)


def grid(T: float) -> np.ndarray:
    return np.linspace(0.0, T, GRID)


# --- random states: the plan ---------------------------------------------------------------------

def test_random_states_plan_invariants(robots, rng, count):
    """Every method, every case: finite duration, exact start, rest at the end, no NaN,
    limits held on a dense grid unless flagged "modal_box_exceeded"."""
    checked = flagged = 0
    for name, case, method, plan in all_plans(robots, rng, count):
        s, L = case.state, case.robot.limits
        what = f"{name} {method} q={s.q.tolist()} dq={s.dq.tolist()} ddq={s.ddq.tolist()}"
        T = plan.duration
        assert np.isfinite(T) and T >= 0.0, what
        assert plan.flags <= set(mb.FLAGS), what
        assert not {"start_above_velocity_limit", "start_above_acceleration_limit"} & plan.flags, what
        np.testing.assert_array_equal(plan.q0, s.q, err_msg=what)

        start = plan.sample(0.0)
        for got, want, field in ((start.q, s.q, "q"), (start.dq, s.dq, "dq"), (start.ddq, s.ddq, "ddq")):
            assert np.max(np.abs(got - want)) <= START_TOL, f"{what}: sample(0).{field}"

        for t in (T, T * (1 + 1e-12) + 1e-12, 1.5 * T + 0.1):
            end = plan.sample(t)
            assert np.max(np.abs(end.dq)) <= REST_TOL, f"{what}: dq at t = {t}"
            assert np.max(np.abs(end.ddq)) <= REST_TOL, f"{what}: ddq at t = {t}"
            assert np.max(np.abs(end.q - plan.stop_positions)) <= STOP_TOL, f"{what}: q at t = {t}"
        np.testing.assert_allclose(plan.stopping_angles, plan.stop_positions - s.q, rtol=0, atol=1e-15)

        g = plan.sample_many(grid(T))
        for field in g._fields:
            assert np.all(np.isfinite(getattr(g, field))), f"{what}: NaN in {field}"
        np.testing.assert_allclose(g.tau, g.ddq @ s.M.T, rtol=0, atol=1e-10 * np.max(L.tau_max))

        if "modal_box_exceeded" in plan.flags:
            flagged += 1
            continue
        checked += 1
        assert np.all(np.abs(g.ddq) <= L.ddq_max * (1 + LIMIT_TOL)), \
            f"{what}: |ddq| / ddq_max up to {np.max(np.abs(g.ddq) / L.ddq_max):.12g}"
        assert np.all(np.abs(g.dddq) <= L.dddq_max * (1 + LIMIT_TOL)), \
            f"{what}: |dddq| / dddq_max up to {np.max(np.abs(g.dddq) / L.dddq_max):.12g}"
        tol = LIMIT_TOL * L.tau_max
        assert np.all(g.tau <= L.tau_max - s.n + tol), f"{what}: tau above tau_max - n"
        assert np.all(g.tau >= L.tau_min - s.n - tol), f"{what}: tau below tau_min - n"
    print(f"\nlimits checked on {checked} plans, {flagged} flagged modal_box_exceeded (skipped)")


def test_random_states_velocity_ratio(robots, rng, count):
    """The largest |dq_j(t)| / dq_max_j along each plan: printed (what the README may state
    about velocity), asserted only within 5 % above max(1, |dq0_j| / dq_max_j). No bound
    of 1 is claimed: a ddq0 along the motion raises the speed before the brake takes hold,
    and the modal stop holds the modal velocity box, not the joint one."""
    worst = {}  # (robot, method) -> (ratio, description)
    for name, case, method, plan in all_plans(robots, rng, count):
        L, s = case.robot.limits, case.state
        g = plan.sample_many(grid(plan.duration))
        ratio = np.max(np.abs(g.dq), axis=0) / L.dq_max
        start = np.abs(s.dq) / L.dq_max
        key = (name, method)
        if ratio.max() > worst.get(key, (-1.0,))[0]:
            j = int(np.argmax(ratio))
            worst[key] = (float(ratio.max()), f"joint {j}, start {start[j]:.4f}, flags {sorted(plan.flags)}")
        bound = np.maximum(1.0, start) * VELOCITY_SLACK
        assert np.all(ratio <= bound), \
            f"{name} {method} dq={s.dq.tolist()}: |dq_j|/dq_max_j {ratio.tolist()} > {bound.tolist()}"
    print("\nlargest |dq_j(t)| / dq_max_j along the plan (random states, start inside the limits):")
    for (name, method), (ratio, where) in sorted(worst.items()):
        print(f"  {name:7s} {method:13s} {ratio:.6f}  ({where})")
    print(f"  overall max {max(r for r, _ in worst.values()):.6f}")


# --- random states: finite differences -----------------------------------------------------------

def modal_knots(plan: mb.BrakePlan, case: Case):
    """The polynomial pieces of every modal profile: (knot times, blends (start, end)).

    Rebuilt from the plan's modal data and the modal jerk limits J_i of the method the plan
    used (include/modalbrake/profile.hpp): first blend [0, c |a_b - a0|], final blend
    [T - c |a_b|, T], c = 1.5 / J_i; a coordinate at rest has none.
    """
    s, core = case.state, plan.core
    ml = mb.modal_limits(s.M, case.robot.limits, plan.method, Mdot=s.Mdot, dq=s.dq, ddq=s.ddq, n=s.n)
    assert np.max(np.abs(np.abs(ml.Q) - np.abs(core.Q))) <= 1e-12, "modal_limits and the plan disagree on Q"
    T, knots, blends = plan.duration, [0.0, plan.duration], []
    for i in range(len(core.m)):
        v0, a0, a_b = core.dq_Q0[i], core.ddq_Q0[i], core.braking_slopes[i]
        if v0 == 0.0 and a0 == 0.0:
            continue
        c = 1.5 / ml.dddq_max[i]
        first, last = (0.0, c * abs(a_b - a0)), (T - c * abs(a_b), T)
        knots += [first[1], last[0]]
        blends += [first, last]
    return np.array(knots), blends


def test_random_states_finite_differences(robots, rng, count):
    """Central differences (h = 1e-6) of sample_many agree with dq, ddq, dddq."""
    h, tested, total = FD_H, 0, 0
    cases = max(10, count // 5)
    for name, case, method, plan in all_plans(robots, rng, cases, mb.MODAL_METHODS):
        L, T = case.robot.limits, plan.duration
        if T == 0.0:
            continue
        knots, blends = modal_knots(plan, case)
        t = np.sort(np.concatenate([rng.uniform(0.0, T, 60), grid(T)[1:-1:8]]))
        keep = np.min(np.abs(t[:, None] - knots[None, :]), axis=1) > 2 * h
        for start, end in blends:
            if end - start < FD_MIN_BLEND:
                keep &= (t < start - 2 * h) | (t > end + 2 * h)
        total += t.size
        t = t[keep]
        if t.size == 0:
            continue
        tested += t.size
        tp, tm = t + h, t - h
        step = (tp - tm)[:, None]
        mid, up, down = plan.sample_many(t), plan.sample_many(tp), plan.sample_many(tm)

        # The rebuilt pieces are those of the plan: the modal jerk is zero on every braking
        # line and rest, and reaches J_i (within the grid) inside a jerk-limited blend.
        what = f"{name} {method} dq={case.state.dq.tolist()} ddq={case.state.ddq.tolist()}"
        for field, scale in (("dq", L.dq_max), ("ddq", L.ddq_max), ("dddq", L.dddq_max)):
            lower = {"dq": "q", "ddq": "dq", "dddq": "ddq"}[field]
            fd = (getattr(up, lower) - getattr(down, lower)) / step
            err = np.abs(fd - getattr(mid, field)) / scale
            assert np.max(err) <= FD_TOL[field], \
                f"{what}: d{lower}/dt vs {field}: {np.max(err):.3g} (relative to the limit) at t = " \
                f"{t[np.unravel_index(np.argmax(err), err.shape)[0]]:.9g} of T = {T:.9g}"
    assert tested >= 0.5 * total, f"finite differences tested at only {tested} of {total} times"
    print(f"\nfinite differences checked at {tested} of {total} times")


def test_modal_knots_match_the_plan(robots, rng, count):
    """The rebuilt pieces (used to place the finite differences) are those of the plan: on
    every braking line the modal acceleration equals a_b and the jerk is zero; at the middle
    of every blend the modal jerk peaks at 1.5 |da| / duration."""
    for name, case, method, plan in all_plans(robots, rng, max(5, count // 20), mb.MODAL_METHODS):
        core, T = plan.core, plan.duration
        if T == 0.0:
            continue
        ml = mb.modal_limits(case.state.M, case.robot.limits, plan.method, Mdot=case.state.Mdot,
                             dq=case.state.dq, ddq=case.state.ddq, n=case.state.n)
        for i in range(len(core.m)):
            v0, a0, a_b = core.dq_Q0[i], core.ddq_Q0[i], core.braking_slopes[i]
            if v0 == 0.0 and a0 == 0.0:
                continue
            c = 1.5 / ml.dddq_max[i]
            t1, t2 = c * abs(a_b - a0), T - c * abs(a_b)
            Qi = core.Q[:, i]
            if t2 - t1 > 1e-6:
                line = plan.sample(0.5 * (t1 + t2))
                assert abs(Qi @ line.ddq - a_b) <= 1e-9 * (1 + abs(a_b)), f"{name} {method} mode {i}: line a"
                assert abs(Qi @ line.dddq) <= 1e-6 * ml.dddq_max[i], f"{name} {method} mode {i}: line jerk"
            for start, end, da in ((0.0, t1, a_b - a0), (t2, T, -a_b)):
                if end - start > 1e-6:
                    j = Qi @ plan.sample(0.5 * (start + end)).dddq
                    assert abs(abs(j) - ml.dddq_max[i]) <= 1e-6 * ml.dddq_max[i], \
                        f"{name} {method} mode {i}: blend [{start}, {end}] peak jerk {j} vs J {ml.dddq_max[i]}"


# --- prediction ----------------------------------------------------------------------------------

def test_prediction(robots, rng, count):
    """The predicted end-effector trajectory starts at the trigger state, ends at rest,
    and its path length is the integral of the speed."""
    for name, case, method, plan in all_plans(robots, rng, max(5, count // 15)):
        robot, s = case.robot, case.state
        what = f"{name} {method} dq={s.dq.tolist()}"
        pred = robot.predict(plan, dt=1e-3)
        assert pred.stopping_time == plan.duration, what
        assert pred.t[0] == 0.0 and pred.t[-1] == plan.duration, what
        assert np.all(np.diff(pred.t) > 0), what
        assert pred.q.shape == (pred.t.size, robot.dofs) and pred.ee_position.shape == (pred.t.size, 3), what
        np.testing.assert_array_equal(pred.stopping_angles, plan.stopping_angles, err_msg=what)
        assert pred.path_length >= pred.displacement - 1e-12, what
        assert np.max(np.abs(pred.ee_position[0] - robot.ee_position(s.q))) <= 1e-12, what
        assert np.max(np.abs(pred.ee_velocity[0] - robot.ee_velocity(s.q, s.dq))) <= 1e-12, what
        assert np.max(np.abs(pred.ee_velocity[-1])) <= 1e-9, what
        speed = np.linalg.norm(pred.ee_velocity, axis=1)
        integral = float(np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(pred.t)))
        assert pred.path_length == pytest.approx(integral, rel=PATH_RTOL, abs=1e-12), \
            f"{what}: path_length {pred.path_length} vs integral of |v| {integral}"


# --- the paper's reference states ----------------------------------------------------------------

def test_reference_states(robots):
    """S1-S4 of docs/reference_states.md: no method beats the kinematic bound or the time-optimal NLP."""
    robot = robots["panda3"]
    L = robot.limits
    q0 = PANDA_READY[[0, 1, 3]]
    np.testing.assert_array_equal(robot.neutral(), q0)
    lines = ["", f"{'state':5s} {'method':13s} {'T [s]':>8s} {'T_opt/T':>8s}  flags"]
    for key, (speed, signs, accel, T_kin, T_opt) in REFERENCE.items():
        signs = np.array(signs, dtype=float)
        dq = speed * 2.175 * signs
        ddq = accel * L.ddq_max * signs
        assert max(np.abs(dq) / L.ddq_max) == pytest.approx(T_kin, abs=5e-5), f"{key}: kinematic bound"
        for method in mb.METHODS:
            plan = mb.BrakePlanner(L, method).plan(robot.state(q0, dq, ddq))
            T = plan.duration
            lines.append(f"{key:5s} {method:13s} {T:8.4f} {T_opt / T:8.3f}  {', '.join(sorted(plan.flags)) or '-'}")
            assert T >= T_kin - KINEMATIC_TOL, f"{key} {method}: T = {T} below the kinematic bound {T_kin}"
            assert T >= T_opt - NLP_TOL, f"{key} {method}: T = {T} below the NLP optimum {T_opt}"
            end = plan.sample(T)
            assert np.max(np.abs(end.dq)) <= REST_TOL and np.max(np.abs(end.ddq)) <= REST_TOL, f"{key} {method}"
    print("\n".join(lines))


# --- edge states ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("method", mb.METHODS)
def test_start_above_velocity_limit(robots, name, method):
    """1.2 dq_max at the ready pose: still a plan, flagged, that reaches rest."""
    robot = robots[name]
    L = robot.limits
    signs = np.where(np.arange(robot.dofs) % 2 == 0, 1.0, -1.0)
    q = robot.neutral()
    dq = 1.2 * L.dq_max * signs
    plan = mb.BrakePlanner(L, method).plan(robot.state(q, dq))
    assert "start_above_velocity_limit" in plan.flags
    assert np.isfinite(plan.duration) and plan.duration > 0
    for t in (plan.duration, 2 * plan.duration):
        end = plan.sample(t)
        assert np.max(np.abs(end.dq)) <= REST_TOL and np.max(np.abs(end.ddq)) <= REST_TOL
        assert np.max(np.abs(end.q - plan.stop_positions)) <= STOP_TOL
    g = plan.sample_many(grid(plan.duration))
    assert all(np.all(np.isfinite(getattr(g, f))) for f in g._fields)
    np.testing.assert_allclose(plan.sample(0.0).dq, dq, rtol=0, atol=START_TOL)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("method", mb.METHODS)
def test_state_at_rest(robots, rng, name, method):
    """dq = ddq = 0: duration 0, stop positions equal q, every sample is q at rest."""
    robot = robots[name]
    L = robot.limits
    for q in (robot.neutral(), rng.uniform(0.9 * L.q_min + 0.1 * L.q_max, 0.1 * L.q_min + 0.9 * L.q_max)):
        plan = mb.BrakePlanner(L, method).plan(robot.state(q, np.zeros(robot.dofs)))
        assert plan.duration == 0.0
        assert plan.flags == frozenset()
        np.testing.assert_array_equal(plan.stop_positions, q)
        np.testing.assert_array_equal(plan.stopping_angles, np.zeros(robot.dofs))
        for t in (0.0, 0.1):
            x = plan.sample(t)
            np.testing.assert_array_equal(x.q, q)
            for f in ("dq", "ddq", "dddq", "tau"):
                np.testing.assert_array_equal(getattr(x, f), np.zeros(robot.dofs))


# --- bad input -----------------------------------------------------------------------------------

@pytest.mark.parametrize("field", ["q", "dq"])
def test_nan_input_is_refused(robots, field):
    """A NaN in q or dq raises InvalidInputError naming the field and the entry, both from
    the robot model (robot.state) and from the core (a BrakeState built by hand)."""
    robot = robots["panda3"]
    planner = mb.BrakePlanner(robot.limits, "optimized")
    good = dict(q=robot.neutral(), dq=0.5 * robot.limits.dq_max)
    bad = dict(good)
    bad[field] = good[field].copy()
    bad[field][1] = np.nan

    with pytest.raises(mb.InvalidInputError) as info:
        robot.state(bad["q"], bad["dq"])
    assert (info.value.field, info.value.index, info.value.code) == (field, 1, mb.Result.ErrorNotFinite.value)
    assert np.isnan(info.value.value)

    state = robot.state(good["q"], good["dq"])
    state = mb.BrakeState(q=bad["q"], dq=bad["dq"], ddq=state.ddq, M=state.M, Mdot=state.Mdot, n=state.n)
    with pytest.raises(mb.InvalidInputError) as info:
        planner.plan(state)
    assert (info.value.field, info.value.index, info.value.code) == (field, 1, mb.Result.ErrorNotFinite.value)
    assert np.isnan(info.value.value)


def test_wrong_size_dq_is_refused(robots):
    """dq of size 2 for 3 moving joints: InvalidInputError naming dq, found 2, expected 3."""
    robot = robots["panda3"]
    q, dq = robot.neutral(), 0.5 * robot.limits.dq_max
    with pytest.raises(mb.InvalidInputError) as info:
        robot.state(q, dq[:2])
    e = info.value
    assert (e.field, e.code, e.value, e.bound) == ("dq", mb.Result.ErrorWrongSize.value, 2.0, 3.0)

    state = robot.state(q, dq)
    state = mb.BrakeState(q=q, dq=dq[:2], ddq=state.ddq, M=state.M, Mdot=state.Mdot, n=state.n)
    with pytest.raises(mb.InvalidInputError) as info:
        mb.BrakePlanner(robot.limits, "conservative").plan(state)
    e = info.value
    assert (e.field, e.code, e.value, e.bound) == ("dq", mb.Result.ErrorWrongSize.value, 2.0, 3.0)


def test_unknown_method_is_refused(robots):
    with pytest.raises(ValueError, match="method"):
        mb.BrakePlanner(robots["panda3"].limits, "fastest")


def test_state_from_measured_torque_gives_n():
    """BrakeState(tau=...) holds n = tau - M ddq, so a planner sees the same state as with n."""
    robot = mb.Robot.panda()
    state = robot.state(PANDA_READY, 0.5 * robot.limits.dq_max, 0.1 * robot.limits.ddq_max)
    tau = state.M @ state.ddq + state.n
    from_tau = mb.BrakeState(q=state.q, dq=state.dq, ddq=state.ddq, M=state.M, Mdot=state.Mdot, tau=tau)
    np.testing.assert_allclose(from_tau.n, state.n, atol=1e-12)
    planner = mb.BrakePlanner(robot.limits, "orthant")  # the torque bounds depend on n
    assert planner.plan(from_tau).duration == pytest.approx(planner.plan(state).duration, rel=1e-12)


@pytest.mark.parametrize("tau, field, index", [("both", "tau", -1), ("short", "tau", -1), ("nan", "tau", 2)])
def test_state_from_measured_torque_rejects_bad_tau(tau, field, index):
    robot = mb.Robot.panda()
    state = robot.state(PANDA_READY, 0.5 * robot.limits.dq_max, np.zeros(7))
    value = {"both": state.n, "short": state.n[:3], "nan": np.where(np.arange(7) == 2, np.nan, state.n)}[tau]
    with pytest.raises(mb.InvalidInputError) as error:
        mb.BrakeState(q=state.q, dq=state.dq, ddq=state.ddq, M=state.M, n=state.n if tau == "both" else None,
                      tau=value)
    assert error.value.field == field and error.value.index == index
