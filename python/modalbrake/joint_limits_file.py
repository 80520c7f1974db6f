"""Joint limits from the files ROS users keep: MoveIt's ``joint_limits.yaml``
(``joint_limits: {joint: {has_velocity_limits, max_velocity, ...}}``) and the
ros2_control joint-limits parameters (the same keys under
``<node>: ros__parameters: joint_limits:``). See :meth:`modalbrake.Limits.from_yaml`.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union, cast

import numpy as np
from numpy.typing import ArrayLike

from ._core import Result
from .errors import InvalidInputError
from .limit_fields import LIMIT_UNITS
from .text_number import finite_number
from .urdf_source import arm_joints, urdf_model

if TYPE_CHECKING:
    import pinocchio as pin

    from .robot import Robot
    from .urdf_source import UrdfSource

#: A joint limits file: a path, or the YAML text itself.
YamlSource = Union[str, "os.PathLike[str]"]

#: What each Limits field reads from a joint's entry: its has_* flag and its key.
_FILE_KEYS = {
    "q_min": ("has_position_limits", "min_position"),
    "q_max": ("has_position_limits", "max_position"),
    "dq_max": ("has_velocity_limits", "max_velocity"),
    "ddq_max": ("has_acceleration_limits", "max_acceleration"),
    "dddq_max": ("has_jerk_limits", "max_jerk"),
    "tau_max": ("has_effort_limits", "max_effort"),
}
_DECELERATION = ("has_deceleration_limits", "max_deceleration")
_WHAT = dict(q_min="lower position limit", q_max="upper position limit", dq_max="velocity limit",
             ddq_max="acceleration limit", dddq_max="jerk limit", tau_max="effort limit",
             dtau_max="torque-rate limit")
#: The fields a URDF also gives (lower, upper, velocity, effort of its <limit>).
_FROM_MODEL = ("q_min", "q_max", "dq_max", "tau_max")

_NOT_FINITE, _NOT_POSITIVE = Result.ErrorNotFinite.value, Result.ErrorNonPositiveLimit.value


def limits_from_yaml(source: YamlSource, joints: Union[Sequence[str], "Robot", None], urdf: Optional["UrdfSource"],
                     node: Optional[str], given: Mapping[str, Optional[ArrayLike]]) -> Dict[str, Any]:
    """The :class:`~modalbrake.Limits` fields of ``joints`` read from ``source`` (keyword
    arguments of Limits); see :meth:`modalbrake.Limits.from_yaml`."""
    table = _joint_table(_load_yaml(source), node)
    names, numbers, model = _joints(joints, urdf)
    explicit = {name: _per_joint(value, name, len(names)) for name, value in given.items() if value is not None}
    values: Dict[str, Any] = {name: [] for name in _WHAT}
    for k, (name, number) in enumerate(zip(names, numbers)):
        joint = _Joint(name, number, k)
        entry = table.get(name)
        if entry is None:
            raise joint.error(f"has no entry under joint_limits (the file has {sorted(map(str, table))})",
                              "joint_limits")
        if not isinstance(entry, dict):
            raise joint.error(f"entry under joint_limits must be a mapping of limit keys, not {entry!r}",
                              "joint_limits")
        fallback = _model_limits(model, name) if model is not None else {}
        for field in _WHAT:
            value = _file_value(joint, entry, field)
            if value is None and field in explicit:
                value = float(explicit[field][k])
            if value is None:
                value = fallback.get(field)
            if value is None:
                raise joint.error(_missing(entry, field, model is not None), field)
            values[field].append(value)
    tau_min = explicit.get("tau_min")
    return dict(values, tau_min=tau_min)


class _Joint:
    """A requested joint: its name, the number the caller knows it by, its position."""

    def __init__(self, name: str, number: int, index: int):
        self.name, self.number, self.index = name, number, index

    def error(self, what: str, field: str, code: int = 0, value: float = math.nan) -> InvalidInputError:
        return InvalidInputError(f"joint {self.number} ({self.name}): {what}", code=code, field=field,
                                 index=self.index, value=value)


def _load_yaml(source: YamlSource) -> Any:
    """The parsed document of a path or of YAML text (a str with a newline, ': ' or '{')."""
    import yaml

    text = source if isinstance(source, str) and any(s in source for s in ("\n", ": ", "{")) else \
        Path(source).read_text()
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise InvalidInputError(f"joint limits file is not valid YAML: {error}", field="yaml") from None


def _joint_table(document: Any, node: Optional[str]) -> Dict[str, Any]:
    """The ``joint_limits`` mapping of a MoveIt or ros2_control document."""
    if not isinstance(document, dict):
        raise InvalidInputError("joint limits file must hold a mapping with joint_limits", field="joint_limits")
    if "joint_limits" in document and node is None:
        table = document["joint_limits"]
    else:
        nodes = {key: value["ros__parameters"]["joint_limits"] for key, value in document.items()
                 if isinstance(value, dict) and isinstance(value.get("ros__parameters"), dict)
                 and "joint_limits" in value["ros__parameters"]}
        if node is not None:
            if node not in nodes:
                raise InvalidInputError(f"node {node!r} has no ros__parameters: joint_limits: in the file "
                                        f"(nodes with joint limits: {sorted(nodes)})", field="joint_limits")
            table = nodes[node]
        elif len(nodes) == 1:
            table = next(iter(nodes.values()))
        elif not nodes:
            raise InvalidInputError("joint limits file has no joint_limits: expected MoveIt's `joint_limits:` or "
                                    "ros2_control's `<node>: ros__parameters: joint_limits:`", field="joint_limits")
        else:
            raise InvalidInputError(f"joint limits file has joint_limits for nodes {sorted(nodes)}; pass node= "
                                    "to choose one", field="joint_limits")
    if not isinstance(table, dict):
        raise InvalidInputError(f"joint_limits must be a mapping of joint names, not {table!r}", field="joint_limits")
    return table


def _joints(joints: Union[Sequence[str], "Robot", None],
            urdf: Optional["UrdfSource"]) -> Tuple[List[str], List[int], Optional["pin.Model"]]:
    """Names of the requested joints, the numbers the caller knows them by, and the model
    whose URDF limits fill what the file lacks (None: no model)."""
    if hasattr(joints, "moving_joints"):  # a Robot (its module imports Limits, hence no import of it here)
        robot = cast("Robot", joints)
        if urdf is not None:
            raise ValueError("give joints as a Robot or a urdf, not both: the Robot's model is its URDF")
        return list(robot.joint_names), list(robot.moving_joints), robot.model
    model = None if urdf is None else urdf_model(urdf)
    if joints is None:
        if model is None:
            raise ValueError("joints (ordered joint names, or a Robot) or urdf (whose arm joints are taken) "
                             "must be given")
        numbers = arm_joints(model)
        return [model.names[j] for j in numbers], numbers, model
    if isinstance(joints, str) or not all(isinstance(name, str) for name in joints):
        raise TypeError(f"joints must be a sequence of joint names or a Robot, not {joints!r}")
    names = list(joints)
    for k, name in enumerate(names):
        if model is not None and not model.existJointName(name):
            raise _Joint(name, k + 1, k).error(f"is not a joint of the URDF {model.name!r}", "joints")
    return names, list(range(1, len(names) + 1)), model


def _file_value(joint: _Joint, entry: Dict[str, Any], field: str) -> Optional[float]:
    """A field's value in a joint's entry, None where its has_* flag is false or missing.
    The acceleration limit is the smaller of max_acceleration and |max_deceleration| where
    both are given: the planner's bound is symmetric."""
    if field not in _FILE_KEYS:
        return None
    value = _flagged(joint, entry, *_FILE_KEYS[field], field, positive=field not in ("q_min", "q_max"))
    if field == "ddq_max":
        deceleration = _flagged(joint, entry, *_DECELERATION, field, positive=False)
        if deceleration is not None:
            magnitude = abs(deceleration)  # ros2_control writes it positive, MoveIt's Pilz planner negative
            if magnitude == 0:
                raise joint.error("max_deceleration = 0 must not be 0 [rad/s^2]", "max_deceleration",
                                  _NOT_POSITIVE, 0.0)
            value = magnitude if value is None else min(value, magnitude)
    return value


