"""Limits.from_yaml: MoveIt's joint_limits.yaml and ros2_control's joint-limits parameters."""

import re
import textwrap

import numpy as np
import pytest

from modalbrake import InvalidInputError, Limits, Robot
from modalbrake.urdf_source import example_robot_data_file

UR5_URDF = example_robot_data_file("ur_description/urdf/ur5_robot.urdf")
UR5_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
              "wrist_3_joint"]

# MoveIt's shape, as its setup assistant writes it: velocity given, acceleration switched off.
MOVEIT_UR5 = "joint_limits:\n" + "".join(f"""\
  {name}:
    has_velocity_limits: true
    max_velocity: {v}
    has_acceleration_limits: false
    max_acceleration: 0
""" for name, v in zip(UR5_JOINTS, [3.0, 3.0, 3.1, 3.2, 3.2, 3.2]))

PANDA_NAMES = [f"panda_joint{j}" for j in range(1, 8)]
PANDA = Limits.panda()


def ros2_control(entries: dict, node: str = "controller_manager") -> str:
    """A ros2_control parameter file with ``entries`` (joint -> YAML lines) under ``node``."""
    body = "".join(f"      {name}:\n" + textwrap.indent(lines, "        ") for name, lines in entries.items())
    return f"{node}:\n  ros__parameters:\n    update_rate: 1000\n    joint_limits:\n{body}"


def panda_entry(k: int) -> str:
    """Joint k's (0-based) FCI limits in ros2_control's keys (no torque rate: it has none)."""
    return textwrap.dedent(f"""\
        has_position_limits: true
        min_position: {PANDA.q_min[k]}
        max_position: {PANDA.q_max[k]}
        has_velocity_limits: true
        max_velocity: {PANDA.dq_max[k]}
        has_acceleration_limits: true
        max_acceleration: {PANDA.ddq_max[k]}
        has_jerk_limits: true
        max_jerk: {PANDA.dddq_max[k]}
        has_effort_limits: true
        max_effort: {PANDA.tau_max[k]}
        angle_wraparound: false
        """)


PANDA_ROS2 = ros2_control({name: panda_entry(k) for k, name in enumerate(PANDA_NAMES)})


def assert_limits_equal(a: Limits, b: Limits) -> None:
    for name in ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_min", "tau_max", "dtau_max"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_ros2_control_file_gives_every_limit_but_the_torque_rate(tmp_path):
    path = tmp_path / "joint_limits.yaml"
    path.write_text(PANDA_ROS2)
    assert_limits_equal(Limits.from_yaml(path, PANDA_NAMES, dtau_max=1000.0), PANDA)
    assert_limits_equal(Limits.from_yaml(str(path), PANDA_NAMES, dtau_max=[1000.0] * 7), PANDA)
    assert_limits_equal(Limits.from_yaml(PANDA_ROS2, PANDA_NAMES, dtau_max=1000.0), PANDA)  # the text itself


def test_joints_come_in_the_order_asked():
    order = [3, 0, 6]
    limits = Limits.from_yaml(PANDA_ROS2, [PANDA_NAMES[k] for k in order], dtau_max=[10.0, 20.0, 30.0])
    for name in ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_min", "tau_max"):
        np.testing.assert_array_equal(getattr(limits, name), getattr(PANDA, name)[order], err_msg=name)
    np.testing.assert_array_equal(limits.dtau_max, [10.0, 20.0, 30.0])


