"""Ruckig as the peer the benchmarks measure against: its velocity-interface stop from a
state, and that stop's torque-rate use, which Ruckig does not know of (no dynamics)."""

from __future__ import annotations

import numpy as np

CHECK_STEP = 1e-3  # [s] sampling of the torque-rate check (a 1 kHz control loop)
JERK_H = 1e-7      # [s] half step of the central difference giving Ruckig's jerk


def ruckig_version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("ruckig")
    except PackageNotFoundError:
        return "unknown"


def ruckig_input(limits, state: dict):
    """Ruckig's velocity-interface stop from ``state``: target velocity and acceleration 0."""
    import ruckig
    n = limits.dofs
    inp = ruckig.InputParameter(n)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.synchronization = ruckig.Synchronization.Time
    inp.current_position = state["q"].tolist()
    inp.current_velocity = state["dq"].tolist()
    inp.current_acceleration = state["ddq"].tolist()
    inp.target_velocity = [0.0] * n
    inp.target_acceleration = [0.0] * n
    inp.max_velocity = limits.dq_max.tolist()
    inp.max_acceleration = limits.ddq_max.tolist()
    inp.max_jerk = limits.dddq_max.tolist()
    return inp


def ruckig_stop_inputs(limits, states: list[dict]) -> tuple[list, tuple]:
    """The stop's input for each of ``states`` (ruckig_input), and the results of a call
    that succeeded."""
    import ruckig
    return [ruckig_input(limits, s) for s in states], (ruckig.Result.Working, ruckig.Result.Finished)


def torque_rate_use(trajectory, M: np.ndarray, dtau_max: np.ndarray) -> float:
    """max over t = 0, 1 ms, ... < duration and joints j of |(M dddq(t))_j| / dtau_max_j.

    Ruckig's Python ``at_time`` gives position, velocity and acceleration; the jerk is the
    central difference of the acceleration over +-JERK_H (exact inside a constant-jerk
    phase; at a phase boundary the mean of the two neighbouring jerks).
    """
    T = trajectory.duration
    worst = 0.0
    for t in np.arange(0.0, T, CHECK_STEP):
        lo, hi = max(0.0, t - JERK_H), min(T, t + JERK_H)
        if hi <= lo:
            continue
        jerk = (np.asarray(trajectory.at_time(hi)[2]) - np.asarray(trajectory.at_time(lo)[2])) / (hi - lo)
        worst = max(worst, float(np.max(np.abs(M @ jerk) / dtau_max)))
    return worst
