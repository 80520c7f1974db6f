#pragma once
/// The knots of a path stop's s(t) (path_stop.hpp): a state (t, s, ds/dt, d^2s/dt^2), its
/// step at constant jerk, the knots of a PathPlan read and written as such states, and
/// the landing at rest that ends every planned s(t).
#include "modalbrake/path/path_plan.hpp"

namespace modalbrake::detail {

/// A knot of s(t): time [s], s, ds/dt and d^2s/dt^2.
struct PathKnot {
  double t, s, v, a;
};

/// The state h [s] after `x` at constant jerk j.
[[nodiscard]] inline PathKnot advance(const PathKnot& x, double j, double h) noexcept {
  return {x.t + h, x.s + h * (x.v + h * (0.5 * x.a + j * h / 6.0)), x.v + h * (x.a + 0.5 * j * h), x.a + j * h};
}

template <int N>
[[nodiscard]] PathKnot knot(const PathPlan<N>& p, int k) noexcept {
  return {p.t[k], p.s[k], p.v[k], p.a[k]};
}

template <int N>
void store(const PathKnot& x, int k, PathPlan<N>& p) noexcept {
  p.t[k] = x.t;
  p.s[k] = x.s;
  p.v[k] = x.v;
  p.a[k] = x.a;
}

/// The state at `time` on the knots 0..last of `p` (constant jerk between knots).
template <int N>
[[nodiscard]] PathKnot state_at(const PathPlan<N>& p, int last, double time) noexcept {
  const int k = p.segment_of(time, last);
  if (k >= last) return knot(p, last);
  const double j = (p.a[k + 1] - p.a[k]) / (p.t[k + 1] - p.t[k]);
  return advance(knot(p, k), j, time - p.t[k]);
}

/// Appends the landing at rest from `x` with constant jerk a^2 / (2 v), and sets the
/// plan's duration to it.
template <int N>
void land(const PathKnot& x, PathPlan<N>& out) noexcept {
  const bool braking = x.a < 0.0 && x.v > 0.0;
  const double tau = braking ? 2.0 * x.v / -x.a : 0.0;
  store(PathKnot{x.t + tau, x.s + (braking ? 2.0 * x.v * x.v / (-3.0 * x.a) : 0.0), 0.0, 0.0}, out.knots++, out);
  out.duration = out.t[out.knots - 1];
}

}  // namespace modalbrake::detail
