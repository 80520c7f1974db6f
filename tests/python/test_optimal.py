"""The time-optimal braking NLP (modalbrake.optimal): symbolic dynamics, solutions, failures, batches.

Small grids (N = 24) keep the file fast; bench/optimal.py runs the paper's N = 100.
Stated tolerances (docs/optimal.md):
- symbolic M(q) vs pin.crba: 1e-12 absolute (the entries are O(1) kg m^2);
- verified limit ratios: dq, ddq, dddq <= 1 + 1e-7 (held everywhere by construction),
  q, tau~, d(tau~)/dt <= 1 + 1e-4 (imposed at the nodes only), final |dq|, |ddq| <= 1e-8;
- discretisation: T at N = 24 lies at most 5 % above the continuous optimum (measured
  at N = 25: up to 2.7 % above N = 200, which is within 0.15 % of N = 100), so no
  feasible real-time plan may be shorter than 0.95 T.
"""

import pickle

import numpy as np
import pinocchio as pin
import pytest

import modalbrake as mb
from modalbrake.optimal import OptimalBraking, OptimalSolveError, OptimalStop, SymbolicDynamics, solve_many
from modalbrake.robot import PANDA_READY
from modalbrake.urdf_source import example_robot_data_file

N = 24
EXACT_TOL = 1e-7      # limits held everywhere by construction
NODE_TOL = 1e-4       # limits imposed at the nodes, checked between them
REST_TOL = 1e-8       # final |dq| [rad/s], |ddq| [rad/s^2]
DISCRETISATION = 0.05


def reference_states(robot):
    """The four states of docs/reference_states.md (for the 3-DoF Panda: signs on joints 1, 2, 4)."""
    lim, q = robot.limits, robot.neutral()
    up = np.ones(robot.dofs)
    s3 = up.copy()
    s3[-1] = -1
    return {
        "S1": robot.state(q, 0.5 * lim.dq_max * up),
        "S2": robot.state(q, 1.0 * lim.dq_max * up),
        "S3": robot.state(q, 1.0 * lim.dq_max * s3),
        "S4": robot.state(q, 0.8 * lim.dq_max * up, 0.3 * lim.ddq_max * up),
    }


def random_states(robot, rng, count):
    """Seeded states inside the limits, away from the position limits (stoppable)."""
    lim = robot.limits
    lo, hi = 0.75 * lim.q_min + 0.25 * lim.q_max, 0.25 * lim.q_min + 0.75 * lim.q_max
    return [robot.state(rng.uniform(lo, hi), rng.uniform(-1, 1, robot.dofs) * lim.dq_max,
                        rng.uniform(-0.5, 0.5, robot.dofs) * lim.ddq_max) for _ in range(count)]


@pytest.fixture(scope="module")
def solver(panda3):
    return OptimalBraking(panda3, intervals=N)


@pytest.fixture(scope="module")
def solved(solver, panda3):
    """(name, state, stop) for the reference states and three seeded random ones."""
    rng = np.random.default_rng(2024)
    states = dict(reference_states(panda3))
    states.update({f"random{i}": s for i, s in enumerate(random_states(panda3, rng, 3))})
    return [(name, state, solver.solve(state)) for name, state in states.items()]


# -- symbolic dynamics -------------------------------------------------------------------------

@pytest.mark.parametrize("robot_name", ["panda3", "panda7"])
def test_symbolic_mass_matrix_equals_crba(robot_name, request, rng):
    robot = request.getfixturevalue(robot_name)
    functions = SymbolicDynamics(robot.model).functions()
    lim = robot.limits
    worst = dict(M=0.0, rnea=0.0, dtau=0.0)
    for _ in range(50):
        q = rng.uniform(lim.q_min, lim.q_max)
        dq, ddq = rng.uniform(-1, 1, robot.dofs) * lim.dq_max, rng.uniform(-1, 1, robot.dofs) * lim.ddq_max
        dddq = rng.uniform(-1, 1, robot.dofs) * lim.dddq_max
        M_crba = pin.crba(robot.model, robot.data, q)
        M_crba = np.triu(M_crba) + np.triu(M_crba, 1).T
        worst["M"] = max(worst["M"], np.abs(np.array(functions["M"](q)) - M_crba).max())
        tau = np.array(functions["rnea"](q, dq, ddq)).ravel()
        worst["rnea"] = max(worst["rnea"], np.abs(tau - pin.rnea(robot.model, robot.data, q, dq, ddq)).max())
        dtau = np.array(functions["dtau"](q, dq, ddq, dddq)).ravel()
        expected = robot.mass_matrix_dot(q, dq) @ ddq + M_crba @ dddq
        worst["dtau"] = max(worst["dtau"], np.abs(dtau - expected).max() / max(1.0, np.abs(expected).max()))
    assert worst["M"] <= 1e-12, worst
    assert worst["rnea"] <= 1e-11, worst       # torques up to ~100 Nm
    assert worst["dtau"] <= 1e-12, worst       # relative to torque rates up to ~1e4 Nm/s


