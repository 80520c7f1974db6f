"""Numbers written as text in input files (URDF attributes, YAML scalars)."""

from __future__ import annotations

import math
import re
from typing import Optional

# A plain decimal: what URDF and ROS parameter files mean by a number. Python's float()
# would also take "inf", "nan", "1_000" and "infinity", which no robot description means.
_DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def finite_number(text: str) -> Optional[float]:
    """The finite number a plain decimal ``text`` writes, or None: for "inf", "nan", "abc",
    "", "0x3", text around the number (urdfdom drops an inertial whose mass is "3.0 ")
    and decimals too large for a double."""
    if not _DECIMAL.fullmatch(text):
        return None
    value = float(text)
    return value if math.isfinite(value) else None
