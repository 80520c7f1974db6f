#pragma once
/// Allocation-free checks of the numbers handed to the core. Each returns the first
/// problem as an `InputError`, or an ok report.
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Core>

#include "modalbrake/result.hpp"

namespace modalbrake {

/// Relative tolerance of the symmetry check: |M_ij - M_ji| <= tol * max(1, max|M|).
constexpr double kSymmetryTolerance = 1e-9;

/// The finite range the core plans in, per quantity (ErrorOutOfRange beyond it). Far
/// beyond any arm, and small enough that no product or quotient of a plan overflows: with
/// every limit at least kMinLimit, a stop lasts at most about 1e20 s.
constexpr double kMaxPosition = 1e3;       ///< |q|, |q_min|, |q_max| [rad]: 160 turns of a joint
constexpr double kMaxVelocity = 1e3;       ///< |dq|, dq_max [rad/s]: 10^4 rpm, a spindle's speed
constexpr double kMaxAcceleration = 1e5;   ///< |ddq|, ddq_max [rad/s^2]: kMaxVelocity in 10 ms
constexpr double kMaxJerk = 1e8;           ///< dddq_max [rad/s^3]: kMaxAcceleration in 1 ms
constexpr double kMaxTorque = 1e6;         ///< |n|, |tau_min|, tau_max [Nm]: a hundred tonnes at 1 m
constexpr double kMaxTorqueRate = 1e9;     ///< dtau_max [Nm/s]: kMaxTorque in 1 ms
constexpr double kMaxInertia = 1e6;        ///< |M_ij| [kg m^2]: a hundred tonnes at 1 m
constexpr double kMinInertia = 1e-9;       ///< smallest eigenvalue of M [kg m^2]: far below any joint's
                                           ///< rotor inertia (1e-5 and up), far above underflow
constexpr double kMaxInertiaRate = 1e8;    ///< |Mdot_ij|, |dn_dv_ij| [kg m^2/s]: kMaxInertia in 10 ms
constexpr double kMaxDuration = 1e6;       ///< model instants along a stop [s]: eleven days
/// Smallest velocity, acceleration, jerk, torque and torque-rate limit [SI]: a millionth
/// of the unit brakes nothing an arm does, and below it the stop's duration overflows.
constexpr double kMinLimit = 1e-6;

template <class Derived>
[[nodiscard]] InputError check_size(const Eigen::DenseBase<Derived>& x, Eigen::Index n,
                                    Field field) noexcept {
  if (x.size() != n) return make_error(Result::ErrorWrongSize, field, -1, -1, double(x.size()), double(n));
  return {};
}

template <class Derived>
[[nodiscard]] InputError check_square(const Eigen::DenseBase<Derived>& A, Eigen::Index n,
                                      Field field) noexcept {
  if (A.rows() != n || A.cols() != n)
    return make_error(Result::ErrorWrongSize, field, -1, -1, double(A.rows() * A.cols()), double(n * n));
  return {};
}

template <class Derived>
[[nodiscard]] InputError check_finite(const Eigen::DenseBase<Derived>& x, Field field) noexcept {
  constexpr bool matrix = Derived::ColsAtCompileTime != 1;  // a 1 x 1 mass matrix is still a matrix
  for (Eigen::Index r = 0; r < x.rows(); ++r)  // row-major: report the upper triangle first
    for (Eigen::Index c = 0; c < x.cols(); ++c)
      if (!std::isfinite(x(r, c)))
        return make_error(Result::ErrorNotFinite, field, int(r), matrix ? int(c) : -1, x(r, c), 0.0);
  return {};
}

template <class Derived>
[[nodiscard]] InputError check_positive(const Eigen::DenseBase<Derived>& x, Field field) noexcept {
  // Subnormal limits count as non-positive: no box built from them is representable.
  constexpr double tiny = std::numeric_limits<double>::min();
  for (Eigen::Index i = 0; i < x.size(); ++i)
    if (!(x[i] >= tiny))
      return make_error(Result::ErrorNonPositiveLimit, field, int(i), -1, x[i], x[i] > 0.0 ? tiny : 0.0);
  return {};
}

template <class Derived>
[[nodiscard]] InputError check_symmetric(const Eigen::DenseBase<Derived>& A, Field field) noexcept {
  const double tol = kSymmetryTolerance * std::max(1.0, A.derived().cwiseAbs().maxCoeff());
  for (Eigen::Index r = 0; r < A.rows(); ++r)
    for (Eigen::Index c = r + 1; c < A.cols(); ++c)
      if (std::abs(A(r, c) - A(c, r)) > tol)
        return make_error(Result::ErrorNotSymmetric, field, int(r), int(c), A(r, c) - A(c, r), tol);
  return {};
}

/// Every |x_i| <= largest (ErrorOutOfRange); NaN passes (check_finite reports it).
template <class Derived>
[[nodiscard]] InputError check_range(const Eigen::DenseBase<Derived>& x, double largest, Field field) noexcept {
  constexpr bool matrix = Derived::ColsAtCompileTime != 1;  // a 1 x 1 mass matrix is still a matrix
  for (Eigen::Index r = 0; r < x.rows(); ++r)
    for (Eigen::Index c = 0; c < x.cols(); ++c)
      if (std::abs(x(r, c)) > largest)
        return make_error(Result::ErrorOutOfRange, field, int(r), matrix ? int(c) : -1, x(r, c), largest);
  return {};
}

/// Every limit x_i (> 0, check_positive) within [kMinLimit, largest].
template <class Derived>
[[nodiscard]] InputError check_limit_range(const Eigen::DenseBase<Derived>& x, double largest, Field field) noexcept {
  for (Eigen::Index i = 0; i < x.size(); ++i)
    if (x[i] < kMinLimit) return make_error(Result::ErrorOutOfRange, field, int(i), -1, x[i], kMinLimit);
  return check_range(x, largest, field);
}

/// Size and finiteness of a square matrix in one call.
template <class Derived>
[[nodiscard]] InputError check_matrix(const Eigen::DenseBase<Derived>& A, Eigen::Index n, Field field) noexcept {
  if (auto e = check_square(A, n, field); !e) return e;
  return check_finite(A, field);
}

/// Size and finiteness of a vector in one call.
template <class Derived>
[[nodiscard]] InputError check_vector(const Eigen::DenseBase<Derived>& x, Eigen::Index n, Field field) noexcept {
  if (auto e = check_size(x, n, field); !e) return e;
  return check_finite(x, field);
}

/// Size, finiteness and range of a vector in one call.
template <class Derived>
[[nodiscard]] InputError check_vector(const Eigen::DenseBase<Derived>& x, Eigen::Index n, double largest,
                                      Field field) noexcept {
  if (auto e = check_vector(x, n, field); !e) return e;
  return check_range(x, largest, field);
}

/// Size, finiteness and range of a square matrix in one call.
template <class Derived>
[[nodiscard]] InputError check_matrix(const Eigen::DenseBase<Derived>& A, Eigen::Index n, double largest,
                                      Field field) noexcept {
  if (auto e = check_matrix(A, n, field); !e) return e;
  return check_range(A, largest, field);
}

}  // namespace modalbrake