def test_unsupported_joint_is_refused():
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    model.appendBodyToJoint(joint, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(NotImplementedError, match="ball"):
        SymbolicDynamics(model)


# -- solutions ---------------------------------------------------------------------------------

def test_every_solve_converges_within_limits_and_reaches_rest(solved, panda3):
    lim = panda3.limits
    for name, state, stop in solved:
        assert stop.success, (name, stop.status)
        assert stop.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        assert stop.flags == frozenset(), (name, stop.flags)
        kinematic_bound = np.max(np.abs(state.dq) / lim.ddq_max)   # docs/lower_bounds.md
        assert stop.duration >= kinematic_bound - 1e-9, name
        v = stop.verification
        for quantity in ("dq", "ddq", "dddq"):
            assert getattr(v, quantity) <= 1 + EXACT_TOL, (name, quantity, getattr(v, quantity))
        for quantity in ("q", "tau", "dtau"):
            assert getattr(v, quantity) <= 1 + NODE_TOL, (name, quantity, getattr(v, quantity))
        assert v.final_dq <= REST_TOL and v.final_ddq <= REST_TOL, (name, v.final_dq, v.final_ddq)
        assert v.points == N * 10   # verify_points per interval


def test_reference_numbers_at_the_papers_grid(panda3):
    """N = 100 reproduces docs/reference_states.md (an independent multiple-shooting formulation), and the
    stop is decided by ddq_max and the 1000 Nm/s torque rate, never by the 87 Nm torque."""
    reference = {"S1": 0.1494, "S2": 0.2947, "S3": 0.2978, "S4": 0.2381}
    fine = OptimalBraking(panda3, intervals=100)
    for name, state in reference_states(panda3).items():
        stop = fine.solve(state)
        assert stop.success and not stop.flags, (name, stop.status, stop.flags)
        assert stop.duration == pytest.approx(reference[name], rel=1e-3), name
        assert stop.verification.ddq >= 1 - 1e-6, name
        assert 1 - 1e-6 <= stop.verification.dtau <= 1 + NODE_TOL, name
        assert stop.verification.tau < 0.5, name


def test_no_realtime_plan_is_shorter_than_the_optimum(solved, panda3):
    planners = [mb.BrakePlanner(panda3.limits, method) for method in mb.METHODS]
    for name, state, stop in solved:
        for planner in planners:
            plan = planner.plan(state)
            assert plan.duration >= (1 - DISCRETISATION) * stop.duration, (name, planner.method)


def test_stop_protocol(solved, panda3):
    _, state, stop = solved[3]   # S4: accelerating at the trigger
    T = stop.duration
    assert stop.method == "optimal"
    s0 = stop.sample(0.0)
    np.testing.assert_array_equal(s0.q, state.q)
    np.testing.assert_array_equal(s0.dq, state.dq)
    np.testing.assert_array_equal(s0.ddq, state.ddq)
    np.testing.assert_allclose(s0.tau, state.M @ state.ddq, rtol=1e-12, atol=1e-12)
    for t in (T, T + 0.1):
        rest = stop.sample(t)
        np.testing.assert_array_equal(rest.dq, 0.0)
        np.testing.assert_array_equal(rest.ddq, 0.0)
        np.testing.assert_array_equal(rest.q, stop.stop_positions)
    np.testing.assert_allclose(stop.stopping_angles, stop.stop_positions - state.q)
    np.testing.assert_array_equal(stop.sample(-0.1).q, state.q)   # before the trigger: clamped, as BrakePlan
    with pytest.raises(ValueError, match="finite"):
        stop.sample(float("nan"))
    ts = np.linspace(0, T, 301)
    s = stop.sample_many(ts)
    assert s.q.shape == (301, panda3.dofs)
    # tau = M(q(t)) ddq(t) of the model, and dq is the derivative of q.
    for i in range(0, 301, 30):
        np.testing.assert_allclose(s.tau[i], panda3.mass_matrix(s.q[i]) @ s.ddq[i], atol=1e-9)
    np.testing.assert_allclose(np.gradient(s.q, ts, axis=0)[1:-1], s.dq[1:-1], atol=1e-3)
    prediction = panda3.predict(stop, dt=1e-3)
    assert prediction.stopping_time == T
    np.testing.assert_allclose(prediction.q[-1], stop.stop_positions)
    copy = pickle.loads(pickle.dumps(stop))
    np.testing.assert_array_equal(copy.sample_many(ts).tau, s.tau)


def test_warm_and_cold_start_agree(solver, solved):
    for name, state, stop in solved[:4]:
        cold = solver.solve(state, warm_start="cold")
        assert cold.success, (name, cold.status)
        assert abs(cold.duration - stop.duration) <= 1e-7 * stop.duration, name
        np.testing.assert_allclose(cold.stop_positions, stop.stop_positions, atol=1e-4, err_msg=name)
        again = solver.solve(state, warm_start=stop)   # from an optimal stop: same solution
        assert abs(again.duration - stop.duration) <= 1e-7 * stop.duration, name


def test_tie_break_barely_moves_the_stopping_time(panda3, solved):
    untied = OptimalBraking(panda3, intervals=N, tie_break=0.0)
    for name, state, stop in solved[:4]:
        free = untied.solve(state)
        assert free.success, name
        assert 0 <= stop.duration - free.duration <= 1e-5 * free.duration + 1e-9, (name, stop.duration, free.duration)


def test_binding_asymmetric_torque_limit(panda3):
    """With tau_min = -0.1 tau_max the braking torque row binds and the stop lengthens."""
    panda = mb.Limits.panda()
    limits = mb.Limits(**{k: getattr(panda, k) for k in ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max",
                                                        "tau_max", "dtau_max")}, tau_min=-0.1 * panda.tau_max)
    q_locked = np.zeros(9)
    q_locked[:7] = PANDA_READY
    weak = mb.Robot.from_urdf(example_robot_data_file("panda_description/urdf/panda.urdf"), limits=limits,
                              moving_joints=[1, 2, 4], locked_configuration=q_locked)
    state = reference_states(weak)["S1"]
    stop = OptimalBraking(weak, intervals=N).solve(state)
    strong = OptimalBraking(panda3, intervals=N).solve(reference_states(panda3)["S1"])
    assert stop.success, stop.status
    assert stop.verification.tau >= 1 - 1e-3
    assert stop.verification.tau <= 1 + NODE_TOL
    assert stop.duration > 1.05 * strong.duration


