#pragma once
/// One group's acceleration trapezoid of the direct stop (direct_stop.hpp): ramp from
/// ddq0 to the plateau ddq_p in r1, hold it for h, ramp to rest in r2.
#include <algorithm>
#include <cmath>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/math/quadratic_roots.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake {

/// One group's acceleration trapezoid: the trigger state of its joints (zero for the
/// others) and displacements from the trigger position.
template <int N>
struct DirectRamps {
  double r1 = 0.0, h = 0.0, r2 = 0.0;  ///< first ramp, plateau, last ramp [s]
  Vector<N> dq0, ddq0;      ///< this group's part of the trigger state
  Vector<N> ddq_p;          ///< plateau acceleration [rad/s^2]
  Vector<N> p1, dq1;        ///< displacement and velocity at the end of the first ramp (t = r1)
  Vector<N> p2, dq2;        ///< the same at the start of the last ramp (t = r1 + h)
  Vector<N> p_stop;         ///< displacement at rest [rad]

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit DirectRamps(Index dofs = (N == Dynamic ? 0 : N))
      : dq0(Vector<N>::Zero(dofs)), ddq0(Vector<N>::Zero(dofs)), ddq_p(Vector<N>::Zero(dofs)),
        p1(Vector<N>::Zero(dofs)), dq1(Vector<N>::Zero(dofs)), p2(Vector<N>::Zero(dofs)), dq2(Vector<N>::Zero(dofs)),
        p_stop(Vector<N>::Zero(dofs)) {}

  [[nodiscard]] double duration() const noexcept { return r1 + h + r2; }

  /// Adds to [lo, hi] the range of this group's displacement over the whole stop, joint
  /// by joint. Exact: after the first ramp every speed falls monotonically to zero
  /// (direct_stop.hpp), so the position is monotone from p1 to p_stop; in the first
  /// ramp the speed is quadratic, and its roots are the only extremes inside. Real-time
  /// safe.
  void add_displacement_range(Vector<N>& lo, Vector<N>& hi) const noexcept {
    for (Index j = 0; j < lo.size(); ++j) {
      double min = std::min({0.0, p1[j], p_stop[j]}), max = std::max({0.0, p1[j], p_stop[j]});
      if (r1 > 0.0) {
        const double g = (ddq_p[j] - ddq0[j]) / r1;  // dq = dq0 + ddq0 t + g t^2 / 2
        double roots[2];
        const int count = quadratic_roots(0.5 * g, ddq0[j], dq0[j], roots);
        for (int k = 0; k < count; ++k) {
          const double t = roots[k];
          if (!(t > 0.0 && t < r1)) continue;
          const double x = dq0[j] * t + ddq0[j] * (0.5 * t * t) + g * (t * t * t / 6.0);
          min = std::min(min, x);
          max = std::max(max, x);
        }
      }
      lo[j] += min;
      hi[j] += max;
    }
  }

  /// Adds this group's displacement (to out.q), velocity, acceleration and jerk t after
  /// the trigger (t <= 0: the trigger state, with the first ramp's jerk). Real-time safe.
  void add_to(double t, BrakeSample<N>& out) const noexcept {
    t = std::max(t, 0.0);
    if (t >= duration()) {
      out.q += p_stop;
    } else if (t < r1) {  // cubic in q: ddq from ddq0 to ddq_p
      const double g = 1.0 / r1;
      out.dddq += (ddq_p - ddq0) * g;
      out.ddq += ddq0 + (ddq_p - ddq0) * (g * t);
      out.dq += dq0 + ddq0 * t + (ddq_p - ddq0) * (g * 0.5 * t * t);
      out.q += dq0 * t + ddq0 * (0.5 * t * t) + (ddq_p - ddq0) * (g * t * t * t / 6.0);
    } else if (t < r1 + h) {
      const double s = t - r1;
      out.ddq += ddq_p;
      out.dq += dq1 + ddq_p * s;
      out.q += p1 + dq1 * s + ddq_p * (0.5 * s * s);
    } else {  // ddq from ddq_p to 0
      const double s = t - r1 - h, g = -1.0 / r2;
      out.dddq += ddq_p * g;
      out.ddq += ddq_p * (1.0 + g * s);
      out.dq += dq2 + ddq_p * s + ddq_p * (g * 0.5 * s * s);
      out.q += p2 + dq2 * s + ddq_p * (0.5 * s * s) + ddq_p * (g * s * s * s / 6.0);
    }
  }
};

}  // namespace modalbrake
