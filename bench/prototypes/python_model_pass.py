"""The model pass written in Python on pin: the policy Robot.plan had before it moved into
the C++ core (include/modalbrake/model_pass.hpp), kept as the Python peer of the C++
pass's plan time (bench/model_stop.py). It rates the actuator torque with n frozen at
the trigger in the torque bounds, as the core did then: a timing peer, not a reference
for the core's stop.

The model comes in as ``dynamics(q, dq) -> (M, Mdot, n, dn/dq dq, dn/d(dq))``.
"""

from __future__ import annotations

import numpy as np

import modalbrake as mb
from modalbrake import _core
from modalbrake.planner import JOINT_SPACE_METHODS

RATE_MARGIN = _core.RATE_MARGIN
INSTANT_TOLERANCE = _core.INSTANT_TOLERANCE
REST_TOLERANCE = _core.REST_TOLERANCE


def plan(dynamics, planner, state):
    """Robot.plan's stop, planned in Python with the model ``dynamics``."""
    plan = planner.plan(state)
    if planner.method not in JOINT_SPACE_METHODS or plan.duration == 0:
        return plan
    plan = model_pass(dynamics, planner, state, plan)
    if planner.method != "critical":
        return plan
    for _ in range(3):
        made_from, plan = plan, model_pass(dynamics, planner, state, plan)
        if same_model_points(plan, made_from):
            return plan
    return min((made_from, plan), key=lambda p: torque_rate_at_knots(dynamics, p, planner.limits.dtau_max))


def torque_rate_at_knots(dynamics, plan, dtau_max) -> float:
    """The largest |d/dt (M(q) ddq + n(q, dq))| / dtau_max just inside the ends of the segments."""
    t, eps = np.asarray(plan.core.knot_times), 1e-9 * plan.duration
    s = plan.sample_many(np.concatenate([t[:-1] + eps, t[1:] - eps]))
    rates = []
    for q, dq, ddq, dddq in zip(s.q, s.dq, s.ddq, s.dddq):
        M, Mdot, _, dn_dq_dq, dn_dv = dynamics(q, dq)
        rates.append(M @ dddq + Mdot @ ddq + (dn_dq_dq + dn_dv @ ddq))
    return float(np.max(np.abs(rates) / dtau_max))


def model_pass(dynamics, planner, state, plan):
    """planner.plan(state) with the model taken along ``plan``."""
    core = plan.core
    instants = model_instants(core, plan.duration)
    path = plan.sample_many(instants)
    at = [dynamics(q, dq) for q, dq in zip(path.q, path.dq)]
    margin = RATE_MARGIN * planner.limits.dtau_max
    _, _, _, shift, dn_dv = dynamics(state.q, state.dq)
    if planner.method == "direct":
        early = np.array([shift + dn_dv @ ddq for ddq in [state.ddq] + early_accelerations(core)])
        return planner.plan(state, mb.StopModel([mb.ModelInstant(a[0]) for a in at],
                                                dtau_reserve=np.abs(early).max(axis=0) + margin))
    return planner.plan(state, mb.StopModel(
        [mb.ModelInstant(a[0], t=t, Mdot=a[1], dtau_shift=a[3], dn_dv=a[4]) for t, a in zip(instants, at)],
        dtau_reserve=margin, dtau_shift=shift, dn_dv=dn_dv))


def model_instants(core, duration: float) -> list:
    if hasattr(core, "knot_times"):
        inner = list(core.knot_times[1:-1])
        if len(inner) > 3:
            inner = inner[:3]
        return inner + [duration]
    if core.groups == 1:
        return [core.r1, core.r1 + core.h, duration]
    r1, h, _ = core.split_ramps
    return [max(core.r1, r1), core.r1 + core.h, r1 + h, duration]


def same_model_points(plan, other) -> bool:
    a, b = model_instants(plan.core, plan.duration), model_instants(other.core, other.duration)
    return (plan.core.critical == other.core.critical and len(a) == len(b)
            and np.max(np.abs(np.subtract(a, b))) <= INSTANT_TOLERANCE * plan.duration
            and np.max(np.abs(plan.core.q_stop - other.core.q_stop)) <= REST_TOLERANCE)


def early_accelerations(core) -> list:
    if hasattr(core, "knot_accelerations"):
        return list(core.knot_accelerations[1:3])
    return [core.ddq_p]