def test_moveit_file_with_the_urdf_fills_from_urdf_and_arguments():
    limits = Limits.from_yaml(MOVEIT_UR5, urdf=UR5_URDF, ddq_max=[10, 10, 10, 12, 12, 12], dddq_max=5000.0,
                              dtau_max=1000.0)
    np.testing.assert_array_equal(limits.dq_max, [3.0, 3.0, 3.1, 3.2, 3.2, 3.2])  # the file
    np.testing.assert_array_equal(limits.ddq_max, [10, 10, 10, 12, 12, 12])       # has_acceleration false
    np.testing.assert_array_equal(limits.dddq_max, [5000.0] * 6)
    np.testing.assert_array_equal(limits.tau_max, [150, 150, 150, 28, 28, 28])    # the URDF's effort
    np.testing.assert_allclose(limits.q_min, [-2 * np.pi, -2 * np.pi, -np.pi, -2 * np.pi, -2 * np.pi, -2 * np.pi],
                               rtol=1e-6)  # the URDF's lower limits, written with 7 digits
    robot = Robot.from_urdf(UR5_URDF, limits=limits)
    assert robot.joint_names == tuple(UR5_JOINTS)


def test_the_file_goes_first_then_the_argument_then_the_urdf():
    limits = Limits.from_yaml(MOVEIT_UR5, UR5_JOINTS, urdf=UR5_URDF, dq_max=1.0, tau_max=50.0, ddq_max=10.0,
                              dddq_max=5000.0, dtau_max=1000.0)
    np.testing.assert_array_equal(limits.dq_max, [3.0, 3.0, 3.1, 3.2, 3.2, 3.2])  # the file over the argument
    np.testing.assert_array_equal(limits.tau_max, [50.0] * 6)                     # the argument over the URDF


def test_a_robot_names_its_joints_and_gives_its_urdf_limits(panda3):
    jerk = "    has_jerk_limits: true\n    max_jerk: 100.0\n"
    moveit = "joint_limits:\n" + "".join(
        f"  {name}:\n    has_acceleration_limits: true\n    max_acceleration: {PANDA.ddq_max[k]}\n"
        + (jerk if k < 2 else "") for k, name in enumerate(PANDA_NAMES))
    limits = Limits.from_yaml(moveit, panda3, dddq_max=[1.0, 2.0, 3.0], dtau_max=1000.0)
    np.testing.assert_array_equal(limits.ddq_max, PANDA.ddq_max[[0, 1, 3]])
    np.testing.assert_array_equal(limits.dddq_max, [100.0, 100.0, 3.0])
    np.testing.assert_array_equal(limits.q_min, panda3.model.lowerPositionLimit)
    np.testing.assert_array_equal(limits.dq_max, panda3.model.velocityLimit)
    np.testing.assert_array_equal(limits.tau_max, panda3.model.effortLimit)
    with pytest.raises(InvalidInputError, match=re.escape("joint 4 (panda_joint4): no jerk limit dddq_max")):
        Limits.from_yaml(moveit, panda3, dtau_max=1000.0)  # numbered as the Panda's joints


def test_deceleration_limits_the_symmetric_acceleration_bound():
    entry = "has_acceleration_limits: true\nmax_acceleration: 5.0\nhas_deceleration_limits: true\n"
    common = dict(urdf=UR5_URDF, dddq_max=5000.0, dtau_max=1000.0)
    smaller = ros2_control({"elbow_joint": entry + "max_deceleration: 4.0\n"})
    assert Limits.from_yaml(smaller, ["elbow_joint"], **common).ddq_max[0] == 4.0
    negative = ros2_control({"elbow_joint": entry + "max_deceleration: -4.5\n"})  # Pilz's sign
    assert Limits.from_yaml(negative, ["elbow_joint"], **common).ddq_max[0] == 4.5
    larger = ros2_control({"elbow_joint": entry + "max_deceleration: 7.5\n"})
    assert Limits.from_yaml(larger, ["elbow_joint"], **common).ddq_max[0] == 5.0


def test_a_numeric_string_is_a_number():
    # PyYAML reads 1e4 (no dot) as a string; ROS's parameter parser reads it as a number.
    text = ros2_control({"elbow_joint": "has_jerk_limits: true\nmax_jerk: 1e4\n"})
    limits = Limits.from_yaml(text, ["elbow_joint"], urdf=UR5_URDF, ddq_max=10.0, dtau_max=1000.0)
    assert limits.dddq_max[0] == 1e4


