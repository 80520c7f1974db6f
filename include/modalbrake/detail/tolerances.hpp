#pragma once
/// The tolerances that the stop planners share.
#include <limits>

namespace modalbrake::detail {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// A limit that a plan holds exactly is checked with this factor: the rounding of its
/// arithmetic, far below anything a robot can notice.
inline constexpr double kLimitSlack = 1.0 + 1e-9;

}  // namespace modalbrake::detail
