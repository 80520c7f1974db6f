"""The paper's simulation study (Sec. 4, Figs. 5-8, Table 1), run in closed loop.

Two trapezoidal motions of the Panda's joints 1, 2 and 4 (:func:`modalbrake.sim.reference.paper_motions`);
braking triggered once in the middle of each phase of each: the six settings
s_1^acc ... s_2^dec. Every setting is braked by every real-time method of the planner
(``mb.METHODS``, so a method added there is in the study with no change here) and by the
time-optimal NLP (``"optimal"``, :mod:`modalbrake.optimal`), each on the full nonlinear
dynamics (:func:`modalbrake.sim.simulation.simulate`). The jobs run through
:func:`modalbrake.sweep.map_jobs` (serial, local processes or Dask, with progress).

:func:`run_study` returns the records; :func:`write_study` writes ``results.json``,
``report.md`` (:mod:`.report`) and the figures (:mod:`.figures`).

The parts: :mod:`.config` (settings, methods, parameters), :mod:`.run` (the jobs),
:mod:`.output` (the files), :mod:`.report` and :mod:`.figures`.
"""

from .config import (FIG8_SETTING, OPTIMAL, QUICK_INTERVALS, Setting, StudyConfig, is_realtime, quick_config, settings,
                     study_methods, study_robot)
from .output import results_json, write_study
from .run import StudyResult, run_job, run_study

__all__ = ["FIG8_SETTING", "OPTIMAL", "QUICK_INTERVALS", "Setting", "StudyConfig", "StudyResult", "is_realtime",
           "quick_config", "results_json", "run_job", "run_study", "settings", "study_methods", "study_robot",
           "write_study"]
