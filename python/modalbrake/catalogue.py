"""Named robots with documented limits: the Panda and further arms shipped by example-robot-data.

A :class:`RobotSpec` is everything modalbrake needs to know about an arm beyond its URDF:
the limits a URDF lacks (acceleration, jerk, torque rate), a ready pose, the end-effector
frame, the rated payload, and the Annex B test poses (see :mod:`modalbrake.annexb`).
``load(name)`` builds the :class:`~modalbrake.Robot`; ``spec(name)`` gives the data.

Where the limits come from (all SI; "URDF" = example-robot-data 6.0.0):

- ``panda``: Franka's FCI documentation (docs/limits.md#panda) for every limit.
- ``ur5``, ``ur10`` (Universal Robots CB3): position, velocity and torque from the URDF;
  they agree with the data sheets (UR5: 180 deg/s on every joint, 150 / 28 Nm for the
  size-3 / size-1 joints; UR10: 120 deg/s base and shoulder, 180 deg/s others, 330 / 150 /
  54 Nm). UR publishes no joint acceleration, jerk or torque-rate limit (its controller
  limits torque only); chosen here: ``ddq_max`` = 10 rad/s^2 (the conservative value
  Universal Robots' own ROS motion-planning configuration uses), ``dddq_max`` = 500 x
  ``ddq_max`` (the ratio of Franka's published limits: full acceleration in 2 ms) and
  ``dtau_max`` = 1000 Nm/s (Franka's published torque-rate limit).
- ``xarm7`` (UFACTORY xArm 7): position, velocity (3.14 rad/s = the data sheet's 180 deg/s)
  and torque (50 / 30 / 20 Nm) from the URDF; acceleration, jerk and torque rate chosen as
  for the UR arms (the data sheet gives none).

The KUKA LBR iiwa is not shipped by example-robot-data 6.0.0 (its loader package, which
pins an older data package, is not a dependency): describe it in a JSON spec file
(:func:`spec_from_json`) with its own URDF.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from .limits import Limits
from .payload import Payload
from .robot import PANDA_READY, Robot
from .urdf_source import example_robot_data_file

PI = np.pi


@dataclass(frozen=True)
class AnnexBPose:
    """The start of one Annex B joint test, as arm joint angles [rad] (size: arm joints).

    ``stretched``: the tested joint's start angle and, for the joints distal to it, the
    pose of largest extension (100 %). ``folded``: the distal joints' pose of smallest
    extension; only its distal entries are used. Intermediate extensions interpolate the
    distal joints between the two (:mod:`modalbrake.annexb`).
    """

    stretched: Tuple[float, ...]
    folded: Tuple[float, ...]


@dataclass(frozen=True)
class RobotSpec:
    """What a named robot is, beyond its URDF.

    Attributes:
        name: registry name.
        urdf: URDF file (absolute path, or a path relative to example-robot-data's
            ``robots`` folder); ``None`` for the Panda (built by :meth:`Robot.panda`).
        ee_frame: end-effector (TCP) frame.
        limits: :class:`Limits` of every arm joint.
        ready: arm joint angles of the default locked configuration [rad].
        rated_payload: rated payload from the data sheet [kg].
        reach: data sheet reach [m] (documentation only).
        annexb_joints: the three joints of largest motion (1-based), tested by Annex B.
        annexb_poses: one :class:`AnnexBPose` per tested joint.
        sources: where the numbers come from.
    """

    name: str
    urdf: Optional[str]
    ee_frame: Optional[str]
    limits: Limits
    ready: Tuple[float, ...]
    rated_payload: float
    reach: float
    annexb_joints: Tuple[int, int, int]
    annexb_poses: Dict[int, AnnexBPose] = field(default_factory=dict)
    sources: str = ""

    def urdf_path(self) -> Path:
        path = Path(self.urdf)
        return path if path.is_absolute() else example_robot_data_file(self.urdf)

    def robot(self, moving_joints: Optional[Sequence[int]] = None,
              locked_configuration: Optional[Sequence[float]] = None, payload: Optional[Payload] = None) -> Robot:
        """The :class:`Robot` with these moving joints, arm joints locked at
        ``locked_configuration`` (default :attr:`ready`), holding ``payload``."""
        arm = self.ready if locked_configuration is None else locked_configuration
        if self.urdf is None:
            return Robot.panda(moving_joints=moving_joints, locked_configuration=arm, payload=payload)
        # The arms here have no joints besides the arm's, so the arm angles are the full configuration.
        return Robot.from_urdf(self.urdf_path(), limits=self.limits, moving_joints=moving_joints,
                               locked_configuration=arm, ee_frame=self.ee_frame, name=self.name, payload=payload)

    def rated(self) -> Payload:
        """The rated payload as a body: a 10 cm cube of uniform density centred 5 cm beyond
        the TCP along its z axis (the data sheets rate a mass, not its shape)."""
        return Payload.box(self.rated_payload, (0.1, 0.1, 0.1), com=(0.0, 0.0, 0.05))


def _chosen(dq_max, tau_max, q_min, q_max) -> Limits:
    """URDF limits plus the chosen acceleration, jerk and torque-rate limits (module docstring)."""
    n = len(dq_max)
    return Limits(q_min=q_min, q_max=q_max, dq_max=dq_max, ddq_max=[10.0] * n, dddq_max=[5000.0] * n,
                  tau_max=tau_max, dtau_max=[1000.0] * n)


_TWO_PI = 6.28318530718  # the URDFs' rounding of 2 pi

_SPECS: Dict[str, RobotSpec] = {}


def _register(spec: RobotSpec) -> None:
    _SPECS[spec.name] = spec


_register(RobotSpec(
    name="panda", urdf=None, ee_frame="panda_hand_tcp", limits=Limits.panda(), ready=tuple(PANDA_READY),
    rated_payload=3.0, reach=0.855, annexb_joints=(1, 2, 4),
    annexb_poses={
        # Base: arm horizontal and straight, hand in line (q6 = pi); folded: upright, elbow and hand bent.
        1: AnnexBPose(stretched=(0.0, PI / 2, 0.0, -0.0698, 0.0, PI, PI / 4),
                      folded=(0.0, 0.0, 0.0, -3.0, 0.0, 0.0, PI / 4)),
        # Shoulder: 0.9 rad forward of upright (room for the downward stop before q_max = 1.7628).
        2: AnnexBPose(stretched=(0.0, 0.9, 0.0, -0.0698, 0.0, PI, PI / 4),
                      folded=(0.0, 0.9, 0.0, -3.0, 0.0, 0.0, PI / 4)),
        # Elbow: upper arm upright, forearm horizontal, hand in line; folded: hand bent back.
        4: AnnexBPose(stretched=(0.0, 0.0, 0.0, -PI / 2, 0.0, PI, PI / 4),
                      folded=(0.0, 0.0, 0.0, -PI / 2, 0.0, 0.0, PI / 4)),
    },
    sources="all limits: Franka FCI documentation (Nov 2022); inertias: Gaz et al. 2019 (example-robot-data)"))

#: Annex B poses of the UR arms (UR5 and UR10 share their kinematic layout).
_UR_POSES = {
    # Base and shoulder: arm horizontal and straight (the UR zero pose), wrist 1 raised.
    1: AnnexBPose(stretched=(0.0, 0.0, 0.0, -PI / 2, 0.0, 0.0), folded=(0.0, -PI / 2, 2.8, 0.0, 0.0, 0.0)),
    2: AnnexBPose(stretched=(0.0, 0.0, 0.0, -PI / 2, 0.0, 0.0), folded=(0.0, 0.0, 2.8, 0.0, 0.0, 0.0)),
    # Elbow: upper arm upright, forearm horizontal; folded: wrist 1 bent back.
    3: AnnexBPose(stretched=(0.0, -PI / 2, PI / 2, -PI / 2, 0.0, 0.0), folded=(0.0, -PI / 2, PI / 2, PI / 2, 0.0, 0.0)),
}

def _ur(model: str, dq_max, tau_max, rated_payload: float, reach: float) -> RobotSpec:
    """A Universal Robots CB3 arm: the URDF's limits (= its data sheet), the shared layout."""
    return RobotSpec(
        name=model, urdf=f"ur_description/urdf/{model}_robot.urdf", ee_frame="tool0",
        limits=_chosen(dq_max=dq_max, tau_max=tau_max,
                       q_min=[-_TWO_PI, -_TWO_PI, -PI, -_TWO_PI, -_TWO_PI, -_TWO_PI],
                       q_max=[_TWO_PI, _TWO_PI, PI, _TWO_PI, _TWO_PI, _TWO_PI]),
        ready=(0.0, -PI / 2, PI / 2, -PI / 2, -PI / 2, 0.0), rated_payload=rated_payload, reach=reach,
        annexb_joints=(1, 2, 3), annexb_poses=_UR_POSES,
        sources=f"q, dq, tau: URDF (= {model.upper()} CB3 data sheet); ddq, dddq, dtau: chosen (catalogue.py docstring)")


