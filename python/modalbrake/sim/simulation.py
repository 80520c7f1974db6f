"""Closed-loop simulation of a brake on the full nonlinear rigid-body dynamics.

Plant: ``M(q) ddq + C(q, dq) dq + g(q) = tau_J`` of ``robot.model`` — the reduced
Pinocchio model, so the locked joints are truly locked (they are not coordinates) —
integrated by the articulated-body algorithm (``pin.aba``) and classic RK4 with
``substeps`` steps per control period; the motor torque is held over each period
(zero-order hold) and saturated at ``[tau_min, tau_max]``, every saturated cycle counted.

Controllers, one command per control period ``dt``:

- before the trigger, computed torque with PD feedback tracking the reference motion:
  ``tau_J = M(q) (ddq_r + Kp (q_r - q) + Kd (dq_r - dq)) + n(q, dq)``;
- at the trigger the state is measured — q, dq, and the plant's actual ddq under the
  torque held from the last cycle, so ``M ddq = tau_J - n`` holds exactly and the plan
  starts continuous with what the robot does — and ``brake(robot, state)`` plans the
  stop (its wall time is the measured computation time);
- after it, ``tau_J = M(q) (ddq_b + Kp (q_b - q) + Kd (dq_b - dq)) + n(q, dq)`` from the
  stop's samples (feedback optional), until ``settle`` seconds after the planned rest.

Zero-order hold of the desired acceleration (``hold``): ``"mean"`` (default) commands
the plan's mean acceleration over the coming period, ``(dq_b(t + dt) - dq_b(t)) / dt``,
so the commanded velocity change per period is the planned one and sampling adds no
drift; ``"sample"`` commands ``ddq_b(t)`` (the velocity then lags by about
``jerk * dt / 2`` during each blend, and feedback has to remove it).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any, Callable, Optional, Union

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError
from .plant import Plant

#: Default rest threshold: at rest once every |dq_j| stays below it [rad/s].
REST_THRESHOLD = 1e-3


@dataclass(frozen=True)
class BrakeMetrics:
    """What one closed-loop brake did, against what was predicted at the trigger.

    Times in s, distances in m, angles in rad. Ratios are the largest over joints and
    over the braking interval (trigger to end of the run) of |value| / limit; the
    torque ratio uses the *commanded* torque before saturation, so a saturated command
    shows as a ratio above 1 as well as in ``saturated_cycles``.
    """

    braking_time: float           # trigger to rest (every |dq| below rest_threshold from then on); nan if never
    rest_reached: bool
    rest_threshold: float         # [rad/s]
    plan_wall_time: float         # wall time of the brake(robot, state) call [s]
    planned_duration: float       # stop.duration [s]
    ee_path_length: float         # simulated end-effector arc length, trigger to end [m]
    ee_displacement: float        # simulated |p(end) - p(trigger)| [m]
    predicted_time: float         # robot.predict(stop).stopping_time [s]
    predicted_path_length: float  # [m]
    predicted_displacement: float  # [m]
    predicted_rest_time: float    # when the predicted |dq| stays below rest_threshold [s]
    time_error: float             # braking_time - predicted_time [s] (includes the threshold's early rest)
    rest_time_error: float        # braking_time - predicted_rest_time [s]: same rest definition on both sides
    path_length_error: float      # simulated - predicted path length [m]
    displacement_error: float     # simulated - predicted displacement [m]
    final_q_error: float          # max_j |q_j(end) - stop_positions_j| [rad]
    ee_final_error: float         # |p(end) - predicted rest position| [m]
    ee_path_deviation: float      # max over the braking of |p_sim(t) - p_pred(t)| [m]
    tau_ratio: float              # max |bounded torque commanded| / tau bound (tau_max or -tau_min by sign)
    dtau_ratio: float             # max |delta rate-limited torque / dt| / dtau_max (the limits' torque
    #                               interface: tau_J, tau_J - g or tau_J - n; includes the step at the trigger)
    dtau_peak_time: float         # time since the trigger of that largest torque rate [s]
    dtau_compensated_ratio: float  # same for the compensated torque tau_J - n(q, dq): without the rate of n
    dq_ratio: float               # max |dq| / dq_max
    ddq_ratio: float              # max |ddq| / ddq_max (plant acceleration at the start of each period)
    jerk_ratio: float             # max |delta ddq / dt| / dddq_max
    q_excess: float               # largest excursion beyond [q_min, q_max] [rad], 0 if none
    saturated_cycles: int         # braking cycles in which some joint's command was clipped
    saturated_samples: int        # clipped (cycle, joint) pairs while braking
    task_saturated_cycles: int    # clipped cycles before the trigger
    tracking_error: float         # max_j |q_j - q_r,j| before the trigger [rad]
    flags: tuple                  # stop.flags, sorted

    def as_dict(self) -> dict:
        d = asdict(self)
        d["flags"] = list(self.flags)
        return d


@dataclass
class BrakeRun:
    """A closed-loop run: the time series (one sample per control period) and the metrics.

    ``t`` (k,) [s]; ``q``, ``dq`` (k, dofs) the plant state at the start of each period;
    ``ddq`` (k, dofs) the plant acceleration right after the period's command is
    applied; ``tau_J`` (k, dofs) the applied (saturated) torque held over the period;
    ``tau_command`` (k, dofs) the command before saturation; ``n`` (k, dofs) the Coriolis
    and gravity torque n(q, dq) and ``g`` (k, dofs) the gravity torque g(q) at the start
    of each period; ``ee_position`` (k, 3).
    ``trigger_index`` is the first braking sample (``t[trigger_index] == trigger_time``).
    Without a trigger (a callable trigger that never fired) ``stop``, ``state``,
    ``prediction`` and ``metrics`` are None.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau_J: np.ndarray
    tau_command: np.ndarray
    n: np.ndarray
    g: np.ndarray
    ee_position: np.ndarray
    trigger_time: Optional[float]
    trigger_index: Optional[int]
    stop: Any
    state: Any                 # mb.BrakeState measured at the trigger
    tau_trigger: Optional[np.ndarray]  # torque held when the trigger fired [Nm]
    prediction: Any            # robot.predict(stop) at the trigger
    metrics: Optional[BrakeMetrics]
    dt: float
    substeps: int

    @property
    def triggered(self) -> bool:
        return self.trigger_index is not None

    def braking(self) -> slice:
        """Index range of the braking samples (empty without a trigger)."""
        return slice(self.trigger_index if self.triggered else len(self.t), None)


