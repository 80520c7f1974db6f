#pragma once
/// The check of a planned s(t) against every limit along the path: its largest ratio of
/// joint speed, acceleration, jerk, torque and torque rate to their limits (peak_ratio)
/// and whether a joint leaves its position range (kPositionLimitCrossed).
#include <algorithm>
#include <cmath>

#include "modalbrake/path/path_constraints.hpp"
#include "modalbrake/path/path_plan.hpp"
#include "modalbrake/plan_checks.hpp"

namespace modalbrake {

/// Looks at every knot of `p`, with the jerk on either side of it, and inside every
/// segment every `spacing` seconds (at most `most_inside` points); sets p.peak_ratio and
/// p.flags (kPositionLimitCrossed or none). `per` holds the reciprocals of `L`; `work`
/// is sized for the path. Real-time safe.
template <int N>
void check_path_plan(PathPlan<N>& p, const PathDynamics<N>& dynamics, const JointLimits<N>& L,
                     const LimitReciprocals<N>& per, double spacing, int most_inside,
                     PathConstraints<N>& work) noexcept {
  double peak = 0.0, j_before = 0.0;
  unsigned flags = kPlanOk;
  for (int k = 0; k < p.knots; ++k) {
    const double h = k + 1 < p.knots ? p.t[k + 1] - p.t[k] : 0.0;
    const double j = h > 0.0 ? (p.a[k + 1] - p.a[k]) / h : 0.0;
    const int inside = std::clamp(int(std::ceil(h / spacing - 1e-9)) - 1, 0, most_inside);
    for (int i = 0; i <= inside; ++i) {
      const double x = h * double(i) / double(inside + 1);
      const double s = p.s[k] + x * (p.v[k] + x * (0.5 * p.a[k] + j * x / 6.0));
      const double v = p.v[k] + x * (p.a[k] + 0.5 * j * x), a = p.a[k] + j * x;
      work.load(dynamics, L.torque_interface, s);
      peak = std::max(peak, work.peak_ratio(per, v, a, j));
      if (i == 0 && k > 0) peak = std::max(peak, work.peak_ratio(per, v, a, j_before));
      if (!within_position_limits(work.point.q, L)) flags |= kPositionLimitCrossed;
    }
    j_before = j;
  }
  p.flags = flags;
  p.peak_ratio = peak;
}

}  // namespace modalbrake