def test_actuator_torque_bounds_along_the_stop(panda3):
    """torque_bounds="along" bounds tau_J = M ddq + n(q, dq) and the rate of the Panda's
    command tau_J - g with n along the stop; with n frozen at the trigger (the default,
    Assumption 1) that rate of S2 exceeds 1000 Nm/s. dtau_J of the verification equals
    finite differences of RNEA less gravity."""
    state = reference_states(panda3)["S2"]
    fine = 60   # the torque rate decides the stop only on a fine enough grid
    frozen = OptimalBraking(panda3, intervals=fine).solve(state)
    along = OptimalBraking(panda3, intervals=fine, torque_bounds="along").solve(state)
    assert along.success and not along.flags, (along.status, along.flags)
    assert along.verification.tau_J <= 1 + NODE_TOL
    assert 1 - 1e-2 <= along.verification.dtau_J <= 1 + NODE_TOL
    assert frozen.verification.dtau_J > 1.02
    assert "torque_rate_limit_exceeded" not in frozen.flags   # not imposed in that mode
    ts = np.linspace(0, along.duration, 4001)
    s = along.sample_many(ts)
    tau_J = np.array([panda3.inverse_dynamics(q, dq, ddq) for q, dq, ddq in zip(s.q, s.dq, s.ddq)])
    g = np.array([panda3.gravity(q) for q in s.q])
    command = panda3.limits.rate_limited_torque(tau_J, tau_J, g)  # the Panda's: tau_J - g
    rate = np.max(np.abs(np.diff(command, axis=0) / np.diff(ts)[:, None]) / panda3.limits.dtau_max)
    assert rate == pytest.approx(along.verification.dtau_J, abs=2e-3)


def test_start_above_the_velocity_limit_is_flagged(solver, panda3):
    state = panda3.state(panda3.neutral(), 1.002 * panda3.limits.dq_max)
    stop = solver.solve(state)
    assert stop.success, stop.status
    assert "start_above_velocity_limit" in stop.flags
    assert stop.verification.dq == pytest.approx(1.002, abs=1e-9)


def test_state_at_rest(solver, panda3):
    stop = solver.solve(panda3.state(panda3.neutral(), np.zeros(3)))
    assert stop.success and stop.status == "At_Rest" and stop.duration == 0.0
    np.testing.assert_array_equal(stop.sample(0.1).q, panda3.neutral())
    np.testing.assert_array_equal(stop.sample(0.1).dq, 0.0)