def test_a_node_is_chosen_where_the_file_has_several():
    two = ros2_control({"elbow_joint": "has_jerk_limits: true\nmax_jerk: 100\n"}, "left") + \
        ros2_control({"elbow_joint": "has_jerk_limits: true\nmax_jerk: 200\n"}, "right")
    common = dict(urdf=UR5_URDF, ddq_max=10.0, dtau_max=1000.0)
    assert Limits.from_yaml(two, ["elbow_joint"], node="right", **common).dddq_max[0] == 200
    with pytest.raises(InvalidInputError, match=re.escape("joint_limits for nodes ['left', 'right']; pass node=")):
        Limits.from_yaml(two, ["elbow_joint"], **common)
    with pytest.raises(InvalidInputError, match="node 'middle' has no ros__parameters"):
        Limits.from_yaml(two, ["elbow_joint"], node="middle", **common)


# Malformed files and missing values: each refused naming the key or field and the joint.

def without_line(text: str, key: str, name: str = "panda_joint3") -> str:
    """``text`` without ``key``'s line in joint ``name``'s entry."""
    head, tail = text.split(f"      {name}:\n", 1)
    entry, rest = tail.split("      panda_joint", 1) if "      panda_joint" in tail else (tail, None)
    entry = "".join(line for line in entry.splitlines(True) if not line.strip().startswith(key + ":"))
    return head + f"      {name}:\n" + entry + ("" if rest is None else "      panda_joint" + rest)


def with_value(text: str, key: str, value: str, name: str = "panda_joint3") -> str:
    return without_line(text, key, name).replace(f"      {name}:\n", f"      {name}:\n        {key}: {value}\n")


@pytest.mark.parametrize("text, field, message", [
    (without_line(PANDA_ROS2, "max_jerk"), "max_jerk",
     "joint 3 (panda_joint3): has_jerk_limits is true but max_jerk is missing"),
    (without_line(PANDA_ROS2, "min_position"), "min_position",
     "joint 3 (panda_joint3): has_position_limits is true but min_position is missing"),
    (with_value(PANDA_ROS2, "max_velocity", "fast"), "max_velocity",
     "joint 3 (panda_joint3): max_velocity = 'fast' is not a finite number [rad/s]"),
    (with_value(PANDA_ROS2, "max_velocity", ".inf"), "max_velocity",
     "joint 3 (panda_joint3): max_velocity = inf is not a finite number [rad/s]"),
    (with_value(PANDA_ROS2, "max_effort", "[87]"), "max_effort",
     "joint 3 (panda_joint3): max_effort = [87] is not a finite number [Nm]"),
    (with_value(PANDA_ROS2, "max_effort", "true"), "max_effort",
     "joint 3 (panda_joint3): max_effort = True is not a finite number [Nm]"),
    (with_value(PANDA_ROS2, "max_acceleration", "-10.0"), "max_acceleration",
     "joint 3 (panda_joint3): max_acceleration = -10 must be > 0 [rad/s^2]"),
    (with_value(PANDA_ROS2, "max_jerk", "0"), "max_jerk",
     "joint 3 (panda_joint3): max_jerk = 0 must be > 0 [rad/s^3]"),
    (with_value(PANDA_ROS2, "has_velocity_limits", "'yes please'"), "has_velocity_limits",
     "joint 3 (panda_joint3): has_velocity_limits = 'yes please' must be true or false"),
    (with_value(PANDA_ROS2, "has_acceleration_limits", "false"), "ddq_max",
     "joint 3 (panda_joint3): no acceleration limit ddq_max [rad/s^2]: has_acceleration_limits is false in the "
     "file; pass ddq_max="),
    (without_line(without_line(PANDA_ROS2, "has_jerk_limits"), "max_jerk"), "dddq_max",
     "joint 3 (panda_joint3): no jerk limit dddq_max [rad/s^3]: has_jerk_limits is missing in the file; "
     "pass dddq_max="),
    (without_line(PANDA_ROS2, "has_velocity_limits"), "dq_max",
     "joint 3 (panda_joint3): no velocity limit dq_max [rad/s]: has_velocity_limits is missing in the file; "
     "pass dq_max="),
    (PANDA_ROS2.replace("panda_joint3:", "panda_joint33:"), "joint_limits",
     "joint 3 (panda_joint3): has no entry under joint_limits"),
])
def test_a_malformed_file_is_refused_naming_key_and_joint(text, field, message):
    with pytest.raises(InvalidInputError, match=re.escape(message)) as info:
        Limits.from_yaml(text, PANDA_NAMES, dtau_max=1000.0)
    assert info.value.field == field
    assert info.value.index == 2  # 0-based, as every modalbrake error's index


