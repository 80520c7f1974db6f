"""Running the braking study: one closed-loop job per (setting, method), through
:func:`modalbrake.sweep.map_jobs`, and the minimum-time attainment of each record."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..lower_bounds import kinematic_bound
from ..machine import machine
from ..sim.reference import paper_motions
from ..sweep import map_jobs, worker_value
from .config import OPTIMAL, StudyConfig, is_realtime, settings, study_methods, study_robot


class BrakeFailed(Exception):
    """The brake produced no usable stop (an NLP that did not converge); carries it."""

    def __init__(self, stop):
        super().__init__(f"no stop: {getattr(stop, 'status', 'failed')}")
        self.stop = stop


def _optimal_solver(intervals: int):
    """The NLP of ``intervals`` grid intervals, built once per worker thread."""
    def build():
        from ..optimal import OptimalBraking

        return OptimalBraking(study_robot(), intervals=intervals)
    return worker_value(("modalbrake.study", "optimal", intervals), build)


def _fastest_plan(robot, state):
    """The shortest real-time plan: the NLP's warm start."""
    from ..planner import METHODS, BrakePlanner

    plans = [robot.plan(BrakePlanner(robot.limits, m), state) for m in METHODS]
    return min(plans, key=lambda p: p.duration)


def _brake(method: str, intervals: int):
    """``brake(robot, state) -> stop`` of ``method``."""
    if method == OPTIMAL:
        solver = _optimal_solver(intervals)  # built before the trigger, as a real controller would

        def brake(robot, state):
            stop = solver.solve(state, warm_start=_fastest_plan(robot, state))
            if not stop.success:
                raise BrakeFailed(stop)
            return stop
        return brake
    from ..planner import BrakePlanner

    planner = BrakePlanner(study_robot().limits, method)
    return lambda robot, state: robot.plan(planner, state)


def _planner_time(method: str, state, repeats: int):
    """(median, 90th percentile) wall time [s] of ``repeats`` plans of ``method`` from ``state``.

    Python wall times of a microsecond call on a shared machine: the median is the
    planner, the upper tail mostly the operating system (bench/planner.py times the C++
    core alone)."""
    from ..planner import BrakePlanner

    robot = study_robot()
    planner = BrakePlanner(robot.limits, method)
    times = []
    for _ in range(max(1, repeats)):
        start = time.perf_counter()
        robot.plan(planner, state)
        times.append(time.perf_counter() - start)
    return float(np.median(times)), float(np.percentile(times, 90))


def run_job(job) -> dict:
    """One (setting, method) closed-loop run: its record and the series the figures draw.

    ``job`` = (Setting, method, StudyConfig). Module-level so that map_jobs can ship it
    to processes or a Dask cluster.
    """
    from ..sim.simulation import simulate

    setting, method, config = job
    robot = study_robot()
    motion = paper_motions(robot)[setting.motion - 1]
    record = dict(setting=setting.name, motion=setting.motion, phase=setting.phase, method=method,
                  realtime=is_realtime(method), trigger_time=setting.trigger_time)
    try:
        brake = _brake(method, config.intervals)
    except ImportError as error:  # the optimal package is missing
        return dict(record=dict(record, success=False, status=f"unavailable: {error}"), series=None)
    started = time.perf_counter()
    try:
        run = simulate(robot, motion, brake, setting.trigger_time, dt=config.dt, substeps=config.substeps,
                       kp=config.kp, kd=config.kd, settle=config.settle, rest_threshold=config.rest_threshold)
    except BrakeFailed as failed:
        stop = failed.stop
        return dict(record=dict(record, success=False, status=str(stop.status),
                                computation_time=float(stop.solve_time)), series=None)
    wall = time.perf_counter() - started
    stop, state, m = run.stop, run.state, run.metrics
    limits = robot.limits
    if method == OPTIMAL:
        computation, computation_p90 = float(stop.solve_time), float(stop.solve_time)
        status, extra = str(stop.status), dict(iterations=int(stop.iterations))
    else:
        computation, computation_p90 = _planner_time(method, state, config.timing_repeats)
        status, extra = "planned", dict(iterations=None)
    record.update(
        success=True, status=status, **extra, computation_time=computation, computation_time_p90=computation_p90,
        simulation_wall_time=wall, trigger_q=state.q.tolist(), trigger_dq=state.dq.tolist(),
        trigger_ddq=state.ddq.tolist(),
        kinematic_bound=kinematic_bound(state.dq, limits),  # no stop can be shorter
        planned_dtau_ratio=_planned_dtau_ratio(stop, limits),
        stop_positions=np.asarray(stop.stop_positions).tolist(), final_q=run.q[-1].tolist(),
        tau_ratio_per_joint=(np.abs(run.tau_command[run.trigger_index:]).max(axis=0) / limits.tau_max).tolist(),
        **m.as_dict())
    k0 = run.trigger_index
    series = dict(t=run.t - run.trigger_time, dq=run.dq, tau_J=run.tau_J, ee_position=run.ee_position[k0:],
                  ee_t=run.t[k0:] - run.trigger_time, predicted_t=run.prediction.t,
                  predicted_ee=run.prediction.ee_position)
    return dict(record=record, series=series)


