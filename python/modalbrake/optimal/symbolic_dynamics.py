"""Symbolic rigid-body dynamics in CasADi, built from a Pinocchio model's own parameters.

PyPI's ``pin`` has no ``pinocchio.casadi``, so the recursive Newton-Euler algorithm is
written here once more, in CasADi operations, reading the joint placements, joint axes,
inertias and gravity of the (reduced) Pinocchio model that the rest of modalbrake uses.
Spatial vectors follow Pinocchio: motion (v, w) and force (f, n), linear part first,
expressed in the joint frames. ``tests/python/test_optimal.py`` checks M(q) against
``pin.crba`` and the torques against ``pin.rnea`` to 1e-12.

Only what the braking NLP needs is exposed: the inertia torque M(q) ddq (O(n) RNEA with
zero velocity and no gravity, so M is never formed inside the NLP), its total time
derivative d(M ddq)/dt = Mdot ddq + M dddq, the mass matrix M(q) and the full inverse
dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class _Joint:
    """One 1-DoF joint of the model: its parent, fixed placement, axis and body inertia."""

    parent: int          # index into the joint list, -1 for the base (universe)
    R: np.ndarray        # (3, 3) rotation of the joint placement in the parent frame
    p: np.ndarray        # (3,) translation of the joint placement [m]
    axis: np.ndarray     # (3,) unit axis in the joint frame
    revolute: bool       # False: prismatic
    mass: float          # [kg]
    com: np.ndarray      # (3,) centre of mass in the joint frame [m]
    inertia: np.ndarray  # (3, 3) rotational inertia about the centre of mass [kg m^2]


class SymbolicDynamics:
    """CasADi expressions of the dynamics of a Pinocchio model with 1-DoF joints only.

    Every method accepts CasADi ``SX``/``MX`` column vectors (or numbers) of size
    ``dofs`` and returns an expression of the same kind. Supported joints: revolute and
    prismatic about any fixed axis (Pinocchio's RX/RY/RZ/RevoluteUnaligned,
    PX/PY/PZ/PrismaticUnaligned); anything else raises ``NotImplementedError``.
    """

    def __init__(self, model: pin.Model):
        joints = []
        for i in range(1, model.njoints):
            joints.append(_read_joint(model, i))
        if model.nq != len(joints) or model.nv != len(joints):
            raise NotImplementedError(f"model {model.name!r} has nq = {model.nq}, nv = {model.nv} for "
                                      f"{len(joints)} joints; only 1-DoF joints are supported")
        self._joints = tuple(joints)
        self._gravity = np.array(model.gravity.linear, dtype=float)
        self.dofs = len(joints)

    # -- algorithms ----------------------------------------------------------------------

    def inverse_dynamics(self, q, dq=None, ddq=None, gravity: bool = True):
        """tau = M(q) ddq + C(q, dq) dq + g(q) by RNEA [Nm]; ``dq``/``ddq`` None mean zero,
        ``gravity=False`` drops g(q). Returns a (dofs, 1) expression."""
        n = self.dofs
        q = _column(q, n)
        dq = None if dq is None else _column(dq, n)
        ddq = None if ddq is None else _column(ddq, n)
        frames, velocities, forces = [], [], []
        # Base acceleration -g: gravity enters as a fictitious upward acceleration of the base.
        base_a = (-self._gravity if gravity else np.zeros(3), np.zeros(3))
        accelerations = []
        for i, joint in enumerate(self._joints):
            R, p = _joint_transform(joint, q[i])          # parent <- joint i
            S = _motion_subspace(joint)
            v_parent = velocities[joint.parent] if joint.parent >= 0 else None
            a_parent = accelerations[joint.parent] if joint.parent >= 0 else base_a
            v = _act_inv(R, p, v_parent) if v_parent is not None else None
            if dq is not None:
                v = _add(v, _scale(S, dq[i]))
            a = _act_inv(R, p, a_parent)
            if ddq is not None:
                a = _add(a, _scale(S, ddq[i]))
            if v is not None and dq is not None:
                a = _add(a, _cross_motion(v, _scale(S, dq[i])))
            f = _inertia_times(joint, a)
            if v is not None:
                f = _add(f, _cross_force(v, _inertia_times(joint, v)))
            frames.append((R, p))
            velocities.append(v)
            accelerations.append(a)
            forces.append(f)
        tau = [None] * n
        for i in reversed(range(n)):
            joint = self._joints[i]
            tau[i] = _dot_subspace(_motion_subspace(joint), forces[i])
            if joint.parent >= 0:
                forces[joint.parent] = _add(forces[joint.parent], _act_force(*frames[i], forces[i]))
        return ca.vertcat(*tau)

    def inertia_torque(self, q, ddq):
        """The compensated torque tau~ = M(q) ddq [Nm] (eq. 2), without forming M."""
        return self.inverse_dynamics(q, None, ddq, gravity=False)

    def torque_rate(self, q, dq, ddq, dddq):
        """d(M(q) ddq)/dt = Mdot(q, dq) ddq + M(q) dddq [Nm/s], by forward differentiation
        of :meth:`inertia_torque` along (dq, dddq). ``q``, ``ddq`` must be symbols."""
        tau = self.inertia_torque(q, ddq)
        return ca.jtimes(tau, ca.vertcat(q, ddq), ca.vertcat(_column(dq, self.dofs), _column(dddq, self.dofs)))

    def mass_matrix(self, q):
        """M(q) (dofs x dofs) [kg m^2]: the Jacobian of the (linear) M(q) ddq in ddq."""
        ddq = (ca.MX if isinstance(q, ca.MX) else ca.SX).sym("ddq", self.dofs)
        return ca.jacobian(self.inertia_torque(q, ddq), ddq)

    # -- numeric CasADi functions ----------------------------------------------------------

    def functions(self) -> dict:
        """SX ``casadi.Function`` objects: ``M(q)``, ``tau(q, ddq)`` = M ddq,
        ``dtau(q, dq, ddq, dddq)`` = d(M ddq)/dt, ``rnea(q, dq, ddq)`` (with gravity)."""
        n = self.dofs
        q, dq, ddq, dddq = (ca.SX.sym(name, n) for name in ("q", "dq", "ddq", "dddq"))
        return {
            "M": ca.Function("M", [q], [self.mass_matrix(q)], ["q"], ["M"]),
            "tau": ca.Function("tau", [q, ddq], [self.inertia_torque(q, ddq)], ["q", "ddq"], ["tau"]),
            "dtau": ca.Function("dtau", [q, dq, ddq, dddq], [self.torque_rate(q, dq, ddq, dddq)],
                                ["q", "dq", "ddq", "dddq"], ["dtau"]),
            "rnea": ca.Function("rnea", [q, dq, ddq], [self.inverse_dynamics(q, dq, ddq)],
                                ["q", "dq", "ddq"], ["tau"]),
        }


# -- reading the Pinocchio model -----------------------------------------------------------

def _read_joint(model: pin.Model, i: int) -> _Joint:
    """The parameters of joint ``i``; its kind and axis are read from Pinocchio's own joint
    motion subspace and checked against Pinocchio's joint transform at a test angle."""
    joint = model.joints[i]
    name = f"joint {i} ({model.names[i]}, {joint.shortname()})"
    if joint.nq != 1 or joint.nv != 1:
        raise NotImplementedError(f"{name} has nq = {joint.nq}, nv = {joint.nv}; only 1-DoF joints are supported")
    data = joint.createData()
    test_angle = 0.7
    q_test = np.zeros(model.nq)  # calc() reads the joint's entry of a full configuration
    q_test[joint.idx_q] = test_angle
    joint.calc(data, q_test)
    S = np.array(data.S).reshape(6)
    linear, angular = S[:3], S[3:]
    revolute = bool(np.linalg.norm(linear) < 1e-12 and abs(np.linalg.norm(angular) - 1) < 1e-12)
    prismatic = bool(np.linalg.norm(angular) < 1e-12 and abs(np.linalg.norm(linear) - 1) < 1e-12)
    if not (revolute or prismatic):
        raise NotImplementedError(f"{name}: motion subspace {S.tolist()} is neither a revolute nor a prismatic axis")
    axis = angular if revolute else linear
    R_expected = _rotation(axis, test_angle) if revolute else np.eye(3)
    p_expected = np.zeros(3) if revolute else axis * test_angle
    if not (np.allclose(data.M.rotation, R_expected, atol=1e-14) and
            np.allclose(data.M.translation, p_expected, atol=1e-14)):
        raise NotImplementedError(f"{name}: its joint transform is not a rotation/translation about {axis.tolist()}")
    placement = model.jointPlacements[i]
    inertia = model.inertias[i]
    return _Joint(parent=int(model.parents[i]) - 1, R=np.array(placement.rotation), p=np.array(placement.translation),
                  axis=axis.copy(), revolute=revolute, mass=float(inertia.mass), com=np.array(inertia.lever),
                  inertia=np.array(inertia.inertia))


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula, numerically."""
    K = _skew_np(axis)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _skew_np(a) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


# -- spatial algebra on (linear, angular) pairs of 3-vectors -----------------------------------

def _column(x, n: int):
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        if x.shape != (n, 1):
            raise ValueError(f"expected a ({n}, 1) CasADi vector, got shape {x.shape}")
        return x
    return ca.DM(np.asarray(x, dtype=float).reshape(n))


def _joint_transform(joint: _Joint, qi):
    """(R, p) of joint frame i in its parent frame: placement * joint motion(qi)."""
    if joint.revolute:
        K = ca.DM(_skew_np(joint.axis))
        R_joint = ca.DM.eye(3) + ca.sin(qi) * K + (1 - ca.cos(qi)) * ca.mtimes(K, K)
        return ca.mtimes(ca.DM(joint.R), R_joint), ca.DM(joint.p)
    return ca.DM(joint.R), ca.DM(joint.p) + ca.mtimes(ca.DM(joint.R), ca.DM(joint.axis)) * qi


def _motion_subspace(joint: _Joint):
    axis = ca.DM(joint.axis)
    return (ca.DM.zeros(3), axis) if joint.revolute else (axis, ca.DM.zeros(3))


def _act_inv(R, p, m):
    """Motion (v, w) given in the parent frame, expressed in the child frame (R, p)."""
    v, w = m
    return ca.mtimes(R.T, v - ca.cross(p, w)), ca.mtimes(R.T, w)


def _act_force(R, p, f):
    """Force (f, n) given in the child frame (R, p), expressed in the parent frame."""
    lin, ang = f
    lin_p = ca.mtimes(R, lin)
    return lin_p, ca.mtimes(R, ang) + ca.cross(p, lin_p)


def _cross_motion(a, b):
    (v1, w1), (v2, w2) = a, b
    return ca.cross(w1, v2) + ca.cross(v1, w2), ca.cross(w1, w2)


def _cross_force(m, f):
    (v, w), (lin, ang) = m, f
    return ca.cross(w, lin), ca.cross(w, ang) + ca.cross(v, lin)


def _inertia_times(joint: _Joint, m):
    """Spatial inertia of the body times motion (v, w), about the joint frame origin."""
    v, w = m
    c = ca.DM(joint.com)
    lin = joint.mass * (v - ca.cross(c, w))
    return lin, ca.mtimes(ca.DM(joint.inertia), w) + ca.cross(c, lin)


def _dot_subspace(S, f):
    return ca.dot(S[0], f[0]) + ca.dot(S[1], f[1])


def _add(a, b):
    if a is None:
        return b
    return a[0] + b[0], a[1] + b[1]


def _scale(S, x):
    return S[0] * x, S[1] * x
