"""The time-optimal stop on a path: min T over s(t) with the path stop's limits (CasADi + IPOPT).

s(t) has piecewise-linear d^2s/dt^2 on ``intervals`` equal steps of T / intervals; at
every node the joint speed, acceleration and torque (M ddq + C dq + g, the actuator
interface) are held, and the joint jerk and torque rate with the jerk on either side.
The path's q, q', q'', q''' are the core's (mb.Path), its torque terms M q',
M q'' + C(q, q') q' and g Pinocchio's on a fine grid of s (their s-derivatives by
differences), interpolated linearly. The solution is then checked on a 5 kHz grid with
the robot's inverse dynamics (``verification``)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class OptimalPathStop:
    success: bool
    duration: float       # T_opt [s]
    verification: dict    # largest ratios to the limits on a 5 kHz grid: speed, acceleration, jerk, torque, torque_rate


def _terms(path, robot, grid):
    n = robot.dofs
    rows = []
    for s in grid:
        q, d1, d2, d3 = path.evaluate(s)
        M, g = robot.mass_matrix(q), robot.gravity(q)
        rows.append(np.concatenate([d1, d2, d3, M @ d1, M @ d2 + robot.nonlinear_effects(q, d1) - g, g]))
    F = np.array(rows)
    dF = np.gradient(F[:, 3 * n:], grid, axis=0)
    return np.hstack([F, dF])  # d1, d2, d3, A, B, C, dA, dB, dC


def solve_optimal_path_stop(path, robot, s0: float, ds0: float, dds0: float = 0.0, warm=None,
                            intervals: int = 60, grid_points: int = 400) -> OptimalPathStop:
    """The time-optimal stop on ``path`` from (s0, ds0, dds0); ``warm``: a path-stop plan
    (mb.plan_on_path) as the initial guess and the extent of s."""
    L, n, N = robot.limits, robot.dofs, intervals
    if L.torque_interface == "compensated":
        raise ValueError("solve_optimal_path_stop bounds the actuator torque: limits with torque_interface "
                         "'actuator' or 'without_gravity', not 'compensated'")
    gravity_rate = 1.0 if L.torque_interface == "actuator" else 0.0  # the Panda's command leaves g out
    T0 = warm.duration if warm is not None else 0.2
    s_far = min(path.end, s0 + 1.5 * ((warm.core.s_stop if warm is not None else path.end) - s0) + 1e-3)
    grid = np.linspace(s0, s_far, grid_points)
    F = _terms(path, robot, grid)
    table = ca.interpolant("terms", "linear", [grid], F.ravel())
    opti = ca.Opti()
    T, s, v, a = opti.variable(), opti.variable(N + 1), opti.variable(N + 1), opti.variable(N + 1)
    h = T / N
    jerk = (a[1:] - a[:-1]) / h
    opti.subject_to(v[1:] == v[:-1] + h * (a[:-1] + a[1:]) / 2)
    opti.subject_to(s[1:] == s[:-1] + h * v[:-1] + h ** 2 * (a[:-1] / 3 + a[1:] / 6))
    opti.subject_to([s[0] == s0, v[0] == ds0, a[0] == dds0, v[N] == 0, a[N] == 0, T >= 1e-3])
    opti.subject_to(opti.bounded(s0, s, s_far))
    opti.subject_to(v >= 0)
    for k in range(N + 1):
        f = table(s[k])
        d1, d2, d3, A, B, C, dA, dB, dC = (f[i * n:(i + 1) * n] for i in range(9))
        opti.subject_to(opti.bounded(-L.dq_max, d1 * v[k], L.dq_max))
        opti.subject_to(opti.bounded(-L.ddq_max, d1 * a[k] + d2 * v[k] ** 2, L.ddq_max))
        opti.subject_to(opti.bounded(L.tau_min, A * a[k] + B * v[k] ** 2 + C, L.tau_max))
        for side in (k - 1, k):
            if 0 <= side < N:
                j = jerk[side]
                opti.subject_to(opti.bounded(-L.dddq_max, d1 * j + 3 * d2 * v[k] * a[k] + d3 * v[k] ** 3,
                                             L.dddq_max))
                rate = A * j + (dA + 2 * B) * v[k] * a[k] + dB * v[k] ** 3 + gravity_rate * dC * v[k]
                opti.subject_to(opti.bounded(-L.dtau_max, rate, L.dtau_max))
    opti.minimize(T)
    ts = np.linspace(0.0, T0, N + 1)
    if warm is not None:
        prof = np.array([warm.core.profile(t)[:3] for t in ts])
        opti.set_initial(s, prof[:, 0])
        opti.set_initial(v, prof[:, 1])
        opti.set_initial(a, prof[:, 2])
    opti.set_initial(T, T0)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": 500, "tol": 1e-9,
                                                 "sb": "yes"})
    try:
        sol = opti.solve()
        success = True
    except RuntimeError:
        sol, success = opti.debug, False
    Tv, sv, vv, av = (np.asarray(sol.value(x), dtype=float).reshape(-1) for x in (T, s, v, a))
    return OptimalPathStop(success, float(Tv[0]), _verify(path, robot, float(Tv[0]), sv, vv, av))


def _verify(path, robot, T, s, v, a, dt=2e-4):
    """Largest ratios to the limits of the piecewise-cubic s(t) on a grid of dt, with the robot."""
    L, N = robot.limits, len(s) - 1
    h = T / N
    out = dict(speed=0.0, acceleration=0.0, jerk=0.0, torque=0.0, torque_rate=0.0)
    previous = None
    for t in np.arange(0.0, T, dt):
        k = min(int(t / h), N - 1)
        x, j = t - k * h, (a[k + 1] - a[k]) / h
        sk = s[k] + x * (v[k] + x * (a[k] / 2 + j * x / 6))
        vk, ak = v[k] + x * (a[k] + j * x / 2), a[k] + j * x
        q, d1, d2, d3 = path.evaluate(sk)
        dq, ddq = d1 * vk, d1 * ak + d2 * vk ** 2
        dddq = d1 * j + 3 * d2 * vk * ak + d3 * vk ** 3
        tau = robot.inverse_dynamics(q, dq, ddq)
        rated = L.rate_limited_torque(tau, tau, robot.gravity(q))  # tau, or tau - g without gravity
        out["speed"] = max(out["speed"], float((np.abs(dq) / L.dq_max).max()))
        out["acceleration"] = max(out["acceleration"], float((np.abs(ddq) / L.ddq_max).max()))
        out["jerk"] = max(out["jerk"], float((np.abs(dddq) / L.dddq_max).max()))
        out["torque"] = max(out["torque"], float(np.where(tau >= 0, tau / L.tau_max, tau / L.tau_min).max()))
        if previous is not None:
            out["torque_rate"] = max(out["torque_rate"], float((np.abs(rated - previous) / dt / L.dtau_max).max()))
        previous = rated
    return out
