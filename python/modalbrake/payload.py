"""A payload rigidly held at the end effector: mass, centre of mass and rotational inertia."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ._core import Result
from .errors import InvalidInputError
from .validation import check_finite


@dataclass(frozen=True)
class Payload:
    """A rigid payload fixed to the end-effector frame.

    Attributes:
        mass: m [kg], >= 0.
        com: centre of mass in the end-effector frame (size 3) [m].
        inertia: rotational inertia about the centre of mass, end-effector frame axes
            (3 x 3, symmetric positive semi-definite) [kg m^2]; default zero (point mass).

    :class:`~modalbrake.Robot` adds it to the body of the end-effector frame's parent
    joint before the locked joints are merged, so M, n and every plan see it.
    """

    mass: float
    com: np.ndarray = (0.0, 0.0, 0.0)  # type: ignore[assignment]  # a tuple default: arrays are mutable
    inertia: np.ndarray = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # type: ignore[assignment]

    if TYPE_CHECKING:
        # What construction takes: anything array-like, stored as read-only float arrays.
        def __init__(self, mass: float, com: ArrayLike = (0.0, 0.0, 0.0),
                     inertia: ArrayLike = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))) -> None: ...

    def __post_init__(self) -> None:
        mass = float(self.mass)
        if not np.isfinite(mass) or mass < 0:
            raise InvalidInputError(f"payload mass = {mass:g} must be finite and >= 0 [kg]",
                                    code=Result.ErrorNotFinite.value, field="payload.mass", value=mass, bound=0.0)
        com = np.array(self.com, dtype=float, copy=True)
        if com.shape != (3,):
            raise InvalidInputError(f"payload com has shape {com.shape}, expected (3,)",
                                    code=Result.ErrorWrongSize.value, field="payload.com", value=float(com.size),
                                    bound=3.0)
        check_finite(com, "payload.com", "m")
        inertia = np.array(self.inertia, dtype=float, copy=True)
        if inertia.shape != (3, 3):
            raise InvalidInputError(f"payload inertia has shape {inertia.shape}, expected (3, 3)",
                                    code=Result.ErrorWrongSize.value, field="payload.inertia",
                                    value=float(inertia.size), bound=9.0)
        check_finite(inertia.reshape(-1), "payload.inertia", "kg m^2")
        asymmetry = float(np.abs(inertia - inertia.T).max())
        if asymmetry > 1e-12 * max(1.0, float(np.abs(inertia).max())):
            raise InvalidInputError(f"payload inertia is not symmetric (max |I - I^T| = {asymmetry:g} kg m^2)",
                                    code=Result.ErrorNotSymmetric.value, field="payload.inertia", value=asymmetry,
                                    bound=0.0)
        smallest = float(np.linalg.eigvalsh(inertia).min())
        if smallest < -1e-12 * max(1.0, float(np.abs(inertia).max())):
            raise InvalidInputError(f"payload inertia has eigenvalue {smallest:g} < 0 [kg m^2]: not positive "
                                    "semi-definite", code=Result.ErrorNotPositiveDefinite.value,
                                    field="payload.inertia", value=smallest, bound=0.0)
        for array in (com, inertia):
            array.setflags(write=False)
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "com", com)
        object.__setattr__(self, "inertia", inertia)

    @classmethod
    def point(cls, mass: float, com: ArrayLike = (0.0, 0.0, 0.0)) -> "Payload":
        """A point mass ``mass`` [kg] at ``com`` [m] in the end-effector frame."""
        return cls(mass, com)

    @classmethod
    def box(cls, mass: float, size: ArrayLike, com: ArrayLike = (0.0, 0.0, 0.0)) -> "Payload":
        """A solid box of uniform density, edges ``size`` = (a, b, c) [m] along the end-effector
        frame axes, centred at ``com`` [m]: I = m/12 diag(b^2 + c^2, a^2 + c^2, a^2 + b^2)."""
        a, b, c = np.asarray(size, dtype=float).reshape(3)
        return cls(mass, com, float(mass) / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b]))

    def scaled(self, factor: float) -> "Payload":
        """The same shape with ``factor`` times the mass (and so the inertia): for payload
        fractions (Annex B: 33 / 66 / 100 % of the rated payload)."""
        if not np.isfinite(factor) or factor < 0:
            raise InvalidInputError(f"payload factor = {factor:g} must be finite and >= 0",
                                    code=Result.ErrorNotFinite.value, field="factor", value=float(factor), bound=0.0)
        return Payload(self.mass * factor, self.com, self.inertia * factor)

    def spatial_inertia(self):
        """The payload as a ``pinocchio.Inertia`` in the end-effector frame."""
        import pinocchio as pin

        return pin.Inertia(self.mass, self.com, self.inertia)

