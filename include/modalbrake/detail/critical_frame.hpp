#pragma once
/// What the parts of one critical-joint stop (critical_stop.hpp) share: the limits, the
/// trigger, the torque-rate rows, and the critical joint with the acceleration it holds
/// at the level being searched.
#include "modalbrake/brake_io.hpp"
#include "modalbrake/detail/critical_rates.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake::detail {

/// The search lengthens the ramps until the stop's duration is known within this
/// fraction; the shortest ramp, a little short for the exact rows, is retried this much
/// of the stop longer.
inline constexpr double kBisectionTolerance = 2e-3;

template <int N>
struct CriticalFrame {
  const JointLimits<N>& limits;
  const BrakeInput<N>& in;
  const CriticalRates<N>& rates;
  double t_ref;             ///< time scale of the LPs: a full acceleration ramp at the jerk limit [s]
  Index c;                  ///< the critical joint
  unsigned held_back;       ///< bit mask of joints whose entry may not end accelerating along their motion
  double a_c;               ///< the acceleration c holds [rad/s^2]
  const Vector<N>& target;  ///< the straight-line plateau dq0 a_c / dq0_c [rad/s^2]
};

}  // namespace modalbrake::detail
