"""Annex B grid tests: complete, physically ordered (faster -> longer stop, heavier -> longer stop,
gravity-aided direction -> longer stop), written as CSV / JSON / PNG; the other robots load, plan
and predict."""

import csv
import itertools
import json

import numpy as np
import pytest

from modalbrake import BrakePlanner, catalogue
from modalbrake.safety.annexb import COLUMNS, FRACTIONS, annexb, extension_configuration, jobs
from modalbrake.cli import main


@pytest.fixture(scope="module")
def grids():
    return {name: annexb(name, workers=1, progress=False) for name in ("panda", "ur5", "xarm7")}


@pytest.mark.parametrize("name, joints", [("panda", (1, 2, 4)), ("ur5", (1, 2, 3)), ("xarm7", (1, 2, 4))])
def test_grid_is_complete_and_every_stop_is_planned(grids, name, joints):
    result = grids[name]
    assert result.joints == joints and len(result.points) == 3 * 27
    keys = [(p["joint"], p["speed"], p["extension"], p["payload"]) for p in result.points]
    assert sorted(keys) == sorted(itertools.product(joints, FRACTIONS, FRACTIONS, FRACTIONS))
    for p in result.points:
        assert p["flags"] == [], p  # no refusal, no limit crossed, no start above a limit
        for key in ("stopping_time", "stopping_angle", "ee_path_length", "ee_displacement"):
            assert np.isfinite(p[key]) and p[key] > 0, (key, p)
        assert p["ee_displacement"] <= p["ee_path_length"] + 1e-12
        assert p["dq0"] == pytest.approx(p["direction"] * p["speed"] * catalogue.spec(name).limits.dq_max[p["joint"] - 1])


@pytest.mark.parametrize("name", ["panda", "ur5", "xarm7"])
def test_more_speed_stops_later_and_farther(grids, name):
    """Every curve of every chart: stopping time, stopping angle and EE path strictly increase with speed."""
    result = grids[name]
    for joint, extension, payload in itertools.product(result.joints, FRACTIONS, FRACTIONS):
        curve = sorted(result.select(joint=joint, extension=extension, payload=payload), key=lambda p: p["speed"])
        for key in ("stopping_time", "stopping_angle", "ee_path_length"):
            values = [p[key] for p in curve]
            assert np.all(np.diff(values) > 0), (joint, extension, payload, key, values)


@pytest.mark.parametrize("name", ["panda", "ur5", "xarm7"])
def test_more_payload_never_stops_sooner(grids, name):
    """One joint alone: more payload, more inertia and more gravity load -> the stop is not shorter."""
    result = grids[name]
    for joint, extension, speed in itertools.product(result.joints, FRACTIONS, FRACTIONS):
        curve = sorted(result.select(joint=joint, extension=extension, speed=speed), key=lambda p: p["payload"])
        times = [p["stopping_time"] for p in curve]
        assert np.all(np.diff(times) >= -1e-12), (joint, extension, speed, times)
        assert np.all(np.diff([p["payload_mass"] for p in curve]) > 0)


def test_shoulder_and_elbow_move_downward_and_that_is_the_longer_stop(grids):
    """Gravity aids the tested motion (direction * g < 0) of every gravity-loaded joint, and braking
    that motion takes at least as long as braking the same speed upward (the Annex B worst case);
    strictly longer for the shoulder, whose 87 Nm bound gravity (65 Nm) nearly uses up. The orthant
    method sees the braking direction's torque bound; the symmetric ones take the smaller side."""
    spec = catalogue.spec("panda")
    for p in grids["panda"].points:
        if p["joint"] == 1:
            assert abs(p["gravity_torque"]) < 1e-6 and p["direction"] == 1.0  # vertical axis
        else:
            assert p["direction"] * p["gravity_torque"] < 0, p
    for job in jobs("panda", joints=[2, 4], speeds=[1.0], extensions=[1.0], payloads=[1.0]):
        robot = spec.robot([job.joint], job.configuration, spec.rated())
        q0, dq = robot.neutral(), robot.limits.dq_max
        down = -np.sign(robot.gravity(q0))
        orthant = BrakePlanner(robot.limits, "orthant")
        t_down = orthant.plan(robot.state(q0, down * dq)).duration
        t_up = orthant.plan(robot.state(q0, -down * dq)).duration
        assert t_down >= t_up - 1e-12, (job.joint, t_down, t_up)
        if job.joint == 2:
            assert t_down > 1.5 * t_up, (t_down, t_up)
        symmetric = BrakePlanner(robot.limits, "optimized")
        assert symmetric.plan(robot.state(q0, -down * dq)).duration == pytest.approx(
            symmetric.plan(robot.state(q0, down * dq)).duration, rel=1e-12)
        assert symmetric.plan(robot.state(q0, down * dq)).duration >= t_down - 1e-12


def test_extension_is_the_tcp_distance_from_the_axis():
    """The pose of extension e puts the TCP at e * r_max from the joint axis (r measured here as the
    distance of the TCP from the axis line through the joint origin, not via the Jacobian)."""
    import pinocchio as pin

    spec = catalogue.spec("panda")
    arm = spec.robot()
    for joint in spec.annexb_joints:
        _, _, _, r_max = extension_configuration(arm, spec.annexb_poses[joint], joint, 1.0)
        for fraction in FRACTIONS:
            q, achieved, clipped, r = extension_configuration(arm, spec.annexb_poses[joint], joint, fraction)
            assert not clipped and achieved == pytest.approx(fraction, abs=1e-6)
            pin.forwardKinematics(arm.model, arm.data, q)
            joint_id = arm.model.getJointId(f"panda_joint{joint}")
            origin, axis = arm.data.oMi[joint_id].translation, arm.data.oMi[joint_id].rotation[:, 2]  # URDF z axes
            offset = arm.ee_position(q) - origin
            distance = np.linalg.norm(offset - axis * (axis @ offset))
            assert distance == pytest.approx(fraction * r_max, abs=1e-6)
            assert r == pytest.approx(distance, abs=1e-6)
            np.testing.assert_array_equal(q[:joint], np.asarray(spec.annexb_poses[joint].stretched)[:joint])