def _flagged(joint: _Joint, entry: Dict[str, Any], flag: str, key: str, field: str,
             positive: bool) -> Optional[float]:
    """``entry[key]`` as a finite number (> 0 if ``positive``) where ``entry[flag]`` is
    true; ``field`` is the Limits field it gives (for its unit)."""
    has = entry.get(flag)
    if has is None or has is False:
        return None
    if has is not True:
        raise joint.error(f"{flag} = {has!r} must be true or false", flag)
    if key not in entry:
        raise joint.error(f"{flag} is true but {key} is missing", key)
    raw = entry[key]
    number = None
    if isinstance(raw, str):
        number = finite_number(raw)
    elif isinstance(raw, (int, float)) and not isinstance(raw, bool) and math.isfinite(raw):
        number = float(raw)
    unit = LIMIT_UNITS[field]
    if number is None:
        raise joint.error(f"{key} = {raw!r} is not a finite number [{unit}]", key, _NOT_FINITE)
    if positive and not number > 0:
        raise joint.error(f"{key} = {number:g} must be > 0 [{unit}]", key, _NOT_POSITIVE, number)
    return number


def _model_limits(model: "pin.Model", name: str) -> Dict[str, float]:
    """The URDF limits Pinocchio holds for joint ``name`` (finite ones; magnitudes > 0)."""
    j = model.getJointId(name)
    values: Dict[str, float] = {}
    if model.nqs[j] == 1:
        values["q_min"] = float(model.lowerPositionLimit[model.idx_qs[j]])
        values["q_max"] = float(model.upperPositionLimit[model.idx_qs[j]])
    if model.nvs[j] == 1:
        values["dq_max"] = float(model.velocityLimit[model.idx_vs[j]])
        values["tau_max"] = float(model.effortLimit[model.idx_vs[j]])
    return {f: v for f, v in values.items() if math.isfinite(v) and (f in ("q_min", "q_max") or v > 0)}


def _missing(entry: Dict[str, Any], field: str, has_model: bool) -> str:
    """Why a field has no value for a joint, and which argument gives it."""
    what = f"no {_WHAT[field]} {field} [{LIMIT_UNITS[field]}]"
    if field not in _FILE_KEYS:
        return f"{what}: joint limits files hold none; pass {field}="
    flag, _ = _FILE_KEYS[field]
    state = "missing" if flag not in entry else "false"
    model = ", nor does the URDF give it" if has_model and field in _FROM_MODEL else ""
    return f"{what}: {flag} is {state} in the file{model}; pass {field}="


def _per_joint(value: ArrayLike, name: str, count: int) -> np.ndarray:
    """An explicit limit argument, a number or one per joint, as ``count`` numbers."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        return np.full(count, float(array))
    if array.shape != (count,):
        raise InvalidInputError(f"{name} has shape {array.shape}: give one number or {count} (one per joint)",
                                code=Result.ErrorWrongSize.value, field=name, value=float(array.size), bound=float(count))
    return array
