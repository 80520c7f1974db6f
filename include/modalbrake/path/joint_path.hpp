#pragma once
/// A joint-space path q(s) given by samples (s_i, q_i, q'_i, q''_i), ' = d/ds: between two
/// samples the quintic that matches q, q' and q'' at both, so q is C2 in s and q''' is
/// exact within each piece. A spline through waypoints sampled at its knots (or any
/// finer) is reproduced exactly where it is a polynomial of degree five or less.
#include <algorithm>
#include <cmath>

#include "modalbrake/input_check.hpp"
#include "modalbrake/result.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake {

/// Most samples of a path: fixed storage, so a path is sized once.
constexpr int kMaxPathSamples = 128;

/// q and its first three s-derivatives at one path parameter.
template <int N>
struct PathPoint {
  Vector<N> q, dq, ddq, dddq;  ///< q [rad], q' , q'', q''' (per path unit)
  explicit PathPoint(Index dofs = (N == Dynamic ? 0 : N))
      : q(Vector<N>::Zero(dofs)), dq(Vector<N>::Zero(dofs)), ddq(Vector<N>::Zero(dofs)), dddq(Vector<N>::Zero(dofs)) {}
};

template <int N>
class JointPath {
 public:
  /// Allocates for `dofs` joints. Not real-time safe.
  explicit JointPath(Index dofs = (N == Dynamic ? 0 : N)) : dofs_(checked_dofs<N>(dofs)) {
    for (int i = 0; i < kMaxPathSamples; ++i) {
      q[i] = Vector<N>::Zero(dofs);
      dq[i] = Vector<N>::Zero(dofs);
      ddq[i] = Vector<N>::Zero(dofs);
    }
  }

  int samples = 0;                  ///< samples used, 2 to kMaxPathSamples
  double s[kMaxPathSamples] = {};   ///< path parameter, strictly increasing
  Vector<N> q[kMaxPathSamples];     ///< q(s_i) [rad]
  Vector<N> dq[kMaxPathSamples];    ///< q'(s_i)
  Vector<N> ddq[kMaxPathSamples];   ///< q''(s_i)

  [[nodiscard]] Index dofs() const noexcept { return dofs_; }
  [[nodiscard]] double begin() const noexcept { return s[0]; }
  [[nodiscard]] double end() const noexcept { return s[samples > 0 ? samples - 1 : 0]; }

  /// The piece holding s (the first for s below it, the last above). Real-time safe.
  [[nodiscard]] int piece(double at) const noexcept {
    const double* upper = std::upper_bound(s + 1, s + samples - 1, at);
    return int(upper - s) - 1;
  }

  /// q, q', q'', q''' at `at` into `out`, on piece `i` (extrapolated outside it). Real-time safe.
  void evaluate(int i, double at, PathPoint<N>& out) const noexcept {
    const double h = s[i + 1] - s[i], u = (at - s[i]) / h;
    const double per_h = 1.0 / h, per_h2 = per_h * per_h, per_h3 = per_h2 * per_h;
    for (Index j = 0; j < dofs_; ++j) {
      const double dp = q[i + 1][j] - q[i][j], d0 = h * dq[i][j], d1 = h * dq[i + 1][j];
      const double e0 = h * h * ddq[i][j], e1 = h * h * ddq[i + 1][j];
      const double c2 = 0.5 * e0;
      const double c3 = 10.0 * dp - 6.0 * d0 - 4.0 * d1 - 1.5 * e0 + 0.5 * e1;
      const double c4 = -15.0 * dp + 8.0 * d0 + 7.0 * d1 + 1.5 * e0 - e1;
      const double c5 = 6.0 * dp - 3.0 * d0 - 3.0 * d1 - 0.5 * e0 + 0.5 * e1;
      out.q[j] = q[i][j] + u * (d0 + u * (c2 + u * (c3 + u * (c4 + u * c5))));
      out.dq[j] = (d0 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5)))) * per_h;
      out.ddq[j] = (2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5))) * per_h2;
      out.dddq[j] = (6.0 * c3 + u * (24.0 * c4 + u * 60.0 * c5)) * per_h3;
    }
  }

  /// The same on the piece holding `at`. Real-time safe.
  void evaluate(double at, PathPoint<N>& out) const noexcept { evaluate(piece(at), at, out); }

  /// Samples first..last of `other` (its sizes checked by validate). Real-time safe.
  void assign(const JointPath<N>& other, int first, int last) noexcept {
    samples = last - first + 1;
    for (int k = 0; k < samples; ++k) {
      s[k] = other.s[first + k];
      q[k] = other.q[first + k];
      dq[k] = other.dq[first + k];
      ddq[k] = other.ddq[first + k];
    }
  }

 private:
  Index dofs_;
};

/// Checks the sample count (2 to kMaxPathSamples: ErrorWrongSize on path_s), every
/// entry's size, finiteness and range (path_s, path_q within kMaxPosition, path_dq_ds
/// and path_ddq_ds2 within kMaxVelocity per path unit), and that s increases strictly
/// (ErrorInvertedBounds on path_s: index i, value s_i, bound s_{i+1}). Real-time safe.
template <int N>
[[nodiscard]] InputError validate(const JointPath<N>& path) noexcept {
  if (path.samples < 2 || path.samples > kMaxPathSamples)
    return make_error(Result::ErrorWrongSize, Field::path_s, -1, -1, double(path.samples),
                      path.samples < 2 ? 2.0 : double(kMaxPathSamples));
  const Index n = path.dofs();
  for (int i = 0; i < path.samples; ++i) {
    if (!std::isfinite(path.s[i])) return make_error(Result::ErrorNotFinite, Field::path_s, i, -1, path.s[i], 0.0);
    if (std::abs(path.s[i]) > kMaxPosition)
      return make_error(Result::ErrorOutOfRange, Field::path_s, i, -1, path.s[i], kMaxPosition);
    if (i > 0 && !(path.s[i - 1] < path.s[i]))
      return make_error(Result::ErrorInvertedBounds, Field::path_s, i - 1, -1, path.s[i - 1], path.s[i]);
    if (auto e = check_vector(path.q[i], n, kMaxPosition, Field::path_q); !e) return e;
    if (auto e = check_vector(path.dq[i], n, kMaxVelocity, Field::path_dq_ds); !e) return e;
    if (auto e = check_vector(path.ddq[i], n, kMaxAcceleration, Field::path_ddq_ds2); !e) return e;
  }
  return {};
}

}  // namespace modalbrake