def test_unreachable_extension_is_clipped_and_reported(grids):
    """UR5 elbow: the wrist cannot bring the TCP to 33 % of r_max; the folded pose is used and said so."""
    point = grids["ur5"].select(joint=3, extension=0.33, payload=1.0, speed=1.0)[0]
    assert point["extension_clipped"] and point["extension_achieved"] > 0.33


def test_cli_writes_csv_json_and_one_chart_per_joint(tmp_path, capsys):
    assert main(["annexb", "--robot", "panda", "--out", str(tmp_path), "--workers", "1", "--no-progress"]) == 0
    assert "panda: 81 points, joints [1, 2, 4]" in capsys.readouterr().out
    with (tmp_path / "annexb_panda.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 81 and tuple(rows[0]) == COLUMNS
    data = json.loads((tmp_path / "annexb_panda.json").read_text())
    assert len(data["points"]) == 81 and data["units"]["stopping_time"] == "s"
    assert float(rows[-1]["stopping_time"]) == pytest.approx(data["points"][-1]["stopping_time"], rel=1e-12)
    for joint in (1, 2, 4):
        png = (tmp_path / f"annexb_panda_joint{joint}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_local_processes_give_the_serial_result(grids):
    parallel = annexb("panda", workers=2, progress=False, joints=[2], speeds=[1.0])
    for p in parallel.points:
        serial = grids["panda"].select(joint=2, speed=1.0, extension=p["extension"], payload=p["payload"])[0]
        assert p == serial


def test_json_spec_file_describes_any_urdf(tmp_path):
    """A robot described in a JSON file (here the UR5 URDF with the registry's limits) runs the same grid."""
    ur5 = catalogue.spec("ur5")
    limits = {f: getattr(ur5.limits, f).tolist() for f in ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max",
                                                          "tau_max", "dtau_max")}
    poses = {str(j): dict(stretched=list(p.stretched), folded=list(p.folded)) for j, p in ur5.annexb_poses.items()}
    path = tmp_path / "myarm.json"
    path.write_text(json.dumps(dict(name="myarm", urdf=str(ur5.urdf_path()), ee_frame="tool0", limits=limits,
                                    ready=list(ur5.ready), rated_payload=5.0, annexb_joints=[1, 2, 3],
                                    annexb_poses=poses)))
    mine = annexb(str(path), workers=1, progress=False, speeds=[1.0], payloads=[1.0])
    reference = annexb("ur5", workers=1, progress=False, speeds=[1.0], payloads=[1.0])
    assert mine.robot == "myarm"
    for a, b in zip(mine.points, reference.points):
        assert a["stopping_time"] == b["stopping_time"] and a["stopping_angle"] == b["stopping_angle"]


@pytest.mark.parametrize("kwargs, message", [
    (dict(robot="nosuchbot"), "unknown robot 'nosuchbot'"),
    (dict(robot="panda", method="fast"), "method must be one of"),
    (dict(robot="panda", speeds=[0.0, 1.0]), r"speeds must be fractions in \(0, 1\], got \[0.0\]"),
    (dict(robot="panda", joints=[3]), "no Annex B pose for joint 3"),
])
def test_bad_arguments_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        jobs(**kwargs)


@pytest.mark.parametrize("name", catalogue.NAMES)
def test_every_named_robot_loads_plans_and_predicts(name):
    """All arm joints moving, from the ready pose at 60 % speed with alternating signs: a finite stop,
    at rest at the end, no flag; the prediction starts at the robot's EE position."""
    robot = catalogue.load(name)
    spec = catalogue.spec(name)
    assert robot.dofs == len(spec.ready) and robot.ee_frame == spec.ee_frame
    dq = 0.6 * robot.limits.dq_max * np.where(np.arange(robot.dofs) % 2 == 0, 1.0, -1.0)
    for method in ("conservative", "optimized", "orthant"):
        plan = BrakePlanner(robot.limits, method).plan(robot.state(robot.neutral(), dq))
        assert 0 < plan.duration < 2.0 and not plan.flags
        end = plan.sample(plan.duration)
        np.testing.assert_allclose(end.dq, 0.0, atol=1e-9)
        prediction = robot.predict(plan, 5e-3)
        np.testing.assert_allclose(prediction.ee_position[0], robot.ee_position(robot.neutral()), atol=1e-12)
        assert prediction.path_length > 0.01


def test_annexb_charts_the_stop_robot_plan_gives():
    """annexb plans through Robot.plan, as `modalbrake plan` does: the same stop for the same
    state, not the frozen-M plan of BrakePlanner.plan."""
    from modalbrake.safety.annexb import jobs, stop_point
    from modalbrake.catalogue import spec as robot_spec

    job = next(j for j in jobs("panda", method="critical", speeds=[1.0], extensions=[1.0], payloads=[1.0], joints=[2]))
    point = stop_point(job)
    spec = robot_spec(job.robot)
    robot = spec.robot(moving_joints=[job.joint], locked_configuration=job.configuration,
                       payload=spec.rated().scaled(job.payload))
    state = robot.state(robot.neutral(), [point["dq0"]])
    planner = BrakePlanner(robot.limits, "critical")
    assert point["stopping_time"] == robot.plan(planner, state).duration
    assert point["stopping_time"] != planner.plan(state).duration
