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
from .modal_limits import MODAL_METHODS, ModalLimits, modal_decomposition, modal_limits
from .planner import FLAGS, METHODS, BrakePlan, BrakePlanner, BrakeState, Sample
from .prediction import Prediction, predict
from .stop_model import ModelInstant, StopModel
from .robot import Robot
from . import catalogue  # mb.catalogue.load(name)
from .safety import ssm  # mb.ssm.protective_separation_distance(...)
from .path import Path
from .path_stop import PathStopPlanner, plan_on_path

Result = _core.Result
__version__ = _core.__version__


def __getattr__(name: str):
    # The braking map loads on first use: it needs pyarrow, which a planner alone does not.
    if name == "BrakingMap":
        from .map import BrakingMap

        return BrakingMap
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BrakingMap", "BrakePlan", "BrakePlanner", "BrakeState", "FLAGS", "Prediction", "Sample", "predict",
    "InfeasibleLimitsError", "InvalidInputError", "Limits", "MODAL_METHODS", "METHODS", "ModalLimits",
    "ModalbrakeError", "ModelInstant", "NotPositiveDefiniteError", "NotSymmetricError", "NumericalError", "Path", "PathStopPlanner",
    "Payload", "Result", "Robot", "StopModel", "TorqueBoundsError", "catalogue", "modal_decomposition", "modal_limits",
    "plan_on_path", "ssm", "__version__",
]
