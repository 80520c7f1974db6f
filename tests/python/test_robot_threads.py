"""One Robot shared by threads plans exactly what it plans serially."""

import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import modalbrake as mb

THREADS = 8
STATES = 200


@pytest.fixture(autouse=True)
def frequent_thread_switches():
    """Switches threads every microsecond (instead of 5 ms), so that calls interleave."""
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    yield
    sys.setswitchinterval(interval)


def random_states(robot, count, rng):
    lim = robot.limits
    return [(rng.uniform(lim.q_min, lim.q_max), rng.uniform(-lim.dq_max, lim.dq_max),
             rng.uniform(-0.5 * lim.ddq_max, 0.5 * lim.ddq_max)) for _ in range(count)]


def plan_numbers(robot, planner, q, dq, ddq):
    """What a plan of robot.plan is, as numbers: duration, rest position, samples along it."""
    plan = robot.plan(planner, robot.state(q, dq, ddq))
    s = plan.sample_many(np.linspace(0.0, plan.duration, 7))
    return np.concatenate([[plan.duration], plan.stop_positions, s.q.ravel(), s.dq.ravel(), s.ddq.ravel()])


@pytest.mark.parametrize("method", ["direct", "critical", "conservative"])
def test_shared_robot_plans_from_threads_as_serially(panda7, rng, method):
    states = random_states(panda7, STATES, rng)
    serial = [plan_numbers(panda7, mb.BrakePlanner(panda7.limits, method), *s) for s in states]
    start = threading.Barrier(THREADS, timeout=600)  # a thread that never starts fails, not hangs
    local = threading.local()

    def plan_in_thread(index):
        if not hasattr(local, "planner"):  # planners hold workspaces: one per thread
            local.planner = mb.BrakePlanner(panda7.limits, method)
            start.wait()  # every thread running before any plans
        return plan_numbers(panda7, local.planner, *states[index])

    with ThreadPoolExecutor(THREADS) as pool:
        threaded = list(pool.map(plan_in_thread, range(STATES)))
    for k, (a, b) in enumerate(zip(serial, threaded)):
        np.testing.assert_array_equal(b, a, err_msg=f"state {k}")


def test_shared_robot_dynamics_from_threads_as_serially(panda7, rng):
    states = random_states(panda7, STATES, rng)

    def dynamics(state):
        q, dq, ddq = state
        dn_dq, dn_dv = panda7.nonlinear_effects_derivatives(q, dq)
        return np.concatenate([panda7.mass_matrix(q).ravel(), panda7.mass_matrix_dot(q, dq).ravel(),
                               panda7.nonlinear_effects(q, dq), dn_dq.ravel(), dn_dv.ravel(),
                               panda7.inverse_dynamics(q, dq, ddq), panda7.gravity(q), panda7.ee_position(q),
                               panda7.ee_jacobian(q).ravel()])

    serial = [dynamics(s) for s in states]
    with ThreadPoolExecutor(THREADS) as pool:
        threaded = list(pool.map(dynamics, states))
    for k, (a, b) in enumerate(zip(serial, threaded)):
        np.testing.assert_array_equal(b, a, err_msg=f"state {k}")


def test_each_thread_computes_in_its_own_data(panda3):
    data = []
    thread = threading.Thread(target=lambda: data.append(panda3.data))
    thread.start()
    thread.join()
    assert panda3.data is panda3.data  # one per thread, kept
    assert data[0] is not panda3.data
