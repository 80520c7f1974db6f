#pragma once
/// Which torque a robot's limits bound, and whose rate: robots differ in the torque
/// they take. With M ddq + n the motor torque (n = C(q, dq) dq + g(q)):
/// - Actuator: tau_min/tau_max and dtau_max both bound M ddq + n.
/// - WithoutGravity: tau_min/tau_max bound M ddq + n, dtau_max the command without
///   gravity, M ddq + C dq. Franka's FCI takes the torque command without gravity (the
///   robot adds g(q) itself) and libfranka rate-limits that command (franka::limitRate
///   with kMaxTorqueRate); its joint torque limits hold for the torque the joint gives.
/// - Compensated: both bound M ddq, the torque left once n is compensated (the paper's
///   limits, eq. (5)).
namespace modalbrake {

enum class TorqueInterface : int { Actuator = 0, WithoutGravity = 1, Compensated = 2 };

/// Whether tau_min/tau_max bound a torque that carries n (else M ddq alone).
[[nodiscard]] constexpr bool bound_carries_n(TorqueInterface t) noexcept { return t != TorqueInterface::Compensated; }
/// Whether dtau_max bounds a torque that carries C dq (else M ddq alone).
[[nodiscard]] constexpr bool rate_carries_coriolis(TorqueInterface t) noexcept {
  return t != TorqueInterface::Compensated;
}
/// Whether dtau_max bounds a torque that carries g(q).
[[nodiscard]] constexpr bool rate_carries_gravity(TorqueInterface t) noexcept { return t == TorqueInterface::Actuator; }

}  // namespace modalbrake
