"""Time-optimal braking reference: the paper's NLP (eqs. 5-7) with CasADi and IPOPT.

``from modalbrake.optimal import OptimalBraking`` (CasADi is imported here, never by
``import modalbrake``)::

    solver = OptimalBraking(robot, intervals=100)   # NLP built once
    stop = solver.solve(robot.state(q, dq, ddq))     # warm start: the real-time plan
    stop.success, stop.duration, stop.verification   # an OptimalStop (stop protocol)
    stops = solve_many(robot, states, workers=2)     # batches, with progress

See docs/optimal.md.
"""

from .batch import solve_many
from .nlp import OptimalBraking
from .stop import OptimalSolveError, OptimalStop
from .symbolic_dynamics import SymbolicDynamics
from .trajectory import JerkTrajectory
from .verification import Verification

__all__ = ["JerkTrajectory", "OptimalBraking", "OptimalSolveError", "OptimalStop", "SymbolicDynamics",
           "Verification", "solve_many"]