def test_the_torque_rate_must_be_given():
    with pytest.raises(InvalidInputError, match=re.escape(
            "joint 1 (panda_joint1): no torque-rate limit dtau_max [Nm/s]: joint limits files hold none; "
            "pass dtau_max=")) as info:
        Limits.from_yaml(PANDA_ROS2, PANDA_NAMES)
    assert info.value.field == "dtau_max"


def test_the_urdf_does_not_give_what_it_has_not():
    no_effort = MOVEIT_UR5  # no has_effort_limits: the URDF's effort fills in; nothing fills the jerk
    with pytest.raises(InvalidInputError, match=re.escape("joint 1 (shoulder_pan_joint): no jerk limit dddq_max")):
        Limits.from_yaml(no_effort, urdf=UR5_URDF, ddq_max=10.0, dtau_max=1000.0)
    with pytest.raises(InvalidInputError, match=re.escape("joint 2 (panda_joint2): no velocity limit dq_max "
                                                          "[rad/s]: has_velocity_limits is missing in the file; "
                                                          "pass dq_max=")):
        Limits.from_yaml(ros2_control({"panda_joint1": panda_entry(0), "panda_joint2": "max_velocity: 2.0\n"}),
                         PANDA_NAMES[:2], ddq_max=1.0, dddq_max=1.0, tau_max=1.0, q_min=-1, q_max=1,
                         dtau_max=1000.0)


def test_a_joint_the_urdf_lacks_is_refused():
    with pytest.raises(InvalidInputError, match=re.escape("joint 2 (panda_joint2): is not a joint of the URDF")):
        Limits.from_yaml(MOVEIT_UR5, ["elbow_joint", "panda_joint2"], urdf=UR5_URDF, ddq_max=10.0, dddq_max=1.0,
                         dtau_max=1000.0)


@pytest.mark.parametrize("text, message", [
    ("just a line: [", "joint limits file is not valid YAML"),
    ("- a\n- list\n", "joint limits file must hold a mapping with joint_limits"),
    ("robot_description: {a: 1}\n", "joint limits file has no joint_limits"),
    ("joint_limits: [panda_joint1]\n", "joint_limits must be a mapping of joint names"),
    ("joint_limits:\n  panda_joint1: 3\n", "joint 1 (panda_joint1): entry under joint_limits must be a mapping"),
])
def test_a_file_of_the_wrong_shape_is_refused(text, message):
    with pytest.raises(InvalidInputError, match=re.escape(message)):
        Limits.from_yaml(text, ["panda_joint1"], dtau_max=1000.0)


def test_explicit_values_of_the_wrong_size_are_refused():
    with pytest.raises(InvalidInputError, match=re.escape("dtau_max has shape (2,): give one number or 7")):
        Limits.from_yaml(PANDA_ROS2, PANDA_NAMES, dtau_max=[1.0, 2.0])


def test_joints_or_a_urdf_must_say_which_joints():
    with pytest.raises(ValueError, match="joints .* or urdf .* must be given"):
        Limits.from_yaml(PANDA_ROS2, dtau_max=1000.0)
    with pytest.raises(TypeError, match="joints must be a sequence of joint names"):
        Limits.from_yaml(PANDA_ROS2, "panda_joint1", dtau_max=1000.0)
