"""The optional parts of modalbrake and the pip extra that brings each.

``pip install modalbrake`` plans, predicts and runs ``modalbrake plan`` and ``limits``
with NumPy and Pinocchio alone. The study, the safety charts and the time-optimal
reference need ``[study]``; the braking map needs ``[map]``. :func:`require` turns a
missing package into one :class:`MissingExtraError` that names the extra to install.
"""

from __future__ import annotations

import importlib.util
from typing import Iterable

from .errors import ModalbrakeError

#: The packages of each extra, as imported.
EXTRAS = {
    "study": ("casadi", "matplotlib", "tqdm"),
    "map": ("dask", "distributed", "pyarrow", "matplotlib", "tqdm"),
}


class MissingExtraError(ModalbrakeError, ImportError):
    """An optional package is not installed; the message names the extra that brings it."""


def missing(extra: str) -> list:
    """The packages of ``extra`` that are not installed."""
    return [name for name in EXTRAS[extra] if importlib.util.find_spec(name) is None]


def require(extras: Iterable[str], purpose: str) -> None:
    """Raises :class:`MissingExtraError` unless every package of ``extras`` is installed."""
    for extra in extras:
        absent = missing(extra)
        if absent:
            raise MissingExtraError(f"{purpose} needs {', '.join(absent)}: pip install 'modalbrake[{extra}]'",
                                    field=extra)