def simulate(robot, reference, brake: Callable, trigger: Union[float, Callable], dt: float = 1e-3,
             substeps: int = 4, kp: float = 400.0, kd: float = 40.0, feedback: bool = True,
             hold: str = "mean", settle: float = 0.2, t_max: Optional[float] = None,
             rest_threshold: float = REST_THRESHOLD, prediction_dt: Optional[float] = None) -> BrakeRun:
    """Runs the reference motion, brakes at the trigger, and measures the stop.

    Args:
        robot: :class:`modalbrake.Robot`; the plant is its (reduced) model.
        reference: a motion with ``sample(t) -> (q, dq, ddq)``; the run starts at t = 0
            on its state there.
        brake: ``brake(robot, state) -> stop`` (the stop protocol: ``duration``,
            ``sample(t)``, ``sample_many(ts)``, ``stop_positions``, ``flags``).
        trigger: a time [s] (the first control cycle at or after it brakes), or
            ``trigger(t, q, dq, ddq) -> bool`` evaluated every cycle before braking.
        dt: control period [s]. substeps: RK4 steps per period.
        kp, kd: PD gains [1/s^2, 1/s] of both controllers (acceleration-level, multiplied by M).
        feedback: whether the braking controller adds the PD term on (q_b, dq_b).
        hold: "mean" or "sample", how the desired acceleration is held (module docstring).
        settle: time simulated after the planned rest [s].
        t_max: end of the run if the trigger never fires [s]; default the reference's
            ``t_end`` (if it has one, else 10 s) plus 1 s.
        rest_threshold: rest is every |dq_j| below this [rad/s].
        prediction_dt: grid of the prediction at the trigger [s]; default ``dt``.
    """
    for name, value, unit in (("dt", dt, "s"), ("rest_threshold", rest_threshold, "rad/s"), ("settle", settle, "s")):
        if not (np.isfinite(value) and value > 0):
            raise InvalidInputError(f"{name} = {value:g} must be finite and > 0 [{unit}]", field=name,
                                    value=float(value), bound=0.0)
    if hold not in ("mean", "sample"):
        raise ValueError(f"hold must be 'mean' or 'sample', not {hold!r}")
    if t_max is None:
        t_max = float(getattr(reference, "t_end", 9.0)) + 1.0
    fires = trigger if callable(trigger) else _at_time(float(trigger), dt)

    plant = Plant(robot, substeps)
    model, data = plant.model, plant.data
    limits = robot.limits
    tau_min, tau_max = limits.tau_min, limits.tau_max

    q, dq, _ = (np.asarray(x, dtype=float).copy() for x in reference.sample(0.0))
    rows = dict(t=[], q=[], dq=[], ddq=[], tau=[], command=[], n=[], g=[])
    tau_held = None
    stop = state = tau_trigger = None
    t_trigger = k_trigger = None
    wall = float("nan")
    sat_task = 0
    k = 0
    while True:
        t = k * dt
        if k_trigger is None:
            if t > t_max:
                break
            ddq_now = plant.acceleration(q, dq, tau_held) if tau_held is not None else reference.sample(t)[2]
            if fires(t, q, dq, ddq_now):
                state = robot.state(q, dq, ddq_now)
                tau_trigger = None if tau_held is None else tau_held.copy()
                start = time.perf_counter()
                stop = brake(robot, state)
                wall = time.perf_counter() - start
                t_trigger, k_trigger = t, k
        if k_trigger is None:
            q_d, dq_d, ddq_d = _desired(reference.sample, t, dt, hold)
            use_feedback = True
        else:
            s = t - t_trigger
            if s > stop.duration + settle:
                break
            q_d, dq_d, ddq_d = _desired(lambda x: stop.sample(x)[:3], s, dt, hold)
            use_feedback = feedback
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        n = np.array(pin.nonLinearEffects(model, data, q, dq))
        ddq_c = ddq_d + (kp * (q_d - q) + kd * (dq_d - dq) if use_feedback else 0.0)
        command = M @ ddq_c + n
        tau = np.clip(command, tau_min, tau_max)
        if k_trigger is None and np.any(tau != command):
            sat_task += 1
        rows["t"].append(t)
        rows["q"].append(q)
        rows["dq"].append(dq)
        rows["ddq"].append(plant.acceleration(q, dq, tau))
        rows["tau"].append(tau)
        rows["command"].append(command)
        rows["n"].append(n)
        rows["g"].append(np.array(pin.computeGeneralizedGravity(model, data, q)))
        q, dq = plant.step(q, dq, tau, dt)
        tau_held = tau
        k += 1

    series = {key: np.array(value) for key, value in rows.items()}
    ee = np.array([robot.ee_position(x) for x in series["q"]])
    run = BrakeRun(t=series["t"], q=series["q"], dq=series["dq"], ddq=series["ddq"], tau_J=series["tau"],
                   tau_command=series["command"], n=series["n"], g=series["g"], ee_position=ee, trigger_time=t_trigger, trigger_index=k_trigger,
                   stop=stop, state=state, tau_trigger=tau_trigger, prediction=None, metrics=None, dt=dt,
                   substeps=plant.substeps)
    if k_trigger is not None:
        run.prediction = robot.predict(stop, prediction_dt or dt)
        run.metrics = _metrics(robot, reference, run, wall, rest_threshold, sat_task)
    return run


