"""The map's robot as plain values: what rebuilds it in a worker process and on load."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from ..errors import InvalidInputError
from ..limits import Limits

#: The Limits fields a map records, in file order.
LIMIT_FIELDS = ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_min", "tau_max", "dtau_max")




# ---------------------------------------------------------------------------------------
# The robot, rebuilt from plain values in every worker process and on load

@dataclass(frozen=True)
class RobotRecipe:
    """Everything that rebuilds the map's robot in another process, as plain values.

    ``kind="panda"``: :meth:`Robot.panda` with ``moving_joints`` and
    ``locked_configuration`` (the 7 arm angles [rad]; None = ready pose).
    ``kind="urdf"``: :meth:`Robot.from_urdf` of the file ``urdf`` with ``limits``
    (a :class:`Limits` field -> values mapping), ``locked_configuration`` of the full
    model, ``ee_frame`` and ``name``. ``payload``: (mass [kg], com (3) [m], inertia (9,
    row-major) [kg m^2]) or None. Use :meth:`panda` / :meth:`from_urdf` to make one.
    """

    kind: str = "panda"
    moving_joints: Optional[tuple] = (1, 2, 4)
    locked_configuration: Optional[tuple] = None
    urdf: Optional[str] = None
    limits: Optional[tuple] = None
    ee_frame: Optional[str] = None
    name: Optional[str] = None
    payload: Optional[tuple] = None

    @classmethod
    def panda(cls, moving_joints: Optional[Sequence[int]] = (1, 2, 4),
              locked_configuration: Optional[Sequence[float]] = None, payload=None) -> "RobotRecipe":
        """The embedded Panda; ``payload`` a :class:`modalbrake.Payload` or None."""
        return cls("panda", _ints(moving_joints), _floats(locked_configuration), payload=payload_tuple(payload))

    @classmethod
    def from_urdf(cls, path, limits: Limits, moving_joints: Optional[Sequence[int]] = None,
                  locked_configuration: Optional[Sequence[float]] = None, ee_frame: Optional[str] = None,
                  name: Optional[str] = None, payload=None) -> "RobotRecipe":
        """A URDF robot (see :meth:`Robot.from_urdf`); ``path`` must exist wherever the map runs."""
        values = tuple((f, tuple(float(x) for x in getattr(limits, f))) for f in LIMIT_FIELDS)
        return cls("urdf", _ints(moving_joints), _floats(locked_configuration), str(Path(path).resolve()), values,
                   ee_frame, name, payload_tuple(payload))

    def build(self):
        """The :class:`modalbrake.Robot` this spec describes."""
        from ..payload import Payload
        from ..robot import Robot

        payload = None
        if self.payload is not None:
            mass, com, inertia = self.payload
            payload = Payload(mass, com, np.reshape(inertia, (3, 3)))
        if self.kind == "panda":
            return Robot.panda(moving_joints=self.moving_joints, locked_configuration=self.locked_configuration,
                               payload=payload)
        if self.kind == "urdf":
            limits = Limits(**{f: np.array(v) for f, v in self.limits})
            return Robot.from_urdf(self.urdf, limits=limits, moving_joints=self.moving_joints,
                                   locked_configuration=self.locked_configuration, ee_frame=self.ee_frame,
                                   name=self.name, payload=payload)
        raise InvalidInputError(f"robot kind {self.kind!r} must be 'panda' or 'urdf'", field="robot.kind")

    def to_dict(self) -> dict:
        d = {name: getattr(self, name) for name in self.__dataclass_fields__}
        d["limits"] = None if self.limits is None else {f: list(v) for f, v in self.limits}
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RobotRecipe":
        limits = d.get("limits")
        payload = d.get("payload")
        return cls(kind=d["kind"], moving_joints=_ints(d.get("moving_joints")),
                   locked_configuration=_floats(d.get("locked_configuration")), urdf=d.get("urdf"),
                   limits=None if limits is None else tuple((f, tuple(limits[f])) for f in LIMIT_FIELDS),
                   ee_frame=d.get("ee_frame"), name=d.get("name"),
                   payload=None if payload is None else (float(payload[0]), tuple(payload[1]), tuple(payload[2])))


def _ints(values) -> Optional[tuple]:
    return None if values is None else tuple(int(v) for v in values)


def _floats(values) -> Optional[tuple]:
    return None if values is None else tuple(float(v) for v in np.ravel(values))


def payload_tuple(payload) -> Optional[tuple]:
    """A :class:`modalbrake.Payload` as (mass, com (3), inertia (9, row-major)), or None."""
    if payload is None:
        return None
    return (float(payload.mass), tuple(float(x) for x in payload.com),
            tuple(float(x) for x in np.ravel(payload.inertia)))
