"""bench/prototypes/frozen_lp.py: the LP bound of any stop with the dynamics frozen at the
trigger, and the same LP with the dynamics taken along a given path."""

import numpy as np
import pytest

import modalbrake as mb

frozen_lp = pytest.importorskip("bench.prototypes.frozen_lp")

K = 12


@pytest.fixture
def moving_state(panda3):
    return panda3.state([0.2, -0.4, -1.9], [0.9, -0.7, 1.2], [0.0, 0.0, 0.0])


def trigger_terms(state, nodes: int) -> dict:
    return dict(M=np.repeat(np.asarray(state.M)[None], nodes, axis=0),
                Mdot=np.repeat(np.asarray(state.Mdot)[None], nodes, axis=0),
                n=np.repeat(np.asarray(state.n)[None], nodes, axis=0))


def test_the_trigger_s_own_terms_along_the_path_are_the_frozen_lp(panda3, moving_state):
    frozen = frozen_lp.lp_rows(0.3, K, moving_state, panda3.limits)
    along = frozen_lp.lp_rows(0.3, K, moving_state, panda3.limits, trigger_terms(moving_state, K))
    assert (frozen["G"] != along["G"]).nnz == 0
    for key in ("lo", "hi", "b_eq", "u_max"):
        np.testing.assert_array_equal(frozen[key], along[key])


def test_the_nodes_own_n_bounds_their_torque(panda3, moving_state):
    L = panda3.limits
    T = frozen_lp.min_stop_time(moving_state, L, K)
    assert frozen_lp.stop_is_feasible(T, K, moving_state, L)
    # n that takes the whole torque range at every node leaves no stop feasible.
    starved = trigger_terms(moving_state, K)
    starved["n"] = np.repeat(np.asarray(L.tau_max)[None], K, axis=0)
    assert not frozen_lp.stop_is_feasible(T, K, moving_state, L, starved)


def test_path_terms_are_the_robot_s_dynamics_at_the_nodes_of_the_stop(panda3, moving_state):
    stop = panda3.plan(mb.BrakePlanner(panda3.limits, "direct"), moving_state)
    terms = frozen_lp.path_terms(panda3, stop, K)
    x = stop.sample(stop.duration * 5 / K)  # node 5 of 1..K
    np.testing.assert_allclose(terms["M"][4], panda3.mass_matrix(x.q), rtol=1e-12)
    np.testing.assert_allclose(terms["n"][4], panda3.nonlinear_effects(x.q, x.dq), rtol=1e-12)
    np.testing.assert_allclose(terms["Mdot"][4], panda3.mass_matrix_dot(x.q, x.dq), rtol=1e-12, atol=1e-14)
