"""Robot.plan through the core's model pass on the C++ Pinocchio model gives the stop of
the same policy written in Python (reference_model_pass.py, on the same model numbers;
pin's are tested against them in test_core_model.py): the same duration and knots to
1e-9 on random Panda (3 and 7 DoF) and UR5 states, for both joint-space methods; the
modal methods are the planner's own stop."""

import numpy as np
import pytest

import modalbrake as mb
from modalbrake import catalogue

import reference_model_pass as reference

TOLERANCE = 1e-9
ROBOTS = {"panda 3": lambda: mb.Robot.panda(moving_joints=[1, 2, 4]), "panda 7": mb.Robot.panda,
          "ur5": lambda: catalogue.load("ur5")}


def random_state(robot, rng):
    """Near the ready pose, up to 90 % of the speed limits, a small acceleration."""
    L = robot.limits
    q = np.clip(robot.neutral() + rng.uniform(-0.5, 0.5, robot.dofs), L.q_min + 0.1, L.q_max - 0.1)
    dq = rng.uniform(-0.9, 0.9, robot.dofs) * L.dq_max
    ddq = rng.uniform(-0.05, 0.05, robot.dofs) * L.ddq_max
    return robot.state(q, dq, ddq)


def assert_same_stop(core, python, what):
    assert core.method == python.method
    assert abs(core.duration - python.duration) <= TOLERANCE * python.duration, what
    np.testing.assert_allclose(core.stop_positions, python.stop_positions, rtol=0, atol=TOLERANCE, err_msg=what)
    if python.method == "critical":
        assert core.core.critical == python.core.critical, what
        np.testing.assert_allclose(core.core.knot_times, python.core.knot_times, rtol=0,
                                   atol=TOLERANCE * python.duration, err_msg=what)
        np.testing.assert_allclose(core.core.knot_accelerations, python.core.knot_accelerations, rtol=0,
                                   atol=TOLERANCE * np.abs(python.core.knot_accelerations).max(), err_msg=what)
    else:
        for ramp in ("r1", "h", "r2"):
            assert abs(getattr(core.core, ramp) - getattr(python.core, ramp)) <= TOLERANCE * python.duration, what
        np.testing.assert_allclose(core.core.ddq_p, python.core.ddq_p, rtol=0,
                                   atol=TOLERANCE * np.abs(python.core.ddq_p).max(), err_msg=what)


@pytest.mark.parametrize("method", ["critical", "direct"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_the_core_model_pass_is_the_python_policy(name, method, rng, count):
    robot = ROBOTS[name]()
    planner = mb.BrakePlanner(robot.limits, method)
    for i in range(max(10, count // 10)):
        state = random_state(robot, rng)
        core = robot.plan(planner, state)
        assert_same_stop(core, reference.plan(robot.core_model.dynamics, planner, state), f"{name} {method} state {i}")
    if method == "direct":
        assert robot._model_pass.planner_calls == 2


def test_the_modal_methods_keep_the_frozen_mass_matrix(rng):
    robot = mb.Robot.panda(moving_joints=[1, 2, 4])
    state = random_state(robot, rng)
    planner = mb.BrakePlanner(robot.limits, "optimized")
    assert robot.plan(planner, state).duration == planner.plan(state).duration


def test_the_model_pass_refuses_a_nan_state_and_another_robots_planner():
    robot = mb.Robot.panda(moving_joints=[1, 2, 4])
    planner = mb.BrakePlanner(robot.limits, "critical")
    state = robot.state(robot.neutral(), 0.5 * robot.limits.dq_max)
    q, dq, ddq, M, Mdot, n = planner.core_state(state)
    dq = dq.copy()
    dq[1] = np.nan
    with pytest.raises(mb.InvalidInputError) as error:
        robot._model_pass.plan(planner.core, q, dq, ddq, M, Mdot, n, robot.core_model)
    assert error.value.field == "dq" and error.value.index == 1
    with pytest.raises(ValueError, match="3 joints, the robot 7"):
        mb.Robot.panda().plan(planner, state)


def test_a_pickled_robot_plans_the_same_stop(rng):
    """Sweeps send robots to worker processes: the C++ model is rebuilt there."""
    import pickle

    robot = mb.Robot.panda(moving_joints=[1, 2, 4], payload=mb.Payload.point(2.0, (0.0, 0.0, 0.05)))
    copy = pickle.loads(pickle.dumps(robot))
    planner = mb.BrakePlanner(robot.limits, "critical")
    state = random_state(robot, rng)
    assert copy.plan(planner, state).duration == robot.plan(planner, state).duration
    assert copy.core_model.dynamics(state.q, state.dq)[0][0, 0] == robot.core_model.dynamics(state.q, state.dq)[0][0, 0]
