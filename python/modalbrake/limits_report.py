"""The modal decomposition and modal limits of a robot state, as data and as text."""

from __future__ import annotations

import time

import numpy as np

from .lower_bounds import kinematic_bound, momentum_bound
from .modal_limits import MODAL_METHODS, modal_limits
from .start_state import torque_inside


def limits_report(robot, q, dq, ddq) -> dict:
    """Decomposition, modal limits of every method and the braking time each implies.

    The implied time is eq. (13) of the paper, max_i |dq_Q,i| / a_i with a_i the modal
    deceleration bound (blends not included); the kinematic and momentum bounds of
    docs/lower_bounds.md hold for any stop. An n beyond the torque bounds is taken inside
    them, as the planners take it (start_state.torque_inside).
    """
    M = robot.mass_matrix(q)
    Mdot = robot.mass_matrix_dot(q, dq)
    n = robot.nonlinear_effects(q, dq)
    L = robot.limits
    held = torque_inside(L, n)
    report = {
        "robot": robot.name, "moving_joints": list(robot.moving_joints), "q": q.tolist(), "dq": dq.tolist(),
        "ddq": ddq.tolist(), "M": M.tolist(), "n": n.tolist(), "methods": {},
    }
    for method in MODAL_METHODS:
        start = time.perf_counter()
        ml = modal_limits(M, L, method, Mdot=Mdot, dq=dq, ddq=ddq, n=held)
        elapsed = time.perf_counter() - start
        dq_Q = ml.Q.T @ dq
        braking = np.where(dq_Q > 0, -ml.ddq_min, ml.ddq_max)  # deceleration against each modal velocity
        report["Q"], report["m"], report["dq_Q"] = ml.Q.tolist(), ml.m.tolist(), dq_Q.tolist()
        report["methods"][method] = {
            "dq_max": ml.dq_max.tolist(), "ddq_min": ml.ddq_min.tolist(), "ddq_max": ml.ddq_max.tolist(),
            "dddq_max": ml.dddq_max.tolist(), "tau_min": ml.tau_min.tolist(), "tau_max": ml.tau_max.tolist(),
            "iterations": ml.iterations, "python_call_us": elapsed * 1e6,
            "implied_stop_time": float(np.max(np.abs(dq_Q) / braking)),
        }
    report["kinematic_bound"] = kinematic_bound(dq, L)
    report["momentum_bound"] = momentum_bound(M, dq, held, L)
    return report


def _row(label: str, values, fmt: str = "{:9.4f}") -> str:
    return f"  {label:<14}" + " ".join(fmt.format(v) for v in values)


def render_limits_report(r: dict) -> str:
    """Plain-text tables of :func:`limits_report`."""
    n = len(r["m"])
    lines = [
        f"robot {r['robot']}, moving joints {r['moving_joints']}",
        _row("q [rad]", r["q"]), _row("dq [rad/s]", r["dq"]), _row("ddq [rad/s^2]", r["ddq"]),
        "",
        "modal decomposition M = Q diag(m) Q^T",
        _row("m [kg m^2]", r["m"]),
    ]
    lines += [_row(f"Q row {j + 1}", row) for j, row in enumerate(r["Q"])]
    lines += [_row("dq_Q [rad/s]", r["dq_Q"]), ""]
    for method, ml in r["methods"].items():
        lines += [
            f"{method} modal limits ({ml['iterations']} interior-point iterations, "
            f"{ml['python_call_us']:.0f} us incl. Python)",
            _row("dq_max", ml["dq_max"]),
            _row("ddq_min", ml["ddq_min"]), _row("ddq_max", ml["ddq_max"]),
            _row("dddq_max", ml["dddq_max"], "{:9.1f}"),
            _row("tau_min [Nm]", ml["tau_min"]), _row("tau_max [Nm]", ml["tau_max"]),
            f"  implied stop time (eq. 13, without blends): {ml['implied_stop_time']:.4f} s",
            "",
        ]
    lines += [
        f"lower bounds on any stop: kinematic max|dq|/ddq_max = {r['kinematic_bound']:.4f} s, "
        f"momentum max|M dq|/(tau - n against it) = {r['momentum_bound']:.4f} s",
    ]
    return "\n".join(lines)
