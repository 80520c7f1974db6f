#pragma once
/// The joint limits seen from the path parameter: at s, with ds/dt = v, d^2s/dt^2 = a and
/// d^3s/dt^3 = j,
///     dq = q' v,   ddq = q' a + q'' v^2,   dddq = q' j + 3 q'' v a + q''' v^3,
/// and the torques of path_dynamics.hpp. Acceleration and torque are linear in a at given
/// (s, v), jerk and torque rate linear in j at given (s, v, a): each limit is an interval
/// of a, or of j, and their intersection is what the stop may use.
#include <algorithm>
#include <cmath>
#include <limits>

#include "modalbrake/limits.hpp"
#include "modalbrake/path/path_dynamics.hpp"

namespace modalbrake {

/// An interval [lo, hi]; empty when lo > hi.
struct Interval {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();

  /// Intersects with {x : lo_bound <= k x + r <= hi_bound}. A k too small to divide by
  /// keeps the interval if r fits, else empties it.
  void intersect(double k, double r, double lo_bound, double hi_bound) noexcept {
    if (std::abs(k) > 1e-12 * (std::abs(r) + std::abs(hi_bound) + std::abs(lo_bound))) {
      double a = (lo_bound - r) / k, b = (hi_bound - r) / k;
      if (k < 0.0) std::swap(a, b);
      lo = std::max(lo, a);
      hi = std::min(hi, b);
    } else if (r < lo_bound || r > hi_bound) {
      lo = std::numeric_limits<double>::infinity();
      hi = -lo;
    }
  }
  [[nodiscard]] double clamp(double x) const noexcept { return std::min(std::max(x, lo), hi); }
};

/// 1 / each limit: a check along the stop multiplies by them at every point it looks at.
template <int N>
struct LimitReciprocals {
  Vector<N> dq, ddq, dddq, tau_max, tau_min, dtau;
  explicit LimitReciprocals(const JointLimits<N>& L)
      : dq(L.dq_max.cwiseInverse()), ddq(L.ddq_max.cwiseInverse()), dddq(L.dddq_max.cwiseInverse()),
        tau_max(L.tau_max.cwiseInverse()), tau_min(L.tau_min.cwiseInverse()), dtau(L.dtau_max.cwiseInverse()) {}
};

/// The path's point, torque coefficients and limits at one s; a workspace sized once.
template <int N>
class PathConstraints {
 public:
  explicit PathConstraints(Index dofs = (N == Dynamic ? 0 : N))
      : point(dofs), terms(dofs), bound(dofs), rate(dofs) {}

  PathPoint<N> point;
  PathTerms<N> terms;
  TorqueCoefficients<N> bound, rate;

  /// Loads q, q', q'', q''' and the torque coefficients at `s`. Real-time safe.
  void load(const PathDynamics<N>& dynamics, TorqueInterface interface, double s) noexcept {
    const int i = dynamics.path().piece(s);
    dynamics.path().evaluate(i, s, point);
    dynamics.evaluate(i, s, terms);
    torque_coefficients(interface, false, terms, bound);
    torque_coefficients(interface, true, terms, rate);
  }

  /// The accelerations a that keep joint acceleration and torque within `scale` of their
  /// limits at speed v (the last load()). Real-time safe.
  [[nodiscard]] Interval acceleration(const JointLimits<N>& L, double v, double scale) const noexcept {
    Interval out;
    const double v2 = v * v;
    for (Index j = 0; j < L.dofs(); ++j) {
      const double A = scale * L.ddq_max[j];
      out.intersect(point.dq[j], point.ddq[j] * v2, -A, A);
      out.intersect(bound.A[j], bound.B[j] * v2 + bound.C[j], scale * L.tau_min[j], scale * L.tau_max[j]);
    }
    return out;
  }

  /// The jerks j that keep joint jerk and torque rate within `scale` of their limits at
  /// (v, a). Real-time safe.
  [[nodiscard]] Interval jerk(const JointLimits<N>& L, double v, double a, double scale) const noexcept {
    Interval out;
    const double v3 = v * v * v, va = v * a;
    for (Index j = 0; j < L.dofs(); ++j) {
      const double J = scale * L.dddq_max[j], R = scale * L.dtau_max[j];
      out.intersect(point.dq[j], 3.0 * point.ddq[j] * va + point.dddq[j] * v3, -J, J);
      out.intersect(rate.A[j], (rate.dA[j] + 2.0 * rate.B[j]) * va + rate.dB[j] * v3 + rate.dC[j] * v, -R, R);
    }
    return out;
  }

  /// The jerks j of a step of length h, from acceleration a0, that keep joint jerk and
  /// torque rate within `scale` of their limits at its end, at speed v (the last load()),
  /// where the acceleration is a0 + j h. Real-time safe.
  [[nodiscard]] Interval step_jerk(const JointLimits<N>& L, double v, double a0, double h,
                                   double scale) const noexcept {
    Interval out;
    const double v3 = v * v * v;
    for (Index j = 0; j < L.dofs(); ++j) {
      const double J = scale * L.dddq_max[j], R = scale * L.dtau_max[j];
      const double k = 3.0 * point.ddq[j] * v, K = (rate.dA[j] + 2.0 * rate.B[j]) * v;
      out.intersect(point.dq[j] + k * h, k * a0 + point.dddq[j] * v3, -J, J);
      out.intersect(rate.A[j] + K * h, K * a0 + rate.dB[j] * v3 + rate.dC[j] * v, -R, R);
    }
    return out;
  }

  /// The largest ratio of joint speed, acceleration, jerk, torque and torque rate to
  /// their limits at (v, a, j) (torque: to the bound on its side), with `per` the
  /// limits' reciprocals. Real-time safe.
  [[nodiscard]] double peak_ratio(const LimitReciprocals<N>& per, double v, double a, double jk) const noexcept {
    double peak = 0.0;
    const double v2 = v * v, v3 = v2 * v;
    for (Index j = 0; j < per.dq.size(); ++j) {
      const double dq = point.dq[j] * v, ddq = point.dq[j] * a + point.ddq[j] * v2;
      const double dddq = point.dq[j] * jk + 3.0 * point.ddq[j] * v * a + point.dddq[j] * v3;
      const double tau = bound.A[j] * a + bound.B[j] * v2 + bound.C[j];
      const double dtau = rate.A[j] * jk + (rate.dA[j] + 2.0 * rate.B[j]) * v * a + rate.dB[j] * v3 + rate.dC[j] * v;
      peak = std::max({peak, std::abs(dq) * per.dq[j], std::abs(ddq) * per.ddq[j], std::abs(dddq) * per.dddq[j],
                       tau * per.tau_max[j], tau * per.tau_min[j], std::abs(dtau) * per.dtau[j]});
    }
    return peak;
  }
};

}  // namespace modalbrake
