"""Initial guesses of the braking NLP: a stop sampled on the NLP grid, or a cold guess.

Any stop of the stop protocol (a real-time ``BrakePlan``, an ``OptimalStop``) is a good
initial guess: the planner's plans hold the limits (with M frozen at the trigger), so
IPOPT starts near the feasible set and only has to shorten the stop.
Each guess is (T, jerk (N, dofs), q, dq, ddq at nodes 1..N (N, dofs)); the jerk is the
difference of the guess's node accelerations, so the acceleration steps are consistent.
"""

from __future__ import annotations

import numpy as np


def guess_from_stop(stop, q0, dq0, ddq0, intervals: int):
    """``stop`` sampled at the N + 1 nodes of its own duration (the NLP grid for T = its duration)."""
    T = float(stop.duration)
    if not (np.isfinite(T) and T > 0):
        raise ValueError(f"warm_start stop has duration {T!r} [s]; a warm start needs a finite positive duration")
    if np.asarray(stop.q0).shape != np.shape(q0):
        raise ValueError(f"warm_start stop has {np.size(stop.q0)} joints, the robot {np.size(q0)}")
    ts = T * np.arange(1, intervals + 1) / intervals
    s = stop.sample_many(ts)
    q, dq, ddq = (np.array(x, dtype=float) for x in (s.q, s.dq, s.ddq))
    dq[-1] = ddq[-1] = 0.0
    jerk = np.diff(np.vstack([ddq0, ddq]), axis=0) / (T / intervals)
    return T, jerk, q, dq, ddq


def cold_guess(q0, dq0, ddq0, limits, intervals: int):
    """Constant deceleration to rest in 1.5 x the kinematic bound (the jump from ddq0 ignored)."""
    T = 1.5 * max(np.max(np.abs(dq0) / limits.ddq_max), np.max(np.abs(ddq0) / limits.dddq_max), 1e-3)
    t = T * np.arange(1, intervals + 1)[:, None] / intervals
    q = q0 + dq0 * (t - t ** 2 / (2 * T))
    dq = dq0 * (1 - t / T)
    ddq = np.repeat(-(dq0 / T)[None, :], intervals, axis=0)
    ddq[-1] = 0.0
    jerk = np.diff(np.vstack([ddq0, ddq]), axis=0) / (T / intervals)
    return T, jerk, q, dq, ddq
