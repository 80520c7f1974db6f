#pragma once
/// Modal decoupling at the braking instant (paper Sec. 3.1, eq. 8):
/// M(q0) = Q diag(m) Q^T with Q orthogonal, m > 0, so that M ddq = tau~ becomes
/// m_i ddq_Q,i = tau_Q,i in the modal coordinates ddq_Q = Q^T ddq, tau_Q = Q^T tau~.
#include <Eigen/Eigenvalues>

#include "modalbrake/input_check.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake {

/// Smallest admissible eigenvalue relative to the largest: below it M counts as not
/// positive definite (its modal coordinates would not be well defined).
constexpr double kPositiveDefiniteTolerance = 1e-12;

template <int N>
class ModalDecomposition {
 public:
  using MatrixN = Matrix<N>;
  using VectorN = Vector<N>;

  /// Allocates the eigen-solver workspace for `dofs` joints. Not real-time safe.
  explicit ModalDecomposition(Index dofs = (N == Dynamic ? 0 : N))
      : solver_(checked_dofs<N>(dofs)), Q_(dofs, dofs), m_(dofs) {}

  /// Decomposes the symmetric positive-definite mass matrix `M` [kg m^2]. Modal masses
  /// `m()` come in ascending order; each column of `Q()` has its entry of largest
  /// magnitude positive, so the result is deterministic. Real-time safe.
  [[nodiscard]] InputError compute(const MatrixN& M) noexcept {
    const Index n = m_.size();
    if (n == 0) return make_error(Result::ErrorWrongSize, Field::M, -1, -1, 0.0, 1.0);
    if (auto e = check_matrix(M, n, Field::M); !e) return e;
    if (auto e = check_symmetric(M, Field::M); !e) return e;
    solver_.compute(M, Eigen::ComputeEigenvectors);
    if (solver_.info() != Eigen::Success) return make_error(Result::ErrorNumerical, Field::M, -1, -1, 0.0, 0.0);
    m_ = solver_.eigenvalues();
    Q_ = solver_.eigenvectors();
    const double threshold = kPositiveDefiniteTolerance * std::max(m_[n - 1], 0.0);
    if (!(m_[0] > threshold))
      return make_error(Result::ErrorNotPositiveDefinite, Field::M, 0, -1, m_[0], threshold);
    for (Index i = 0; i < n; ++i) {
      Index k;
      Q_.col(i).cwiseAbs().maxCoeff(&k);
      if (Q_(k, i) < 0.0) Q_.col(i) = -Q_.col(i);
    }
    return {};
  }

  [[nodiscard]] const MatrixN& Q() const noexcept { return Q_; }  ///< columns: modal directions
  [[nodiscard]] const VectorN& m() const noexcept { return m_; }  ///< modal masses [kg m^2]
  [[nodiscard]] Index dofs() const noexcept { return m_.size(); }

 private:
  Eigen::SelfAdjointEigenSolver<MatrixN> solver_;
  MatrixN Q_;
  VectorN m_;
};

}  // namespace modalbrake
