"""Robot.plan through the core's model pass on the C++ Pinocchio model (pin's numbers are
tested against it in test_core_model.py; what the stop keeps, in test_torque_interface.py):
its planner calls are bounded, the direct stop with the model is never shorter than the
frozen one, and the modal methods are the planner's own stop."""

import numpy as np
import pytest

import modalbrake as mb
from modalbrake import catalogue

ROBOTS = {"panda 3": lambda: mb.Robot.panda(moving_joints=[1, 2, 4]), "panda 7": mb.Robot.panda,
          "ur5": lambda: catalogue.load("ur5")}


def random_state(robot, rng):
    """Near the ready pose, up to 90 % of the speed limits, a small acceleration."""
    L = robot.limits
    q = np.clip(robot.neutral() + rng.uniform(-0.5, 0.5, robot.dofs), L.q_min + 0.1, L.q_max - 0.1)
    dq = rng.uniform(-0.9, 0.9, robot.dofs) * L.dq_max
    ddq = rng.uniform(-0.05, 0.05, robot.dofs) * L.ddq_max
    return robot.state(q, dq, ddq)


@pytest.mark.parametrize("method", ["critical", "direct"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_the_model_pass_calls_the_planner_a_bounded_number_of_times(name, method, rng, count):
    robot = ROBOTS[name]()
    planner = mb.BrakePlanner(robot.limits, method)
    calls = set()
    for _ in range(max(10, count // 10)):
        state = random_state(robot, rng)
        plan = robot.plan(planner, state)
        calls.add(robot._model_pass.planner_calls)
        assert plan.method == method and plan.duration > 0.0
        if method == "direct":  # the model's M, n and rates only narrow the frozen stop's limits
            assert plan.duration >= planner.plan(state).duration
    # One pass and the torque peaks it holds (2 + ModelPass::kMaxTorquePeaks); ModelPass::kMaxPlannerCalls
    assert calls <= ({2, 3, 4} if method == "direct" else set(range(2, 11)))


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
