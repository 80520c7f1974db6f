"""Joint limits of paper eq. (5), per moving joint, SI units."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Optional, Sequence

import numpy as np

from . import _core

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

_UNITS = dict(q_min="rad", q_max="rad", dq_max="rad/s", ddq_max="rad/s^2", dddq_max="rad/s^3",
              tau_min="Nm", tau_max="Nm", dtau_max="Nm/s")


@dataclass(frozen=True)
class Limits:
    """Joint limits, one entry per moving joint.

    Velocity, acceleration, jerk and torque-rate limits are symmetric half-widths
    (> 0). Torque bounds may be asymmetric: ``tau_min`` defaults to ``-tau_max``.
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
    core: _core.JointLimits = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        for f in fields(self):
            if f.name == "core":
                continue
            value = getattr(self, f.name)
            if f.name == "tau_min" and value is None:
                value = -np.asarray(self.tau_max, dtype=float)
            array = np.array(value, dtype=float, copy=True).reshape(-1)
            array.setflags(write=False)
            object.__setattr__(self, f.name, array)
        object.__setattr__(self, "core", _core.JointLimits(**{name: getattr(self, name) for name in _UNITS}))

    def __reduce__(self):
        # The core object does not pickle; the arrays rebuild (and re-validate) it.
        return Limits, tuple(getattr(self, f.name) for f in fields(self) if f.name != "core")

    @property
    def dofs(self) -> int:
        return int(self.dq_max.size)

    @classmethod
    def panda(cls) -> "Limits":
        """The Franka Emika Panda limits (FCI documentation, Nov 2022), joints 1-7."""
        return cls(**_PANDA)

    def subset(self, indices: Sequence[int]) -> "Limits":
        """The limits of the joints at 0-based ``indices`` (e.g. the moving joints)."""
        idx = np.asarray(indices, dtype=int)
        return Limits(**{name: getattr(self, name)[idx] for name in _UNITS})

    def scaled(self, **factors: float) -> "Limits":
        """A copy with fields multiplied, e.g. ``limits.scaled(dq_max=0.5)``."""
        values = {name: getattr(self, name) for name in _UNITS}
        for name, k in factors.items():
            if name not in _UNITS:
                raise KeyError(f"unknown limit field {name!r}; fields are {sorted(_UNITS)}")
            values[name] = values[name] * k
        return Limits(**values)

    @staticmethod
    def unit(name: str) -> str:
        """SI unit of a limit field."""
        return _UNITS[name]
