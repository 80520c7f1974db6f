"""bench/attainment_settings.py: the robots and payloads of the attainment benchmark, and
its seeded states, of which only those whose n the actuators can hold are kept."""

import numpy as np
import pytest

settings = pytest.importorskip("bench.attainment_settings")


def test_the_sweep_runs_every_catalogue_arm_at_no_payload_and_at_3_kg():
    sweep = settings.sweep(states=50, panda_3dof_states=200)
    assert [(s.label, s.payload) for s in sweep] == [
        (label, kg) for label in ("panda (1, 2, 4)", "panda", "ur5", "ur10", "xarm7") for kg in (0.0, 3.0)]
    assert [s.states for s in sweep] == [200, 200] + [50] * 8


def test_a_payload_above_the_rated_one_is_the_rated_one_and_the_label_says_so():
    s = settings.setting("xarm7", None, 5.0, 10)
    assert (s.payload, s.requested) == (3.5, 5.0)
    assert s.payload_label == "3.5 kg (rated; 5 kg asked)"
    assert settings.setting("ur10", None, 3.0, 10).payload_label == "3 kg"
    assert s.build().payload.mass == pytest.approx(3.5)


def test_admitted_states_are_the_seeded_ones_whose_n_and_trigger_torque_lie_inside_the_torque_bounds():
    from bench.common import attainment_states

    robot = settings.setting("xarm7", None, 3.0, 12).build()
    states, indices = settings.admitted_states(robot, 12, seed=0, ddq_mode="along")
    drawn = attainment_states(robot, indices[-1] + 1, 0, "along")
    L = robot.limits
    refused = [i for i in range(indices[-1] + 1) if i not in indices]
    assert refused, "the loaded xArm 7 cannot hold gravity in some seeded states: the test needs one"

    def torques(state):
        return state.n, L.bounded_torque(state.M @ state.ddq + state.n, state.n)

    for i in refused:
        assert any(np.any((tau <= L.tau_min) | (tau >= L.tau_max)) for tau in torques(drawn[i]))
    for state, i in zip(states, indices):
        np.testing.assert_array_equal(state.q, drawn[i].q)
        for tau in torques(state):
            assert np.all((L.tau_min < tau) & (tau < L.tau_max))
