"""The critical-joint stop (method "critical", include/modalbrake/critical_stop.hpp) on the Panda.

What it adds to the direct stop: the critical joint c = argmax |dq_j| / ddq_max_j held at
its acceleration limit from a few ms after the trigger, the others spending their slack
on short ramps of c; never longer than the direct stop, which it falls back to. The
generic invariants (exact start, rest, prediction, refused inputs) run for every method
in test_planner.py.

Tolerances: limits 1e-9 relative on a dense grid (M and Mdot frozen at the trigger, or
M(q(t)) through robot.plan); the reference states S1-S4 (docs/reference_states.md): at least 98 % of
the NLP optimum (measured 98.4-99.9 %, printed), against 96.5 % for direct.
"""

import numpy as np
import pytest

import modalbrake as mb
from modalbrake.robot import PANDA_READY, model_instants
from test_direct import GRID, LIMIT_TOL, REFERENCE, ratios

ATTAINMENT = 0.98


def test_reference_states_are_nearer_optimal_than_direct(panda3):
    L = panda3.limits
    q0 = PANDA_READY[[0, 1, 3]]
    critical, direct = mb.BrakePlanner(L, "critical"), mb.BrakePlanner(L, "direct")
    lines = ["", "state  T_critical [s]  T_direct [s]  T_opt [s]  attainment"]
    for key, (speed, signs, accel, T_opt) in REFERENCE.items():
        signs = np.array(signs, dtype=float)
        state = panda3.state(q0, speed * L.dq_max * signs, accel * L.ddq_max * signs)
        plan, fallback = critical.plan(state), direct.plan(state)
        lines.append(f"{key:5s}  {plan.duration:14.4f}  {fallback.duration:12.4f}  {T_opt:9.4f}  "
                     f"{T_opt / plan.duration:10.4f}")
        assert plan.method == "critical" and plan.core.critical, key
        assert plan.duration < fallback.duration, key
        assert T_opt / plan.duration >= ATTAINMENT, f"{key}: attainment {T_opt / plan.duration:.4f}"
        assert plan.flags == frozenset(), f"{key}: {plan.flags}"
        r = ratios(panda3, state, plan)
        assert max(r.values()) <= 1 + LIMIT_TOL, f"{key}: {r}"
        # c holds its acceleration limit through the middle (knots 2 and 3: the plateau).
        c = plan.core.critical_joint
        assert np.all(np.abs(plan.core.knot_accelerations[2:4, c]) == pytest.approx(L.ddq_max[c], rel=1e-12))
    print("\n".join(lines))


