"""The map's columns: their names in file order and their Arrow types (docs/braking_map.md)."""

from __future__ import annotations

from typing import Sequence

from .boxes import SYMMETRIC_METHODS

#: Stored modal half-widths: velocity, acceleration, jerk.
BOXES = ("dq_max", "ddq_max", "dddq_max")


def column_names(moving_joints: Sequence[int], methods: Sequence[str]) -> list[str]:
    """The map's columns, in file order (see docs/braking_map.md)."""
    n = len(moving_joints)
    names = [f"q_j{j}" for j in moving_joints] + [f"m_{i}" for i in range(1, n + 1)]
    for method in SYMMETRIC_METHODS:
        names += [f"{method}_{box}_{i}" for box in BOXES for i in range(1, n + 1)]
    for method in methods:
        names += [f"{method}_{q}" for q in ("stopping_time", "path_length", "displacement")]
        names += [f"{method}_stopping_angle_j{j}" for j in moving_joints]
        names += [f"{method}_flags", f"{method}_worst_vertex"]
    return names + ["error"]


def column_type(name: str) -> str:
    """The Arrow type of a map column: the refusal text, the integer flags and vertex, or a value."""
    if name == "error":
        return "string"
    if name.endswith(("_flags", "_worst_vertex")):
        return "int64"
    return "double"