_register(_ur("ur5", dq_max=[3.15, 3.15, 3.15, 3.2, 3.2, 3.2], tau_max=[150.0, 150.0, 150.0, 28.0, 28.0, 28.0],
              rated_payload=5.0, reach=0.85))
_register(_ur("ur10", dq_max=[2.16, 2.16, 3.15, 3.2, 3.2, 3.2], tau_max=[330.0, 330.0, 150.0, 54.0, 54.0, 54.0],
              rated_payload=10.0, reach=1.3))

_register(RobotSpec(
    name="xarm7", urdf="xarm_description/urdf/xarm7.urdf", ee_frame="link_eef",
    limits=_chosen(dq_max=[3.14] * 7, tau_max=[50.0, 50.0, 30.0, 30.0, 30.0, 20.0, 20.0],
                   q_min=[-_TWO_PI, -2.059, -_TWO_PI, -0.19198, -_TWO_PI, -1.69297, -_TWO_PI],
                   q_max=[_TWO_PI, 2.0944, _TWO_PI, 3.927, _TWO_PI, PI, _TWO_PI]),
    ready=(0.0, 0.0, 0.0, PI / 2, 0.0, PI / 2, 0.0), rated_payload=3.5, reach=0.7, annexb_joints=(1, 2, 4),
    annexb_poses={
        # Base: arm straight (q4 = pi/2, q6 = 0), 1.1 rad forward of upright; folded: elbow fully bent (q4 = -0.19).
        1: AnnexBPose(stretched=(0.0, 1.1, 0.0, PI / 2, 0.0, 0.0, 0.0), folded=(0.0, 0.0, 0.0, -0.19, 0.0, 0.0, 0.0)),
        # Shoulder: arm straight at q2 = 0 (it leans forward there: the links are offset), so the rated
        # payload loads the 50 Nm joint to 33 Nm, not beyond its limit as at q2 = 0.8.
        2: AnnexBPose(stretched=(0.0, 0.0, 0.0, PI / 2, 0.0, 0.0, 0.0), folded=(0.0, 0.0, 0.0, -0.19, 0.0, 0.0, 0.0)),
        # Elbow: upper arm tilted back 0.8 rad, forearm and hand in line (13 Nm of 30 Nm with the
        # rated payload); folded: hand bent back (q6 = 3.1).
        4: AnnexBPose(stretched=(0.0, -0.8, 0.0, PI / 2, 0.0, 0.0, 0.0),
                      folded=(0.0, -0.8, 0.0, PI / 2, 0.0, 3.1, 0.0)),
    },
    sources="q, dq, tau: URDF (dq = xArm 7 data sheet 180 deg/s); ddq, dddq, dtau: chosen (catalogue.py docstring)"))

