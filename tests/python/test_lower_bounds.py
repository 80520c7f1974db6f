"""modalbrake.lower_bounds: no stop planned with the dynamics frozen at the trigger is
shorter than the kinematic or the momentum bound (docs/lower_bounds.md)."""

from types import SimpleNamespace

import numpy as np
import pytest

import modalbrake as mb
from modalbrake.lower_bounds import kinematic_bound, momentum_bound


def one_joint_limits(torque_interface: str = "actuator"):
    return SimpleNamespace(tau_min=np.array([-5.0]), tau_max=np.array([10.0]), ddq_max=np.array([4.0]),
                           torque_interface=torque_interface)


def test_the_momentum_is_shed_by_the_share_of_the_bound_n_leaves_against_it():
    L, M, n = one_joint_limits(), np.array([[2.0]]), np.array([3.0])
    assert momentum_bound(M, np.array([1.0]), n, L) == pytest.approx(2.0 / 8.0)    # n - tau_min
    assert momentum_bound(M, np.array([-1.0]), n, L) == pytest.approx(2.0 / 7.0)   # tau_max - n
    assert momentum_bound(M, np.array([1.0]), n, one_joint_limits("compensated")) == pytest.approx(2.0 / 5.0)
    assert momentum_bound(M, np.array([1.0]), np.array([-6.0]), L) == np.inf      # n beyond the braking side
    assert momentum_bound(M, np.array([0.0]), n, L) == 0.0
    assert kinematic_bound(np.array([-2.0]), L) == pytest.approx(0.5)


def test_no_frozen_plan_is_shorter_than_either_bound(panda7, rng):
    """Torque bounds a few Nm either side of each state's n, unequal on the two sides: the
    momentum bound, on the side against each joint's momentum, decides many stops."""
    P = panda7.limits
    lo, hi = P.q_min + 0.25 * (P.q_max - P.q_min), P.q_max - 0.25 * (P.q_max - P.q_min)
    decided = 0
    for _ in range(60):
        q, dq = rng.uniform(lo, hi), rng.uniform(-0.8 * P.dq_max, 0.8 * P.dq_max)
        n = panda7.nonlinear_effects(q, dq)
        L = mb.Limits(P.q_min, P.q_max, P.dq_max, P.ddq_max, P.dddq_max, tau_max=np.abs(n) + rng.uniform(0.5, 4.0, 7),
                      tau_min=-np.abs(n) - rng.uniform(0.5, 4.0, 7), dtau_max=P.dtau_max)
        state = panda7.state(q, dq, np.zeros(7))
        T_kin, T_mom = kinematic_bound(dq, L), momentum_bound(state.M, dq, state.n, L)
        decided += T_mom > T_kin
        for method in ("direct", "critical"):
            T = mb.BrakePlanner(L, method).plan(state).duration
            assert T >= max(T_kin, T_mom) * (1 - 1e-9), (method, q.tolist(), dq.tolist())
    assert decided >= 20, f"the momentum bound decides only {decided} of 60 states"


def test_the_direct_stop_of_the_starved_payload_state_is_at_the_momentum_bound():
    settings = pytest.importorskip("bench.attainment_settings")
    from modalbrake.start_state import torque_inside

    robot = settings.setting("panda", None, 3.0, 2).build()
    states, indices = settings.admitted_states(robot, 2, seed=0, ddq_mode="along")
    state, L = states[indices.index(1)], robot.limits
    T_mom = momentum_bound(state.M, state.dq, torque_inside(L, state.n), L)
    T = mb.BrakePlanner(L, "direct").plan(state).duration
    assert 3.7 < T_mom <= T <= 1.003 * T_mom
