"""The distance-triggered brake (paper Fig. 1) in the closed-loop simulation.

A person walks toward the moving robot. Every control cycle the predictor plans the stop
from the measured state and turns it into the ISO/TS 15066 protective separation
distance S_p (:mod:`modalbrake.ssm`); when the measured distance d falls to S_p, the
detection is passed on after the reaction time T_r and the robot brakes. The check: the
robot is at rest before the separation has fallen to the intrusion distance C.

Documented scenario (:class:`Scenario` defaults; docs/safety.md):

- Panda, joints 1, 2, 4 moving (others locked at the ready pose), a trapezoidal motion
  of all three at 50 % of dq_max in +q (0.4 s up, 1.6 s cruise, 0.4 s down, 50 ms jerk
  ramps, start at 0.1 s), centred in the joints' ranges, tracked by computed torque at 1 kHz.
- The person: a point 2.6 m in front of the robot (+x) at the TCP's start height,
  walking toward the robot's base axis (-x) at v_h = 1.6 m/s throughout, also after the
  trigger (the ISO/TS 15066 assumption). d is the distance between that point and the
  TCP (the closest-point distance to every link is not modelled).
- T_r = 0.1 s, C = 0.2 m (ISO 13855 for a 40 mm detection capability: 8 (40 - 14) mm),
  Z_d = 0.1 m, Z_r = 0.01 m; v_r = the task's largest TCP speed (a bound over T_r).

Prediction grid: planning is the C++ core's (microseconds); predicting on the 1 ms grid
every cycle would cost milliseconds in Python, so the trigger predicts on a coarser grid
(``prediction_dt`` = 5 ms) and bounds the path length from above by
``S_s = sum_k h_k max(|v_k|, |v_k+1|)`` (speed sampled exactly, J_v(q) dq): an upper
bound of the arc length on every segment where the TCP speed is monotone — during a
stop it rises at most once, in the first blend — unlike the chord sum, which only grows
with refinement (a lower bound). ``SsmRun.grid_check`` compares it, at the trigger,
with the 1 ms chord-sum path length of ``robot.predict``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import List, Optional

import numpy as np

from ..errors import ModalbrakeError
from .ssm import SeparationDistance, protective_separation_distance


class SeparationViolationError(ModalbrakeError):
    """The robot was still moving when the separation reached the intrusion distance."""


@dataclass(frozen=True)
class Scenario:
    """The demo's parameters (module docstring). Times in s, distances in m."""

    moving_joints: tuple = (1, 2, 4)
    speed: float = 0.5                  # fraction of dq_max of every moving joint
    t_acc: float = 0.4
    t_cruise: float = 1.6
    t_dec: float = 0.4
    t_ramp: float = 0.05
    t_start: float = 0.1
    person_distance: float = 2.6        # initial distance in front of the base, along +x [m]
    v_h: float = 1.6                    # [m/s]
    T_r: float = 0.1
    C: float = 0.2
    Z_d: float = 0.1
    Z_r: float = 0.01
    method: str = "optimized"
    prediction_dt: float = 5e-3
    dt: float = 1e-3
    trigger_delay: float = 0.0          # extra lateness of the brake beyond T_r (to test the check) [s]

    def person_start(self, ee_start: np.ndarray) -> np.ndarray:
        return np.array([self.person_distance, 0.0, ee_start[2]])

    def person_position(self, t, ee_start: np.ndarray) -> np.ndarray:
        """The person's point at time(s) ``t`` [s], walking along -x at v_h."""
        t = np.asarray(t, dtype=float)
        return self.person_start(ee_start) + np.multiply.outer(self.v_h * t, np.array([-1.0, 0.0, 0.0]))


