"""Checks of user input shared by the modules that take it: each kind of value is checked
here once, and its error names the field, the entry, the value and the bound."""

from __future__ import annotations

from typing import Optional

import numpy as np

from ._core import Result
from .errors import InvalidInputError


def positive_int(value, name: str) -> int:
    """``value`` as an int >= 1 (a bool is not one), else InvalidInputError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidInputError(f"{name} = {value!r} must be an integer >= 1", field=name)
    return int(value)


#: Units of the state vectors, for the messages of :func:`finite_vector`.
STATE_UNITS = {"q": "rad", "dq": "rad/s", "ddq": "rad/s^2", "dddq": "rad/s^3", "n": "Nm", "tau": "Nm", "locked_configuration": "rad"}


def finite_vector(value, name: str, size: int) -> np.ndarray:
    """``value`` as a float vector of ``size`` finite entries, else InvalidInputError naming it."""
    x = np.ascontiguousarray(value, dtype=float)
    if x.shape != (size,):
        found = f"size {x.size}, expected {size}" if x.ndim == 1 else f"shape {x.shape}, expected ({size},)"
        raise InvalidInputError(f"{name} has {found}", code=Result.ErrorWrongSize.value, field=name,
                                value=float(x.size), bound=float(size))
    check_finite(x, name, STATE_UNITS.get(name, ""))
    return x


def check_finite(x: np.ndarray, name: str, unit: Optional[str] = None, label: Optional[str] = None) -> None:
    """InvalidInputError naming the first NaN or infinite entry of the vector ``x``, its unit
    in brackets unless ``unit`` is None; the message names it ``label`` (default ``name``)."""
    if not np.isfinite(x).all():
        i = int(np.flatnonzero(~np.isfinite(x))[0])
        unit_text = "" if unit is None else f" [{unit}]"
        raise InvalidInputError(f"{label or name}[{i}] = {x[i]:g} must be finite{unit_text}",
                                code=Result.ErrorNotFinite.value, field=name, index=i, value=float(x[i]))


def float_vector(x) -> np.ndarray:
    """``x`` flattened to floats; its size and entries are the core's to check."""
    return np.asarray(x, dtype=float).reshape(-1)


def optional_vector(x) -> Optional[np.ndarray]:
    return None if x is None else float_vector(x)


def matrix(A, name: str) -> np.ndarray:
    """``A`` as a 2-D float array, else InvalidInputError; its shape and entries are the core's to check."""
    A = np.asarray(A, dtype=float)
    if A.ndim != 2:
        raise InvalidInputError(f"{name} must be a square matrix, got shape {A.shape}",
                                code=Result.ErrorWrongSize.value, field=name)
    return A


def optional_matrix(A, name: str) -> Optional[np.ndarray]:
    return None if A is None else matrix(A, name)
