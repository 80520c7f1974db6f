"""The symmetric modal boxes at a configuration: the tightest design state, and the
boxes scaled down to hold at the actual M(q) (docs/modal_limits.md)."""

from __future__ import annotations

import numpy as np

from .. import _core
from ..limits import Limits

#: Methods whose modal limits the map stores (symmetric boxes: a function of q alone).
SYMMETRIC_METHODS = ("conservative", "optimized")


def worst_state(limits: Limits, Q: np.ndarray, Mdot: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An (Mdot, n) whose modal-limit rows are the tightest over the states (Mdot[s], n[s]).

    The symmetric methods see the state only through the compensated torque bound
    ``min(tau_max - n, n - tau_min)`` and ``|Mdot Q|`` (docs/modal_limits.md). Taking per joint the
    n with the smallest bound, and ``Mdot = W Q^T`` with ``W`` the entrywise maximum of
    ``|Mdot_s Q|``, gives the modal limits that hold at every state at once.
    """
    bound = np.minimum(limits.tau_max - n, n - limits.tau_min)
    worst = bound.argmin(axis=0)
    W = np.abs(Mdot @ Q).max(axis=0)
    return W @ Q.T, n[worst, np.arange(n.shape[1])]


def feasible_modal_box(M, limits: Limits, dq_max_Q, ddq_max_Q, dddq_max_Q, Mdot, n):
    """Symmetric modal boxes scaled down to hold at a configuration (docs/modal_limits.md).

    ``M``: the actual M(q) [kg m^2]. Boxes: modal half-widths of velocity [rad/s],
    acceleration [rad/s^2], jerk [rad/s^3], e.g. a map's stored ones. ``Mdot`` (S, n, n)
    and ``n`` (S, n): the states the boxes must hold at (:func:`worst_state` makes them
    one). Each box is scaled by the largest ``k <= 1`` that the core's conservative rows
    (velocity, torque and acceleration, torque rate and jerk) allow there.

    Returns ``(b_v, b_a, b_j, (k_v, k_a, k_j))``. Raises :class:`TorqueBoundsError` /
    :class:`InfeasibleLimitsError` where no box exists (gravity or ``Mdot ddq`` leave no
    torque or torque rate), naming the joint.
    """
    M = np.asarray(M, dtype=float)
    dofs = len(M)
    Q, _ = _core.modal_decomposition(M)
    Mdot_w, n_w = worst_state(limits, Q, np.asarray(Mdot, dtype=float).reshape(-1, dofs, dofs),
                              np.asarray(n, dtype=float).reshape(-1, dofs))
    b_v, b_a, b_j, k = _core.fit_modal_limits(M, limits.core, np.asarray(dq_max_Q, dtype=float),
                                              np.asarray(ddq_max_Q, dtype=float),
                                              np.asarray(dddq_max_Q, dtype=float), Mdot_w, n_w)
    return b_v, b_a, b_j, k
