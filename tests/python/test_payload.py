"""Payload tests: a payload at the end effector changes M, g and every plan exactly as rigid-body
mechanics says (checked against Jacobians, not against the code that adds it)."""

import numpy as np
import pinocchio as pin
import pytest

from modalbrake import BrakePlanner, InvalidInputError
from modalbrake.payload import Payload

G0 = 9.81  # [m/s^2], Pinocchio's default gravity magnitude


def random_configurations(robot, count, seed):
    rng = np.random.default_rng(seed)
    return [rng.uniform(robot.limits.q_min, robot.limits.q_max) for _ in range(min(count, 50))]


def frame_jacobian6(robot, q):
    """6 x dofs Jacobian (linear; angular) of the end-effector frame, LOCAL_WORLD_ALIGNED, and its rotation."""
    J = pin.computeFrameJacobian(robot.model, robot.data, q, robot.model.getFrameId(robot.ee_frame),
                                 pin.LOCAL_WORLD_ALIGNED)
    R = robot.data.oMf[robot.model.getFrameId(robot.ee_frame)].rotation
    return np.array(J), np.array(R)


def test_point_mass_at_tcp_adds_m_jT_j(panda7, panda3, count, seed):
    """A point mass m at the TCP adds m J_v^T J_v to M (to 1e-12 kg m^2) and m g0 J_v,z to g."""
    m = 2.5
    for robot in (panda7, panda3):
        loaded = robot.with_payload(Payload.point(m))
        for q in random_configurations(robot, count, seed):
            J = robot.ee_jacobian(q)
            np.testing.assert_allclose(loaded.mass_matrix(q) - robot.mass_matrix(q), m * J.T @ J, rtol=0,
                                       atol=1e-12)
            np.testing.assert_allclose(loaded.gravity(q) - robot.gravity(q), m * G0 * J[2], rtol=0, atol=1e-10)


def test_offset_payload_with_inertia_adds_its_kinetic_energy(panda7, count, seed):
    """m at an offset c with rotational inertia I adds m J_c^T J_c + J_w^T (R I R^T) J_w, where J_c is
    the Jacobian of the point p + R c: the payload's kinetic energy, built from the frame Jacobian."""
    c = np.array([0.02, -0.03, 0.08])
    inertia = np.array([[0.010, 0.001, 0.0], [0.001, 0.020, -0.002], [0.0, -0.002, 0.015]])
    payload = Payload(1.7, c, inertia)
    loaded = panda7.with_payload(payload)
    for q in random_configurations(panda7, count, seed):
        J6, R = frame_jacobian6(panda7, q)
        Jv, Jw = J6[:3], J6[3:]
        r = R @ c
        skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        Jc = Jv - skew @ Jw  # v_c = v + w x r = v - [r]x w
        expected = payload.mass * Jc.T @ Jc + Jw.T @ (R @ inertia @ R.T) @ Jw
        np.testing.assert_allclose(loaded.mass_matrix(q) - panda7.mass_matrix(q), expected, rtol=0, atol=1e-12)


def test_zero_payload_and_none_leave_the_robot_unchanged(panda3):
    q = panda3.neutral() + 0.1
    dq = np.array([0.3, -0.2, 0.5])
    for robot in (panda3.with_payload(Payload(0.0)), panda3.with_payload(None)):
        np.testing.assert_array_equal(robot.mass_matrix(q), panda3.mass_matrix(q))
        np.testing.assert_array_equal(robot.nonlinear_effects(q, dq), panda3.nonlinear_effects(q, dq))
        np.testing.assert_array_equal(robot.ee_position(q), panda3.ee_position(q))