def test_random_states_keep_every_limit_and_never_lose_to_direct(panda7, panda3, rng, count):
    found = 0
    for robot in (panda7, panda3):
        L = robot.limits
        critical, direct = mb.BrakePlanner(L, "critical"), mb.BrakePlanner(L, "direct")
        centre, half = 0.5 * (L.q_max + L.q_min), 0.45 * (L.q_max - L.q_min)
        for _ in range(max(20, count // 3)):
            q = rng.uniform(centre - half, centre + half)
            state = robot.state(q, rng.uniform(-L.dq_max, L.dq_max), rng.uniform(-0.3, 0.3, robot.dofs) * L.ddq_max)
            if np.any(np.abs(state.M @ state.ddq) > 0.5 * np.minimum(L.tau_max - state.n, state.n - L.tau_min)):
                continue  # a start beyond the torque limits is a different test
            plan, fallback = critical.plan(state), direct.plan(state)
            r = ratios(robot, state, plan)
            assert max(r.values()) <= 1 + LIMIT_TOL, f"q={q.tolist()}: {r}"
            if len(plan.flags) == len(fallback.flags):
                assert plan.duration <= fallback.duration * (1 + 1e-12)
            found += plan.core.critical
            end = plan.sample(plan.duration)
            assert np.max(np.abs(end.dq)) <= 1e-9 and np.max(np.abs(end.ddq)) <= 1e-9
    assert found > 0, "the critical structure was never used"


def test_robot_plan_holds_the_torque_rate_under_the_moving_mass_matrix(panda3):
    """Frozen at the trigger, the critical stop's torque rate under M(q(t)) breaks the
    limit (it rides the limits closer than direct); through robot.plan it holds, with the
    rate of C dq (the Panda's command leaves gravity to the robot) added."""
    L = panda3.limits
    q0 = PANDA_READY[[0, 1, 3]]
    state = panda3.state(q0, L.dq_max * np.array([1.0, 1.0, 1.0]))
    planner = mb.BrakePlanner(L, "critical")

    def rate_under_moving_M(p):
        s = p.sample_many(np.linspace(0.0, p.duration, GRID))
        return max(np.max(np.abs(panda3.torque_rate(q, dq, ddq, dddq)) / L.dtau_max)
                   for q, dq, ddq, dddq in zip(s.q, s.dq, s.ddq, s.dddq))

    frozen, modelled = planner.plan(state), panda3.plan(planner, state)
    print(f"\ntorque rate under M(q(t)) / dtau_max: frozen {rate_under_moving_M(frozen):.4f}, "
          f"robot.plan {rate_under_moving_M(modelled):.4f}")
    assert rate_under_moving_M(frozen) > 1.0
    assert rate_under_moving_M(modelled) <= 1.0 + 1e-3  # Mdot(q(t), dq(t)) is evaluated, not planned
    assert modelled.core.critical


def test_robot_plan_holds_the_full_torque_rate_on_random_states(panda3, rng):
    """Along robot.plan's critical stops, the rate of the Panda's command d/dt (M(q) ddq +
    C(q, dq) dq) = M(q) dddq + Mdot(q, dq) ddq + dn/dt - dg/dt stays within dtau_max on random states (q in the middle half of the range,
    dq within dq_max, ddq along the motion: bench/attainment.py's states). Before the rate
    of n was taken at the middle's plateau and the model pass repeated from its own plan,
    37 of 300 such states passed the limit, by up to 4.4 %."""
    L = panda3.limits
    planner = mb.BrakePlanner(L, "critical")
    worst = []
    for _ in range(60):
        q = rng.uniform(0.75 * L.q_min + 0.25 * L.q_max, 0.25 * L.q_min + 0.75 * L.q_max)
        dq = rng.uniform(-1, 1, 3) * L.dq_max
        ddq = rng.uniform(-0.5, 0.5) * np.min(L.ddq_max / np.maximum(np.abs(dq), 1e-9)) * dq
        plan = panda3.plan(planner, panda3.state(q, dq, ddq))
        s = plan.sample_many(np.linspace(0.0, plan.duration, 400))
        worst.append(max(np.max(np.abs(panda3.torque_rate(q, dq, ddq, dddq)) / L.dtau_max)
                         for q, dq, ddq, dddq in zip(s.q, s.dq, s.ddq, s.dddq)))
    print(f"\nfull torque rate / dtau_max over 60 states: median {np.median(worst):.4f}, max {max(worst):.4f}")
    assert max(worst) <= 1.0 + 1e-3  # the model is evaluated at instants, between them it moves
    assert np.median(worst) > 0.99   # and the stops do ride the limit


# Random states (bench/attainment.py's kind) whose model passes did not settle: the plan
# from a direct stop's instants, or one whose middle's ramps or rest moved between passes,
# reached 1.002-1.005 of the torque rate before robot.plan checked that the instants and
# the rest position it planned at are its own.
UNSETTLED_STATES = [
    ([-0.9481684584402256, 0.5705375092073109, -1.2990265376903043],
     [1.9131675759225182, 0.5615014345055706, -1.195540526071746],
     [0.8570631873792461, 0.2515421101799256, -0.5355797300829904]),
    ([0.40632039332348246, 0.7322050373012247, -1.1191043236632405],
     [-1.4746112917102332, -0.09858957846928616, -0.03511319817130746],
     [-7.342241622261426, -0.4908876736722051, -0.1748322331135031]),
    ([0.2996480227425766, -0.02243586536782916, -1.1890913738053632],
     [-1.9807916090934967, 0.6926338105326991, 0.48180737732503925],
     [1.9006121936133253, -0.6645970529983056, -0.4623045514292675]),
]


@pytest.mark.parametrize("q, dq, ddq", UNSETTLED_STATES)
def test_robot_plan_keeps_a_stop_planned_at_its_own_points(panda3, q, dq, ddq):
    """robot.plan takes a critical stop only where it rests and has its model instants
    where the plan it was planned from did; else the better of the two that take turns.
    Either way the full torque rate stays within the limit."""
    L = panda3.limits
    plan = panda3.plan(mb.BrakePlanner(L, "critical"), panda3.state(np.array(q), np.array(dq), np.array(ddq)))
    s = plan.sample_many(np.linspace(0.0, plan.duration, 2000))
    worst = max(np.max(np.abs(panda3.mass_matrix(q) @ dddq + panda3.mass_matrix_dot(q, dq) @ ddq
                              + panda3.nonlinear_effects_rate(q, dq, ddq)) / L.dtau_max)
                for q, dq, ddq, dddq in zip(s.q, s.dq, s.ddq, s.dddq))
    assert worst <= 1.0 + 1e-3


def test_a_position_limit_the_critical_stop_would_cross_gets_the_direct_split(panda3):
    import dataclasses

    L = panda3.limits
    state = panda3.state(PANDA_READY[[0, 1, 3]], 0.8 * L.dq_max)
    free = mb.BrakePlanner(L, "critical").plan(state)
    j = int(np.argmin(np.abs(state.dq) / L.ddq_max))  # the joint with the most time to spare
    q_max = L.q_max.copy()
    q_max[j] = state.q[j] + 0.9 * (free.stop_positions[j] - state.q[j])
    tight = dataclasses.replace(L, q_max=q_max)
    plan = mb.BrakePlanner(tight, "critical").plan(state)
    assert not plan.core.critical and "position_limit_crossed" not in plan.flags
    s = plan.sample_many(np.linspace(0.0, plan.duration, GRID))
    assert np.all(s.q[:, j] <= q_max[j] + 1e-12)


def test_a_joint_the_trigger_speeds_along_its_motion_is_braked_within_its_speed_limit(panda3):
    """State #75 of the attainment benchmark's seeded sequence (joint 4 at 0.999 of dq_max,
    the trigger accelerating it along its motion at 0.28 of ddq_max; joint 4 is c): the
    first search's entry is long enough for joint 4's speed to peak past its limit
    before its acceleration turns. Held back, c's fixed acceleration bounds the entry's
    length instead, and the stop keeps the limit, with M frozen and with the model."""
    from bench.attainment_settings import admitted_states

    states, indices = admitted_states(panda3, 76, seed=0, ddq_mode="along")
    state = states[indices.index(75)]
    L = panda3.limits
    planner = mb.BrakePlanner(L, "critical")
    for plan in (planner.plan(state), panda3.plan(planner, state)):
        assert plan.core.critical and "velocity_limit_exceeded" not in plan.flags
        s = plan.sample_many(np.linspace(0.0, plan.duration, GRID))
        assert np.max(np.abs(s.dq) / L.dq_max) <= 1.0 + 1e-9


def test_critical_plan_exposes_its_knots(panda3):
    L = panda3.limits
    state = panda3.state(panda3.neutral(), 0.5 * L.dq_max)
    plan = mb.BrakePlanner(L, "critical").plan(state)
    core = plan.core
    t, a = core.knot_times, core.knot_accelerations
    assert t[0] == 0.0 and t[-1] == pytest.approx(plan.duration, rel=1e-15) and np.all(np.diff(t) >= 0)
    assert a.shape == (t.size, 3)
    np.testing.assert_allclose(plan.sample_many(t[:-1]).ddq, a[:-1], atol=1e-12)
    np.testing.assert_allclose(a[-1], 0.0, atol=0)


def test_model_instants_let_each_phase_use_the_mass_matrices_around_it(panda3):
    """With each instant's t the limits of each phase are held under M at the trigger and
    the matrices of the instants around it, not under all of them: never a longer stop on
    the reference states; a t for some instants only is refused."""
    L = panda3.limits
    planner = mb.BrakePlanner(L, "critical")
    q0 = PANDA_READY[[0, 1, 3]]
    for key, (speed, signs, accel, _) in REFERENCE.items():
        signs = np.array(signs, dtype=float)
        state = panda3.state(q0, speed * L.dq_max * signs, accel * L.ddq_max * signs)
        timed = panda3.plan(planner, state)
        first = planner.plan(state)
        instants = model_instants(first)  # where robot.plan evaluates M
        M_path = [panda3.mass_matrix(q) for q in first.sample_many(instants).q]
        everywhere = planner.plan(state, mb.StopModel([mb.ModelInstant(M) for M in M_path], 1e-3 * L.dtau_max))
        around = planner.plan(state, mb.StopModel([mb.ModelInstant(M, t) for M, t in zip(M_path, instants)],
                                                  1e-3 * L.dtau_max))
        assert around.duration <= everywhere.duration * (1 + 1e-9), key
        assert timed.core.critical, key
    some_timed = [mb.ModelInstant(M, t) for M, t in zip(M_path[:2], instants)] + [mb.ModelInstant(M_path[2])]
    with pytest.raises(mb.InvalidInputError) as error:
        planner.plan(state, mb.StopModel(some_timed))
    assert (error.value.field, error.value.instant) == ("t", 2)
    with pytest.raises(ValueError, match="StopModel"):
        mb.BrakePlanner(L, "optimized").plan(state, mb.StopModel(some_timed[:1]))


def test_the_reserve_along_the_stop_is_kept_free_in_its_phase(panda3):
    """An instant's dtau_reserve: a reserve at the last two instants (the exit's) lengthens
    the exit only (the direct fallback would keep it everywhere); None is the trigger's
    reserve; a negative one is refused naming the field and the instant."""
    L = panda3.limits
    state = panda3.state(PANDA_READY[[0, 1, 3]], 0.8 * L.dq_max)
    planner = mb.BrakePlanner(L, "critical")
    first = planner.plan(state)
    instants = model_instants(first)

    def model(reserves):
        return mb.StopModel([mb.ModelInstant(state.M, t, dtau_reserve=r) for t, r in zip(instants, reserves)])

    zero = [np.zeros(3)] * 4
    free = planner.plan(state, model(zero))
    exit_reserved = planner.plan(state, model(zero[:2] + [0.3 * L.dtau_max] * 2))
    assert free.core.critical and exit_reserved.core.critical
    assert free.duration == pytest.approx(first.duration, rel=1e-9)  # M frozen, nothing reserved: the same stop
    t_free, t_res = free.core.knot_times, exit_reserved.core.knot_times
    assert t_res[1] == pytest.approx(t_free[1], rel=1e-9)             # the entry is untouched
    assert t_res[5] - t_res[4] > 1.3 * (t_free[5] - t_free[4])         # the exit has 70 % of the torque rate
    trigger = planner.plan(state, model([None] * 4))
    assert trigger.duration == pytest.approx(free.duration, rel=1e-9)  # dtau_reserve (zero) everywhere
    with pytest.raises(mb.InvalidInputError) as error:
        planner.plan(state, model(zero[:1] + [-np.ones(3)] * 3))
    assert (error.value.field, error.value.instant) == ("dtau_reserve", 1)
    assert str(error.value).startswith("instants[1].dtau_reserve[0] = -1")


def test_the_rate_of_n_takes_from_one_side_only(panda3):
    """dtau_shift: with n's rate passed signed, the stop needs less than with its
    magnitude kept free on both sides (dtau_reserve), and stays within the limit with it
    added; a shift past the limit or of the wrong size is refused naming the field."""
    L = panda3.limits
    state = panda3.state(PANDA_READY[[0, 1, 3]], 0.8 * L.dq_max)
    planner = mb.BrakePlanner(L, "critical")
    shift = 0.3 * L.dtau_max * np.array([1.0, -1.0, 1.0])
    signed = planner.plan(state, mb.StopModel(dtau_shift=shift))
    symmetric = planner.plan(state, mb.StopModel(dtau_reserve=np.abs(shift)))
    assert signed.core.critical and symmetric.core.critical
    assert signed.duration < symmetric.duration
    s = signed.sample_many(np.linspace(0.0, signed.duration, GRID))
    rate = np.array([state.M @ dddq + state.Mdot @ ddq + shift for ddq, dddq in zip(s.ddq, s.dddq)])
    assert np.max(np.abs(rate) / L.dtau_max) <= 1 + LIMIT_TOL
    with pytest.raises(mb.InfeasibleLimitsError) as error:
        planner.plan(state, mb.StopModel(dtau_shift=1.5 * L.dtau_max))
    assert error.value.field == "dtau_reserve" and str(error.value).startswith("no torque rate left: dtau_reserve[0]")
    with pytest.raises(mb.InvalidInputError) as error:
        planner.plan(state, mb.StopModel([mb.ModelInstant(state.M, dtau_shift=np.zeros(2))]))
    assert (error.value.field, error.value.instant) == ("dtau_shift", 0)
    with pytest.raises(ValueError, match="StopModel"):
        mb.BrakePlanner(L, "conservative").plan(state, mb.StopModel(dtau_shift=shift))


def test_the_rate_of_n_growing_with_the_acceleration_is_held(panda3):
    """dn_dv (dn/d(dq) at the trigger, from the model): the stop keeps M dddq + (Mdot +
    dn_dv) ddq + dtau_shift within the limit, which the stop without it breaks; a
    non-finite dn_dv, an instant's Mdot with a NaN and its dn_dv of the wrong size are
    refused naming the field."""
    L = panda3.limits
    state = panda3.state(PANDA_READY[[0, 1, 3]], 0.8 * L.dq_max, 0.2 * L.ddq_max)
    dn_dq, dn_dv = panda3.nonlinear_effects_derivatives(state.q, state.dq)
    shift = dn_dq @ state.dq
    planner = mb.BrakePlanner(L, "critical")

    def worst_rate(plan):
        s = plan.sample_many(np.linspace(0.0, plan.duration, GRID))
        return max(np.max(np.abs(state.M @ dddq + (state.Mdot + dn_dv) @ ddq + shift) / L.dtau_max)
                   for ddq, dddq in zip(s.ddq, s.dddq))

    assert worst_rate(planner.plan(state, mb.StopModel(dtau_shift=shift, dn_dv=dn_dv))) <= 1 + LIMIT_TOL
    assert worst_rate(planner.plan(state, mb.StopModel(dtau_shift=shift))) > 1 + 1e-3
    bad = dn_dv.copy()
    bad[1, 2] = np.inf
    with pytest.raises(mb.InvalidInputError) as error:
        planner.plan(state, mb.StopModel(dn_dv=bad))
    assert error.value.field == "dn_dv" and (error.value.index, error.value.column) == (1, 2)
    partial = np.zeros((3, 3))
    partial[0, 1] = np.nan
    with pytest.raises(mb.InvalidInputError) as error:
        planner.plan(state, mb.StopModel([mb.ModelInstant(state.M, 0.1, Mdot=partial)]))
    assert (error.value.field, error.value.instant, error.value.index, error.value.column) == ("Mdot", 0, 0, 1)
    with pytest.raises(mb.InvalidInputError) as error:
        planner.plan(state, mb.StopModel([mb.ModelInstant(state.M), mb.ModelInstant(state.M, dn_dv=np.zeros((2, 2)))]))
    assert (error.value.field, error.value.instant) == ("dn_dv", 1)


def test_a_work_budget_too_small_for_the_search_gives_the_direct_stop_flagged(panda3):
    L = panda3.limits
    q0 = PANDA_READY[[0, 1, 3]]
    state = panda3.state(q0, 0.8 * L.dq_max * np.array([1.0, -1.0, 1.0]), np.zeros(3))
    default = mb.BrakePlanner(L, "critical").plan(state)
    starved = mb.BrakePlanner(L, "critical", work_budget=(1, 1000)).plan(state)
    direct = mb.BrakePlanner(L, "direct").plan(state)
    assert default.core.critical and "work_budget_exhausted" not in default.flags
    assert "work_budget_exhausted" in starved.flags and not starved.core.critical
    assert starved.duration == pytest.approx(direct.duration, rel=1e-12)
    assert default.duration < starved.duration
    assert mb.BrakePlanner(L, "critical", work_budget=(10 ** 6, 10 ** 8)).plan(state).duration == default.duration


@pytest.mark.parametrize("budget, field, shown", [((0, 1000), "work_budget[0] (LP solves)", "= 0 "),
                                                  ((100, -1), "work_budget[1] (simplex pivots)", "= -1 "),
                                                  ((100,), "work_budget", "(100,)"), ("100", "work_budget", "'100'")])
def test_a_work_budget_that_is_not_two_positive_counts_is_refused(panda3, budget, field, shown):
    with pytest.raises(mb.InvalidInputError) as error:
        mb.BrakePlanner(panda3.limits, "critical", work_budget=budget)
    assert error.value.field == field and shown in str(error.value)


def test_only_the_critical_stop_takes_a_work_budget(panda3):
    with pytest.raises(ValueError, match="work_budget"):
        mb.BrakePlanner(panda3.limits, "direct", work_budget=(100, 1000))
