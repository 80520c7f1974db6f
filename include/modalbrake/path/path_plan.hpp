#pragma once
/// A stop along a path: s(t) with piecewise-linear d^2s/dt^2 between knots (constant
/// d^3s/dt^3 on each segment), monotone and at rest at the last knot, and the part of the
/// path it covers, so that q(t) = q(s(t)) exactly. Samples as the other plans do.
#include <algorithm>
#include <cmath>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/path/joint_path.hpp"

namespace modalbrake {

/// Plan flags of the path stop, beyond brake_io.hpp's.
enum PathPlanFlag : unsigned {
  /// The path ends before the robot can stop on it within its limits: the plan is the
  /// stop that ends at the path's end with every limit scaled by the least common factor.
  kPathEndsBeforeRest = 1u << 6,
  /// The stop exceeds a speed, acceleration, jerk, torque or torque-rate limit by more
  /// than kPathLimitTolerance (peak_ratio): the start state leaves no stop within them.
  kPathLimitExceeded = 1u << 7,
};

/// Share of a limit by which the planned stop may exceed it before kPathLimitExceeded.
constexpr double kPathLimitTolerance = 1e-3;

template <int N>
class PathPlan {
 public:
  /// Most knots of s(t).
  static constexpr int kMaxKnots = 400;

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit PathPlan(Index dofs = (N == Dynamic ? 0 : N))
      : path(checked_dofs<N>(dofs)), q0(Vector<N>::Zero(dofs)), q_stop(Vector<N>::Zero(dofs)) {}

  double duration = 0.0;  ///< trigger to rest [s]
  unsigned flags = kPlanOk;
  double peak_ratio = 0.0;  ///< largest ratio of a limited quantity to its limit, along the planned s(t)
  int knots = 0;            ///< knots used; t[0] = 0, t[knots - 1] = duration
  double t[kMaxKnots] = {};  ///< knot times [s]
  double s[kMaxKnots] = {};  ///< path parameter
  double v[kMaxKnots] = {};  ///< ds/dt
  double a[kMaxKnots] = {};  ///< d^2s/dt^2 (the last is zero: rest)
  JointPath<N> path;         ///< the samples of the path around [s[0], s[knots - 1]]
  Vector<N> q0, q_stop;      ///< q at the trigger and at rest [rad]

  [[nodiscard]] Index dofs() const noexcept { return q0.size(); }
  [[nodiscard]] bool has(unsigned flag) const noexcept { return (flags & flag) != 0u; }
  [[nodiscard]] double s_stop() const noexcept { return knots > 0 ? s[knots - 1] : 0.0; }

  /// The segment holding t (the first for t <= 0). Real-time safe.
  [[nodiscard]] int segment(double time) const noexcept { return segment_of(time, knots - 1); }

  /// The same among knots 0..last (last: at or after t[last]).
  [[nodiscard]] int segment_of(double time, int last) const noexcept {
    if (last < 1) return 0;
    if (time >= t[last]) return last;
    const double* upper = std::upper_bound(t + 1, t + last, time);
    return int(upper - t) - 1;
  }

  /// s, ds/dt, d^2s/dt^2, d^3s/dt^3 at `time` (rest at the end after duration). Real-time safe.
  void profile(double time, double& s_t, double& v_t, double& a_t, double& j_t) const noexcept {
    if (knots < 2 || time >= duration) {
      s_t = s_stop();
      v_t = a_t = j_t = 0.0;
      return;
    }
    time = std::max(time, 0.0);
    const int k = std::min(segment(time), knots - 2);
    const double h = t[k + 1] - t[k], x = time - t[k];
    j_t = h > 0.0 ? (a[k + 1] - a[k]) / h : 0.0;
    a_t = a[k] + j_t * x;
    v_t = v[k] + x * (a[k] + 0.5 * j_t * x);
    s_t = s[k] + x * (v[k] + x * (0.5 * a[k] + j_t * x / 6.0));
  }

  /// The planned joint state `time` after the trigger: q(s), q' v, q' a + q'' v^2 and
  /// q' j + 3 q'' v a + q''' v^3. `out.tau` and the modal entries are zero: the torque
  /// along the path is the robot model's. Real-time safe.
  void sample(double time, BrakeSample<N>& out) const noexcept {
    double s_t, v_t, a_t, j_t;
    profile(time, s_t, v_t, a_t, j_t);
    PathPoint<N> p(dofs());  // fixed storage (types.hpp): no allocation
    path.evaluate(s_t, p);
    out.q = p.q;
    out.dq = p.dq * v_t;
    out.ddq = p.dq * a_t + p.ddq * (v_t * v_t);
    out.dddq = p.dq * j_t + p.ddq * (3.0 * v_t * a_t) + p.dddq * (v_t * v_t * v_t);
    out.tau.setZero();
    out.p_Q.setZero();
    out.v_Q.setZero();
    out.a_Q.setZero();
    out.j_Q.setZero();
  }
};

}  // namespace modalbrake