# -- failures ------------------------------------------------------------------------------------

def test_iteration_limit_reports_failure(panda3):
    stop = OptimalBraking(panda3, intervals=N, max_iter=1).solve(reference_states(panda3)["S2"])
    assert isinstance(stop, OptimalStop)
    assert not stop.success
    assert stop.status == "Maximum_Iterations_Exceeded"
    assert stop.iterations == 1
    assert np.isnan(stop.duration) and stop.verification is None
    with pytest.raises(OptimalSolveError, match="Maximum_Iterations_Exceeded"):
        stop.sample(0.0)
    with pytest.raises(OptimalSolveError):
        stop.stop_positions
    with pytest.raises(OptimalSolveError):
        panda3.predict(stop)


def test_unstoppable_before_the_position_limit_is_infeasible(solver, panda3):
    q = panda3.neutral().copy()
    q[2] = panda3.limits.q_max[2] - 0.02          # joint 4, 2 rad/s towards its upper limit
    stop = solver.solve(panda3.state(q, np.array([0.0, 0.0, 2.0])))
    assert not stop.success
    assert "Infeasible" in stop.status
    relaxed = OptimalBraking(panda3, intervals=N, position_limits=False).solve(panda3.state(q, np.array([0, 0, 2.0])))
    assert relaxed.success and relaxed.stop_positions[2] > panda3.limits.q_max[2]


def test_bad_input_raises_clearly(solver, panda3):
    for kwargs, match in ((dict(intervals=1), "intervals"), (dict(intervals=2.5), "intervals"),
                          (dict(tie_break=-1.0), "tie_break"), (dict(hessian="newton"), "hessian"),
                          (dict(verify_points=1), "verify_points"), (dict(tol=0.0), "tol"),
                          (dict(warm_start_method="fast"), "warm_start_method"),
                          (dict(torque_bounds="both"), "torque_bounds")):
        with pytest.raises(ValueError, match=match):
            OptimalBraking(panda3, **kwargs)
    with pytest.raises(TypeError):
        solve_many(panda3, [], intervals=N, tie_brake=1e-3)
    state = reference_states(panda3)["S1"]
    with pytest.raises(mb.InvalidInputError, match=r"state.dq has size 2, expected 3") as error:
        solver.solve(mb.BrakeState(q=state.q, dq=state.dq[:2], ddq=state.ddq, M=state.M))
    assert error.value.field == "dq"
    with pytest.raises(mb.InvalidInputError, match=r"state.ddq\[1\] = nan") as error:
        solver.solve(mb.BrakeState(q=state.q, dq=state.dq, ddq=np.array([0, np.nan, 0]), M=state.M))
    assert error.value.index == 1
    q = state.q.copy()
    q[1] = 2.0
    with pytest.raises(mb.InvalidInputError, match=r"q\[1\] = 2 is outside") as error:
        solver.solve(mb.BrakeState(q=q, dq=state.dq, ddq=state.ddq, M=state.M))
    assert error.value.bound == panda3.limits.q_max[1]
    with pytest.raises(ValueError, match="warm_start"):
        solver.solve(state, warm_start="hot")
    with pytest.raises(ValueError, match="joints"):
        seven = mb.Robot.panda()
        solver.solve(state, warm_start=mb.BrakePlanner(seven.limits).plan(seven.state(seven.neutral(),
                                                                                      seven.limits.dq_max / 2)))


# -- batches -------------------------------------------------------------------------------------

def test_solve_many_in_processes_equals_serial(panda3, rng):
    states = random_states(panda3, rng, 3)
    serial = solve_many(panda3, states, intervals=16, workers=1, progress=False)
    parallel = solve_many(panda3, states, intervals=16, workers=2, progress=False)
    assert len(serial) == len(parallel) == 3
    for a, b in zip(serial, parallel):
        assert a.success and b.success
        assert a.status == b.status and a.iterations == b.iterations
        assert abs(a.duration - b.duration) <= 1e-12
        np.testing.assert_allclose(a.stop_positions, b.stop_positions, atol=1e-12)
        assert a.verification == b.verification


# -- command line --------------------------------------------------------------------------------

def test_optimal_subcommand(capsys):
    import json

    from modalbrake.cli import main

    assert main(["optimal", "--intervals", "16", "--speed", "0.8", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["success"] and result["status"] == "Solve_Succeeded"
    assert [m["method"] for m in result["methods"]] == list(mb.METHODS)
    for m in result["methods"]:
        assert m["attainment"] == pytest.approx(result["T_optimal"] / m["duration"])
    assert result["verification"]["final_dq"] <= REST_TOL
