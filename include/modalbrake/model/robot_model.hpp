#pragma once
/// What a robot model tells the planners at one state (q, dq): the dynamics under which
/// the model pass (model_pass.hpp) holds the torque and torque-rate limits along a stop,
/// and the end effector for the prediction. The core sees only this interface (Eigen
/// only); modalbrake::pinocchio implements it on Pinocchio.
#include <Eigen/Core>

#include "modalbrake/result.hpp"
#include "modalbrake/torque_interface.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake {

/// The model at one state, sized once. All matrices are dofs x dofs, SI units.
/// `rated_torque`, set by the caller, says whose rate dn_dq_dq serves
/// (torque_interface.hpp), so that a model computes only the derivative that torque needs.
template <int N>
struct ModelState {
  using Jacobian = Eigen::Matrix<double, 3, N, Eigen::ColMajor, 3, max_rows<N, 1>>;

  Matrix<N> M;         ///< mass matrix M(q), symmetric [kg m^2]
  Matrix<N> Mdot;      ///< dM/dt at (q, dq) = C + C^T [kg m^2/s]
  Vector<N> n;         ///< C(q, dq) dq + g(q) [Nm]
  /// dn_r/dq dq [Nm/s], n_r the share of n that the rate-limited torque carries: n
  /// (Actuator), C dq (WithoutGravity) or none (Compensated, zero): the rate of n_r along
  /// the motion at zero acceleration.
  Vector<N> dn_dq_dq;
  Matrix<N> dn_dv;  ///< dn/d(dq) = dn_r/d(dq) [Nm s/rad]: the rate of n_r is dn_dq_dq + dn_dv ddq
  TorqueInterface rated_torque = TorqueInterface::Actuator;  ///< read by dynamics(), set by the caller
  Eigen::Vector3d ee_position = Eigen::Vector3d::Zero();  ///< end-effector origin, world frame [m]
  Jacobian ee_jacobian;  ///< its translational Jacobian, world axes (LOCAL_WORLD_ALIGNED) [m/rad]

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit ModelState(Index dofs = (N == Dynamic ? 0 : N))
      : M(Matrix<N>::Identity(checked_dofs<N>(dofs), dofs)), Mdot(Matrix<N>::Zero(dofs, dofs)),
        n(Vector<N>::Zero(dofs)), dn_dq_dq(Vector<N>::Zero(dofs)), dn_dv(Matrix<N>::Zero(dofs, dofs)),
        ee_jacobian(Jacobian::Zero(3, dofs)) {}

  [[nodiscard]] Index dofs() const noexcept { return M.rows(); }

  /// The rate of n_r at acceleration ddq, dn_dq_dq + dn_dv ddq [Nm/s], into `out`.
  void nonlinear_effects_rate(const Vector<N>& ddq, Vector<N>& out) const noexcept {
    out = dn_dq_dq;
    out.noalias() += dn_dv * ddq;
  }
};

/// A robot model reduced to its moving joints. Implementations evaluate without
/// allocating or throwing, and refuse a state of the wrong size or with a non-finite
/// entry (ErrorWrongSize, ErrorNotFinite on Field::q or Field::dq).
template <int N>
class RobotModel {
 public:
  virtual ~RobotModel() = default;

  /// Number of moving joints.
  [[nodiscard]] virtual Index dofs() const noexcept = 0;

  /// M, Mdot, n, dn_dq_dq (for out.rated_torque) and dn_dv of `out` at (q [rad], dq [rad/s]).
  /// Real-time safe.
  [[nodiscard]] virtual InputError dynamics(const Vector<N>& q, const Vector<N>& dq, ModelState<N>& out) noexcept = 0;

  /// ee_position and ee_jacobian of `out` at q [rad]. Real-time safe.
  [[nodiscard]] virtual InputError end_effector(const Vector<N>& q, ModelState<N>& out) noexcept = 0;
};

}  // namespace modalbrake
