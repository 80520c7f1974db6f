"""The core's gate seen from Python: a velocity near DBL_MIN plans as rest through
``robot.plan``, a finite magnitude beyond the core's range is refused with its field
named, and planners held by several threads plan what one thread plans (the bindings
release the GIL in ``plan``, one plan at a time per planner)."""

import sys
import threading

import numpy as np
import pytest

import modalbrake as mb
from modalbrake import InvalidInputError

TINY = (1e-300, sys.float_info.min, 5e-324)


@pytest.mark.parametrize("method", mb.METHODS)
@pytest.mark.parametrize("tiny", TINY, ids=["1e-300", "DBL_MIN", "denorm_min"])
def test_near_rest_velocity_plans_as_rest(panda7, method, tiny):
    planner = mb.BrakePlanner(panda7.limits, method)
    q = panda7.neutral()
    dq = np.zeros(panda7.dofs)
    dq[2] = tiny  # the tail of a decaying velocity filter
    plan = panda7.plan(planner, panda7.state(q, dq))
    assert plan.duration == 0.0
    assert np.array_equal(plan.stop_positions, q)
    s = plan.sample_many(np.linspace(0.0, 0.1, 11))
    assert np.all(np.isfinite(s.q)) and np.all(s.dq == 0.0)


@pytest.mark.parametrize("method", mb.METHODS)
def test_moving_with_one_joint_near_rest_plans_as_exactly_at_rest(panda7, method):
    planner = mb.BrakePlanner(panda7.limits, method)
    q = panda7.neutral()
    dq = 0.4 * panda7.limits.dq_max * np.array([1, -1, 1, 0, 1, -1, 1])
    exact = panda7.plan(planner, panda7.state(q, dq))
    dq[3] = 1e-300
    tiny = panda7.plan(planner, panda7.state(q, dq))
    assert np.isfinite(tiny.duration) and tiny.duration == exact.duration
    assert np.array_equal(tiny.stop_positions, exact.stop_positions)
    assert np.all(np.isfinite(tiny.sample_many(np.linspace(0.0, tiny.duration, 101)).dq))


@pytest.mark.parametrize("method", mb.METHODS)
@pytest.mark.parametrize("field", ["q", "dq", "ddq", "M", "n"])
def test_huge_finite_input_is_out_of_range(panda7, method, field):
    planner = mb.BrakePlanner(panda7.limits, method)
    state = panda7.state(panda7.neutral(), 0.3 * panda7.limits.dq_max)
    values = {name: np.array(getattr(state, name), dtype=float) for name in ("q", "dq", "ddq", "M", "Mdot", "n")}
    values[field].flat[0] = 1e300
    with pytest.raises(InvalidInputError) as raised:
        planner.plan(mb.BrakeState(**values))
    e = raised.value
    assert (e.code, e.field, e.index, e.value) == (mb.Result.ErrorOutOfRange.value, field, 0, 1e300)
    assert "out of range" in str(e)


def test_planners_in_threads_plan_as_serial(panda7, rng):
    states = [panda7.state(panda7.neutral() + rng.uniform(-0.3, 0.3, 7), rng.uniform(-0.8, 0.8, 7) * panda7.limits.dq_max)
              for _ in range(20)]
    planners = [mb.BrakePlanner(panda7.limits, "critical") for _ in range(4)]
    serial = [planners[0].plan(s).duration for s in states]
    results = {}

    def work(k, planner):  # each thread its own planner, and two threads share one
        results[k] = [planner.plan(s).duration for s in states]

    threads = [threading.Thread(target=work, args=(k, planners[k % 4])) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(results[k] == serial for k in range(8))
