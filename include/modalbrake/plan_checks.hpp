#pragma once
/// The flags every planner sets the same way: the start state against the limits, and
/// the planned stop against the position and velocity limits.
#include <algorithm>
#include <cmath>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/limits.hpp"

namespace modalbrake {

/// Instants (evenly spaced over the stop, besides rest) at which `stop_flags` looks at
/// positions and speeds. A plan that can do better checks itself (DirectPlanner finds
/// every joint's position range and speed peak in closed form, and so does KnotPlan).
constexpr int kPlanChecks = 16;

/// Relative slack before a speed counts as above its limit (rounding of the profiles).
constexpr double kSpeedTolerance = 1e-9;

/// The rounding a planned velocity may carry where a stop comes to rest (or where two
/// pieces of a profile join), relative to the stop's velocity scale: its start speed
/// plus its largest acceleration times its duration. A plan beyond it is refused
/// (ErrorNumerical): its velocity would jump at the end.
constexpr double kRestTolerance = 1e-9;

/// Whether velocity v is rounding at velocity scale `scale` (kRestTolerance; false for NaN).
[[nodiscard]] inline bool is_rounding(double v, double scale) noexcept {
  return std::abs(v) <= kRestTolerance * scale;
}

/// kStartAboveVelocityLimit / kStartAboveAccelerationLimit of the trigger state.
template <int N>
[[nodiscard]] unsigned start_flags(const BrakeInput<N>& in, const JointLimits<N>& L) noexcept {
  unsigned flags = kPlanOk;
  for (Index j = 0; j < L.dofs(); ++j) {
    if (std::abs(in.dq[j]) > L.dq_max[j]) flags |= kStartAboveVelocityLimit;
    if (std::abs(in.ddq[j]) > L.ddq_max[j]) flags |= kStartAboveAccelerationLimit;
  }
  return flags;
}

template <int N>
[[nodiscard]] bool within_position_limits(const Vector<N>& q, const JointLimits<N>& L) noexcept {
  return (q.array() >= L.q_min.array()).all() && (q.array() <= L.q_max.array()).all();
}

/// The speed bound of joint j along a stop from dq0: its limit, or the start speed when
/// that is already above it (braking must not make it worse).
template <int N>
[[nodiscard]] double speed_bound(const Vector<N>& dq0, const JointLimits<N>& L, Index j) noexcept {
  return std::max(L.dq_max[j], std::abs(dq0[j])) * (1.0 + kSpeedTolerance);
}

/// kPositionLimitCrossed (rest position, or any of kPlanChecks instants: a joint may pass
/// its limit and come back) and kVelocityLimitExceeded (at the same instants) of a
/// planned stop. `plan.sample(t, work)` is all it needs of the plan. Real-time safe.
template <int N, class Plan>
[[nodiscard]] unsigned stop_flags(const Plan& plan, const Vector<N>& dq0, const JointLimits<N>& L,
                                  BrakeSample<N>& work) noexcept {
  unsigned flags = within_position_limits(plan.q_stop, L) ? kPlanOk : kPositionLimitCrossed;
  for (int k = 1; k < kPlanChecks; ++k) {
    plan.sample(plan.duration * double(k) / double(kPlanChecks), work);
    if (!within_position_limits(work.q, L)) flags |= kPositionLimitCrossed;
    for (Index j = 0; j < L.dofs(); ++j)
      if (std::abs(work.dq[j]) > speed_bound(dq0, L, j)) flags |= kVelocityLimitExceeded;
  }
  return flags;
}

}  // namespace modalbrake
