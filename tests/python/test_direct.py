"""The direct stop (method "direct", include/modalbrake/direct_stop.hpp) on the Panda.

What the modal methods do not promise and the direct stop does: the torque rate
M(q0) dddq + Mdot ddq within dtau_max everywhere, and near time-optimality. The generic
invariants (exact start, rest, limits, prediction, refused inputs) run for every
method in test_planner.py; these tests add what is particular to "direct".

Tolerances: limits 1e-9 relative on a dense grid; the reference states S1-S4
(docs/reference_states.md): duration at least the kinematic bound, and at least 96.5 % of the NLP optimum there
(measured 97.0-99.5 %, printed).
"""

import dataclasses

import numpy as np
import pytest

import modalbrake as mb
from modalbrake.robot import PANDA_READY

LIMIT_TOL = 1e-9
GRID = 2001

# docs/reference_states.md: (speed fraction, signs on (j1, j2, j4), ddq0 fraction along the motion, NLP optimum [s]).
REFERENCE = {
    "S1": (0.5, (1, 1, 1), 0.0, 0.1494),
    "S2": (1.0, (1, 1, 1), 0.0, 0.2947),
    "S3": (1.0, (1, 1, -1), 0.0, 0.2978),
    "S4": (0.8, (1, 1, 1), 0.3, 0.2381),
}
ATTAINMENT = 0.965


def torque_rate(plan: mb.BrakePlan, state: mb.BrakeState, s: mb.Sample) -> np.ndarray:
    """d/dt (M ddq) with M and Mdot frozen at the trigger: M dddq + Mdot ddq."""
    return s.dddq @ state.M.T + s.ddq @ state.Mdot.T


def ratios(robot: mb.Robot, state: mb.BrakeState, plan: mb.BrakePlan) -> dict:
    L = robot.limits
    s = plan.sample_many(np.linspace(0.0, plan.duration, GRID))
    hi, lo = L.tau_max - state.n, L.tau_min - state.n
    return {
        "ddq": np.max(np.abs(s.ddq) / L.ddq_max),
        "dddq": np.max(np.abs(s.dddq) / L.dddq_max),
        "tau": np.max(np.where(s.tau > 0, s.tau / hi, s.tau / lo)),
        "dtau": np.max(np.abs(torque_rate(plan, state, s)) / L.dtau_max),
    }


def test_reference_states_are_near_optimal(panda3):
    L = panda3.limits
    q0 = PANDA_READY[[0, 1, 3]]
    planner = mb.BrakePlanner(L, "direct")
    lines = ["", "state  T_direct [s]  T_opt [s]  attainment"]
    for key, (speed, signs, accel, T_opt) in REFERENCE.items():
        signs = np.array(signs, dtype=float)
        dq = speed * L.dq_max * signs
        state = panda3.state(q0, dq, accel * L.ddq_max * signs)
        plan = planner.plan(state)
        T = plan.duration
        lines.append(f"{key:5s}  {T:12.4f}  {T_opt:9.4f}  {T_opt / T:10.4f}")
        assert T >= np.max(np.abs(dq) / L.ddq_max) - 1e-12, f"{key}: below the kinematic bound"
        assert T_opt / T >= ATTAINMENT, f"{key}: attainment {T_opt / T:.4f}"
        assert plan.flags == frozenset(), f"{key}: {plan.flags}"
        r = ratios(panda3, state, plan)
        assert max(r.values()) <= 1 + LIMIT_TOL, f"{key}: {r}"
        assert r["ddq"] == pytest.approx(1.0, abs=1e-9), f"{key}: the plateau uses the acceleration limit"
    print("\n".join(lines))


