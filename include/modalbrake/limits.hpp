#pragma once
/// Joint limits of paper eq. (5), one entry per (moving) joint, SI units.
#include <tuple>
#include <utility>

#include "modalbrake/input_check.hpp"
#include "modalbrake/result.hpp"
#include "modalbrake/torque_interface.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake {

template <int N>
struct JointLimits {
  using VectorN = Vector<N>;

  VectorN q_min;     ///< lower position limit [rad], < q_max
  VectorN q_max;     ///< upper position limit [rad]
  VectorN dq_max;    ///< velocity limit [rad/s], > 0 (symmetric)
  VectorN ddq_max;   ///< acceleration limit [rad/s^2], > 0 (symmetric)
  VectorN dddq_max;  ///< jerk limit [rad/s^3], > 0 (symmetric)
  VectorN tau_min;   ///< lower motor torque [Nm], < tau_max (often -tau_max)
  VectorN tau_max;   ///< upper motor torque [Nm]
  VectorN dtau_max;  ///< torque-rate limit [Nm/s], > 0 (symmetric)
  /// Which torque tau_min/tau_max bound and whose rate dtau_max bounds (torque_interface.hpp).
  TorqueInterface torque_interface = TorqueInterface::Actuator;

  /// Allocates for `dofs` joints (for fixed N, `dofs` must equal N). Not real-time safe.
  explicit JointLimits(Index dofs = (N == Dynamic ? 0 : N))
      : q_min(dofs), q_max(dofs), dq_max(dofs), ddq_max(dofs), dddq_max(dofs),
        tau_min(dofs), tau_max(dofs), dtau_max(dofs) {}

  /// The same limits in another instantiation (e.g. dynamic to fixed size).
  template <int M>
  explicit JointLimits(const JointLimits<M>& other)
      : q_min(other.q_min), q_max(other.q_max), dq_max(other.dq_max), ddq_max(other.ddq_max),
        dddq_max(other.dddq_max), tau_min(other.tau_min), tau_max(other.tau_max), dtau_max(other.dtau_max),
        torque_interface(other.torque_interface) {}

  [[nodiscard]] Index dofs() const noexcept { return dq_max.size(); }
};

/// The bounds [lo, hi] on M ddq that keep the bounded torque of L's interface within
/// [tau_min, tau_max] when the rest of the motor torque is n: tau - n, or tau itself
/// where the limits bound M ddq alone. Real-time safe.
template <int N>
void bounds_on_Mddq(const JointLimits<N>& L, const Vector<N>& n, Vector<N>& lo, Vector<N>& hi) noexcept {
  if (bound_carries_n(L.torque_interface)) {
    lo = L.tau_min - n;
    hi = L.tau_max - n;
  } else {
    lo = L.tau_min;
    hi = L.tau_max;
  }
}

/// Checks sizes, finiteness, positivity of the symmetric limits, the range of every
/// limit (input_check.hpp: positions within kMaxPosition, the symmetric limits and
/// -tau_min within [kMinLimit, their largest]), q_min < q_max and tau_min < 0 < tau_max.
/// Real-time safe. First problem found is reported.
template <int N>
[[nodiscard]] InputError validate(const JointLimits<N>& L) noexcept {
  const Index n = L.dofs();
  for (auto [v, f] : {std::pair{&L.q_min, Field::q_min}, {&L.q_max, Field::q_max},
                      {&L.dq_max, Field::dq_max}, {&L.ddq_max, Field::ddq_max},
                      {&L.dddq_max, Field::dddq_max}, {&L.tau_min, Field::tau_min},
                      {&L.tau_max, Field::tau_max}, {&L.dtau_max, Field::dtau_max}}) {
    if (auto e = check_vector(*v, n, f); !e) return e;
  }
  for (auto [v, f] : {std::pair{&L.dq_max, Field::dq_max}, {&L.ddq_max, Field::ddq_max},
                      {&L.dddq_max, Field::dddq_max}, {&L.tau_max, Field::tau_max},
                      {&L.dtau_max, Field::dtau_max}}) {
    if (auto e = check_positive(*v, f); !e) return e;
  }
  for (auto [v, f] : {std::pair{&L.q_min, Field::q_min}, {&L.q_max, Field::q_max}})
    if (auto e = check_range(*v, kMaxPosition, f); !e) return e;
  for (auto [v, f, largest] : {std::tuple{&L.dq_max, Field::dq_max, kMaxVelocity},
                               {&L.ddq_max, Field::ddq_max, kMaxAcceleration},
                               {&L.dddq_max, Field::dddq_max, kMaxJerk}, {&L.tau_max, Field::tau_max, kMaxTorque},
                               {&L.dtau_max, Field::dtau_max, kMaxTorqueRate}}) {
    if (auto e = check_limit_range(*v, largest, f); !e) return e;
  }
  for (Index j = 0; j < n; ++j) {
    if (!(L.q_min[j] < L.q_max[j]))
      return make_error(Result::ErrorInvertedBounds, Field::q_min, int(j), -1, L.q_min[j], L.q_max[j]);
    if (!(L.tau_min[j] < 0.0))
      return make_error(Result::ErrorTorqueBoundsExcludeZero, Field::tau_min, int(j), -1,
                        L.tau_min[j], 0.0);
    if (!(-L.tau_min[j] >= kMinLimit && -L.tau_min[j] <= kMaxTorque))
      return make_error(Result::ErrorOutOfRange, Field::tau_min, int(j), -1, L.tau_min[j],
                        -L.tau_min[j] < kMinLimit ? kMinLimit : kMaxTorque);
  }
  return {};
}

}  // namespace modalbrake