def test_with_payload_is_a_new_robot_with_the_same_joints_and_limits(panda3):
    loaded = panda3.with_payload(Payload.point(3.0))
    assert loaded is not panda3 and panda3.payload is None and loaded.payload.mass == 3.0
    assert loaded.moving_joints == panda3.moving_joints and loaded.ee_frame == panda3.ee_frame
    np.testing.assert_array_equal(loaded.q_locked, panda3.q_locked)
    np.testing.assert_array_equal(loaded.limits.ddq_max, panda3.limits.ddq_max)
    assert repr(loaded) == "Robot(name='panda', dofs=3, moving_joints=[1, 2, 4], payload=3 kg)"
    # Replacing (not stacking) the payload: 3 kg then 1 kg is 1 kg.
    q = panda3.neutral()
    np.testing.assert_allclose(loaded.with_payload(Payload.point(1.0)).mass_matrix(q),
                               panda3.with_payload(Payload.point(1.0)).mass_matrix(q), rtol=0, atol=1e-15)


def test_payload_on_a_locked_wrist_reaches_the_moving_joint():
    """Joint 1 alone moving, wrist locked: the payload still adds m r^2 (r = TCP distance from the axis)."""
    from modalbrake import Robot

    robot = Robot.panda(moving_joints=[1])
    loaded = Robot.panda(moving_joints=[1], payload=Payload.point(3.0))
    p = robot.ee_position(robot.neutral())
    r2 = p[0] ** 2 + p[1] ** 2  # joint 1 axis is the world z axis through the origin
    assert loaded.mass_matrix(robot.neutral())[0, 0] - robot.mass_matrix(robot.neutral())[0, 0] == pytest.approx(
        3.0 * r2, abs=1e-12)


@pytest.mark.parametrize("joint", [1, 2, 4])
def test_payload_lengthens_a_single_joint_stop(joint):
    """One joint moving alone (the Annex B setting): a heavier payload raises M (and the gravity
    load), so the stop is strictly longer, 0 -> 1 -> 3 kg (the 1000 Nm/s torque-rate ramps take
    longer). (With several joints the modal decomposition changes with M, so no such order holds.)"""
    from modalbrake import Robot

    robot = Robot.panda(moving_joints=[joint])
    q, dq = robot.neutral(), 0.8 * robot.limits.dq_max
    durations = []
    for mass in (0.0, 1.0, 3.0):
        loaded = robot.with_payload(Payload.point(mass))
        durations.append(BrakePlanner(loaded.limits, "optimized").plan(loaded.state(q, dq)).duration)
    assert durations[0] + 1e-4 < durations[1] < durations[2] - 1e-4


def test_box_and_scaled():
    box = Payload.box(1.2, (0.1, 0.2, 0.3), com=(0, 0, 0.05))
    np.testing.assert_allclose(np.diag(box.inertia), 1.2 / 12 * np.array([0.13, 0.10, 0.05]), rtol=1e-14)
    half = box.scaled(0.5)
    assert half.mass == pytest.approx(0.6)
    np.testing.assert_allclose(half.inertia, 0.5 * box.inertia, rtol=1e-15)
    np.testing.assert_array_equal(half.com, box.com)


@pytest.mark.parametrize("kwargs, field, text", [
    (dict(mass=-1.0), "payload.mass", "payload mass = -1 must be finite and >= 0 [kg]"),
    (dict(mass=float("nan")), "payload.mass", "payload mass = nan must be finite and >= 0 [kg]"),
    (dict(mass=1.0, com=(0.0, 0.1)), "payload.com", "payload com has shape (2,), expected (3,)"),
    (dict(mass=1.0, com=(0.0, np.inf, 0.0)), "payload.com", "payload.com[1] = inf must be finite [m]"),
    (dict(mass=1.0, inertia=np.eye(2)), "payload.inertia", "payload inertia has shape (2, 2), expected (3, 3)"),
    (dict(mass=1.0, inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "payload.inertia", "not symmetric"),
    (dict(mass=1.0, inertia=np.diag([1.0, -0.1, 1.0])), "payload.inertia", "eigenvalue -0.1 < 0"),
])
def test_bad_payload_raises_naming_the_field(kwargs, field, text):
    with pytest.raises(InvalidInputError, match=text.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")
                       .replace("]", r"\]")) as info:
        Payload(**kwargs)
    assert info.value.field == field


def test_payload_must_be_a_payload(panda3):
    with pytest.raises(TypeError, match="payload must be a modalbrake.Payload"):
        panda3.with_payload(3.0)
