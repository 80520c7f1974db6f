"""ISO/TS 15066 speed and separation monitoring: the protective separation distance.

    S_p = S_h + S_r + S_s + C + Z_d + Z_r,   S_h = v_h (T_r + T_s),   S_r = v_r T_r

(the constant-speed form, docs/safety.md): the person approaches at v_h during the
reaction time T_r and the robot's stopping time T_s; the robot moves at v_r during T_r
and then travels S_s while it stops; C is the intrusion distance (ISO 13855), Z_d and
Z_r the uncertainties of the person's and the robot's measured positions. The predictor
supplies T_s and S_s for the actual state instead of worst-case tables.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Optional

import numpy as np

from .._core import Result
from ..errors import InvalidInputError

#: Human approach speed of ISO 13855 / ISO/TS 15066 [m/s] (2.0 m/s within 0.5 m).
V_HUMAN = 1.6


@dataclass(frozen=True)
class SeparationDistance:
    """Every term of the protective separation distance [m], and its inputs."""

    S_p: float   # protective separation distance [m]
    S_h: float   # person's travel, v_h (T_r + T_s) [m]
    S_r: float   # robot's travel during the reaction time, v_r T_r [m]
    S_s: float   # robot's stopping distance (predicted end-effector path length) [m]
    C: float     # intrusion distance [m]
    Z_d: float   # person position uncertainty [m]
    Z_r: float   # robot position uncertainty [m]
    v_h: float   # [m/s]
    v_r: float   # [m/s]
    T_r: float   # reaction time [s]
    T_s: float   # stopping time (predicted) [s]

    def as_dict(self) -> dict:
        return asdict(self)


def protective_separation_distance(prediction, v_h: float = V_HUMAN, *, T_r: float, C: float, Z_d: float,
                                   Z_r: float, v_r: Optional[float] = None, S_s: Optional[float] = None
                                   ) -> SeparationDistance:
    """S_p of ISO/TS 15066 from a stopping prediction, every term returned.

    Args:
        prediction: a :class:`~modalbrake.Prediction` of the stop from the actual state
            (``robot.predict(plan)``): T_s = its ``stopping_time``, S_s = its
            ``path_length`` (the arc the end effector travels, an upper bound on how far it
            can get in any direction), v_r default = the end effector's speed at the
            trigger, ``|ee_velocity[0]|``.
        v_h: person's approach speed [m/s] (1.6; ISO 13855 uses 2.0 within 0.5 m).
        T_r: reaction time of sensing and control, up to the brake's trigger [s].
        C: intrusion distance [m]. Z_d, Z_r: sensing and robot position uncertainties [m].
        v_r: robot speed toward the person during T_r [m/s]; give a bound if the robot may
            accelerate within T_r (the default assumes it keeps its current speed).
        S_s: override of the stopping distance [m] (e.g. a conservative bound computed on a
            coarse grid); default ``prediction.path_length``.
    All inputs must be finite and >= 0; raises InvalidInputError naming the one that is not.
    """
    T_s = float(prediction.stopping_time)
    S_s = float(prediction.path_length) if S_s is None else float(S_s)
    if v_r is None:
        v_r = float(np.linalg.norm(np.asarray(prediction.ee_velocity)[0]))
    values = dict(v_h=v_h, T_r=T_r, C=C, Z_d=Z_d, Z_r=Z_r, v_r=v_r, T_s=T_s, S_s=S_s)
    units = dict(v_h="m/s", v_r="m/s", T_r="s", T_s="s")
    for name, value in values.items():
        value = float(value)
        if not np.isfinite(value) or value < 0:
            raise InvalidInputError(f"{name} = {value:g} must be finite and >= 0 [{units.get(name, 'm')}]",
                                    code=Result.ErrorNotFinite.value, field=name, value=value, bound=0.0)
        values[name] = value
    S_h = values["v_h"] * (values["T_r"] + T_s)
    S_r = values["v_r"] * values["T_r"]
    S_p = S_h + S_r + values["S_s"] + values["C"] + values["Z_d"] + values["Z_r"]
    return SeparationDistance(S_p=S_p, S_h=S_h, S_r=S_r, **values)
