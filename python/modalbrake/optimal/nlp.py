"""The time-optimal braking NLP (paper eqs. 5-7), built once, solved for many states.

Formulation (docs/optimal.md has the derivation and the measured effect of each choice):

- decision variables: the stop duration T, and on a grid of N intervals of length
  h = T/N the node states q_k, dq_k, ddq_k (k = 1..N) and one constant jerk u_k per
  interval (k = 0..N-1), all scaled by their limits;
- dynamics: the joint motion is a triple integrator, integrated exactly over each
  interval (multiple shooting without integration error); the compensated torque is
  eq. (2), tau~ = M(q) ddq, with the configuration-dependent M(q) of the robot model;
- limits of eq. (5): q, dq, ddq and u as variable bounds at the nodes; ddq is piecewise
  linear, so its node bounds hold everywhere, and dq (quadratic per interval) is held
  everywhere through its middle Bezier control point; tau~ at every node and
  d(tau~)/dt = Mdot ddq + M u at both ends of every interval, against the compensated
  bounds [tau_min - n, tau_max - n] with n the Coriolis and gravity torque at the
  trigger (paper Assumption 1, as the real-time core), or with ``torque_bounds="along"``
  the actuator torque tau_J = M ddq + n(q, dq) and its rate with n along the stop; what
  q and the torques do between the nodes is measured by the verification;
- boundary conditions of eq. (7): the initial state is the NLP *parameter* (so the
  solver is built once), the initial torque M(q0) ddq0 follows; final dq = ddq = 0, and
  so tau~ = 0; final q free;
- objective: T + w * integral of sum_j (tau~_j / tau_scale_j)^2 dt. Minimising T alone
  leaves the joints that do not decide the stop free; the small tie-break ``w`` makes
  the optimal trajectory, and so its stopping distance, unique; it lengthens T by
  O(w^2) (about 1e-6 relative at the default w = 1e-3, measured in docs/optimal.md).
"""

from __future__ import annotations

import inspect
import time
from typing import Optional

import numpy as np

from .._core import Result
from ..errors import InvalidInputError, TorqueBoundsError
from ..validation import check_finite
from .stop import OptimalStop
from .trajectory import JerkTrajectory
from .verification import verify
from .warm_start import cold_guess, guess_from_stop

#: IPOPT statuses counted as a solution.
SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

HESSIANS = ("exact", "limited-memory")

#: "trigger": tau~ = M(q) ddq in [tau_min - n0, tau_max - n0], |d tau~/dt| <= dtau_max, with
#: n0 = n(q0, dq0) frozen (paper Assumption 1, as the real-time core); "along": the actuator
#: torque tau_J = M(q) ddq + n(q, dq) in [tau_min, tau_max] and |d tau_J/dt| <= dtau_max with
#: n evaluated along the stop.
TORQUE_BOUNDS = ("trigger", "along")