@dataclass
class SsmRun:
    """The outcome: the simulation, the per-cycle separation data up to the trigger, and the check."""

    scenario: Scenario
    sim: object                        # modalbrake.simulation.BrakeRun
    t_monitor: np.ndarray              # cycles at which S_p was evaluated [s]
    d_monitor: np.ndarray              # measured distance then [m]
    separation: List[SeparationDistance]
    detection_time: Optional[float]    # first cycle with d <= S_p [s]
    trigger_time: Optional[float]      # brake start [s]
    rest_time: Optional[float]         # robot at rest (every |dq| below the rest threshold) [s]
    intrusion_time: float              # first time d <= C, robot at rest after the run's end [s]
    t: np.ndarray = field(repr=False, default=None)   # full time line for the figure [s]
    d: np.ndarray = field(repr=False, default=None)   # distance on it [m]
    grid_check: dict = field(default_factory=dict)

    @property
    def margin(self) -> float:
        """Separation left when the robot is at rest, beyond C [m] (negative: violated)."""
        if self.rest_time is None:
            return float("-inf")
        return float(np.min(self.d[self.t <= self.rest_time + 1e-12]) - self.scenario.C)

    def verify(self) -> "SsmRun":
        """Raises :class:`SeparationViolationError` unless the robot rests before d reaches C."""
        s = self.scenario
        if self.trigger_time is None:
            raise SeparationViolationError("the distance trigger never fired although the person reached the robot")
        if self.rest_time is None:
            raise SeparationViolationError(f"braking from t = {self.trigger_time:.3f} s never reached rest")
        if not self.rest_time < self.intrusion_time:
            raise SeparationViolationError(
                f"the separation reached the intrusion distance C = {s.C:.3f} m at t = {self.intrusion_time:.3f} s "
                f"(and fell to {self.margin + s.C:.3f} m) before the robot was at rest at t = {self.rest_time:.3f} s "
                f"(brake triggered at {self.trigger_time:.3f} s, {self.trigger_time - self.detection_time:.3f} s "
                f"after detection)", field="C", value=self.margin + s.C, bound=s.C)
        return self


def upper_path_length(prediction) -> float:
    """Upper estimate of the TCP arc length from sampled speeds (module docstring) [m]."""
    speed = np.linalg.norm(prediction.ee_velocity, axis=1)
    if speed.size < 2:
        return 0.0
    return float(np.sum(np.diff(prediction.t) * np.maximum(speed[:-1], speed[1:])))


def reference_motion(robot, scenario: Scenario):
    """The task: every moving joint at ``speed`` x dq_max in +q, centred in its range."""
    from ..sim.reference import TrapezoidalMotion

    limits = robot.limits
    dq_cruise = scenario.speed * limits.dq_max
    travel = dq_cruise * (0.5 * scenario.t_acc + scenario.t_cruise + 0.5 * scenario.t_dec)
    q_start = 0.5 * (limits.q_min + limits.q_max) - 0.5 * travel
    return TrapezoidalMotion(q_start=q_start, dq_cruise=dq_cruise, t_acc=scenario.t_acc, t_cruise=scenario.t_cruise,
                             t_dec=scenario.t_dec, t_ramp=scenario.t_ramp, t_start=scenario.t_start,
                             name="ssm demo task")


def run(scenario: Scenario = Scenario()) -> SsmRun:
    """Simulates the scenario in closed loop (:func:`modalbrake.simulation.simulate`)."""
    from ..planner import BrakePlanner
    from ..prediction import predict
    from ..robot import Robot
    from ..sim.simulation import simulate

    robot = Robot.panda(moving_joints=list(scenario.moving_joints))
    reference = reference_motion(robot, scenario)
    ee_start = robot.ee_position(reference.sample(0.0)[0])
    # v_r: a bound on the TCP speed over T_r, from the task itself (1 ms samples).
    ts = np.arange(0.0, reference.t_end + scenario.dt, scenario.dt)
    q_r, dq_r, _ = reference.sample_many(ts)
    v_r = float(max(np.linalg.norm(robot.ee_velocity(q, dq)) for q, dq in zip(q_r, dq_r)))
    planner = BrakePlanner(robot.limits, scenario.method)

    log_t, log_d, log_sep = [], [], []
    detected: List[float] = []

    def trigger(t, q, dq, ddq) -> bool:
        d = float(np.linalg.norm(scenario.person_position(t, ee_start) - robot.ee_position(q)))
        prediction = predict(robot, robot.plan(planner, robot.state(q, dq, ddq)), scenario.prediction_dt)
        sep = protective_separation_distance(prediction, scenario.v_h, T_r=scenario.T_r, C=scenario.C,
                                             Z_d=scenario.Z_d, Z_r=scenario.Z_r, v_r=v_r,
                                             S_s=upper_path_length(prediction))
        log_t.append(t)
        log_d.append(d)
        log_sep.append(sep)
        if not detected and d <= sep.S_p:
            detected.append(t)
        # The detection reaches the brake T_r later (sensing and control latency).
        return bool(detected) and t >= detected[0] + scenario.T_r + scenario.trigger_delay - 1e-9 * scenario.dt

    sim = simulate(robot, reference, lambda r, state: r.plan(planner, state), trigger, dt=scenario.dt)
    # After the run the robot stands where it ended: extend the time line until d <= C.
    t_sim, p_sim = sim.t, sim.ee_position
    t_after = t_sim[-1] + scenario.dt * np.arange(1, int(np.ceil(4.0 / scenario.dt)))
    t_all = np.concatenate([t_sim, t_after])
    p_all = np.vstack([p_sim, np.repeat(p_sim[-1:], t_after.size, axis=0)])
    d_all = np.linalg.norm(scenario.person_position(t_all, ee_start) - p_all, axis=1)
    below = np.flatnonzero(d_all <= scenario.C)
    intrusion = float(t_all[below[0]]) if below.size else float("inf")

    rest = None
    grid = {}
    if sim.triggered and sim.metrics is not None and sim.metrics.rest_reached:
        rest = float(sim.trigger_time + sim.metrics.braking_time)
        fine = predict(robot, sim.stop, 1e-3)
        coarse = predict(robot, sim.stop, scenario.prediction_dt)
        grid = dict(prediction_dt=scenario.prediction_dt, upper_path_length=upper_path_length(coarse),
                    chord_path_length_1ms=fine.path_length, chord_path_length_coarse=coarse.path_length,
                    simulated_path_length=sim.metrics.ee_path_length)
    return SsmRun(scenario=scenario, sim=sim, t_monitor=np.array(log_t), d_monitor=np.array(log_d),
                  separation=log_sep, detection_time=detected[0] if detected else None,
                  trigger_time=sim.trigger_time, rest_time=rest, intrusion_time=intrusion, t=t_all, d=d_all,
                  grid_check=grid)


