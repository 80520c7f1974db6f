#pragma once
/// A stop whose joint acceleration is piecewise linear between knots (constant jerk on
/// each segment): the critical-joint stop, and a direct stop written the same way. The
/// acceleration, torque and torque rate of such a stop peak at its knots, its speeds
/// where an acceleration crosses zero and its positions where a speed does, so every
/// check of it is exact.
#include <algorithm>
#include <cmath>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/direct_stop.hpp"
#include "modalbrake/math/quadratic_roots.hpp"

namespace modalbrake {

template <int N>
class KnotPlan {
 public:
  /// Most knots: a split direct stop has the trigger, and three ramp ends per group.
  static constexpr int kMaxKnots = 8;

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit KnotPlan(Index dofs = (N == Dynamic ? 0 : N))
      : q0(Vector<N>::Zero(checked_dofs<N>(dofs))), q_stop(Vector<N>::Zero(dofs)), M(Matrix<N>::Identity(dofs, dofs)) {
    for (int k = 0; k < kMaxKnots; ++k) {
      ddq[k] = Vector<N>::Zero(dofs);
      dq[k] = Vector<N>::Zero(dofs);
      p[k] = Vector<N>::Zero(dofs);
    }
  }

  double duration = 0.0;  ///< trigger to rest [s]
  unsigned flags = kPlanOk;
  bool critical = false;  ///< true: the critical-joint structure; false: the direct stop it fell back to
  Index critical_joint = -1;  ///< the joint held at its acceleration limit (critical only)
  int knots = 0;              ///< knots used; t[0] = 0, t[knots - 1] = duration
  double t[kMaxKnots] = {};   ///< knot times [s]
  Vector<N> ddq[kMaxKnots];   ///< acceleration at each knot [rad/s^2] (the last is zero: rest)
  Vector<N> dq[kMaxKnots];    ///< velocity at each knot [rad/s] (integrated by integrate())
  Vector<N> p[kMaxKnots];     ///< displacement from q0 at each knot [rad]
  Vector<N> q0, q_stop;       ///< position at the trigger and at rest [rad]
  Matrix<N> M;                ///< mass matrix frozen at the trigger

  [[nodiscard]] Index dofs() const noexcept { return q0.size(); }
  [[nodiscard]] bool has(PlanFlag flag) const noexcept { return (flags & flag) != 0u; }

  /// Velocities and displacements at the knots from dq[0] and the accelerations, and
  /// the duration and rest position. Real-time safe.
  void integrate() noexcept {
    p[0].setZero();
    for (int k = 0; k + 1 < knots; ++k) {
      const double h = t[k + 1] - t[k];
      dq[k + 1] = dq[k] + (ddq[k] + ddq[k + 1]) * (0.5 * h);
      p[k + 1] = p[k] + dq[k] * h + ddq[k] * (h * h / 3.0) + ddq[k + 1] * (h * h / 6.0);
    }
    duration = t[knots - 1];
    q_stop = q0 + p[knots - 1];
  }

  /// The planned state t after the trigger (t <= 0: the trigger state, with the first
  /// segment's jerk; t >= duration: rest at q_stop). Real-time safe.
  void sample(double time, BrakeSample<N>& out) const noexcept {
    out.p_Q.setZero();
    out.v_Q.setZero();
    out.a_Q.setZero();
    out.j_Q.setZero();
    if (time >= duration || knots < 2) {
      out.q = q_stop;
      out.dq.setZero();
      out.ddq.setZero();
      out.dddq.setZero();
      out.tau.setZero();
      return;
    }
    time = std::max(time, 0.0);
    int k = 0;
    while (k + 2 < knots && time >= t[k + 1]) ++k;
    const double s = time - t[k], h = t[k + 1] - t[k];
    out.dddq = h > 0.0 ? Vector<N>((ddq[k + 1] - ddq[k]) / h) : Vector<N>(Vector<N>::Zero(dofs()));
    out.ddq = ddq[k] + out.dddq * s;
    out.dq = dq[k] + ddq[k] * s + out.dddq * (0.5 * s * s);
    out.q = q0 + p[k] + dq[k] * s + ddq[k] * (0.5 * s * s) + out.dddq * (s * s * s / 6.0);
    out.tau.noalias() = M * out.ddq;
  }

  /// The lowest and highest position of every joint over the stop, exact: on each
  /// segment the speed is quadratic, so its roots are the only extremes inside.
  /// Real-time safe.
  void position_range(Vector<N>& lo, Vector<N>& hi) const noexcept {
    lo = q0;
    hi = q0;
    for (Index j = 0; j < dofs(); ++j) {
      for (int k = 0; k + 1 < knots; ++k) {
        const double h = t[k + 1] - t[k];
        const double x1 = p[k + 1][j];
        lo[j] = std::min(lo[j], q0[j] + x1);
        hi[j] = std::max(hi[j], q0[j] + x1);
        if (!(h > 0.0)) continue;
        const double g = (ddq[k + 1][j] - ddq[k][j]) / h;  // dq = dq_k + a_k s + g s^2 / 2
        double roots[2];
        const int count = quadratic_roots(0.5 * g, ddq[k][j], dq[k][j], roots);
        for (int r = 0; r < count; ++r) {
          const double s = roots[r];
          if (!(s > 0.0 && s < h)) continue;
          const double x = q0[j] + p[k][j] + dq[k][j] * s + ddq[k][j] * (0.5 * s * s) + g * (s * s * s / 6.0);
          lo[j] = std::min(lo[j], x);
          hi[j] = std::max(hi[j], x);
        }
      }
    }
  }

