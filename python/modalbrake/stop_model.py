"""What a robot model adds to a joint-space stop planned with M frozen at the trigger.

``BrakePlanner(limits, "critical").plan(state, model)`` with a :class:`StopModel` holds
the torque and torque-rate limits under the model at instants of the stop as well.
``robot.plan(planner, state)`` fills it from the robot model and re-plans until the
plan settles; this module is for callers who bring their own model values.

The torque rate the plan keeps within ``[-dtau_max + dtau_reserve, dtau_max -
dtau_reserve]`` is ``M dddq + (Mdot + dn_dv) ddq + dtau_shift``: ``dtau_shift + dn_dv
ddq`` is the rate of n = C dq + g (of the part of n that the limits' torque interface
rates), signed, so that it takes from one side only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from .errors import InvalidInputError
from .validation import float_vector, matrix

@dataclass(frozen=True)
class ModelInstant:
    """The robot model at one instant of the stop. A field left None takes the trigger's:
    ``Mdot`` and ``n`` those of the state, the rates and the reserve those of the
    :class:`StopModel`.

    ``t`` [s] after the trigger (None: the instant holds anywhere), ``M`` [kg m^2],
    ``Mdot`` [kg m^2/s], ``n`` [Nm], ``dtau_shift`` [Nm/s] (the rate of n at zero
    acceleration, dn/dq dq), ``dn_dv`` [Nm s/rad] (dn/d(dq)), ``dtau_reserve`` [Nm/s]
    (torque rate kept free there)."""

    M: ArrayLike
    t: Optional[float] = None
    Mdot: Optional[ArrayLike] = None
    n: Optional[ArrayLike] = None
    dtau_shift: Optional[ArrayLike] = None
    dn_dv: Optional[ArrayLike] = None
    dtau_reserve: Optional[ArrayLike] = None


@dataclass(frozen=True)
class StopModel:
    """Up to six :class:`ModelInstant` and, at the trigger, the torque rate kept free
    (``dtau_reserve`` [Nm/s]) and the rate of n (``dtau_shift`` [Nm/s], ``dn_dv``
    [Nm s/rad]); None: zero.

    Every instant with its ``t``: the critical stop holds each phase under the instants
    around it; every instant without one: each of them everywhere. The direct stop holds
    every instant's M and n everywhere and keeps the largest reserve and |dtau_shift| free
    on both sides."""

    instants: Sequence[ModelInstant] = ()
    dtau_reserve: Optional[ArrayLike] = None
    dtau_shift: Optional[ArrayLike] = None
    dn_dv: Optional[ArrayLike] = None

    def core(self, dofs: int, Mdot: np.ndarray, n: np.ndarray) -> "_core.CoreStopModel":
        """The core's StopModel for ``dofs`` joints, None fields filled with the trigger's
        (``Mdot``, ``n`` of the state as the planner takes it). Raises InvalidInputError
        naming the field and the instant: more instants than the core holds, a ``t`` given
        for some instants only, a matrix that is not 2-D (sizes and values are the core's
        to check)."""
        given = [at.t is not None for at in self.instants]
        if any(given) and not all(given):
            k = given.index(False)
            raise InvalidInputError(f"instants[{k}].t is None, but {sum(given)} of the {len(given)} instants have "
                                    "theirs: give every instant its t, or none",
                                    code=_core.Result.ErrorWrongSize.value, field="t", instant=k,
                                    value=float(sum(given)), bound=float(len(given)))
        out = _core.CoreStopModel(dofs)
        if self.dtau_reserve is not None:
            out.dtau_reserve = float_vector(self.dtau_reserve)
        if self.dtau_shift is not None:
            out.dtau_shift = float_vector(self.dtau_shift)
        if self.dn_dv is not None:
            out.dn_dv = matrix(self.dn_dv, "dn_dv")
        def vector(x, trigger):
            return trigger if x is None else float_vector(x)

        def square(A, trigger, name, k):
            if A is None and trigger is not None:
                return trigger
            A = np.asarray(A, dtype=float)
            if A.ndim != 2:
                raise InvalidInputError(f"instants[{k}].{name} must be a square matrix, got shape {A.shape}",
                                        code=_core.Result.ErrorWrongSize.value, field=name, instant=k)
            return A

        for k, at in enumerate(self.instants):
            out.add(0.0 if at.t is None else float(at.t), square(at.M, None, "M", k),
                    square(at.Mdot, Mdot, "Mdot", k), vector(at.n, n), vector(at.dtau_shift, out.dtau_shift),
                    square(at.dn_dv, out.dn_dv, "dn_dv", k), vector(at.dtau_reserve, out.dtau_reserve))
        out.timed = bool(self.instants) and all(given)
        return out