def _planned_dtau_ratio(stop, limits, dt: float = 1e-4) -> float:
    """Largest |d tau~/dt| / dtau_max of the stop's own torque (``sample().tau``) on a fine grid:
    what the planner promised (M frozen for a BrakePlan, M(q(t)) for the NLP)."""
    T = float(stop.duration)
    if T <= 0:
        return 0.0
    ts = np.append(np.arange(0.0, T, dt), T)
    tau = stop.sample_many(ts).tau
    return float((np.abs(np.diff(tau, axis=0)) / np.diff(ts)[:, None] / limits.dtau_max).max())


@dataclass
class StudyResult:
    """Records (one per setting and method), the series for the figures, and what was run."""

    records: list
    series: dict                # (setting, method) -> series dict
    config: StudyConfig
    settings: list
    methods: list
    motions: tuple
    wall_time: float
    notes: list = field(default_factory=list)
    machine: dict = field(default_factory=dict)  # modalbrake.machine.machine() at the start of the run

    def record(self, setting: str, method: str) -> Optional[dict]:
        for r in self.records:
            if r["setting"] == setting and r["method"] == method:
                return r
        return None


def run_study(config: StudyConfig = StudyConfig(), *, scheduler=None, workers=None,
              progress: bool = True) -> StudyResult:
    """Runs every (setting, method) job and adds the minimum-time attainment to each record."""
    robot = study_robot()
    motions = paper_motions(robot)
    all_settings = settings(motions)
    chosen = [s for s in all_settings if config.settings is None or s.name in config.settings]
    methods = list(config.methods) if config.methods is not None else study_methods()
    unknown = sorted(set(methods) - set(study_methods()))
    if unknown:
        raise ValueError(f"unknown methods {unknown}; the study knows {study_methods()}")
    if config.settings is not None and len(chosen) != len(config.settings):
        raise ValueError(f"unknown settings in {list(config.settings)}; settings are {[s.name for s in all_settings]}")
    notes = []
    if OPTIMAL in methods:
        try:
            import modalbrake.optimal  # noqa: F401
        except ImportError as error:
            notes.append(f"the optimal reference is not available ({error}): attainment is not computed")
            methods = [m for m in methods if m != OPTIMAL]
    # The NLP jobs are the long ones: start them first so the pool stays busy.
    jobs = [(s, m, config) for m in sorted(methods, key=lambda m: m != OPTIMAL) for s in chosen]
    host = machine()  # before the jobs: the load of the other work, not of this study's workers
    started = time.perf_counter()
    outputs = map_jobs(run_job, jobs, scheduler=scheduler, workers=workers, progress=progress,
                       description="braking study")
    wall = time.perf_counter() - started
    records = [o["record"] for o in outputs]
    series = {(o["record"]["setting"], o["record"]["method"]): o["series"] for o in outputs if o["series"]}
    _add_attainment(records)
    order = {m: i for i, m in enumerate(methods)}
    names = [s.name for s in chosen]
    records.sort(key=lambda r: (order[r["method"]], names.index(r["setting"])))
    return StudyResult(records=records, series=series, config=config, settings=chosen, methods=methods,
                       motions=motions, wall_time=wall, notes=notes, machine=host)


def _add_attainment(records: list) -> None:
    """T_optimal / T_method per setting, simulated braking times and planned durations
    (None where the optimal run of the setting is missing or failed)."""
    optimal = {r["setting"]: r for r in records if r["method"] == OPTIMAL and r.get("success")}
    for r in records:
        ref = optimal.get(r["setting"])
        ok = ref is not None and r.get("success") and r.get("rest_reached") and ref.get("rest_reached")
        r["attainment"] = ref["braking_time"] / r["braking_time"] if ok else None
        r["planned_attainment"] = (ref["planned_duration"] / r["planned_duration"]
                                   if ref is not None and r.get("success") else None)
