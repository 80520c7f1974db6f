"""Modal decomposition and modal limits (paper Sec. 3.1-3.3), computed by the C++ core."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from .limits import Limits
from .validation import matrix, optional_matrix, optional_vector

#: The modal planner methods, one per way of choosing modal limits (mb.METHODS adds the joint-space ones).
MODAL_METHODS = ("conservative", "optimized", "orthant")


def modal_decomposition(M: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``M = Q diag(m) Q^T``: returns ``(Q, m)``, m ascending, Q orthogonal.

    Raises :class:`modalbrake.InvalidInputError` (NaN, wrong size, not symmetric,
    not positive definite) naming the entry and the bound it broke.
    """
    return _core.modal_decomposition(matrix(M, "M"))


@dataclass(frozen=True)
class ModalLimits:
    """Modal limits per modal coordinate i (order of ``m``), with the decomposition.

    ``dq_max``, ``dddq_max`` are symmetric half-widths; the acceleration box is
    ``[ddq_min, ddq_max]`` (symmetric except for ``"orthant"``) and the modal torque box
    ``[tau_min, tau_max] = m * [ddq_min, ddq_max]``. Every box maps inside the joint
    limits: ``|Q| dq_max <= limits.dq_max`` and so on (docs/modal_limits.md).
    """

    method: str
    Q: np.ndarray
    m: np.ndarray
    dq_max: np.ndarray
    ddq_min: np.ndarray
    ddq_max: np.ndarray
    dddq_max: np.ndarray
    tau_min: np.ndarray
    tau_max: np.ndarray
    iterations: int
    #: Every interior-point solve ended on its certified gap (log-volume within 1e-12 of the
    #: optimum); False: every box is still feasible but may be smaller than the optimum.
    converged: bool = True

    @property
    def log_volume(self) -> float:
        """Log-volume of the acceleration box, sum log(ddq_max - ddq_min)."""
        return float(np.sum(np.log(self.ddq_max - self.ddq_min)))


def modal_limits(M: ArrayLike, limits: Limits, method: str = "conservative", Mdot: Optional[ArrayLike] = None,
                 dq: Optional[ArrayLike] = None, ddq: Optional[ArrayLike] = None,
                 n: Optional[ArrayLike] = None) -> ModalLimits:
    """Modal limits for mass matrix ``M`` [kg m^2] and joint ``limits``.

    method: ``"conservative"`` (paper Alg. 1 as intended, closed form),
    ``"optimized"`` (volume-maximal symmetric boxes, Mansfeld et al. 2016) or
    ``"orthant"`` (volume-maximal acceleration box of the braking orthant
    ``-sign(Q^T dq)``, keeping room for the current acceleration ``ddq``).
    Mdot [kg m^2/s] enters the torque-rate rows of the jerk box; ``n`` [Nm] (C dq + g)
    shifts the torque bounds to ``[tau_min - n, tau_max - n]``.
    """
    if method not in MODAL_METHODS:
        raise ValueError(f"method must be one of {MODAL_METHODS}, not {method!r}")
    out, Q, m = _core.modal_limits(matrix(M, "M"), limits.core, method, optional_matrix(Mdot, "Mdot"),
                                   optional_vector(dq), optional_vector(ddq), optional_vector(n))
    return ModalLimits(method=method, Q=Q, m=m, dq_max=out.dq_max, ddq_min=out.ddq_min, ddq_max=out.ddq_max,
                       dddq_max=out.dddq_max, tau_min=out.tau_min, tau_max=out.tau_max,
                       iterations=out.iterations, converged=out.converged)
