"""Where the map samples: configurations inside the position limits, and the design
states (rest and the velocity vertices) its modal limits hold at."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInputError
from ..limits import Limits
from ..validation import positive_int

SAMPLINGS = ("halton", "grid", "random")
_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53)


def halton(count: int, dims: int) -> np.ndarray:
    """The first ``count`` points of the Halton sequence in [0, 1)^dims, skipping the origin
    (point 0): radical inverses of 1..count in the first ``dims`` primes. (count, dims)."""
    if dims > len(_PRIMES):
        raise InvalidInputError(f"halton supports up to {len(_PRIMES)} dimensions, got {dims}", field="dims",
                                value=float(dims), bound=float(len(_PRIMES)))
    index = np.arange(1, count + 1)
    out = np.zeros((count, dims))
    for d, base in enumerate(_PRIMES[:dims]):
        i = index.copy()
        scale = 1.0
        while i.any():
            scale /= base
            out[:, d] += scale * (i % base)
            i //= base
    return out


def sample_configurations(limits: Limits, samples: int, sampling: str = "halton", seed: int = 0) -> np.ndarray:
    """Configurations (rows) inside ``[limits.q_min, limits.q_max]`` [rad].

    ``halton``: the first ``samples`` Halton points (low discrepancy). ``grid``: a full
    grid with ``floor(samples^(1/n))`` points per joint, the bounds included (at most
    ``samples`` rows). ``random``: uniform, seeded by ``seed``.
    """
    samples = positive_int(samples, "samples")
    if sampling not in SAMPLINGS:
        raise InvalidInputError(f"sampling = {sampling!r} must be one of {SAMPLINGS}", field="sampling")
    lo, hi, n = limits.q_min, limits.q_max, limits.dofs
    if sampling == "halton":
        u = halton(samples, n)
    elif sampling == "random":
        u = np.random.default_rng(seed).uniform(size=(samples, n))
    else:
        per_axis = int(np.floor(samples ** (1.0 / n) + 1e-9))
        if per_axis < 2:
            raise InvalidInputError(f"samples = {samples} gives fewer than 2 grid points per joint for {n} joints; "
                                    f"a grid needs samples >= {2 ** n}", field="samples", value=float(samples),
                                    bound=float(2 ** n))
        axes = np.meshgrid(*[np.linspace(0.0, 1.0, per_axis)] * n, indexing="ij")
        u = np.stack([a.ravel() for a in axes], axis=1)
    return lo + u * (hi - lo)


def velocity_vertices(dq_max, speed: float) -> np.ndarray:
    """The 2^n velocities ``s * speed * dq_max`` [rad/s]; row k has s_j = +1 where bit j of k is set."""
    dq_max = np.asarray(dq_max, dtype=float)
    k = np.arange(2 ** dq_max.size)[:, None]
    signs = np.where((k >> np.arange(dq_max.size)) & 1, 1.0, -1.0)
    return signs * (speed * dq_max)


def state_dynamics(robot, q, dqs) -> tuple[np.ndarray, np.ndarray]:
    """``Mdot(q, dq_s)`` (S, n, n) [kg m^2/s] and ``n(q, dq_s) = C dq_s + g`` (S, n) [Nm] for
    the velocity rows ``dqs``. C(q, dq) is linear in dq, so n + 1 Pinocchio calls serve
    any number of states: C(q, dq) = sum_k dq_k C(q, e_k)."""
    import pinocchio as pin

    q = np.ascontiguousarray(q, dtype=float)
    dqs = np.atleast_2d(np.asarray(dqs, dtype=float))
    basis = np.eye(robot.dofs)
    C = np.array([np.array(pin.computeCoriolisMatrix(robot.model, robot.data, q, e)) for e in basis])
    Cs = np.einsum("sk,kij->sij", dqs, C)
    return Cs + Cs.transpose(0, 2, 1), robot.gravity(q) + np.einsum("sij,sj->si", Cs, dqs)


def design_velocities(dq_max, speed: float) -> np.ndarray:
    """Rest followed by the 2^n velocity vertices: the states the stored limits hold at."""
    return np.vstack([np.zeros(len(dq_max)), velocity_vertices(dq_max, speed)])
