"""Robot model tests, in the style of Pinocchio's own: dynamics checked against RNEA and
finite differences over seeded random states, for the Panda (7 and 3 DoF) and a UR5."""

import re

import numpy as np
import pytest

from modalbrake import InvalidInputError, Limits, Result, Robot
from modalbrake.robot import PANDA_READY
from modalbrake.urdf_source import example_robot_data_file

#: The FCI table (docs/limits.md#panda), written out independently of Limits.panda().
FCI = dict(
    q_max=[2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
    q_min=[-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973],
    dq_max=[2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61],
    ddq_max=[15, 7.5, 10, 12.5, 15, 20, 20],
    dddq_max=[7500, 3750, 5000, 6250, 7500, 10000, 10000],
    tau_max=[87, 87, 87, 87, 12, 12, 12],
    dtau_max=[1000] * 7,
)


def ur5_limits() -> Limits:
    """UR5 limits for the test: position, velocity and effort from ur5_robot.urdf; the
    acceleration (10 rad/s^2), jerk (5000 rad/s^3) and torque-rate (1000 Nm/s) limits are
    made up (positive, plausible), since a URDF has none."""
    return Limits(q_min=[-2 * np.pi, -2 * np.pi, -np.pi, -2 * np.pi, -2 * np.pi, -2 * np.pi],
                  q_max=[2 * np.pi, 2 * np.pi, np.pi, 2 * np.pi, 2 * np.pi, 2 * np.pi],
                  dq_max=[3.15, 3.15, 3.15, 3.2, 3.2, 3.2], ddq_max=[10.0] * 6, dddq_max=[5000.0] * 6,
                  tau_max=[150.0, 150.0, 150.0, 28.0, 28.0, 28.0], dtau_max=[1000.0] * 6)


@pytest.fixture(scope="module")
def panda7():
    return Robot.panda()


@pytest.fixture(scope="module")
def panda3():
    return Robot.panda(moving_joints=[1, 2, 4])


@pytest.fixture(scope="module")
def ur5():
    return Robot.from_urdf(example_robot_data_file("ur_description/urdf/ur5_robot.urdf"), limits=ur5_limits())


@pytest.fixture(scope="module", params=["panda7", "panda3", "ur5"])
def robot(request):
    return request.getfixturevalue(request.param)


def states(robot, count, seed):
    """``count`` seeded states (q, dq, ddq) uniform inside the robot's limits (``--count``, ``--seed``)."""
    rng = np.random.default_rng(seed)
    lim = robot.limits
    for _ in range(count):
        yield (rng.uniform(lim.q_min, lim.q_max), rng.uniform(-lim.dq_max, lim.dq_max),
               rng.uniform(-lim.ddq_max, lim.ddq_max))


# --- loading -------------------------------------------------------------------------------------

def test_panda_loads_with_gaz_inertias_and_fci_limits(panda7):
    assert panda7.dofs == 7 and panda7.name == "panda"
    assert panda7.moving_joints == (1, 2, 3, 4, 5, 6, 7)
    assert panda7.joint_names == tuple(f"panda_joint{j}" for j in range(1, 8))
    assert panda7.ee_frame == "panda_hand_tcp"
    assert panda7.model.inertias[1].mass == pytest.approx(4.970684, abs=1e-12)  # [kg], Gaz et al. 2019
    for field, values in FCI.items():
        np.testing.assert_array_equal(getattr(panda7.limits, field), values, err_msg=field)
    np.testing.assert_array_equal(panda7.limits.tau_min, -np.array(FCI["tau_max"]))
    np.testing.assert_array_equal(panda7.neutral(), PANDA_READY)
    np.testing.assert_array_equal(panda7.q_locked, np.r_[PANDA_READY, 0.0, 0.0])  # fingers closed
    assert repr(panda7) == "Robot(name='panda', dofs=7, moving_joints=[1, 2, 3, 4, 5, 6, 7])"


def test_panda_3dof_selects_joints_and_limits(panda3):
    assert panda3.dofs == 3 and panda3.model.nq == 3
    assert panda3.moving_joints == (1, 2, 4)
    assert panda3.joint_names == ("panda_joint1", "panda_joint2", "panda_joint4")
    np.testing.assert_array_equal(panda3.limits.ddq_max, [15.0, 7.5, 12.5])
    np.testing.assert_array_equal(panda3.limits.q_max, [2.8973, 1.7628, -0.0698])
    np.testing.assert_array_equal(panda3.neutral(), PANDA_READY[[0, 1, 3]])
    q = np.array([0.1, 0.2, -1.0])
    np.testing.assert_array_equal(panda3.full_configuration(q), [0.1, 0.2, 0, -1.0, 0, np.pi / 2, np.pi / 4, 0, 0])


def test_locking_is_exact(panda7, panda3, count, seed):
    """A locked joint is a rigid body: the 3-DoF M is the 7-DoF M restricted to rows/cols (0, 1, 3),
    at the ready pose and at random configurations of the moving joints (to 1e-12 kg m^2)."""
    rows = np.ix_([0, 1, 3], [0, 1, 3])
    M7 = panda7.mass_matrix(PANDA_READY)
    np.testing.assert_allclose(panda3.mass_matrix(panda3.neutral()), M7[rows], rtol=0, atol=1e-12)
    for q, dq, _ in states(panda3, count, seed):
        q7 = panda3.full_configuration(q)[:7]
        np.testing.assert_allclose(panda3.mass_matrix(q), panda7.mass_matrix(q7)[rows], rtol=0, atol=1e-12)
        np.testing.assert_allclose(panda3.ee_position(q), panda7.ee_position(q7), rtol=0, atol=1e-12)
        dq7 = np.zeros(7)
        dq7[[0, 1, 3]] = dq
        np.testing.assert_allclose(panda3.nonlinear_effects(q, dq), panda7.nonlinear_effects(q7, dq7)[[0, 1, 3]],
                                   rtol=0, atol=1e-10)


def test_from_urdf_subselects_arm_limits():
    robot = Robot.from_urdf(example_robot_data_file("panda_description/urdf/panda.urdf"), limits=Limits.panda(),
                            moving_joints=[2, 6])
    assert robot.dofs == 2 and robot.ee_frame == "panda_hand_tcp"  # last body frame of the URDF
    np.testing.assert_array_equal(robot.limits.dddq_max, [3750.0, 10000.0])
    np.testing.assert_array_equal(robot.neutral(), [0.0, 0.0])  # neutral clipped into [q_min, q_max]


def test_ur5_loads_from_urdf(ur5, count, seed):
    assert ur5.dofs == 6 and ur5.name == "ur5" and ur5.ee_frame == "tool0"
    assert ur5.joint_names[0] == "shoulder_pan_joint"
    for q, _, _ in states(ur5, count, seed):
        M = ur5.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 1e-6  # [kg m^2]


# --- dynamics against RNEA and finite differences ------------------------------------------------

def test_mass_matrix_symmetric_positive_definite_and_equal_to_rnea_columns(robot, count, seed):
    """M is exactly symmetric, positive definite (smallest eigenvalue > 1e-6 kg m^2), and its
    columns are rnea(q, 0, e_i) - g(q) to 1e-10 kg m^2."""
    zero = np.zeros(robot.dofs)
    for q, _, _ in states(robot, count, seed):
        M = robot.mass_matrix(q)
        assert M.shape == (robot.dofs, robot.dofs)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 1e-6
        g = robot.gravity(q)
        columns = np.column_stack([robot.inverse_dynamics(q, zero, e) - g for e in np.eye(robot.dofs)])
        np.testing.assert_allclose(M, columns, rtol=0, atol=1e-10)


def test_inverse_dynamics_equals_m_ddq_plus_n(robot, count, seed):
    """tau = M ddq + n to 1e-9 Nm; n(q, 0) = g(q) to 1e-12 Nm."""
    for q, dq, ddq in states(robot, count, seed):
        tau = robot.inverse_dynamics(q, dq, ddq)
        np.testing.assert_allclose(tau, robot.mass_matrix(q) @ ddq + robot.nonlinear_effects(q, dq), rtol=0,
                                   atol=1e-9)
        np.testing.assert_allclose(robot.nonlinear_effects(q, np.zeros(robot.dofs)), robot.gravity(q), rtol=0,
                                   atol=1e-12)


def test_mass_matrix_dot_equals_finite_differences(robot, count, seed):
    """Mdot = (M(q + h dq) - M(q - h dq)) / 2h, h = 1e-6 s, to 1e-6 relative (max(1, |Mdot|))."""
    h = 1e-6
    for q, dq, _ in states(robot, count, seed):
        Mdot = robot.mass_matrix_dot(q, dq)
        fd = (robot.mass_matrix(q + h * dq) - robot.mass_matrix(q - h * dq)) / (2 * h)
        np.testing.assert_allclose(Mdot, fd, rtol=0, atol=1e-6 * max(1.0, np.abs(Mdot).max()))
        np.testing.assert_array_equal(Mdot, Mdot.T)


def test_nonlinear_effects_rate_equals_finite_differences(robot, count, seed):
    """d/dt n(q, dq) along (dq, ddq) = (n(q + h dq, dq + h ddq) - n(q - h dq, dq - h ddq)) / 2h,
    h = 1e-6 s, to 1e-5 relative (max(1, |rate|))."""
    h = 1e-6
    rng = np.random.default_rng(seed)
    for q, dq, _ in states(robot, count, seed):
        ddq = rng.uniform(-1, 1, robot.dofs) * robot.limits.ddq_max
        rate = robot.nonlinear_effects_rate(q, dq, ddq)
        fd = (robot.nonlinear_effects(q + h * dq, dq + h * ddq) - robot.nonlinear_effects(q - h * dq, dq - h * ddq)) / (2 * h)
        np.testing.assert_allclose(rate, fd, rtol=0, atol=1e-5 * max(1.0, np.abs(rate).max()))


def test_ee_jacobian_equals_finite_differences(robot, count, seed):
    """J_v column i = d ee_position / d q_i (central, h = 1e-6 rad) to 1e-6 m/rad; v = J_v dq to 1e-12 m/s."""
    h = 1e-6
    for q, dq, _ in states(robot, count, seed):
        J = robot.ee_jacobian(q)
        assert J.shape == (3, robot.dofs)
        fd = np.column_stack([(robot.ee_position(q + h * e) - robot.ee_position(q - h * e)) / (2 * h)
                              for e in np.eye(robot.dofs)])
        np.testing.assert_allclose(J, fd, rtol=0, atol=1e-6)
        np.testing.assert_allclose(robot.ee_velocity(q, dq), J @ dq, rtol=0, atol=1e-12)


def test_results_are_fresh_arrays(panda3):
    """Results own their memory: changing one leaves the robot and the next result alone."""
    q = panda3.neutral()
    for query in (panda3.mass_matrix, panda3.gravity, panda3.ee_position, panda3.ee_jacobian):
        first = query(q)
        expected = first.copy()
        first[...] = np.nan
        np.testing.assert_array_equal(query(q), expected)
    neutral = panda3.neutral()
    neutral[0] = 1.0
    assert panda3.neutral()[0] == 0.0


# --- bad input -----------------------------------------------------------------------------------

@pytest.mark.parametrize("call, message", [
    (lambda r: r.mass_matrix(np.zeros(7)), "q has size 7, expected 3"),
    (lambda r: r.mass_matrix(np.zeros((3, 1))), "q has shape (3, 1), expected (3,)"),
    (lambda r: r.mass_matrix_dot(np.zeros(3), np.zeros(2)), "dq has size 2, expected 3"),
    (lambda r: r.inverse_dynamics(np.zeros(3), np.zeros(3), np.zeros(4)), "ddq has size 4, expected 3"),
    (lambda r: r.full_configuration(np.zeros(9)), "q has size 9, expected 3"),
])
def test_wrong_size_raises(panda3, call, message):
    with pytest.raises(InvalidInputError, match=f"^{re.escape(message)}$") as info:
        call(panda3)
    assert info.value.code == Result.ErrorWrongSize.value


@pytest.mark.parametrize("call, field, index, message", [
    (lambda r: r.gravity([0.0, np.nan, 0.0]), "q", 1, "q[1] = nan must be finite [rad]"),
    (lambda r: r.ee_velocity(np.zeros(3), [0.0, 0.0, np.inf]), "dq", 2, "dq[2] = inf must be finite [rad/s]"),
    (lambda r: r.inverse_dynamics(np.zeros(3), np.zeros(3), [-np.inf, 0, 0]), "ddq", 0,
     "ddq[0] = -inf must be finite [rad/s^2]"),
])
def test_not_finite_raises(panda3, call, field, index, message):
    with pytest.raises(InvalidInputError) as info:
        call(panda3)
    assert str(info.value) == message
    assert (info.value.code, info.value.field, info.value.index) == (Result.ErrorNotFinite.value, field, index)


def test_from_urdf_without_limits_raises():
    with pytest.raises(ValueError, match="ddq_max"):
        Robot.from_urdf(example_robot_data_file("panda_description/urdf/panda.urdf"))


@pytest.mark.parametrize("kwargs, message", [
    (dict(moving_joints=[2, 1]), "strictly increasing"),
    (dict(moving_joints=[1, 10]), "does not exist"),
    (dict(moving_joints=[]), "empty"),
    (dict(ee_frame="no_such_frame"), "no_such_frame"),
    (dict(limits=Limits.panda().subset([0, 1])), "limits has 2 joints"),
    (dict(locked_configuration=np.zeros(7)), "locked_configuration has size 7, expected 9"),
])
def test_from_urdf_refuses_bad_arguments(kwargs, message):
    kwargs = dict(dict(limits=Limits.panda()), **kwargs)
    with pytest.raises(ValueError, match=re.escape(message)):
        Robot.from_urdf(example_robot_data_file("panda_description/urdf/panda.urdf"), **kwargs)


def test_panda_keeps_fingers_locked():
    with pytest.raises(ValueError, match="fingers"):
        Robot.panda(moving_joints=[1, 8])


def test_ee_trajectory_equals_the_per_sample_queries_and_checks_once(panda7, count, seed):
    rng = np.random.default_rng(seed)
    L = panda7.limits
    qs = rng.uniform(L.q_min, L.q_max, (max(5, count // 10), panda7.dofs))
    dqs = rng.uniform(-1, 1, qs.shape) * L.dq_max
    p, v = panda7.ee_trajectory(qs, dqs)
    np.testing.assert_allclose(p, [panda7.ee_position(q) for q in qs], rtol=0, atol=1e-14)
    np.testing.assert_allclose(v, [panda7.ee_velocity(q, dq) for q, dq in zip(qs, dqs)], rtol=0, atol=1e-13)
    bad = dqs.copy()
    bad[2, 3] = np.nan
    with pytest.raises(InvalidInputError, match=re.escape("dqs[2,3] = nan must be finite [rad/s]")):
        panda7.ee_trajectory(qs, bad)
    with pytest.raises(InvalidInputError, match="qs has shape"):
        panda7.ee_trajectory(qs[:, :3], dqs)


def test_limits_and_robot_pickle(panda3):
    import pickle
    again = pickle.loads(pickle.dumps(panda3.limits))
    for name in ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_min", "tau_max", "dtau_max"):
        np.testing.assert_array_equal(getattr(again, name), getattr(panda3.limits, name))
    assert again.core is not None
    robot = pickle.loads(pickle.dumps(panda3))
    q = panda3.neutral()
    np.testing.assert_array_equal(robot.mass_matrix(q), panda3.mass_matrix(q))