def late(scenario: Scenario, delay: float) -> Scenario:
    """The same scenario with the brake ``delay`` seconds later than T_r allows."""
    return replace(scenario, trigger_delay=delay)


def summary(result: SsmRun) -> dict:
    """The run's numbers, JSON-ready."""
    s = result.scenario
    at_detection = None
    if result.detection_time is not None:
        at_detection = result.separation[int(np.flatnonzero(result.t_monitor == result.detection_time)[0])]
    return dict(scenario={k: (list(v) if isinstance(v, tuple) else v) for k, v in s.__dict__.items()},
                detection_time=result.detection_time, trigger_time=result.trigger_time, rest_time=result.rest_time,
                intrusion_time=result.intrusion_time if np.isfinite(result.intrusion_time) else None,
                margin=result.margin, separation_at_detection=None if at_detection is None else at_detection.as_dict(),
                braking=None if result.sim.metrics is None else result.sim.metrics.as_dict(),
                grid_check=result.grid_check)


def draw(result: SsmRun, path) -> None:
    """Distance, threshold S_p and the trigger over time (paper Fig. 1 as a time plot), PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result.scenario
    end = min(result.t[-1], (result.intrusion_time if np.isfinite(result.intrusion_time) else result.t[-1]) + 0.1)
    keep = result.t <= end
    fig, (ax, ax_v) = plt.subplots(2, 1, figsize=(8.0, 6.4), sharex=True, gridspec_kw=dict(height_ratios=[2.2, 1]))
    ax.plot(result.t[keep], result.d[keep], color="C0", label="measured distance d (person to TCP)")
    ax.plot(result.t_monitor, [x.S_p for x in result.separation], color="C3", label="protective separation S_p")
    ax.plot(result.t_monitor, [x.S_s + x.C + x.Z_d + x.Z_r for x in result.separation], color="C3", ls=":",
            lw=1, label="S_s + C + Z_d + Z_r")
    ax.axhline(s.C, color="k", ls="--", lw=1, label=f"intrusion distance C = {s.C:.2f} m")
    events = ((result.detection_time, "d = S_p", "C1"), (result.trigger_time, "brake (T_r later)", "C3"),
              (result.rest_time, "at rest", "C2"), (result.intrusion_time, "d = C", "k"))
    for height, (time, label, style) in zip((0.30, 0.20, 0.10, 0.02), events):
        if time is not None and np.isfinite(time):
            for axis in (ax, ax_v):
                axis.axvline(time, color=style, lw=1)
            ax.text(time, height, f" {label} {time:.3f} s", transform=ax.get_xaxis_transform(), color=style,
                    fontsize=8)
    ax.set_ylabel("distance [m]")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(True, alpha=0.3)
    margin = result.margin
    ax.set_title(f"Distance-triggered brake: at rest {margin:.3f} m before C (Panda joints "
                 f"{list(s.moving_joints)}, v_h = {s.v_h} m/s, T_r = {s.T_r} s)" if np.isfinite(margin) else
                 "Distance-triggered brake", fontsize=10)
    sim = result.sim
    speed = np.linalg.norm(np.diff(sim.ee_position, axis=0), axis=1) / s.dt
    ax_v.plot(sim.t[1:], speed, color="C0")
    ax_v.set_ylabel("TCP speed [m/s]")
    ax_v.set_xlabel("time [s]")
    ax_v.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
