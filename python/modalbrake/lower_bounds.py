"""The two lower bounds on any stop's time of docs/lower_bounds.md, with the dynamics frozen
at the trigger: no plan that holds the acceleration limits, or the torque bounds under M
and n of the trigger, stops sooner."""

from __future__ import annotations

import numpy as np


def kinematic_bound(dq: np.ndarray, limits) -> float:
    """T_kin = max_j |dq0_j| / ddq_max_j [s]."""
    return float(np.max(np.abs(dq) / limits.ddq_max))


def momentum_bound(M: np.ndarray, dq: np.ndarray, n: np.ndarray, limits) -> float:
    """T_mom [s]: with M and n frozen, M ddq = tau - n takes the momentum p = M dq0 to zero,
    so joint j sheds |p_j| at most at the share of its torque bounds left against p_j once n
    is held (the whole bound where the limits bound M ddq itself, "compensated"). Infinite
    where a joint with momentum has no such share."""
    p = np.asarray(M) @ np.asarray(dq)
    held = 0.0 if limits.torque_interface == "compensated" else np.asarray(n)
    braking = np.where(p > 0, held - limits.tau_min, limits.tau_max - held)
    times = np.divide(np.abs(p), braking, out=np.full(p.shape, np.inf), where=braking > 0)
    return float(np.max(np.where(p == 0, 0.0, times)))