  /// The joints whose speed rises above their bound (speed_bound) somewhere along the
  /// stop, as a bit mask: at a knot, or where the acceleration crosses zero inside a
  /// segment. Real-time safe.
  [[nodiscard]] unsigned speeding(const Vector<N>& dq0, const JointLimits<N>& L) const noexcept {
    unsigned mask = 0u;
    for (Index j = 0; j < dofs(); ++j) {
      const double bound = speed_bound(dq0, L, j);
      for (int k = 0; k + 1 < knots; ++k) {
        const double a0 = ddq[k][j], a1 = ddq[k + 1][j], h = t[k + 1] - t[k];
        bool above = std::abs(dq[k + 1][j]) > bound;
        if (h > 0.0 && ((a0 < 0.0 && a1 > 0.0) || (a0 > 0.0 && a1 < 0.0))) {
          const double s = h * a0 / (a0 - a1);
          above |= std::abs(dq[k][j] + 0.5 * a0 * s) > bound;  // a linear, so dq gains a0 s / 2
        }
        if (above) mask |= 1u << j;
      }
    }
    return mask;
  }

  /// Whether the plan is finite throughout and comes to rest at its last knot with a
  /// continuous velocity (what CriticalPlanner checks before it returns a plan).
  /// Real-time safe.
  [[nodiscard]] bool finite_and_at_rest() const noexcept {
    if (!(knots >= 1 && knots <= kMaxKnots && t[0] == 0.0 && duration == t[knots - 1] && std::isfinite(duration)))
      return false;
    if (!(q0.allFinite() && q_stop.allFinite())) return false;
    double largest = 0.0;  // acceleration
    for (int k = 0; k < knots; ++k) {
      if (k > 0 && !(t[k] >= t[k - 1])) return false;
      if (!(ddq[k].allFinite() && dq[k].allFinite() && p[k].allFinite())) return false;
      largest = std::max(largest, ddq[k].cwiseAbs().maxCoeff());
    }
    if (!(ddq[knots - 1].array() == 0.0).all()) return false;
    const double scale = dq[0].cwiseAbs().maxCoeff() + largest * duration;
    for (Index j = 0; j < dofs(); ++j)
      if (!is_rounding(dq[knots - 1][j], scale)) return false;
    return true;
  }

  /// The direct stop `direct` as knots: its ramp ends (both groups' for a split), with
  /// the summed acceleration there. Where a last ramp is too short to move its end off
  /// its start in floating point (below one ulp of it), the acceleration steps to zero
  /// there: two knots at that instant, the plateau's and zero, keep the plateau's area.
  /// Real-time safe.
  void assign(const DirectPlan<N>& direct, const Vector<N>& dq0, BrakeSample<N>& work) noexcept {
    critical = false;
    critical_joint = -1;
    flags = direct.flags;
    q0 = direct.q0;
    M = direct.M;
    double times[1 + 3 * DirectPlan<N>::kMaxGroups];
    int count = 0;
    times[count++] = 0.0;
    for (int g = 0; g < direct.groups; ++g) {
      const DirectRamps<N>& r = direct.group[g];
      for (double x : {r.r1, r.r1 + r.h, r.duration()}) times[count++] = x;
    }
    std::sort(times, times + count);
    count = int(std::unique(times, times + count) - times);
    t[0] = 0.0;
    ddq[0] = direct.group[0].ddq0;
    if (direct.groups > 1) ddq[0] += direct.group[1].ddq0;
    knots = 1;
    for (int i = 1; i < count; ++i) {
      direct.sample(times[i], work);
      t[knots] = times[i];
      ddq[knots] = work.ddq;  // just after times[i]
      for (int g = 0; g < direct.groups; ++g) {
        const DirectRamps<N>& r = direct.group[g];
        const bool step = r.duration() > 0.0 && times[i] == r.duration() && r.r1 + r.h == r.duration();
        if (step) ddq[knots] += r.ddq_p;  // just before: the plateau, still held
      }
      if (ddq[knots] != work.ddq && knots + 1 < kMaxKnots) {  // (a step merges two ramp ends: room)
        t[knots + 1] = times[i];
        ddq[knots + 1] = work.ddq;
        ++knots;
      }
      ++knots;
    }
    ddq[knots - 1].setZero();
    dq[0] = dq0;
    integrate();
    q_stop = direct.q_stop;
  }
};

}  // namespace modalbrake
