"""Time-optimal braking reference: the paper's NLP (eqs. 5-7) with CasADi and IPOPT.

``from modalbrake.optimal import OptimalBraking`` (CasADi is imported here, never by
``import modalbrake``)::

    solver = OptimalBraking(robot, intervals=100)   # NLP built once
    stop = solver.solve(robot.state(q, dq, ddq))     # warm start: the real-time plan
    stop.success, stop.duration, stop.verification   # an OptimalStop (stop protocol)
    stops = solve_many(robot, states, workers=2)     # batches, with progress

See docs/optimal.md.
"""

from ..extras import require

require(["study"], "modalbrake.optimal (the time-optimal reference)")

from .batch import solve_many  # noqa: E402
from .nlp import OptimalBraking  # noqa: E402
from .path_stop import OptimalPathStop, solve_optimal_path_stop  # noqa: E402
from .stop import OptimalSolveError, OptimalStop  # noqa: E402
from .symbolic_dynamics import SymbolicDynamics  # noqa: E402
from .trajectory import JerkTrajectory  # noqa: E402
from .verification import Verification  # noqa: E402

__all__ = ["JerkTrajectory", "OptimalBraking", "OptimalPathStop", "OptimalSolveError", "OptimalStop",
           "SymbolicDynamics", "Verification", "solve_many", "solve_optimal_path_stop"]