def test_random_states_keep_every_limit_including_torque_rate(panda7, panda3, rng, count):
    """Random q, dq within the limits, ddq up to 30 % of ddq_max: every limit on the grid."""
    worst = {}
    for robot in (panda7, panda3):
        L = robot.limits
        planner = mb.BrakePlanner(L, "direct")
        centre, half = 0.5 * (L.q_max + L.q_min), 0.45 * (L.q_max - L.q_min)
        for _ in range(max(20, count // 3)):
            q = rng.uniform(centre - half, centre + half)
            dq = rng.uniform(-L.dq_max, L.dq_max)
            ddq = rng.uniform(-0.3, 0.3, robot.dofs) * L.ddq_max
            state = robot.state(q, dq, ddq)
            if np.any(np.abs(state.M @ ddq) > 0.5 * np.minimum(L.tau_max - state.n, state.n - L.tau_min)):
                continue  # a start beyond the torque limits is a different test
            plan = planner.plan(state)
            r = ratios(robot, state, plan)
            for k, v in r.items():
                worst[k] = max(worst.get(k, 0.0), v)
            assert max(r.values()) <= 1 + LIMIT_TOL, f"q={q.tolist()} dq={dq.tolist()} ddq={ddq.tolist()}: {r}"
            end = plan.sample(plan.duration)
            assert np.max(np.abs(end.dq)) <= 1e-9 and np.max(np.abs(end.ddq)) <= 1e-9
    print(f"\nlargest ratios to the limits over the random states: {worst}")
    assert worst["dtau"] == pytest.approx(1.0, abs=1e-6), "the torque-rate limit is the one the ramps use"


def test_direct_plan_exposes_its_phases(panda3):
    L = panda3.limits
    state = panda3.state(panda3.neutral(), 0.5 * L.dq_max)
    plan = mb.BrakePlanner(L, "direct").plan(state)
    core = plan.core
    assert plan.method == "direct"
    assert core.r1 + core.h + core.r2 == pytest.approx(plan.duration, rel=1e-15)
    mid = plan.sample(core.r1 + 0.5 * core.h)
    np.testing.assert_allclose(mid.ddq, core.ddq_p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mid.dddq, 0.0, atol=0)
    # Against the motion: ddq0 = 0, so the plateau is exactly -dq0 / D.
    direction = -state.dq / np.linalg.norm(state.dq)
    np.testing.assert_allclose(core.ddq_p / np.linalg.norm(core.ddq_p), direction, rtol=0, atol=1e-12)


def test_position_limit_splits_the_stop_and_keeps_every_joint_inside(panda3):
    """The position limit of the least critical joint (joint 1, fastest to stop on its own)
    moved to 90 % of its unsplit travel: the crossing joint gets its own trapezoid
    (core.groups == 2), every joint stays inside on a dense grid, and every other limit holds."""
    L = panda3.limits
    state = panda3.state(PANDA_READY[[0, 1, 3]], L.dq_max * np.array([0.3, 1.0, 0.5]))
    unsplit = mb.BrakePlanner(L, "direct").plan(state)
    assert unsplit.core.groups == 1 and "position_limit_crossed" not in unsplit.flags
    j = 0  # |dq_j| / ddq_max_j: 0.044 s for joint 1, 0.29 s for joint 2, 0.087 s for joint 4
    travel = unsplit.stop_positions[j] - state.q[j]
    q_max = L.q_max.copy()
    q_max[j] = state.q[j] + 0.9 * travel
    tight = dataclasses.replace(L, q_max=q_max)
    plan = mb.BrakePlanner(tight, "direct").plan(state)
    assert plan.core.groups == 2 and 0.0 < plan.core.share < 1.0
    assert "position_limit_crossed" not in plan.flags
    s = plan.sample_many(np.linspace(0.0, plan.duration, GRID))
    assert np.all(s.q <= tight.q_max + 1e-12) and np.all(s.q >= tight.q_min - 1e-12)
    assert plan.stop_positions[j] <= q_max[j]
    r = ratios(panda3, state, plan)
    assert max(r.values()) <= 1 + LIMIT_TOL, r
    # Planned through the model, the split holds the torque rate under M(q(t)) along the stop
    # too (instants at both groups' ramps); frozen at the trigger it does not.
    def rate_under_moving_M(p):
        s = p.sample_many(np.linspace(0.0, p.duration, 400))
        return max(np.max(np.abs(panda3.mass_matrix(q) @ dddq) / L.dtau_max) for q, dddq in zip(s.q, s.dddq))

    assert rate_under_moving_M(plan) > 1.05
    modelled = panda3.plan(mb.BrakePlanner(tight, "direct"), state)
    assert modelled.core.groups == 2 and not modelled.flags
    assert rate_under_moving_M(modelled) <= 1.0
    # A limit closer than dq^2 / (2 ddq_max) no stop can keep: the plan is the direct stop, flagged.
    q_max = L.q_max.copy()
    q_max[1] = state.q[1] + 0.5 * state.dq[1] ** 2 / (2 * L.ddq_max[1])
    tight = dataclasses.replace(L, q_max=q_max)
    kept = mb.BrakePlanner(tight, "direct").plan(state)
    assert kept.core.groups == 1 and "position_limit_crossed" in kept.flags
    assert kept.duration == pytest.approx(unsplit.duration, rel=1e-12)
