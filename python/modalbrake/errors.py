"""The one exception hierarchy of modalbrake.

Every refusal of the C++ core arrives as one of these, carrying the core's report:
``code`` (a :class:`modalbrake.Result` value), ``field`` (the paper's symbol),
``index`` (joint or matrix row, -1 if none), ``column``, ``value``, ``bound`` and
``instant`` (which instant of a :class:`modalbrake.StopModel` the field is of, -1 if none).
"""

from __future__ import annotations


class ModalbrakeError(Exception):
    """Base class of every error modalbrake raises."""

    def __init__(self, message: str, code: int = 0, field: str = "", index: int = -1,
                 column: int = -1, value: float = float("nan"), bound: float = float("nan"),
                 instant: int = -1):
        super().__init__(message)
        self.instant = instant
        self.code = code
        self.field = field
        self.index = index
        self.column = column
        self.value = value
        self.bound = bound


class InvalidInputError(ModalbrakeError, ValueError):
    """An input was refused: NaN/inf, wrong size, non-positive limit, inverted bounds, out of range."""


class NotSymmetricError(InvalidInputError):
    """The mass matrix is not symmetric."""


class NotPositiveDefiniteError(InvalidInputError):
    """The mass matrix is not positive definite."""


class TorqueBoundsError(InvalidInputError):
    """The compensated torque box [tau_min - n, tau_max - n] does not contain zero."""


class InfeasibleLimitsError(ModalbrakeError):
    """No admissible modal box exists for this state (field ``dtau_reserve``: the
    joint-space model's reserve and rate of n leave no torque rate)."""


class NumericalError(ModalbrakeError):
    """A decomposition or solver failed numerically."""


class CorruptMapError(InvalidInputError):
    """A braking-map file that cannot be trusted: not a map, damaged (its SHA-256 does not
    match, or it does not parse), or with a schema or metadata that is not a map's
    (``field`` names the column or metadata entry)."""


_BY_CODE = {
    -100: InvalidInputError,
    -101: InvalidInputError,
    -102: NotSymmetricError,
    -103: NotPositiveDefiniteError,
    -104: InvalidInputError,
    -105: InvalidInputError,
    -106: TorqueBoundsError,
    -107: InvalidInputError,
    -110: InfeasibleLimitsError,
    -120: NumericalError,
}


def from_core(code: int, field: str, index: int, column: int, value: float, bound: float,
              message: str, instant: int = -1) -> ModalbrakeError:
    """Builds the exception for a core report (called by the C++ bindings)."""
    cls = _BY_CODE.get(code, ModalbrakeError)
    return cls(message, code=code, field=field, index=index, column=column, value=value, bound=bound,
               instant=instant)
