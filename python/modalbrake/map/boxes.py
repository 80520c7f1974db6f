"""The symmetric modal boxes at a configuration: the tightest design state, and the
boxes scaled down to hold at the actual M(q) (docs/modal_limits.md)."""

from __future__ import annotations

import numpy as np

from ..errors import InfeasibleLimitsError, TorqueBoundsError
from ..limits import Limits
from .._core import Result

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


def _shrink(b: np.ndarray, A: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boxes ``k b`` (rows of ``b``, (B, n)) with the largest k <= 1 each such that
    ``A (k b) <= c`` (A (R, n); c (R,) or (B, R)).

    Closed form ``k = min(1, min_r c_r / (A b)_r)``, re-checked in floating point on the
    scaled boxes themselves (a ratio can round up by an ulp). Every row of |Q| has a
    non-zero entry and b > 0, so no load is zero.
    """
    k = np.minimum(1.0, (c / (b @ A.T)).min(axis=1))
    out = b * k[:, None]
    for _ in range(8):
        over = ((out @ A.T) / c).max(axis=1)
        if not (over > 1.0).any():
            break
        k = np.where(over > 1.0, k / over * (1.0 - 4 * np.finfo(float).eps), k)
        out = b * k[:, None]
    return out, k


def feasible_boxes(Q, m, limits: Limits, boxes: np.ndarray, Mdot: np.ndarray, n: np.ndarray):
    """:func:`feasible_modal_box` for B boxes at once: ``boxes`` (B, 3, n) -> (boxes, k (B, 3))."""
    A = np.abs(Q)
    b_v, k_v = _shrink(boxes[:, 0], A, limits.dq_max)

    tau_bound = np.minimum(limits.tau_max - n, n - limits.tau_min).min(axis=0)
    if not (tau_bound > 0).all():
        j = int(np.argmin(tau_bound))
        raise TorqueBoundsError(f"tau_max[{j}] - |n[{j}]| = {tau_bound[j]:g} Nm: gravity and Coriolis leave no "
                                f"braking torque at this configuration", code=Result.ErrorTorqueBoundsExcludeZero.value,
                                field="tau_max", index=j, value=float(tau_bound[j]), bound=0.0)
    b_a, k_a = _shrink(boxes[:, 1], np.vstack([A * m, A]), np.concatenate([tau_bound, limits.ddq_max]))

    # Torque rate left for jerk, worst state: dtau_max - |Mdot Q| b_a, per box (B, n).
    rate_left = limits.dtau_max - np.einsum("sij,bj->bsi", np.abs(Mdot @ Q), b_a).max(axis=1)
    if not (rate_left > 0).all():
        j = int(np.argmin(rate_left.min(axis=0)))
        value = float(rate_left[:, j].min())
        raise InfeasibleLimitsError(f"dtau_max[{j}] - |Mdot Q| ddq_max_Q = {value:g} Nm/s: the Mdot ddq term uses "
                                    "the whole torque rate", code=Result.ErrorInfeasibleLimits.value, field="dtau_max",
                                    index=j, value=value, bound=0.0)
    c_j = np.hstack([rate_left, np.broadcast_to(limits.dddq_max, rate_left.shape)])
    b_j, k_j = _shrink(boxes[:, 2], np.vstack([A * m, A]), c_j)
    return np.stack([b_v, b_a, b_j], axis=1), np.stack([k_v, k_a, k_j], axis=1)


def feasible_modal_box(Q, m, limits: Limits, dq_max_Q, ddq_max_Q, dddq_max_Q, Mdot, n):
    """Symmetric modal boxes scaled down to hold at a configuration (docs/modal_limits.md).

    ``Q``, ``m``: the modal basis and eigenvalues of the actual M(q). Boxes: modal
    half-widths of velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3]. ``Mdot``
    (S, n, n) and ``n`` (S, n): the states the boxes must hold at. For a symmetric box
    the worst case of ``|sum_i A_ji b_i|`` is ``(|A| b)_j``, so each box is scaled by the
    largest ``k <= 1`` (closed form) with, at every state,

    - velocity ``|Q| b_v <= dq_max``;
    - acceleration ``|Q| (m b_a) <= min(tau_max - n, n - tau_min)`` and ``|Q| b_a <= ddq_max``;
    - jerk ``|Q| (m b_j) <= dtau_max - |Mdot Q| b_a`` and ``|Q| b_j <= dddq_max``.

    Returns ``(b_v, b_a, b_j, (k_v, k_a, k_j))``. Raises :class:`TorqueBoundsError` /
    :class:`InfeasibleLimitsError` where no box exists (gravity or ``Mdot ddq`` leave no
    torque or torque rate), naming the joint.
    """
    m = np.asarray(m, dtype=float)
    dofs = len(m)
    boxes = np.array([dq_max_Q, ddq_max_Q, dddq_max_Q], dtype=float).reshape(1, 3, dofs)
    out, k = feasible_boxes(np.asarray(Q, dtype=float), m, limits, boxes,
                             np.asarray(Mdot, dtype=float).reshape(-1, dofs, dofs),
                             np.asarray(n, dtype=float).reshape(-1, dofs))
    return out[0, 0], out[0, 1], out[0, 2], tuple(float(x) for x in k[0])
