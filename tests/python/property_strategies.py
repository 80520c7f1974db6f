"""Hypothesis strategies of valid planner inputs: limits in physical ranges, SPD mass
matrices of bounded condition, and trigger states inside the limits.

Every draw is a map of unit floats, so a failing case shrinks towards zeros (an identity
rotation, the smallest limits of each range, a state at the middle of its ranges)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import modalbrake as mb

#: Joints of a drawn case: 1 to 7, as on the arms the package ships.
DOFS = st.integers(min_value=1, max_value=7)

#: Largest condition number m_max / m_min of a drawn mass matrix (a Panda's is about 1e3).
CONDITION = 1e3

#: Share of each compensated torque bound and acceleration limit a drawn ddq0 may use.
DDQ_SHARE = 0.3

#: Share of the smallest dtau_max the worst Mdot ddq term may use (room for the jerk box).
MDOT_SHARE = 0.2


def unit(shape) -> st.SearchStrategy:
    """Arrays of floats in [0, 1]."""
    return arrays(np.float64, shape, elements=st.floats(0.0, 1.0))


def signed(shape) -> st.SearchStrategy:
    """Arrays of floats in [-1, 1]."""
    return arrays(np.float64, shape, elements=st.floats(-1.0, 1.0))


@st.composite
def rotations(draw, dofs: int) -> np.ndarray:
    """An orthogonal matrix: the Q factor of a drawn matrix (orthogonal for any input)."""
    Q, _ = np.linalg.qr(draw(signed((dofs, dofs))) + np.eye(dofs))
    return Q


@st.composite
def mass_matrices(draw, dofs: int, eigenvalues=None) -> np.ndarray:
    """A symmetric M = R diag(m) R^T [kg m^2]; by default SPD, m_max in [0.1, 10] and
    m_max / m_min at most CONDITION. ``eigenvalues`` (a strategy of arrays) replaces m."""
    R = draw(rotations(dofs))
    if eigenvalues is None:
        m_max = 0.1 * 100.0 ** draw(st.floats(0.0, 1.0))
        m = m_max * CONDITION ** -draw(unit(dofs))
    else:
        m = draw(eigenvalues)
    M = (R * m) @ R.T
    return 0.5 * (M + M.T)


@st.composite
def limits(draw, dofs: int) -> mb.Limits:
    """Joint limits in physical ranges (Panda-like spreads, asymmetric torque bounds)."""
    u = draw(unit((8, dofs)))
    ddq_max = 2.0 + 18.0 * u[3]
    tau_max = 5.0 + 95.0 * u[5]
    return mb.Limits(q_min=-0.5 - 2.5 * u[0], q_max=0.5 + 2.5 * u[1], dq_max=0.5 + 2.5 * u[2], ddq_max=ddq_max,
                     dddq_max=ddq_max * (100.0 + 900.0 * u[4]), tau_max=tau_max, tau_min=-tau_max * (0.5 + u[6]),
                     dtau_max=100.0 + 1900.0 * u[7])


def admissible_ddq(direction: np.ndarray, M: np.ndarray, L: mb.Limits, n: np.ndarray) -> np.ndarray:
    """``direction`` (entries in [-1, 1]) times ddq_max, scaled so that ddq uses at most
    DDQ_SHARE of every acceleration limit and of every compensated torque bound, also in
    every modal coordinate taken as a box (so every modal box, orthant's too, exists)."""
    ddq = direction * L.ddq_max
    if not np.any(ddq):
        return ddq
    m, Q = np.linalg.eigh(M)
    a = np.abs(Q.T @ ddq)
    room = np.maximum(np.minimum(L.tau_max - n, n - L.tau_min), 0.0)
    with np.errstate(divide="ignore", over="ignore"):  # a modal coordinate ddq leaves at zero
        k = min(np.min(room / (np.abs(Q) @ (m * a))), np.min(L.ddq_max / (np.abs(Q) @ a)), 1.0)
    return DDQ_SHARE * k * ddq


def bounded_mdot(shape_draw: np.ndarray, M: np.ndarray, L: mb.Limits, share: float) -> np.ndarray:
    """A symmetric Mdot [kg m^2/s] whose term |Mdot ddq| stays below ``share`` x MDOT_SHARE
    of the smallest dtau_max for any ddq within sqrt(dofs) ddq_max in every modal coordinate."""
    A = 0.5 * (shape_draw + shape_draw.T)
    largest = np.max(np.abs(A))
    if largest == 0.0:
        return A
    scale = MDOT_SHARE * np.min(L.dtau_max) / (M.shape[0] ** 1.5 * np.max(L.ddq_max))
    return share * scale * (A / largest)  # A / largest first: a subnormal largest would overflow the scale


@dataclass(frozen=True)
class Case:
    """A valid planner input: limits and a trigger state inside them."""

    limits: mb.Limits
    state: mb.BrakeState

    @property
    def dofs(self) -> int:
        return self.limits.dofs


@st.composite
def cases(draw, dofs=None) -> Case:
    """Limits, an SPD M, and q inside the position limits (5 % margin), dq inside the
    velocity limits, n inside half of [tau_min, tau_max], an admissible ddq and a bounded Mdot."""
    dofs = draw(DOFS) if dofs is None else dofs
    L = draw(limits(dofs))
    M = draw(mass_matrices(dofs))
    u = draw(unit((3, dofs)))
    q = L.q_min + (L.q_max - L.q_min) * (0.05 + 0.9 * u[0])
    dq = L.dq_max * (2.0 * u[1] - 1.0)
    n = 0.5 * (L.tau_min + (L.tau_max - L.tau_min) * u[2])
    ddq = admissible_ddq(draw(signed(dofs)), M, L, n)
    Mdot = bounded_mdot(draw(signed((dofs, dofs))), M, L, draw(st.floats(0.0, 1.0)))
    return Case(L, mb.BrakeState(q=q, dq=dq, ddq=ddq, M=M, Mdot=Mdot, n=n))


@st.composite
def robot_states(draw, robot: mb.Robot) -> mb.BrakeState:
    """A state of ``robot``: q inside its position limits shrunk by 10 % about their centre,
    dq inside its velocity limits, an admissible ddq; M, Mdot, n from the model."""
    L = robot.limits
    u = draw(unit((2, robot.dofs)))
    centre, half = 0.5 * (L.q_max + L.q_min), 0.45 * (L.q_max - L.q_min)
    q = centre + half * (2.0 * u[0] - 1.0)
    dq = L.dq_max * (2.0 * u[1] - 1.0)
    n = robot.nonlinear_effects(q, dq)
    ddq = admissible_ddq(draw(signed(robot.dofs)), robot.mass_matrix(q), L, n)
    return robot.state(q, dq, ddq)
