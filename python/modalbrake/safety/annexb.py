"""ISO 10218-1 Annex B style stopping data, predicted for any arm with a :class:`RobotSpec`.

Annex B asks, for the three joints of largest motion, each moving alone: the stopping
time (trigger to rest) and stopping distance (joint angle travelled) at 33 / 66 / 100 %
of speed, of extension and of payload, the shoulder and elbow moving downward. Here
every point of that grid is a planned stop of the real-time planner from the state
"joint j at the given speed, every other joint locked", predicted before braking. These
are model predictions, not the measurement Annex B means.

Definitions (documented in docs/safety.md):

- **speed** s: dq0 = s * dq_max[j] of the tested joint j, ddq0 = 0.
- **extension** e of joint j: the distance r of the TCP (the spec's ``ee_frame``) from
  the axis of joint j, as a fraction of ``r_max``, its value in the spec's stretched
  pose. The joints distal to j move between the spec's folded pose (s = 0) and its
  stretched pose (s = 1) along ``q(s) = folded + s (stretched - folded)``; the pose of
  extension e is the first s with ``r(q(s)) = e r_max``. Where even the folded pose is
  farther than ``e r_max`` the folded pose is used and the achieved extension reported
  (``extension_achieved``, ``extension_clipped``). r is the norm of joint j's column of
  the TCP's translational Jacobian (the lever arm of a unit joint rate).
- **payload** p: p times the spec's rated payload (:meth:`RobotSpec.rated`), held at
  the TCP.
- **downward**: the tested joint moves in the direction gravity accelerates it at the
  start, ``-sign(g_j(q0))`` (payload included); a joint gravity does not load
  (|g_j| < 1e-6 Nm, a vertical base axis) moves in +q.
- **stopping angle**: |q_stop - q0| of the tested joint; **EE stopping distance**: the
  TCP's path length (an upper bound) and its straight-line displacement.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional, Sequence

import numpy as np

from ..catalogue import spec as robot_spec

#: Annex B fractions of speed, extension and payload.
FRACTIONS = (0.33, 0.66, 1.0)

#: Columns of the CSV, in order (units in docs/safety.md and :data:`UNITS`).
COLUMNS = ("robot", "method", "joint", "joint_name", "speed", "extension", "payload", "extension_achieved",
           "extension_clipped", "radius", "payload_mass", "direction", "q0", "dq0", "gravity_torque",
           "stopping_time", "stopping_angle", "stopping_angle_deg", "ee_path_length", "ee_displacement", "flags")

UNITS = dict(speed="fraction of dq_max", extension="fraction of r_max", payload="fraction of rated payload",
             extension_achieved="fraction of r_max", radius="m", payload_mass="kg", direction="sign", q0="rad",
             dq0="rad/s", gravity_torque="Nm", stopping_time="s", stopping_angle="rad", stopping_angle_deg="deg",
             ee_path_length="m", ee_displacement="m")


@dataclass(frozen=True)
class Job:
    """One grid point, picklable (the robot by name or JSON spec path)."""

    robot: str
    joint: int
    speed: float
    extension: float
    payload: float
    configuration: tuple   # arm joint angles at the start [rad]
    extension_achieved: float
    extension_clipped: bool
    radius: float          # [m]
    method: str
    dt: float


@dataclass(frozen=True)
class AnnexB:
    """Every point of an Annex B grid (a list of dicts with :data:`COLUMNS`)."""

    robot: str
    method: str
    joints: tuple
    points: List[dict]

    def select(self, **where) -> List[dict]:
        """The points whose fields equal ``where``, e.g. ``select(joint=2, payload=1.0)``."""
        return [p for p in self.points if all(p[k] == v for k, v in where.items())]

    def write_csv(self, path) -> Path:
        path = Path(path)
        with path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=COLUMNS)
            writer.writeheader()
            for p in self.points:
                writer.writerow({**p, "flags": " ".join(p["flags"])})
        return path

    def write_json(self, path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(dict(robot=self.robot, method=self.method, joints=list(self.joints), units=UNITS,
                                        definitions=__doc__, points=self.points), indent=1))
        return path


def extension_configuration(robot, pose, joint: int, fraction: float, samples: int = 201):
    """Arm angles of extension ``fraction`` for ``joint`` (module docstring).

    Args:
        robot: the arm with *all* arm joints moving (``spec.robot()``).
        pose: the :class:`~modalbrake.catalogue.AnnexBPose` of the joint.
        joint: 1-based tested joint; fraction: target r / r_max, in (0, 1].
    Returns:
        (configuration, achieved fraction, clipped, r [m]).
    """
    if not 0 < fraction <= 1:
        raise ValueError(f"extension fraction = {fraction} must be in (0, 1]")
    index = robot.moving_joints.index(joint)
    stretched = np.asarray(pose.stretched, dtype=float)
    folded = stretched.copy()
    folded[index + 1:] = np.asarray(pose.folded, dtype=float)[index + 1:]  # only the distal joints fold

    def radius(s: float) -> float:
        return float(np.linalg.norm(robot.ee_jacobian(folded + s * (stretched - folded))[:, index]))

    r_max = radius(1.0)
    if not r_max > 1e-9:
        raise ValueError(f"joint {joint}: the TCP lies on the joint axis in the stretched pose (r = {r_max:g} m)")
    target = fraction * r_max
    if fraction == 1.0:
        return stretched, 1.0, False, r_max
    grid = np.linspace(0.0, 1.0, samples)
    r = np.array([radius(s) for s in grid])
    if r[0] >= target:
        return folded, r[0] / r_max, bool(r[0] > target + 1e-9), r[0]
    k = int(np.flatnonzero(r >= target)[0])  # first crossing, bracketed by grid[k-1], grid[k]
    lo, hi = grid[k - 1], grid[k]
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if radius(mid) < target else (lo, mid)
    s = 0.5 * (lo + hi)
    return folded + s * (stretched - folded), radius(s) / r_max, False, radius(s)


def stop_point(job: Job) -> dict:
    """Plans and predicts the stop of one grid point (runs in a worker)."""
    from ..errors import ModalbrakeError
    from ..planner import BrakePlanner

    spec = robot_spec(job.robot)
    robot = spec.robot(moving_joints=[job.joint], locked_configuration=job.configuration,
                       payload=spec.rated().scaled(job.payload))
    q0 = robot.neutral()
    g = float(robot.gravity(q0)[0])
    direction = 1.0 if abs(g) < 1e-6 else -float(np.sign(g))  # downward: the way gravity pulls
    dq0 = direction * job.speed * robot.limits.dq_max
    point = dict(robot=spec.name, method=job.method, joint=job.joint, joint_name=robot.joint_names[0],
                 speed=job.speed, extension=job.extension, payload=job.payload,
                 extension_achieved=round(job.extension_achieved, 6), extension_clipped=job.extension_clipped,
                 radius=job.radius, payload_mass=robot.payload.mass, direction=direction, q0=float(q0[0]),
                 dq0=float(dq0[0]), gravity_torque=g)
    try:
        plan = robot.plan(BrakePlanner(robot.limits, job.method), robot.state(q0, dq0))
    except ModalbrakeError as error:  # e.g. gravity above the torque limit: no stop exists, say so
        nan = float("nan")
        return dict(point, stopping_time=nan, stopping_angle=nan, stopping_angle_deg=nan, ee_path_length=nan,
                    ee_displacement=nan, flags=[f"refused: {error}"])
    prediction = robot.predict(plan, job.dt)
    angle = float(abs(plan.stopping_angles[0]))
    return dict(point, method=plan.method, stopping_time=plan.duration, stopping_angle=angle,
                stopping_angle_deg=float(np.degrees(angle)), ee_path_length=prediction.path_length,
                ee_displacement=prediction.displacement, flags=sorted(plan.flags))


def jobs(robot: str, method: str = "orthant", speeds: Sequence[float] = FRACTIONS,
         extensions: Sequence[float] = FRACTIONS, payloads: Sequence[float] = FRACTIONS,
         joints: Optional[Sequence[int]] = None, dt: float = 1e-3) -> List[Job]:
    """The grid: every (joint, extension, payload, speed), extension poses solved here."""
    from ..planner import METHODS

    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, not {method!r}")
    # By name (or spec path), not by object: workers look the robot up again.
    name = str(robot)
    spec = robot_spec(name)
    for label, values in (("speeds", speeds), ("payloads", payloads)):
        bad = [v for v in values if not 0 < v <= 1]
        if bad:
            raise ValueError(f"{label} must be fractions in (0, 1], got {bad}")
    joints = tuple(spec.annexb_joints if joints is None else joints)
    arm = spec.robot()
    grid = []
    for joint in joints:
        if joint not in spec.annexb_poses:
            raise ValueError(f"{spec.name}: no Annex B pose for joint {joint} (have {sorted(spec.annexb_poses)})")
        for extension in extensions:
            q, achieved, clipped, r = extension_configuration(arm, spec.annexb_poses[joint], joint, extension)
            for payload in payloads:
                for speed in speeds:
                    grid.append(Job(name, joint, float(speed), float(extension), float(payload),
                                    tuple(float(x) for x in q), float(achieved), bool(clipped), float(r), method, dt))
    return grid


def annexb(robot: str = "panda", method: str = "orthant", *, speeds=FRACTIONS,
           extensions=FRACTIONS, payloads=FRACTIONS, joints=None, dt: float = 1e-3, scheduler=None,
           workers: Optional[int] = None, progress: bool = True) -> AnnexB:
    """The Annex B grid of ``robot`` (a name of :data:`modalbrake.catalogue.NAMES` or a .json
    spec path), run through :func:`modalbrake.sweep.map_jobs` (progress bar; local processes
    or a Dask ``scheduler``)."""
    from ..sweep import map_jobs

    grid = jobs(robot, method, speeds, extensions, payloads, joints, dt)
    name = robot_spec(str(robot)).name
    points = map_jobs(stop_point, grid, scheduler=scheduler, workers=workers, progress=progress,
                      description=f"Annex B {name}")
    return AnnexB(robot=name, method=method, joints=tuple(dict.fromkeys(j.joint for j in grid)),
                  points=points)
