"""Robot model on Pinocchio: URDF -> moving and locked joints, limits, dynamics, kinematics.

The planner core sees only numbers (M, Mdot, n, state, limits); this module produces
them. A :class:`Robot` wraps a Pinocchio model reduced to the *moving* joints: every
other joint is locked at a fixed angle and its bodies are merged rigidly into their
parent, so the reduced mass matrix equals the full one restricted to the moving rows
and columns. All vectors are moving-joint vectors of size ``dofs``, SI units
(rad, rad/s, rad/s^2, Nm, m).
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Optional, Sequence, Tuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from . import _core
from .errors import InvalidInputError
from .limits import Limits
from .payload import Payload
from .start_state import n_beyond_torque_bounds
from .urdf_source import UrdfSource, arm_joints, example_robot_data_file, urdf_text
from .validation import finite_vector

if TYPE_CHECKING:
    from .planner import BrakePlan, BrakePlanner, BrakeState
    from .prediction import Prediction

#: Panda ready pose q0 [rad], joints 1-7 (docs/limits.md#panda); the default locked configuration.
PANDA_READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])


class Robot:
    """A robot arm reduced to its moving joints, with its joint limits.

    One Robot may be shared by threads: each thread computes in its own Pinocchio data.

    Attributes:
        model, data: the reduced Pinocchio model (``nq == nv == dofs``) and the calling
            thread's data of it.
        moving_joints: 1-based joint numbers of the full model that move, increasing
            (joints are numbered in URDF order of the actuated joints).
        joint_names: names of the moving joints.
        q_locked: full-model configuration (size ``nq`` of the full model) [rad] at
            which the other joints are locked.
        ee_frame: name of the end-effector frame.
        name: robot name.
        payload: the :class:`~modalbrake.Payload` held at ``ee_frame``, or None.
    """

    def __init__(self, model: pin.Model, limits: Optional[Limits] = None,
                 moving_joints: Optional[Sequence[int]] = None,
                 locked_configuration: Optional[ArrayLike] = None,
                 ee_frame: Optional[str] = None, name: Optional[str] = None,
                 payload: Optional[Payload] = None, urdf: Optional[str] = None) -> None:
        """Reduces the full Pinocchio ``model`` to ``moving_joints``; see :meth:`from_urdf`.
        ``urdf``: the URDF text ``model`` was built from, for the C++ model of :meth:`plan`."""
        joints = range(1, model.njoints)
        arm = arm_joints(model)
        moving = tuple(int(j) for j in (arm if moving_joints is None else moving_joints))
        _check_moving_joints(model, moving)
        if locked_configuration is None:
            q_locked = np.clip(pin.neutral(model), model.lowerPositionLimit, model.upperPositionLimit)
        else:
            q_locked = finite_vector(locked_configuration, "locked_configuration", model.nq).copy()
        q_locked.setflags(write=False)

        self.moving_joints = moving
        self.joint_names = tuple(model.names[j] for j in moving)
        self.q_locked = q_locked
        self.name = name or model.name or "robot"
        locked = [j for j in joints if j not in moving]
        self.model = pin.buildReducedModel(model, locked, q_locked)
        self._q_index = np.array([model.idx_qs[j] for j in moving])
        self._limits = _moving_limits(model, limits, arm, moving)
        self.ee_frame = ee_frame or _last_body_frame(self.model)
        if not self.model.existFrame(self.ee_frame):
            raise ValueError(f"ee_frame {self.ee_frame!r} is not a frame of {self.name}")
        self._source_model = model  # without the payload: with_payload starts from it
        self.payload = payload
        if payload is not None:
            if not isinstance(payload, Payload):
                raise TypeError(f"payload must be a modalbrake.Payload, not {type(payload).__name__}")
            # Added in the full model, so locking merges it into the moving joint that carries it.
            self.model = pin.buildReducedModel(_with_payload(model, self.ee_frame, payload), locked, q_locked)
        self._per_thread = threading.local()
        self._ee_id = self.model.getFrameId(self.ee_frame)
        self._urdf = urdf
        self._build_core()

    def _build_core(self) -> None:
        """The C++ model of :meth:`plan` (from the URDF text, if given) and its model pass."""
        payload = self.payload
        self._core_model = None if self._urdf is None else _core.CorePinocchioModel.from_urdf_xml(
            self._urdf, list(self.moving_joints), self.q_locked.tolist(), self.ee_frame,
            *(() if payload is None else (payload.mass, payload.com, payload.inertia)))
        self._model_pass = _core.CoreModelPass(self.dofs)
        self._plan_lock = threading.Lock()


    @property
    def data(self) -> pin.Data:
        """The calling thread's Pinocchio data of ``model``, made on its first use there:
        every query writes into it and reads its results from it."""
        data = getattr(self._per_thread, "data", None)
        if data is None:
            data = self._per_thread.data = self.model.createData()
        return data

    def __getstate__(self) -> dict:
        # Neither thread-local data nor the core's objects pickle (sweeps send robots to
        # worker processes): the copy makes its own.
        state = self.__dict__.copy()
        del state["_per_thread"], state["_core_model"], state["_model_pass"], state["_plan_lock"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._per_thread = threading.local()
        self._build_core()

    @classmethod
    def from_urdf(cls, urdf: UrdfSource, limits: Optional[Limits] = None,
                  moving_joints: Optional[Sequence[int]] = None,
                  locked_configuration: Optional[ArrayLike] = None, ee_frame: Optional[str] = None,
                  name: Optional[str] = None, payload: Optional[Payload] = None) -> "Robot":
        """Loads a fixed-base robot from a URDF file or URDF text.

        Args:
            urdf: URDF file path, or the URDF's XML text (a str starting with '<' after
                whitespace, or containing '<robot'), e.g. ROS's ``robot_description``.
                Its inertial, limit and joint-origin numbers must be finite decimals, else
                :class:`~modalbrake.InvalidInputError` names the link or joint and attribute.
            limits: :class:`Limits` either for all arm joints (every joint whose name does
                not contain "finger") or for the moving joints only; ``robot.limits`` is
                sub-selected to the moving joints. Required: a URDF gives position,
                velocity and effort limits but no acceleration, jerk or torque-rate limits.
            moving_joints: 1-based, strictly increasing joint numbers (URDF order of the
                actuated joints) of 1-DoF revolute or prismatic joints; default all arm joints.
            locked_configuration: full-model configuration (size nq of the URDF model) [rad]
                at which the other joints are locked; default the neutral configuration
                clipped into the position limits.
            ee_frame: end-effector frame name; default the last body frame of the model.
            name: robot name; default the URDF robot name.
            payload: a :class:`~modalbrake.Payload` held rigidly at ``ee_frame``; default none.
        """
        xml = urdf_text(urdf)
        return cls(pin.buildModelFromXML(xml), limits, moving_joints, locked_configuration, ee_frame, name, payload,
                   xml)

    @classmethod
    def panda(cls, moving_joints: Optional[Sequence[int]] = None,
              locked_configuration: Optional[ArrayLike] = None,
              payload: Optional[Payload] = None) -> "Robot":
        """The Franka Emika Panda of ``example-robot-data`` (Gaz et al. 2019 inertias), FCI limits.

        Args:
            moving_joints: 1-based arm joints 1-7 that move (default all seven);
                ``[1, 2, 4]`` is the paper's 3-DoF study robot.
            locked_configuration: the 7 arm joint angles [rad] at which the other arm
                joints are locked; default the ready pose :data:`PANDA_READY`. The fingers
                are always locked, closed (0 m).
            payload: a :class:`~modalbrake.Payload` at the TCP frame ``panda_hand_tcp``
                (rated payload of the Panda: 3 kg); default none.
        """
        urdf = urdf_text(example_robot_data_file("panda_description/urdf/panda.urdf"))
        model = pin.buildModelFromXML(urdf)
        if moving_joints is not None and not all(1 <= int(j) <= 7 for j in moving_joints):
            raise ValueError(f"Robot.panda moves arm joints 1-7 only (the fingers are locked), "
                             f"got moving_joints={list(moving_joints)}")
        q_locked = np.zeros(model.nq)
        q_locked[:7] = PANDA_READY if locked_configuration is None else finite_vector(
            locked_configuration, "locked_configuration", 7)
        ee_frame = "panda_hand_tcp" if model.existFrame("panda_hand_tcp") else "panda_link8"
        return cls(model, Limits.panda(), moving_joints, q_locked, ee_frame, "panda", payload, urdf)

    def with_payload(self, payload: Optional[Payload]) -> "Robot":
        """The same robot (joints, locked configuration, limits, end effector) holding
        ``payload`` instead of its current one (``None``: no payload)."""
        return Robot(self._source_model, self._limits, self.moving_joints, self.q_locked, self.ee_frame, self.name,
                     payload, self._urdf)

    def with_limits(self, limits: Limits) -> "Robot":
        """The same robot (joints, locked configuration, end effector, payload) with
        ``limits`` (of its arm joints or its moving joints), e.g. another torque interface:
        ``robot.with_limits(robot.limits.with_torque_interface("actuator"))``."""
        return Robot(self._source_model, limits, self.moving_joints, self.q_locked, self.ee_frame, self.name,
                     self.payload, self._urdf)

    @property
    def limits(self) -> Limits:
        """Joint limits of the moving joints (size ``dofs`` each)."""
        return self._limits

    @property
    def dofs(self) -> int:
        """Number of moving joints (nv of the reduced model)."""
        return int(self.model.nv)

    def neutral(self) -> np.ndarray:
        """The moving joints' part of ``q_locked`` (size dofs) [rad]."""
        return self.q_locked[self._q_index]

    def full_configuration(self, q: ArrayLike) -> np.ndarray:
        """``q_locked`` with the moving joints set to ``q`` (size dofs) [rad]; full-model size."""
        full = self.q_locked.copy()
        full[self._q_index] = finite_vector(q, "q", self.dofs)
        return full

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Joint-space mass matrix M(q) (dofs x dofs) [kg m^2], symmetric positive definite.

        CRBA (Pinocchio) computes the upper triangle; the lower one is mirrored from it.
        """
        M = pin.crba(self.model, self.data, finite_vector(q, "q", self.dofs))
        return np.triu(M) + np.triu(M, 1).T

    def mass_matrix_dot(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """Time derivative dM/dt at (q [rad], dq [rad/s]) (dofs x dofs) [kg m^2/s].

        Equals C + C^T for Pinocchio's Coriolis matrix C (Mdot - 2C is skew-symmetric).
        """
        C = pin.computeCoriolisMatrix(self.model, self.data, finite_vector(q, "q", self.dofs),
                                      finite_vector(dq, "dq", self.dofs))
        return C + C.T

    def nonlinear_effects(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques n = C(q, dq) dq + g(q) (size dofs) [Nm]."""
        return np.array(pin.nonLinearEffects(self.model, self.data, finite_vector(q, "q", self.dofs),
                                             finite_vector(dq, "dq", self.dofs)))

    def nonlinear_effects_rate(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> np.ndarray:
        """Time derivative of n(q, dq) along a motion with acceleration ddq (size dofs)
        [Nm/s]: dn/dq dq + dn/d(dq) ddq."""
        dn_dq, dn_dv = self.nonlinear_effects_derivatives(q, dq)
        return dn_dq @ dq + dn_dv @ finite_vector(ddq, "ddq", self.dofs)

    def nonlinear_effects_derivatives(self, q: ArrayLike, dq: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
        """(dn/dq [Nm/rad], dn/d(dq) [Nm s/rad]) of n(q, dq) (dofs x dofs each): Pinocchio's
        RNEA derivatives at zero acceleration."""
        q, dq = finite_vector(q, "q", self.dofs), finite_vector(dq, "dq", self.dofs)
        dn_dq, dn_dv, _ = pin.computeRNEADerivatives(self.model, self.data, q, dq, np.zeros(self.dofs))
        return np.array(dn_dq), np.array(dn_dv)

    def gravity(self, q: ArrayLike) -> np.ndarray:
        """Gravity torques g(q) (size dofs) [Nm]."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, finite_vector(q, "q", self.dofs)))

    def torque_rate(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike, dddq: ArrayLike) -> np.ndarray:
        """The rate of the torque whose rate the limits bound (``limits.torque_interface``,
        docs/limits.md#torque-interface) along a motion (size dofs) [Nm/s]: d/dt (M(q) ddq)
        = M dddq + Mdot ddq, plus the rate of n for "actuator", plus the rate of n less
        dg/dq dq (the command without gravity) for "without_gravity"."""
        q, dq = finite_vector(q, "q", self.dofs), finite_vector(dq, "dq", self.dofs)
        ddq = finite_vector(ddq, "ddq", self.dofs)
        shift, slope = self.rate_of_n(q, dq)
        return (self.mass_matrix(q) @ finite_vector(dddq, "dddq", self.dofs) + self.mass_matrix_dot(q, dq) @ ddq
                + shift + slope @ ddq)

    def rate_of_n(self, q: ArrayLike, dq: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
        """The part of n's rate that the limits' torque interface rates, as (dtau_shift
        [Nm/s], dn_dv [Nm s/rad]): its rate is dtau_shift + dn_dv ddq, the form mb.StopModel
        and mb.ModelInstant take. dn/dq dq and dn/d(dq) for "actuator"; for
        "without_gravity" (the robot adds gravity itself) dn/dq less dg/dq; zero for
        "compensated"."""
        q, dq = finite_vector(q, "q", self.dofs), finite_vector(dq, "dq", self.dofs)
        interface = self._limits.torque_interface
        if interface == "compensated":
            return np.zeros(self.dofs), np.zeros((self.dofs, self.dofs))
        dn_dq, dn_dv = self.nonlinear_effects_derivatives(q, dq)
        if interface == "without_gravity":
            dn_dq = dn_dq - self.gravity_derivative(q)
        return dn_dq @ dq, dn_dv

    def gravity_derivative(self, q: ArrayLike) -> np.ndarray:
        """dg/dq (dofs x dofs) [Nm/rad]: the rate of gravity along a motion is dg/dq dq."""
        return np.array(pin.computeGeneralizedGravityDerivatives(self.model, self.data, finite_vector(q, "q", self.dofs)))

    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> np.ndarray:
        """Joint torques tau = M(q) ddq + C(q, dq) dq + g(q) (size dofs) [Nm] (RNEA)."""
        return np.array(pin.rnea(self.model, self.data, finite_vector(q, "q", self.dofs), finite_vector(dq, "dq", self.dofs),
                                 finite_vector(ddq, "ddq", self.dofs)))

    def ee_position(self, q: ArrayLike) -> np.ndarray:
        """World position of the end-effector frame (size 3) [m]."""
        pin.forwardKinematics(self.model, self.data, finite_vector(q, "q", self.dofs))
        return np.array(pin.updateFramePlacement(self.model, self.data, self._ee_id).translation)

    def ee_jacobian(self, q: ArrayLike) -> np.ndarray:
        """Translational Jacobian J_v of the end-effector frame (3 x dofs) [m/rad].

        Expressed in LOCAL_WORLD_ALIGNED: the frame origin's velocity in world axes is J_v dq.
        """
        return self._ee_jacobian(finite_vector(q, "q", self.dofs))

    def _ee_jacobian(self, q: np.ndarray) -> np.ndarray:
        """ee_jacobian of a checked q; also updates the frame placement data.oMf."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self._ee_id, pin.LOCAL_WORLD_ALIGNED)
        return np.array(J[:3]).reshape(3, self.dofs)  # Pinocchio hands a 6 x 1 Jacobian back as a vector

    def ee_velocity(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """World velocity of the end-effector frame origin, J_v(q) dq (size 3) [m/s]."""
        return self.ee_jacobian(q) @ finite_vector(dq, "dq", self.dofs)

    def ee_trajectory(self, qs: ArrayLike, dqs: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
        """:meth:`ee_position` and :meth:`ee_velocity` along a joint trajectory: ``qs``,
        ``dqs`` of shape (k, dofs) -> positions and velocities of shape (k, 3). Checked once,
        not per sample (the prediction's hot loop)."""
        qs, dqs = np.asarray(qs, dtype=float), np.asarray(dqs, dtype=float)
        for name, a in (("qs", qs), ("dqs", dqs)):
            if a.ndim != 2 or a.shape[1] != self.dofs or a.shape[0] != qs.shape[0]:
                raise InvalidInputError(f"{name} has shape {a.shape}, expected ({qs.shape[0]}, {self.dofs})",
                                        code=-101, field=name)
            if not np.all(np.isfinite(a)):
                row, col = np.argwhere(~np.isfinite(a))[0]
                unit = "rad" if name == "qs" else "rad/s"
                raise InvalidInputError(f"{name}[{row},{col}] = {a[row, col]:g} must be finite [{unit}]", code=-100,
                                        field=name, index=int(row), column=int(col), value=float(a[row, col]))
        p, v = np.empty((len(qs), 3)), np.empty((len(qs), 3))
        for k, (q, dq) in enumerate(zip(qs, dqs)):
            v[k] = self._ee_jacobian(q) @ dq
            p[k] = self.data.oMf[self._ee_id].translation  # placed by _ee_jacobian
        return p, v

    def state(self, q: ArrayLike, dq: ArrayLike, ddq: Optional[ArrayLike] = None) -> BrakeState:
        """The :class:`~modalbrake.BrakeState` at (q, dq, ddq): M, Mdot and n from the model."""
        from .planner import BrakeState

        q = finite_vector(q, "q", self.dofs)
        dq = finite_vector(dq, "dq", self.dofs)
        ddq = np.zeros(self.dofs) if ddq is None else finite_vector(ddq, "ddq", self.dofs)
        return BrakeState(q=q, dq=dq, ddq=ddq, M=self.mass_matrix(q), Mdot=self.mass_matrix_dot(q, dq),
                          n=self.nonlinear_effects(q, dq))

    def plan(self, planner: BrakePlanner, state: BrakeState) -> BrakePlan:
        """``planner.plan(state)`` with what only the model knows. The joint-space methods
        (``"direct"``, ``"critical"``) are planned by the core's model pass
        (include/modalbrake/model_pass.hpp) on the C++ Pinocchio model of this robot: the
        torque and torque-rate limits held under M, Mdot and the rate of n at points of
        the plan (the critical stop planned again until those points settle), so the real
        robot, whose M changes along the stop, keeps them too. The modal methods keep the
        paper's frozen M, as does a start whose n the actuators cannot hold (modalbrake/start_state.py)."""
        from .planner import JOINT_SPACE_METHODS, BrakePlan

        if planner.method not in JOINT_SPACE_METHODS:
            return planner.plan(state)
        args, start = planner.admitted(state)
        if n_beyond_torque_bounds(planner.limits, state.n):  # state.n admitted: the frozen stop under n taken inside
            return BrakePlan(planner.core.plan(*args), start)
        if self._core_model is None:
            raise ValueError("Robot.plan needs the URDF of the robot for the joint-space methods: build it with "
                             "Robot.from_urdf, Robot.panda or modalbrake.catalogue.load")
        if planner.limits.dofs != self.dofs:
            raise ValueError(f"the planner has {planner.limits.dofs} joints, the robot {self.dofs}")
        with self._plan_lock:  # the model pass and the C++ model are one workspace; the call runs without the GIL
            return BrakePlan(self._model_pass.plan(planner.core, *args, self._core_model), start)

    @property
    def core_model(self):
        """The C++ Pinocchio model of this robot (``_core.CorePinocchioModel``), built from
        the same URDF, joints, locked configuration and payload; None without a URDF."""
        return self._core_model

    def predict(self, plan: BrakePlan, dt: float = 1e-3) -> Prediction:
        """The end-effector stopping trajectory and distance of ``plan`` (eq. 18)."""
        from .prediction import predict

        return predict(self, plan, dt)

    def __repr__(self) -> str:
        payload = "" if self.payload is None else f", payload={self.payload.mass:g} kg"
        return f"Robot(name={self.name!r}, dofs={self.dofs}, moving_joints={list(self.moving_joints)}{payload})"


def model_instants(plan) -> list:
    """Where the model pass evaluates the model along a joint-space stop [s] (the core's
    ModelPass::instants): for a direct stop its ramp ends and rest, for a knot plan its
    first three inner knots and rest."""
    return list(_core.CoreModelPass.instants(plan.core))


def _check_moving_joints(model: pin.Model, moving: tuple) -> None:
    """Raises ValueError unless ``moving`` are increasing 1-DoF joints of ``model``."""
    if not moving:
        raise ValueError("moving_joints is empty: at least one joint must move")
    if any(b <= a for a, b in zip(moving, moving[1:])):
        raise ValueError(f"moving_joints must be strictly increasing, got {list(moving)}")
    for j in moving:
        if not 1 <= j < model.njoints:
            raise ValueError(f"moving joint {j} does not exist: {model.name} has joints 1-{model.njoints - 1}")
        if model.nqs[j] != 1 or model.nvs[j] != 1:
            raise ValueError(f"moving joint {j} ({model.names[j]}) is not a 1-DoF revolute or prismatic joint "
                             f"(nq = {model.nqs[j]}, nv = {model.nvs[j]})")


def _moving_limits(model: pin.Model, limits: Optional[Limits], arm: list, moving: tuple) -> Limits:
    """``limits`` (for the arm joints or the moving joints) sub-selected to the moving joints."""
    if limits is None:
        v = [model.idx_vs[j] for j in moving]
        raise ValueError(
            "limits must be given: the URDF gives q_min, q_max, dq_max and tau_max but not ddq_max, dddq_max "
            "and dtau_max; pass limits=Limits(...) with all of them (URDF values for the moving joints: "
            f"q_min={model.lowerPositionLimit[v].tolist()}, q_max={model.upperPositionLimit[v].tolist()}, "
            f"dq_max={model.velocityLimit[v].tolist()}, tau_max={model.effortLimit[v].tolist()})")
    if limits.dofs == len(moving):
        return limits
    if limits.dofs == len(arm) and all(j in arm for j in moving):
        return limits.subset([arm.index(j) for j in moving])
    raise ValueError(f"limits has {limits.dofs} joints; expected {len(arm)} (the arm joints) or "
                     f"{len(moving)} (the moving joints {list(moving)})")


def _with_payload(model: pin.Model, ee_frame: str, payload: Payload) -> pin.Model:
    """A copy of ``model`` whose body at ``ee_frame``'s parent joint also carries ``payload``."""
    if not model.existFrame(ee_frame):
        raise ValueError(f"ee_frame {ee_frame!r} is not a frame of the full model {model.name!r}")
    loaded = pin.Model(model)
    frame = loaded.frames[loaded.getFrameId(ee_frame)]
    loaded.appendBodyToJoint(frame.parentJoint, payload.spatial_inertia(), frame.placement)
    return loaded


def _last_body_frame(model: pin.Model) -> str:
    """Name of the last BODY frame of ``model`` (the default end effector)."""
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY][-1]
