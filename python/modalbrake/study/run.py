"""The paper's simulation study (Sec. 4, Figs. 5-8, Table 1), run in closed loop.

Two trapezoidal motions of the Panda's joints 1, 2 and 4 (:func:`modalbrake.reference.paper_motions`);
braking triggered once in the middle of each phase of each: the six settings
s_1^acc ... s_2^dec. Every setting is braked by every real-time method of the planner
(``mb.METHODS``, so a method added there is in the study with no change here) and by the
time-optimal NLP (``"optimal"``, :mod:`modalbrake.optimal`), each on the full nonlinear
dynamics (:func:`modalbrake.simulation.simulate`). The jobs run through
:func:`modalbrake.sweep.map_jobs` (serial, local processes or Dask, with progress).

:func:`run_study` returns the records; :func:`write_study` writes ``results.json``,
``report.md`` (:mod:`modalbrake.study_report`) and the figures (:mod:`modalbrake.study_figures`).
"""

from __future__ import annotations

import functools
import json
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Optional

import numpy as np

from .reference import PHASES, paper_motions

#: The NLP reference's method name in the study.
OPTIMAL = "optimal"

#: The setting whose time series the report draws (paper Fig. 8).
FIG8_SETTING = "s_1^cruise"


@dataclass(frozen=True)
class Setting:
    """One brake trigger: ``motion`` (1 or 2) braked at ``trigger_time`` [s], in ``phase``."""

    name: str
    motion: int
    phase: str
    trigger_time: float


@dataclass(frozen=True)
class StudyConfig:
    """Parameters of the study (all recorded in results.json).

    dt: control period [s]; substeps: RK4 steps per period; kp, kd: PD gains of the task
    and braking controllers [1/s^2, 1/s]; rest_threshold [rad/s]; settle: time simulated
    after the planned rest [s]; intervals: N of the NLP; timing_repeats: planner calls whose
    median is a real-time method's computation time; settings: names to run (None = all
    six); methods: names to run (None = every real-time method and "optimal").
    """

    dt: float = 1e-3
    substeps: int = 4
    kp: float = 400.0
    kd: float = 40.0
    rest_threshold: float = 1e-3
    settle: float = 0.2
    intervals: int = 100
    timing_repeats: int = 51
    settings: Optional[tuple] = None
    methods: Optional[tuple] = None


def settings(motions) -> list:
    """The six settings: the middle of each phase of each motion (paper Fig. 5)."""
    out = []
    for i, motion in enumerate(motions, start=1):
        for phase in PHASES:
            t0, t1 = motion.phase_interval(phase)
            out.append(Setting(f"s_{i}^{phase}", i, phase, 0.5 * (t0 + t1)))
    return out


def study_methods() -> list:
    """Every real-time planner method, then the NLP reference."""
    from . import METHODS  # the package's list: a new planner method joins the study by itself

    return list(METHODS) + [OPTIMAL]


def is_realtime(method: str) -> bool:
    """The planner's methods run in the real-time core (no allocation, microseconds); the NLP does not."""
    return method != OPTIMAL


class BrakeFailed(Exception):
    """The brake produced no usable stop (an NLP that did not converge); carries it."""

    def __init__(self, stop):
        super().__init__(f"no stop: {getattr(stop, 'status', 'failed')}")
        self.stop = stop


@functools.lru_cache(maxsize=None)
def _robot():
    from .robot import Robot

    return Robot.panda(moving_joints=[1, 2, 4])


@functools.lru_cache(maxsize=None)
def _optimal_solver(intervals: int):
    from .optimal import OptimalBraking

    return OptimalBraking(_robot(), intervals=intervals)


def _fastest_plan(robot, state):
    """The shortest real-time plan: the NLP's warm start."""
    from . import METHODS  # the package's list: a new planner method joins the study by itself
    from .planner import BrakePlanner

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
    from .planner import BrakePlanner

    planner = BrakePlanner(_robot().limits, method)
    return lambda robot, state: robot.plan(planner, state)


def _planner_time(method: str, state, repeats: int):
    """(median, 90th percentile) wall time [s] of ``repeats`` plans of ``method`` from ``state``.

    Python wall times of a microsecond call on a shared machine: the median is the
    planner, the upper tail mostly the operating system (bench/planner.py times the C++
    core alone)."""
    from .planner import BrakePlanner

    robot = _robot()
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
    from .simulation import simulate

    setting, method, config = job
    robot = _robot()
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
        # The lower bounds of docs/lower_bounds.md at the trigger (frozen M): no stop can be shorter.
        kinematic_bound=float(np.max(np.abs(state.dq) / limits.ddq_max)),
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

    def record(self, setting: str, method: str) -> Optional[dict]:
        for r in self.records:
            if r["setting"] == setting and r["method"] == method:
                return r
        return None


def run_study(config: StudyConfig = StudyConfig(), *, scheduler=None, workers=None,
              progress: bool = True) -> StudyResult:
    """Runs every (setting, method) job and adds the minimum-time attainment to each record."""
    robot = _robot()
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
    started = time.perf_counter()
    from .sweep import map_jobs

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
                       motions=motions, wall_time=wall, notes=notes)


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


def results_json(result: StudyResult) -> dict:
    """The JSON document: parameters, settings, methods and one record per method and setting."""
    return dict(
        study="Hamad et al., Sec. 4: closed-loop braking of the Panda (joints 1, 2, 4), six settings",
        robot=dict(name="panda", moving_joints=[1, 2, 4], locked="ready pose (docs/limits.md#panda)"),
        config=asdict(result.config),
        motions=[m.as_dict() for m in result.motions],
        settings=[asdict(s) for s in result.settings],
        methods=[dict(name=m, realtime=is_realtime(m)) for m in result.methods],
        wall_time=result.wall_time, notes=result.notes,
        records=[_jsonable(r) for r in result.records],
    )


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return None if not np.isfinite(value) else float(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def write_study(result: StudyResult, out, figures: bool = True) -> dict:
    """Writes DIR/results.json, DIR/report.md and the figures; returns {name: path}."""
    from .study_report import render_report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    if figures:
        from .study_figures import draw_figures

        paths.update(draw_figures(result, out))
    paths["results.json"] = out / "results.json"
    paths["results.json"].write_text(json.dumps(results_json(result), indent=1))
    paths["report.md"] = out / "report.md"
    paths["report.md"].write_text(render_report(result, {k: Path(v).name for k, v in paths.items()}))
    return paths


def quick_config(config: StudyConfig = StudyConfig()) -> StudyConfig:
    """The ``--quick`` variant: every setting and method, a coarser NLP grid, fewer timing repeats."""
    return replace(config, intervals=min(config.intervals, QUICK_INTERVALS), timing_repeats=11)


#: NLP intervals of the quick run.
QUICK_INTERVALS = 40


__all__ = ["OPTIMAL", "Setting", "StudyConfig", "StudyResult", "run_study", "write_study", "settings",
           "study_methods", "results_json", "quick_config", "run_job"]
