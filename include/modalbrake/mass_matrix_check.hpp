#pragma once
/// The one test every planner applies to a mass matrix: size, finiteness, range
/// (kMaxInertia), symmetry, and smallest eigenvalue above kPositiveDefiniteTolerance
/// times the largest and above kMinInertia. Below that M counts as singular (its modal
/// coordinates, and the torque a joint-space stop needs, are not well defined to working
/// precision, or no real joint has so little inertia).
#include <algorithm>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "modalbrake/input_check.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake {

/// Smallest admissible eigenvalue of a mass matrix relative to its largest.
constexpr double kPositiveDefiniteTolerance = 1e-12;

template <int N>
class MassMatrixCheck {
 public:
  /// Allocates the factorisation workspaces for `dofs` joints. Not real-time safe.
  explicit MassMatrixCheck(Index dofs = (N == Dynamic ? 0 : N))
      : dofs_(checked_dofs<N>(dofs)), shifted_(dofs, dofs), llt_(dofs), eigen_(dofs) {}

  /// The report on `M` [kg m^2] as `field` (ErrorNotPositiveDefinite: the smallest
  /// eigenvalue as value, the larger of kMinInertia and the tolerance times the largest
  /// as bound). Real-time safe.
  [[nodiscard]] InputError check(const Matrix<N>& M, Field field) noexcept {
    if (dofs_ == 0) return make_error(Result::ErrorWrongSize, field, -1, -1, 0.0, 1.0);
    if (auto e = check_matrix(M, dofs_, kMaxInertia, field); !e) return e;
    if (auto e = check_symmetric(M, field); !e) return e;
    // The largest absolute row sum bounds the largest eigenvalue: where M less the bound
    // it gives has a Cholesky factor, the smallest eigenvalue is above the bound (the
    // eigenvalues decide only the rest, near or below it).
    const double row_sum = M.cwiseAbs().rowwise().sum().maxCoeff();
    shifted_ = M;
    shifted_.diagonal().array() -= std::max(kPositiveDefiniteTolerance * row_sum, kMinInertia);
    llt_.compute(shifted_);
    if (llt_.info() == Eigen::Success) return {};
    eigen_.compute(M, Eigen::EigenvaluesOnly);
    if (eigen_.info() != Eigen::Success) return make_error(Result::ErrorNumerical, field, -1, -1, 0.0, 0.0);
    const auto& m = eigen_.eigenvalues();  // ascending
    const double bound = std::max(kPositiveDefiniteTolerance * std::max(m[dofs_ - 1], 0.0), kMinInertia);
    if (!(m[0] > bound)) return make_error(Result::ErrorNotPositiveDefinite, field, 0, -1, m[0], bound);
    return {};
  }

 private:
  Index dofs_;
  Matrix<N> shifted_;
  Eigen::LLT<Matrix<N>> llt_;
  Eigen::SelfAdjointEigenSolver<Matrix<N>> eigen_;
};

}  // namespace modalbrake
