#pragma once
/// The gate every planner passes the trigger state through before it reads it: sizes,
/// finiteness and range of each quantity (input_check.hpp), the mass matrix as every
/// planner checks it (MassMatrixCheck), and velocities and accelerations too small to
/// move a joint taken as rest.
#include <cmath>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/input_check.hpp"
#include "modalbrake/mass_matrix_check.hpp"

namespace modalbrake {

/// Below these a joint's velocity or acceleration at the trigger is zero to the planners:
/// in a second it moves the joint less than a picoradian, and a stop planned from the
/// tail of a decaying filter (1e-300 rad/s) would otherwise divide by it.
constexpr double kRestVelocity = 1e-12;      ///< [rad/s]
constexpr double kRestAcceleration = 1e-12;  ///< [rad/s^2]

/// Checks `raw` for a planner of `mass`'s joints and writes the state to plan from into
/// `admitted`: `raw` with every |dq_j| < kRestVelocity and |ddq_j| < kRestAcceleration
/// set to zero. On a refusal `admitted` is unspecified. Real-time safe.
template <int N>
[[nodiscard]] InputError admit_trigger(const BrakeInput<N>& raw, Index dofs, MassMatrixCheck<N>& mass,
                                       BrakeInput<N>& admitted) noexcept {
  if (auto e = check_vector(raw.q, dofs, kMaxPosition, Field::q); !e) return e;
  if (auto e = check_vector(raw.dq, dofs, kMaxVelocity, Field::dq); !e) return e;
  if (auto e = check_vector(raw.ddq, dofs, kMaxAcceleration, Field::ddq); !e) return e;
  if (auto e = mass.check(raw.M, Field::M); !e) return e;
  if (auto e = check_matrix(raw.Mdot, dofs, kMaxInertiaRate, Field::Mdot); !e) return e;
  if (auto e = check_vector(raw.n, dofs, kMaxTorque, Field::n); !e) return e;
  admitted = raw;
  for (Index j = 0; j < dofs; ++j) {
    if (std::abs(admitted.dq[j]) < kRestVelocity) admitted.dq[j] = 0.0;
    if (std::abs(admitted.ddq[j]) < kRestAcceleration) admitted.ddq[j] = 0.0;
  }
  return {};
}

}  // namespace modalbrake
