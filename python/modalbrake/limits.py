"""Joint limits of paper eq. (5), per moving joint, SI units."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from .errors import InvalidInputError
from .limit_fields import LIMIT_UNITS

if TYPE_CHECKING:
    from .joint_limits_file import YamlSource
    from .robot import Robot
    from .urdf_source import UrdfSource

#: Franka Emika Panda limits from the FCI documentation (docs/limits.md#panda), joints 1-7.
_PANDA = dict(
    q_max=[2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
    q_min=[-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973],
    dq_max=[2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100],
    ddq_max=[15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
    dddq_max=[7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0],
    tau_max=[87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
    dtau_max=[1000.0] * 7,
)

#: Which torque tau_min/tau_max bound and whose rate dtau_max bounds (docs/limits.md#torque-interface).
TORQUE_INTERFACES = ("actuator", "without_gravity", "compensated")

_UNITS = LIMIT_UNITS


@dataclass(frozen=True)
class Limits:
    """Joint limits, one entry per moving joint.

    Velocity, acceleration, jerk and torque-rate limits are symmetric half-widths
    (> 0). Torque bounds may be asymmetric: ``tau_min`` defaults to ``-tau_max``.
    ``torque_interface`` says which torque the robot takes and its limits bound
    (docs/limits.md#torque-interface): ``"actuator"`` (tau_min/tau_max and dtau_max bound
    the motor torque M ddq + C dq + g), ``"without_gravity"`` (they bound the motor
    torque, dtau_max the command without gravity M ddq + C dq, as Franka's FCI takes and
    rate-limits it; :meth:`panda`'s default) or ``"compensated"`` (both bound M ddq, the
    paper's limits).
    Construction validates everything in the C++ core and raises
    :class:`modalbrake.InvalidInputError` naming field, joint, value and bound.
    """

    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray       # [rad/s]
    ddq_max: np.ndarray      # [rad/s^2]
    dddq_max: np.ndarray     # [rad/s^3]
    tau_max: np.ndarray      # [Nm]
    dtau_max: np.ndarray     # [Nm/s]
    tau_min: Optional[np.ndarray] = None  # [Nm], default -tau_max
    torque_interface: str = "actuator"
    core: _core.JointLimits = field(init=False, repr=False, compare=False)

    if TYPE_CHECKING:
        # What construction takes: anything array-like, stored as read-only float arrays.
        def __init__(self, q_min: ArrayLike, q_max: ArrayLike, dq_max: ArrayLike, ddq_max: ArrayLike,
                     dddq_max: ArrayLike, tau_max: ArrayLike, dtau_max: ArrayLike,
                     tau_min: Optional[ArrayLike] = None, torque_interface: str = "actuator") -> None: ...

    def __post_init__(self) -> None:
        if self.torque_interface not in TORQUE_INTERFACES:
            raise InvalidInputError(f"torque_interface = {self.torque_interface!r} must be one of "
                                    f"{', '.join(TORQUE_INTERFACES)}", field="torque_interface")
        for f in fields(self):
            if f.name in ("core", "torque_interface"):
                continue
            value = getattr(self, f.name)
            if f.name == "tau_min" and value is None:
                value = -np.asarray(self.tau_max, dtype=float)
            array = np.array(value, dtype=float, copy=True).reshape(-1)
            array.setflags(write=False)
            object.__setattr__(self, f.name, array)
        object.__setattr__(self, "core", _core.JointLimits(**{name: getattr(self, name) for name in _UNITS},
                                                           torque_interface=TORQUE_INTERFACES.index(self.torque_interface)))

    def __reduce__(self) -> tuple:
        # The core object does not pickle; the arrays rebuild (and re-validate) it.
        return Limits, tuple(getattr(self, f.name) for f in fields(self) if f.name != "core")

    @property
    def dofs(self) -> int:
        return int(self.dq_max.size)

    @classmethod
    def panda(cls, torque_interface: str = "without_gravity") -> "Limits":
        """The Franka Emika Panda limits (FCI documentation, Nov 2022), joints 1-7, for the
        torque it takes: the command without gravity, rate-limited by libfranka."""
        return cls(**_PANDA, torque_interface=torque_interface)

    @classmethod
    def from_yaml(cls, source: "YamlSource", joints: Union[Sequence[str], "Robot", None] = None, *,
                  urdf: Optional["UrdfSource"] = None, node: Optional[str] = None,
                  dtau_max: Optional[ArrayLike] = None, ddq_max: Optional[ArrayLike] = None,
                  dddq_max: Optional[ArrayLike] = None, dq_max: Optional[ArrayLike] = None,
                  tau_max: Optional[ArrayLike] = None, q_min: Optional[ArrayLike] = None,
                  q_max: Optional[ArrayLike] = None, tau_min: Optional[ArrayLike] = None) -> "Limits":
        """The limits of ``joints`` from MoveIt's ``joint_limits.yaml`` or a ros2_control
        joint-limits parameter file (``<node>: ros__parameters: joint_limits:``).

        Args:
            source: the file's path, or its YAML text (a str with a newline, ': ' or '{').
            joints: the joint names in the order the limits are for, or a :class:`Robot`
                (its moving joints, and its URDF limits fill in); default the arm joints
                of ``urdf`` (the joints :meth:`Robot.from_urdf` takes limits for).
            urdf: URDF path or text whose <limit> values (position, velocity, effort)
                fill in what the file lacks.
            node: the ros2_control node to read, where the file has several.
            dtau_max: torque-rate limit [Nm/s], one number or one per joint; required,
                since neither file format has one.
            ddq_max, dddq_max, dq_max, tau_max, q_min, q_max: one number or one per joint,
                for the joints whose entry has no such limit (its ``has_*_limits`` false
                or missing). Each field is taken from the file first, then from the
                argument, then from the URDF (q, dq, tau only).
            tau_min: lower torque bound [Nm]; default -tau_max.

        A ``max_deceleration`` (ros2_control; either sign) bounds ``ddq_max`` too: the
        planner's acceleration bound is symmetric, so the smaller magnitude holds.
        A limit no source gives, a key missing where its ``has_*_limits`` is true, or a
        value that is not a finite number (> 0 for magnitudes) raises
        :class:`~modalbrake.InvalidInputError` naming the key or field and the joint
        (by number, 1-based in the caller's order or the robot's joint numbers, and by name).
        """
        from .joint_limits_file import limits_from_yaml

        given = dict(q_min=q_min, q_max=q_max, dq_max=dq_max, ddq_max=ddq_max, dddq_max=dddq_max, tau_max=tau_max,
                     dtau_max=dtau_max, tau_min=tau_min)
        return Limits(**limits_from_yaml(source, joints, urdf, node, given))

    def subset(self, indices: Sequence[int]) -> "Limits":
        """The limits of the joints at 0-based ``indices`` (e.g. the moving joints)."""
        idx = np.asarray(indices, dtype=int)
        return Limits(**{name: getattr(self, name)[idx] for name in _UNITS}, torque_interface=self.torque_interface)

    def bounded_torque(self, tau_J: np.ndarray, n: np.ndarray) -> np.ndarray:
        """The torque tau_min/tau_max bound, from the actuator torque tau_J = M ddq + n and
        n = C dq + g [Nm] (any shape, joints last): tau_J, or M ddq for "compensated"."""
        return np.asarray(tau_J) - np.asarray(n) if self.torque_interface == "compensated" else np.asarray(tau_J)

    def rate_limited_torque(self, tau_J: np.ndarray, n: np.ndarray, g: np.ndarray) -> np.ndarray:
        """The torque whose rate dtau_max bounds, from the actuator torque tau_J, n and the
        gravity torque g [Nm] (any shape, joints last): tau_J, the command without gravity
        tau_J - g, or M ddq = tau_J - n."""
        tau_J = np.asarray(tau_J)
        if self.torque_interface == "without_gravity":
            return tau_J - np.asarray(g)
        return tau_J - np.asarray(n) if self.torque_interface == "compensated" else tau_J

    def with_torque_interface(self, torque_interface: str) -> "Limits":
        """A copy whose limits bound the torque of ``torque_interface``."""
        return Limits(**{name: getattr(self, name) for name in _UNITS}, torque_interface=torque_interface)

    def scaled(self, **factors: float) -> "Limits":
        """A copy with fields multiplied, e.g. ``limits.scaled(dq_max=0.5)``."""
        values = {name: getattr(self, name) for name in _UNITS}
        for name, k in factors.items():
            if name not in _UNITS:
                raise KeyError(f"unknown limit field {name!r}; fields are {sorted(_UNITS)}")
            values[name] = values[name] * k
        return Limits(**values, torque_interface=self.torque_interface)

    @staticmethod
    def unit(name: str) -> str:
        """SI unit of a limit field."""
        return _UNITS[name]
