"""The numbers of a URDF checked before Pinocchio reads them.

Pinocchio's parser takes "inf", "nan" and even unparsable text without complaint and
plans with values other than those written, so every inertial, limit and kinematic
number of the description is read here first and refused unless it is a finite decimal.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from ._core import Result
from .errors import InvalidInputError
from .text_number import finite_number

# (owner tag, path below the owner, attribute, how many numbers it holds)
_CHECKED = (
    ("link", "inertial/origin", "xyz", 3),
    ("link", "inertial/origin", "rpy", 3),
    ("link", "inertial/mass", "value", 1),
    *(("link", "inertial/inertia", name, 1) for name in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")),
    *(("joint", "limit", name, 1) for name in ("lower", "upper", "velocity", "effort")),
    ("joint", "origin", "xyz", 3),
    ("joint", "origin", "rpy", 3),
    ("joint", "axis", "xyz", 3),
)

_NOT_FINITE = Result.ErrorNotFinite.value


def check_urdf_values(xml: str) -> None:
    """Raises :class:`~modalbrake.InvalidInputError` naming the link or joint, element and
    attribute of the first number of ``xml`` (URDF text) that is not a finite decimal, or
    if ``xml`` is not well-formed. Attributes the URDF leaves out are not checked here."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as error:
        raise InvalidInputError(f"URDF is not well-formed XML: {error}", code=_NOT_FINITE, field="urdf") from None
    for owner_tag, path, attribute, count in _CHECKED:
        for owner in root.iter(owner_tag):
            for element in owner.findall(path):
                text = element.get(attribute)
                if text is None:
                    continue
                parts = text.split() if count > 1 else [text]  # a vector's numbers are space-separated
                if len(parts) != count or any(finite_number(part) is None for part in parts):
                    what = "a finite number" if count == 1 else f"{count} finite numbers"
                    field = f"{path.split('/')[-1]}.{attribute}"
                    raise InvalidInputError(
                        f"URDF {owner_tag} {owner.get('name')!r}: <{path}> {attribute}={text!r} must be {what}",
                        code=_NOT_FINITE, field=field)
