"""What the braking study runs: its settings (the six brake triggers), its methods and
its parameters, and the robot every job rebuilds (the Panda, joints 1, 2, 4)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional

from ..sim.reference import PHASES
from ..sweep import worker_value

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
    from ..planner import METHODS  # the package's list: a new planner method joins the study by itself

    return list(METHODS) + [OPTIMAL]


def is_realtime(method: str) -> bool:
    """The planner's methods run in the real-time core (no allocation, microseconds); the NLP does not."""
    return method != OPTIMAL


def study_robot():
    """The study's robot, built once per worker thread."""
    def build():
        from ..robot import Robot

        return Robot.panda(moving_joints=[1, 2, 4])
    return worker_value(("modalbrake.study", "robot"), build)


def quick_config(config: StudyConfig = StudyConfig()) -> StudyConfig:
    """The ``--quick`` variant: every setting and method, a coarser NLP grid, fewer timing repeats."""
    return replace(config, intervals=min(config.intervals, QUICK_INTERVALS), timing_repeats=11)


#: NLP intervals of the quick run.
QUICK_INTERVALS = 40
