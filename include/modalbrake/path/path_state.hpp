#pragma once
/// The state on the path at the trigger, and its check against the path.
#include <cmath>
#include <utility>

#include "modalbrake/input_check.hpp"
#include "modalbrake/path/joint_path.hpp"

namespace modalbrake {

struct PathState {
  double s = 0.0;    ///< path parameter, within the path
  double ds = 0.0;   ///< ds/dt >= 0 [path unit/s]
  double dds = 0.0;  ///< d^2s/dt^2 [path unit/s^2]
};

/// Checks a path of at least two samples (ErrorWrongSize on path_s), s, ds and dds
/// finite, s within the path, 0 <= ds <= kMaxVelocity and |dds| <= kMaxAcceleration
/// (ErrorOutOfRange). Real-time safe.
template <int N>
[[nodiscard]] InputError validate(const PathState& x, const JointPath<N>& path) noexcept {
  if (path.samples < 2) return make_error(Result::ErrorWrongSize, Field::path_s, -1, -1, double(path.samples), 2.0);
  for (auto [value, f] : {std::pair{x.s, Field::s}, {x.ds, Field::ds}, {x.dds, Field::dds}})
    if (!std::isfinite(value)) return make_error(Result::ErrorNotFinite, f, -1, -1, value, 0.0);
  if (x.s < path.begin() || x.s > path.end())
    return make_error(Result::ErrorOutOfRange, Field::s, -1, -1, x.s, x.s < path.begin() ? path.begin() : path.end());
  if (x.ds < 0.0) return make_error(Result::ErrorOutOfRange, Field::ds, -1, -1, x.ds, 0.0);
  if (x.ds > kMaxVelocity) return make_error(Result::ErrorOutOfRange, Field::ds, -1, -1, x.ds, kMaxVelocity);
  if (std::abs(x.dds) > kMaxAcceleration)
    return make_error(Result::ErrorOutOfRange, Field::dds, -1, -1, x.dds, kMaxAcceleration);
  return {};
}

}  // namespace modalbrake
