"""The C++ Pinocchio model (include/modalbrake/pinocchio/pinocchio_model.hpp) against the
Python model on pin: M, Mdot, n, the rate terms of n and the end effector agree to 1e-12
on random states of every catalogue robot, with moving subsets, locked joints and a
payload; bad input is a one-line error, never a crash."""

import numpy as np
import pytest

import modalbrake as mb
from modalbrake import _core, catalogue
from modalbrake.urdf_source import example_robot_data_file

TOLERANCE = 1e-12


def robots_under_test():
    for name in catalogue.NAMES:
        spec = catalogue.spec(name)
        yield name, spec.robot()
        yield f"{name} joints 1, 2, 4 with its rated payload", spec.robot(moving_joints=[1, 2, 4], payload=spec.rated())


@pytest.mark.parametrize("name, robot", list(robots_under_test()), ids=lambda x: x if isinstance(x, str) else "")
def test_the_core_model_is_pin_to_1e_12(name, robot, rng):
    model = robot.core_model
    assert model.dofs == robot.dofs and tuple(model.joint_names) == robot.joint_names
    assert model.ee_frame == robot.ee_frame
    L = robot.limits
    lo, hi = np.maximum(L.q_min, -np.pi), np.minimum(L.q_max, np.pi)
    for _ in range(20):
        q = rng.uniform(lo, hi)
        dq = rng.uniform(-1, 1, robot.dofs) * L.dq_max
        M, Mdot, n, dn_dq_dq, dn_dv = model.dynamics(q, dq)
        dn_dq, dn_dv_pin = robot.nonlinear_effects_derivatives(q, dq)
        # For the rate without gravity (1): the rate of C dq; compensated (2): none.
        without_gravity, compensated = (model.dynamics(q, dq, torque_interface=code) for code in (1, 2))
        p, J = model.end_effector(q)
        expected = {"M": (M, robot.mass_matrix(q)), "Mdot": (Mdot, robot.mass_matrix_dot(q, dq)),
                    "n": (n, robot.nonlinear_effects(q, dq)), "dn/dq dq": (dn_dq_dq, dn_dq @ dq),
                    "dn/d(dq)": (dn_dv, dn_dv_pin),
                    "d(C dq)/dq dq": (without_gravity[3], (dn_dq - robot.gravity_derivative(q)) @ dq),
                    "n without gravity's rate": (without_gravity[2], n), "n compensated": (compensated[2], n),
                    "M without gravity's rate": (without_gravity[0], M),
                    "dn/d(dq) without gravity's rate": (without_gravity[4], dn_dv),
                    "compensated's rate": (compensated[3], np.zeros(robot.dofs)),
                    "ee position": (p, robot.ee_position(q)),
                    "ee Jacobian": (J, robot.ee_jacobian(q))}
        for what, (core, python) in expected.items():
            scale = max(1.0, float(np.abs(python).max()))
            np.testing.assert_allclose(core, python, rtol=0, atol=TOLERANCE * scale, err_msg=f"{name}: {what}")
        np.testing.assert_array_equal(M, M.T)
        # The plant of the control loop: ABA inverts the inverse dynamics.
        tau = robot.inverse_dynamics(q, dq, rng.uniform(-1, 1, robot.dofs))
        ddq = model.forward_dynamics(q, dq, tau)
        np.testing.assert_allclose(robot.inverse_dynamics(q, dq, ddq), tau, rtol=0, atol=1e-9 * np.abs(tau).max())


def test_the_locked_configuration_and_payload_change_the_model():
    """Not the same model whatever the arguments: the locked pose and the payload reach M."""
    ready = mb.Robot.panda(moving_joints=[1, 2, 4])
    bent = mb.Robot.panda(moving_joints=[1, 2, 4], locked_configuration=mb.robot.PANDA_READY + 0.3)
    loaded = ready.with_payload(mb.Payload.point(3.0, (0.0, 0.0, 0.1)))
    q, dq = ready.neutral(), np.zeros(3)
    M_ready, M_bent, M_loaded = (r.core_model.dynamics(q, dq)[0] for r in (ready, bent, loaded))
    assert np.abs(M_bent - M_ready).max() > 1e-3 and np.abs(M_loaded - M_ready).max() > 1e-2
    np.testing.assert_allclose(M_loaded, loaded.mass_matrix(q), rtol=0, atol=TOLERANCE * np.abs(M_loaded).max())


URDF = example_robot_data_file("panda_description/urdf/panda.urdf").read_text()


@pytest.mark.parametrize("xml, moving, locked, frame, match", [
    ("<robot name='broken'><link name='a'></robot", [1], [], "", "URDF"),
    (URDF, [1, 2, 12], [], "", "moving joint 12 does not exist"),
    (URDF, [2, 1], [], "", "strictly increasing"),
    (URDF, [1, 2], [0.0] * 3, "", "locked_configuration has size 3"),
    (URDF, [1, 2], [], "no_such_frame", "ee_frame 'no_such_frame'"),
])
def test_bad_input_to_the_factory_is_a_one_line_error(xml, moving, locked, frame, match):
    with pytest.raises(ValueError, match=match) as error:
        _core.CorePinocchioModel.from_urdf_xml(xml, moving, locked, frame)
    assert "\n" not in str(error.value).strip()


def test_a_nan_state_is_a_result_code():
    model = mb.Robot.panda().core_model
    q, dq = np.zeros(7), np.zeros(7)
    q[3] = np.nan
    with pytest.raises(mb.InvalidInputError) as error:
        model.dynamics(q, dq)
    assert error.value.field == "q" and error.value.index == 3 and error.value.code == mb.Result.ErrorNotFinite.value
    with pytest.raises(mb.InvalidInputError) as error:
        model.end_effector(np.zeros(6))
    assert error.value.code == mb.Result.ErrorWrongSize.value