#: Names :func:`load` accepts.
NAMES = tuple(_SPECS)


def spec(name: str) -> RobotSpec:
    """The :class:`RobotSpec` of a named robot, or of a JSON spec file (path ending in .json)."""
    if str(name).endswith(".json"):
        return spec_from_json(name)
    try:
        return _SPECS[name]
    except KeyError:
        raise ValueError(f"unknown robot {name!r}; known: {', '.join(NAMES)} (or a .json spec file)") from None


def load(name: str, moving_joints: Optional[Sequence[int]] = None,
         locked_configuration: Optional[Sequence[float]] = None, payload: Optional[Payload] = None) -> Robot:
    """The :class:`Robot` of a named robot (``NAMES``) or a JSON spec file, e.g.
    ``load("ur5", moving_joints=[1, 2, 3])``; see :meth:`RobotSpec.robot`."""
    return spec(name).robot(moving_joints, locked_configuration, payload)


def spec_from_json(path) -> RobotSpec:
    """A :class:`RobotSpec` from a JSON file, for any URDF of a serial arm::

        {"name": "iiwa14", "urdf": "iiwa14.urdf", "ee_frame": "iiwa_link_ee",
         "limits": {"q_min": [...], "q_max": [...], "dq_max": [...], "ddq_max": [...],
                    "dddq_max": [...], "tau_max": [...], "dtau_max": [...]},
         "ready": [...], "rated_payload": 14.0, "reach": 0.82, "annexb_joints": [1, 2, 4],
         "annexb_poses": {"1": {"stretched": [...], "folded": [...]}, ...},
         "sources": "..."}

    A relative ``urdf`` is taken relative to the JSON file. ``ee_frame``, ``reach``,
    ``sources`` and ``annexb_poses`` are optional (missing poses: stretched = ``ready``,
    folded = ``ready``, i.e. a single extension).
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not valid JSON ({error})") from None
    missing = [k for k in ("name", "urdf", "limits", "ready", "rated_payload", "annexb_joints") if k not in data]
    if missing:
        raise ValueError(f"{path}: missing field(s) {', '.join(missing)}")
    urdf = Path(data["urdf"])
    urdf = urdf if urdf.is_absolute() else (path.parent / urdf).resolve()
    ready = tuple(float(x) for x in data["ready"])
    joints = tuple(int(j) for j in data["annexb_joints"])
    if len(joints) != 3:
        raise ValueError(f"{path}: annexb_joints must name 3 joints, got {list(joints)}")
    poses = {int(j): AnnexBPose(tuple(map(float, p["stretched"])), tuple(map(float, p["folded"])))
             for j, p in data.get("annexb_poses", {}).items()}
    for j in joints:
        poses.setdefault(j, AnnexBPose(ready, ready))
    return RobotSpec(name=str(data["name"]), urdf=str(urdf), ee_frame=data.get("ee_frame"),
                     limits=Limits(**data["limits"]), ready=ready, rated_payload=float(data["rated_payload"]),
                     reach=float(data.get("reach", float("nan"))), annexb_joints=joints, annexb_poses=poses,
                     sources=str(data.get("sources", "")))