class OptimalBraking:
    """The minimum-time stop of ``robot`` from any trigger state, by CasADi + IPOPT.

    Construction builds the NLP and the IPOPT solver once (1-2 s for 3 joints and
    N = 100, 7-10 s for 7 joints); every
    :meth:`solve` reuses it with the trigger state as a parameter.

    Args:
        robot: a :class:`modalbrake.Robot` (its reduced model and ``robot.limits``).
        intervals: number N of grid intervals (>= 2).
        tie_break: weight w [s per (normalised torque)^2 s] of the integrated squared
            compensated torque, each joint scaled by its largest torque bound; >= 0.
        hessian: ``"exact"`` (default, faster here, see bench/optimal.py) or ``"limited-memory"``.
        position_limits: impose q_min <= q <= q_max (default True).
        warm_start_method: real-time method whose plan is the default initial guess.
        tol: IPOPT's convergence tolerance ``tol`` (scaled problem).
        max_iter: IPOPT iteration limit.
        ipopt_options: further IPOPT options (override the defaults).
        verify_points: fine-grid points per interval of the verification (>= 2).
        limit_tolerance: relative excess of a verified limit ratio above 1 that flags the
            stop (the NLP imposes torque and torque rate only at the nodes).
        rest_tolerance: final |dq| [rad/s] and |ddq| [rad/s^2] above which the stop is
            flagged ``not_at_rest``.
        torque_bounds: ``"trigger"`` (default): the compensated torque tau~ = M(q) ddq and
            its rate are bounded, with the Coriolis and gravity torque n frozen at the
            trigger (paper Assumption 1, as the real-time planner); ``"along"``: the
            actuator torque tau_J = M(q) ddq + n(q, dq) and its rate, n along the stop.
    """

    def __init__(self, robot, intervals: int = 100, *, tie_break: float = 1e-3, hessian: str = "exact",
                 position_limits: bool = True, warm_start_method: str = "orthant", tol: float = 1e-10,
                 max_iter: int = 3000, ipopt_options: Optional[dict] = None, verify_points: int = 10,
                 limit_tolerance: float = 1e-2, rest_tolerance: float = 1e-6, torque_bounds: str = "trigger"):
        self._check_options(intervals, dict(
            tie_break=tie_break, hessian=hessian, position_limits=position_limits,
            warm_start_method=warm_start_method, tol=tol, max_iter=max_iter, ipopt_options=ipopt_options,
            verify_points=verify_points, limit_tolerance=limit_tolerance, rest_tolerance=rest_tolerance,
            torque_bounds=torque_bounds))
        self.robot = robot
        self.limits = robot.limits
        self.intervals = int(intervals)
        self.tie_break = float(tie_break)
        self.hessian = hessian
        self.position_limits = bool(position_limits)
        self.warm_start_method = warm_start_method
        self.verify_points = int(verify_points)
        self.limit_tolerance = float(limit_tolerance)
        self.rest_tolerance = float(rest_tolerance)
        self.torque_bounds = torque_bounds
        options = {"print_level": 0, "sb": "yes", "linear_solver": "mumps", "tol": float(tol),
                   "max_iter": int(max_iter), "mu_strategy": "adaptive",
                   "hessian_approximation": hessian}
        options.update(ipopt_options or {})
        self.ipopt_options = options

        started = time.perf_counter()
        self._build()
        self.build_time = time.perf_counter() - started

    @classmethod
    def _check_options(cls, intervals, options: dict) -> None:
        """Raises TypeError for an unknown option, ValueError naming a bad value."""
        from ..planner import METHODS

        bound = inspect.signature(cls.__init__).bind(None, None, intervals, **options)
        bound.apply_defaults()
        o = bound.arguments

        def integer(name, lowest):
            value = o[name]
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lowest:
                raise ValueError(f"{name} = {value!r} must be an integer >= {lowest}")

        integer("intervals", 2)
        integer("verify_points", 2)
        integer("max_iter", 0)
        if not (isinstance(o["tie_break"], (int, float)) and np.isfinite(o["tie_break"]) and o["tie_break"] >= 0):
            raise ValueError(f"tie_break = {o['tie_break']!r} must be finite and >= 0 [s]")
        for name in ("tol", "limit_tolerance", "rest_tolerance"):
            if not (isinstance(o[name], (int, float)) and np.isfinite(o[name]) and o[name] > 0):
                raise ValueError(f"{name} = {o[name]!r} must be finite and > 0")
        if o["hessian"] not in HESSIANS:
            raise ValueError(f"hessian must be one of {HESSIANS}, not {o['hessian']!r}")
        if o["warm_start_method"] not in METHODS:
            raise ValueError(f"warm_start_method must be one of {METHODS}, not {o['warm_start_method']!r}")
        if o["torque_bounds"] not in TORQUE_BOUNDS:
            raise ValueError(f"torque_bounds must be one of {TORQUE_BOUNDS}, not {o['torque_bounds']!r}")
        if o["ipopt_options"] is not None and not isinstance(o["ipopt_options"], dict):
            raise ValueError(f"ipopt_options must be a dict, not {type(o['ipopt_options']).__name__}")

    # -- building the NLP ------------------------------------------------------------------

    def _build(self) -> None:
        import casadi as ca

        from .symbolic_dynamics import SymbolicDynamics

        n, N, lim = self.robot.dofs, self.intervals, self.limits
        self._dynamics = SymbolicDynamics(self.robot.model)
        self._functions = self._dynamics.functions()
        # Scales: every variable and constraint of order one.
        self._tau_scale = np.maximum(np.abs(lim.tau_max), np.abs(lim.tau_min))
        dq_s, ddq_s, u_s = (np.asarray(x, float) for x in (lim.dq_max, lim.ddq_max, lim.dddq_max))

        T = ca.SX.sym("T")
        J = ca.SX.sym("u", n, N)          # jerk / dddq_max, interval k = column k
        Q = ca.SX.sym("q", n, N)          # q at nodes 1..N [rad]
        V = ca.SX.sym("v", n, N)          # dq / dq_max at nodes 1..N
        A = ca.SX.sym("a", n, N)          # ddq / ddq_max at nodes 1..N
        P = ca.SX.sym("p", 3 * n + 1)     # parameters: q0, dq0, ddq0 and the tie-break weight w
        q0, dq0, ddq0, tie_break = P[:n], P[n:2 * n], P[2 * n:3 * n], P[3 * n]

        Dq, Ddq, Dddq = ca.DM(dq_s), ca.DM(ddq_s), ca.DM(u_s)
        q_all = ca.horzcat(q0, Q)                                  # nodes 0..N
        dq_all = ca.horzcat(dq0, V * ca.repmat(Dq, 1, N))
        ddq_all = ca.horzcat(ddq0, A * ca.repmat(Ddq, 1, N))
        u = J * ca.repmat(Dddq, 1, N)
        h = T / N

        # Exact triple-integrator step per interval, defects scaled by the limits.
        qk, dqk, ddqk = q_all[:, :N], dq_all[:, :N], ddq_all[:, :N]
        defect_q = q_all[:, 1:] - (qk + h * dqk + h ** 2 / 2 * ddqk + h ** 3 / 6 * u)
        defect_dq = (dq_all[:, 1:] - (dqk + h * ddqk + h ** 2 / 2 * u)) / ca.repmat(Dq, 1, N)
        defect_ddq = (ddq_all[:, 1:] - (ddqk + h * u)) / ca.repmat(Ddq, 1, N)
        # dq is quadratic in each interval: its middle Bezier control point dq_k + h/2 ddq_k
        # inside the bounds keeps the whole curve inside (convex hull), not only the nodes.
        dq_mid = (dqk + h / 2 * ddqk) / ca.repmat(Dq, 1, N)

        # Per node: the bounded torque (tau~ = M ddq, or tau_J) and its rate on both sides (the
        # jerk of the interval before and after). One function shares the kinematics of the node.
        node = self._node_function(ca)
        u_left = ca.horzcat(u[:, :1], u)            # node 0 has no interval before: unused
        u_right = ca.horzcat(u, u[:, N - 1:])       # node N has none after: unused
        tau, dtau_left, dtau_right, tau_tilde = node.map(N + 1)(q_all, dq_all, ddq_all, u_left, u_right)
        tau = tau / ca.repmat(ca.DM(self._tau_scale), 1, N + 1)
        tau_tilde = tau_tilde / ca.repmat(ca.DM(self._tau_scale), 1, N + 1)
        dtau_scale = ca.repmat(ca.DM(np.asarray(lim.dtau_max, float)), 1, N)
        dtau_right = dtau_right[:, :N] / dtau_scale
        dtau_left = dtau_left[:, 1:] / dtau_scale

        # Trapezoidal integral of the squared normalised torque (node N is at rest).
        weights = np.ones(N + 1)
        weights[0] = weights[-1] = 0.5
        effort = h * ca.mtimes(ca.sum1(tau_tilde ** 2), ca.DM(weights))
        objective = T + tie_break * effort

        w = ca.vertcat(T, ca.vec(J), ca.vec(Q), ca.vec(V), ca.vec(A))
        g = ca.vertcat(ca.vec(defect_q), ca.vec(defect_dq), ca.vec(defect_ddq), ca.vec(dq_mid),
                       ca.vec(tau[:, 1:N]), ca.vec(dtau_right), ca.vec(dtau_left))
        self._solver = ca.nlpsol("optimal_braking", "ipopt", {"x": w, "p": P, "f": objective, "g": g},
                                 {"ipopt": self.ipopt_options, "print_time": False})
        self.variables = int(w.numel())
        self.constraints = int(g.numel())

    def _node_function(self, ca):
        """(q, dq, ddq, u_left, u_right) -> (tau, dtau_left, dtau_right, tau~) at one node:
        the torque the bounds apply to (tau~ or tau_J, see ``torque_bounds``), its rate on
        both sides of the node, and tau~ = M ddq for the tie-break."""
        n, dyn = self.robot.dofs, self._dynamics
        q, dq, ddq, ul, ur = (ca.SX.sym(name, n) for name in ("q", "dq", "ddq", "u_left", "u_right"))
        if self.torque_bounds == "trigger":
            tau = dyn.inertia_torque(q, ddq)
            rate = ca.jtimes(tau, q, dq)   # Mdot(q, dq) ddq; the jerk part M u is linear in u
            outputs = [tau, rate + dyn.inertia_torque(q, ul), rate + dyn.inertia_torque(q, ur), tau]
        else:
            tau = dyn.inverse_dynamics(q, dq, ddq)
            # The rate of the command without gravity where the robot adds gravity itself.
            rated = tau - dyn.inverse_dynamics(q) if self.limits.torque_interface == "without_gravity" else tau
            rate = ca.jtimes(rated, ca.vertcat(q, dq), ca.vertcat(dq, ddq))   # dn/dt (less dg/dt) + Mdot ddq
            outputs = [tau, rate + dyn.inertia_torque(q, ul), rate + dyn.inertia_torque(q, ur),
                       dyn.inertia_torque(q, ddq)]
        return ca.Function("node", [q, dq, ddq, ul, ur], outputs, {"cse": True})

    # -- one solve -------------------------------------------------------------------------

    def solve(self, state, warm_start=None) -> OptimalStop:
        """The minimum-time stop from ``state`` (a :class:`modalbrake.BrakeState`, e.g.
        ``robot.state(q, dq, ddq)``).

        ``warm_start``: None (default) starts from the real-time plan of
        ``warm_start_method``; any stop (a ``BrakePlan``, an ``OptimalStop``) is sampled on
        the NLP grid; ``"cold"`` starts from a constant-deceleration guess.

        Returns an :class:`OptimalStop`; if IPOPT does not converge, ``success`` is False,
        ``status`` says why and the stop has no trajectory (never a guess).
        """
        started = time.perf_counter()
        n, N, lim = self.robot.dofs, self.intervals, self.limits
        q0, dq0, ddq0, nle = self._check_state(state)
        if self.torque_bounds == "trigger":
            tau0 = np.asarray(self._functions["tau"](q0, ddq0)).reshape(n)
            tau_lo, tau_hi = lim.tau_min - nle, lim.tau_max - nle
        else:
            tau0 = np.asarray(self._functions["rnea"](q0, dq0, ddq0)).reshape(n)
            tau_lo, tau_hi = np.array(lim.tau_min), np.array(lim.tau_max)
        flags = set()

        if not (np.any(dq0) or np.any(ddq0)):  # at rest already: the stop is empty, no NLP to solve
            trajectory = JerkTrajectory(q0, dq0, ddq0, np.zeros((N, n)), 0.0)
            return self._finish(state, trajectory, "At_Rest", True, 0, 0.0, started, flags, nle)

        # Bounds; a start beyond a limit widens that bound (it cannot be met at t = 0) and is flagged.
        dq_bound = np.maximum(lim.dq_max, np.abs(dq0))
        ddq_bound = np.maximum(lim.ddq_max, np.abs(ddq0))
        if np.any(np.abs(dq0) > lim.dq_max):
            flags.add("start_above_velocity_limit")
        if np.any(np.abs(ddq0) > lim.ddq_max):
            flags.add("start_above_acceleration_limit")
        if np.any(tau0 > tau_hi) or np.any(tau0 < tau_lo):
            flags.add("start_above_torque_limit")
        tau_lo, tau_hi = np.minimum(tau_lo, tau0), np.maximum(tau_hi, tau0)

        inf = np.inf
        q_lo = lim.q_min if self.position_limits else np.full(n, -inf)
        q_hi = lim.q_max if self.position_limits else np.full(n, inf)
        T_lower = max(np.max(np.abs(dq0) / ddq_bound), np.max(np.abs(ddq0) / lim.dddq_max))
        v_end = np.zeros((N, n))
        v_end[:-1] = 1.0  # final node: dq = 0 and ddq = 0
        lbx = np.concatenate([[T_lower], np.full(n * N, -1.0), np.tile(q_lo, N),
                              -(v_end * dq_bound / lim.dq_max).ravel(), -(v_end * ddq_bound / lim.ddq_max).ravel()])
        ubx = -lbx
        ubx[0] = inf
        ubx[1 + n * N:1 + 2 * n * N] = np.tile(q_hi, N)
        tau_s = self._tau_scale
        dq_mid = np.tile(dq_bound / lim.dq_max, (N, 1))
        if "start_above_velocity_limit" in flags:
            dq_mid[0] = inf  # the first interval starts beyond the bound; later ones are held
        lbg = np.concatenate([np.zeros(3 * n * N), -dq_mid.ravel(), np.tile(tau_lo / tau_s, N - 1),
                              -np.ones(2 * n * N)])
        ubg = np.concatenate([np.zeros(3 * n * N), dq_mid.ravel(), np.tile(tau_hi / tau_s, N - 1),
                              np.ones(2 * n * N)])

        if isinstance(warm_start, str):
            if warm_start != "cold":
                raise ValueError(f"warm_start must be None, a stop or 'cold', not {warm_start!r}")
            guess = cold_guess(q0, dq0, ddq0, lim, N)
        elif warm_start is None:
            plan = self._plan(state)
            guess = guess_from_stop(plan, q0, dq0, ddq0, N) if plan is not None else cold_guess(q0, dq0, ddq0, lim, N)
        else:
            guess = guess_from_stop(warm_start, q0, dq0, ddq0, N)
        T_guess, U, Qg, dQg, ddQg = guess
        x0 = np.concatenate([[max(T_guess, T_lower * 1.001 + 1e-9)],
                             np.clip(U / lim.dddq_max, -1, 1).ravel(),
                             Qg.ravel(), (dQg / lim.dq_max).ravel(), (ddQg / lim.ddq_max).ravel()])
        x0 = np.clip(x0, lbx, ubx)

        p = np.concatenate([q0, dq0, ddq0, [self.tie_break]])
        t_solve = time.perf_counter()
        result = self._solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = self._solver.stats()
        status = str(stats["return_status"])
        iterations = int(stats["iter_count"])
        if status not in SOLVED:
            return OptimalStop.failed(status, iterations, time.perf_counter() - t_solve, q0, sorted(flags),
                                      time.perf_counter() - started)
        x = np.asarray(result["x"]).reshape(-1)
        solve_time = time.perf_counter() - t_solve
        T = float(x[0])
        U = x[1:1 + n * N].reshape(N, n) * lim.dddq_max
        trajectory = JerkTrajectory(q0, dq0, ddq0, U, T / N)
        return self._finish(state, trajectory, status, True, iterations, solve_time, started, flags, nle)

    def _finish(self, state, trajectory, status, success, iterations, solve_time, started, flags, nle):
        verification = verify(self.robot, trajectory, nle, self.verify_points, self.torque_bounds)
        flags = set(flags) | verification.flags(self.limit_tolerance, self.rest_tolerance)
        return OptimalStop(trajectory=trajectory, status=status, success=success, iterations=iterations,
                           solve_time=solve_time, verification=verification, flags=frozenset(flags),
                           tau_function=self._functions["tau"], total_time=time.perf_counter() - started)

    def _plan(self, state):
        """The real-time plan used as the default warm start, or None where the planner
        refuses the state (the NLP then starts cold: a guess only, never the answer)."""
        from ..errors import ModalbrakeError
        from ..planner import BrakePlanner

        if getattr(self, "_planner", None) is None:
            self._planner = BrakePlanner(self.limits, self.warm_start_method)
        try:
            plan = self.robot.plan(self._planner, state)
        except ModalbrakeError:
            return None
        return plan if np.isfinite(plan.duration) and plan.duration > 0 else None

    def _check_state(self, state):
        """(q0, dq0, ddq0, n) of ``state`` as float vectors, or an InvalidInputError naming the field."""
        n, lim = self.robot.dofs, self.limits
        values = []
        for name in ("q", "dq", "ddq", "n"):
            value = getattr(state, name, None)
            if value is None:
                if name == "n":
                    values.append(np.zeros(n))
                    continue
                raise InvalidInputError(f"state has no {name}: pass robot.state(q, dq, ddq)", field=name)
            x = np.asarray(value, dtype=float).reshape(-1)
            if x.size != n:
                raise InvalidInputError(f"state.{name} has size {x.size}, expected {n} (the robot's moving joints)",
                                        code=Result.ErrorWrongSize.value, field=name, value=float(x.size),
                                        bound=float(n))
            check_finite(x, name, label=f"state.{name}")
            values.append(x)
        q0, dq0, ddq0, nle = values
        if self.position_limits:
            for j in range(n):
                if not lim.q_min[j] <= q0[j] <= lim.q_max[j]:
                    bound = lim.q_min[j] if q0[j] < lim.q_min[j] else lim.q_max[j]
                    raise InvalidInputError(
                        f"q[{j}] = {q0[j]:g} is outside [q_min, q_max] = [{lim.q_min[j]:g}, {lim.q_max[j]:g}] [rad]; "
                        "no stop can respect the position limits (OptimalBraking(..., position_limits=False) "
                        "drops them)", field="q", index=j, value=float(q0[j]), bound=float(bound))
        for j in range(n):
            if not lim.tau_min[j] - nle[j] < 0 < lim.tau_max[j] - nle[j]:
                raise TorqueBoundsError(
                    f"tau~ bounds [tau_min - n, tau_max - n][{j}] = [{lim.tau_min[j] - nle[j]:g}, "
                    f"{lim.tau_max[j] - nle[j]:g}] exclude 0 [Nm]: gravity and Coriolis leave no braking torque",
                    code=Result.ErrorTorqueBoundsExcludeZero.value, field="n", index=j, value=float(nle[j]),
                    bound=float(lim.tau_max[j]))
        return q0, dq0, ddq0, nle

    def __repr__(self) -> str:
        return (f"OptimalBraking(robot={self.robot.name!r}, dofs={self.robot.dofs}, intervals={self.intervals}, "
                f"tie_break={self.tie_break:g}, hessian={self.hessian!r})")