def _at_time(t_trigger: float, dt: float) -> Callable:
    """The trigger that fires at the first control cycle at or after ``t_trigger``."""
    def fires(t, q, dq, ddq) -> bool:
        return t >= t_trigger - 1e-9 * dt
    return fires


def _desired(sample: Callable, t: float, dt: float, hold: str):
    """(q, dq, ddq) to command over [t, t + dt] from ``sample(t) -> (q, dq, ddq)``."""
    q, dq, ddq = (np.asarray(x, dtype=float) for x in sample(t))
    if hold == "mean":
        ddq = (np.asarray(sample(t + dt)[1], dtype=float) - dq) / dt
    return q, dq, ddq


def _metrics(robot, reference, run: BrakeRun, wall: float, threshold: float, sat_task: int) -> BrakeMetrics:
    limits = robot.limits
    k0 = run.trigger_index
    stop, pred = run.stop, run.prediction
    t = run.t[k0:] - run.trigger_time
    dq = run.dq[k0:]
    speed = np.abs(dq).max(axis=1)
    braking_time, rest = _rest_time(t, speed, threshold)
    predicted_rest = _rest_time(pred.t, np.abs(pred.dq).max(axis=1), threshold)[0]

    p = run.ee_position[k0:]
    path = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    disp = float(np.linalg.norm(p[-1] - p[0]))
    # The predicted EE path at the simulated sample times (held at rest after the stop).
    p_pred = np.array([np.interp(t, pred.t, pred.ee_position[:, i]) for i in range(3)]).T

    tau_cmd = limits.bounded_torque(run.tau_command[k0:], run.n[k0:])
    tau_ratio = np.where(tau_cmd >= 0, tau_cmd / limits.tau_max, tau_cmd / limits.tau_min)
    first = max(k0 - 1, 0)  # include the change from the last task command to the first brake command
    dtau = np.diff(limits.rate_limited_torque(run.tau_J[first:], run.n[first:], run.g[first:]), axis=0) / run.dt
    dtau_compensated = np.diff(run.tau_J[first:] - run.n[first:], axis=0) / run.dt
    jerk = np.diff(run.ddq[first:], axis=0) / run.dt
    q = run.q[k0:]
    excess = np.maximum(np.maximum(q - limits.q_max, limits.q_min - q), 0.0)
    clipped = run.tau_J[k0:] != run.tau_command[k0:]

    pre_t = run.t[:k0]
    if pre_t.size:
        q_ref = reference.sample_many(pre_t)[0] if hasattr(reference, "sample_many") else \
            np.array([reference.sample(x)[0] for x in pre_t])
        tracking = float(np.abs(run.q[:k0] - q_ref).max())
    else:
        tracking = 0.0
    return BrakeMetrics(
        braking_time=braking_time, rest_reached=rest, rest_threshold=threshold, plan_wall_time=wall,
        planned_duration=float(stop.duration), ee_path_length=path, ee_displacement=disp,
        predicted_time=float(pred.stopping_time), predicted_path_length=float(pred.path_length),
        predicted_displacement=float(pred.displacement), predicted_rest_time=predicted_rest,
        time_error=braking_time - float(pred.stopping_time), rest_time_error=braking_time - predicted_rest,
        path_length_error=path - float(pred.path_length), displacement_error=disp - float(pred.displacement),
        final_q_error=float(np.abs(run.q[-1] - np.asarray(stop.stop_positions)).max()),
        ee_final_error=float(np.linalg.norm(p[-1] - pred.ee_position[-1])),
        ee_path_deviation=float(np.linalg.norm(p - p_pred, axis=1).max()),
        tau_ratio=float(tau_ratio.max()), dtau_ratio=_ratio(dtau, limits.dtau_max),
        dtau_peak_time=_peak_time(run.t[first + 1:] - run.trigger_time, dtau, limits.dtau_max),
        dtau_compensated_ratio=_ratio(dtau_compensated, limits.dtau_max),
        dq_ratio=_ratio(dq, limits.dq_max), ddq_ratio=_ratio(run.ddq[k0:], limits.ddq_max),
        jerk_ratio=_ratio(jerk, limits.dddq_max), q_excess=float(excess.max()),
        saturated_cycles=int(np.any(clipped, axis=1).sum()), saturated_samples=int(clipped.sum()),
        task_saturated_cycles=int(sat_task), tracking_error=tracking, flags=tuple(sorted(stop.flags)))


def _ratio(values: np.ndarray, limit: np.ndarray) -> float:
    return float((np.abs(values) / limit).max()) if values.size else 0.0


def _peak_time(t: np.ndarray, values: np.ndarray, limit: np.ndarray) -> float:
    """Time of the largest |value| / limit (the end of the period whose change it is)."""
    return float(t[int(np.argmax((np.abs(values) / limit).max(axis=1)))]) if values.size else 0.0


def _rest_time(t: np.ndarray, speed: np.ndarray, threshold: float):
    """First time after which ``speed`` stays below ``threshold`` (linear between samples).

    Returns (time, reached); (nan, False) if the last sample is not below it."""
    above = np.flatnonzero(speed >= threshold)
    if above.size == 0:
        return 0.0, True
    i = int(above[-1])
    if i == len(t) - 1:
        return float("nan"), False
    s0, s1 = speed[i], speed[i + 1]
    return float(t[i] + (t[i + 1] - t[i]) * (s0 - threshold) / (s0 - s1)), True
