#pragma once
/// Modal decoupling at the braking instant (paper Sec. 3.1, eq. 8):
/// M(q0) = Q diag(m) Q^T with Q orthogonal, m > 0, so that M ddq = tau~ becomes
/// m_i ddq_Q,i = tau_Q,i in the modal coordinates ddq_Q = Q^T ddq, tau_Q = Q^T tau~.
#include <Eigen/Eigenvalues>

#include "modalbrake/mass_matrix_check.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake {

template <int N>
class ModalDecomposition {
 public:
  using MatrixN = Matrix<N>;
  using VectorN = Vector<N>;

  /// Allocates the eigen-solver workspace for `dofs` joints. Not real-time safe.
  explicit ModalDecomposition(Index dofs = (N == Dynamic ? 0 : N))
      : check_(dofs), solver_(dofs), Q_(dofs, dofs), m_(dofs) {}

  /// Decomposes the symmetric positive-definite mass matrix `M` [kg m^2], refused as
  /// every planner refuses one (MassMatrixCheck). Modal masses `m()` come in ascending
  /// order; each column of `Q()` has its entry of largest magnitude positive, so the
  /// result is deterministic. Real-time safe.
  [[nodiscard]] InputError compute(const MatrixN& M) noexcept {
    const Index n = m_.size();
    if (auto e = check_.check(M, Field::M); !e) return e;
    solver_.compute(M, Eigen::ComputeEigenvectors);
    if (solver_.info() != Eigen::Success) return make_error(Result::ErrorNumerical, Field::M, -1, -1, 0.0, 0.0);
    m_ = solver_.eigenvalues();
    Q_ = solver_.eigenvectors();
    if (!(m_[0] > 0.0))  // rounding only: the check put it above the tolerance
      return make_error(Result::ErrorNumerical, Field::M, 0, -1, m_[0], 0.0);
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
  MassMatrixCheck<N> check_;
  Eigen::SelfAdjointEigenSolver<MatrixN> solver_;
  MatrixN Q_;
  VectorN m_;
};

}  // namespace modalbrake
