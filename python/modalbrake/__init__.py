"""modalbrake: fast, smooth, predictable braking manoeuvres for robot arms.

Implements Hamad et al., "Fast yet predictable braking manoeuvres for real-time robot
control": modal decoupling at the braking instant, modal limits, synchronised modal
braking profiles, and prediction of the stopping trajectory.
"""

from . import _core
from .errors import (InfeasibleLimitsError, InvalidInputError, ModalbrakeError, NotPositiveDefiniteError,
                     NotSymmetricError, NumericalError, TorqueBoundsError)
from .limits import Limits
from .payload import Payload
from .modal_limits import LIMITS_METHODS, ModalLimits, modal_decomposition, modal_limits
from .planner import FLAGS, METHODS, BrakePlan, BrakePlanner, BrakeState, Sample
from .prediction import Prediction, predict
from .robot import Robot
from .path import Path
from .path_stop import PathStopPlanner, plan_on_path
from . import robots, ssm  # mb.robots.load(name), mb.ssm.protective_separation_distance(...)
from .braking_map import BrakingMap

Result = _core.Result
__version__ = _core.__version__

__all__ = [
    "BrakingMap", "BrakePlan", "BrakePlanner", "BrakeState", "FLAGS", "Prediction", "Sample", "predict",
    "InfeasibleLimitsError", "InvalidInputError", "Limits", "LIMITS_METHODS", "METHODS", "ModalLimits", "ModalbrakeError",
    "NotPositiveDefiniteError", "NotSymmetricError", "NumericalError", "Path", "PathStopPlanner", "Payload", "Result",
    "Robot", "plan_on_path",
    "TorqueBoundsError", "modal_decomposition", "modal_limits", "__version__",
]
