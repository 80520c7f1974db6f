#pragma once
/// Boxes inside a polytope: the two ways the core turns joint limits into modal limits.
///
/// Both work on `A b <= c` with `A >= 0` entrywise and `c > 0`, the form every
/// modal-limit question takes (docs/modal_limits.md): a symmetric modal box of half-widths `b`
/// maps into a joint box iff `|Q| b <= c`.
///
/// - `scale_box`: the largest uniform scaling `k L` of a given box `L` (paper Alg. 1
///   in closed form), `k = min(1, min_r c_r / (A L)_r)`.
/// - `MaxVolumeBox`: the box of maximal volume, `max sum_i log b_i` (Mansfeld et al.
///   2016), by a primal-dual interior-point method. Every iterate is strictly
///   feasible, so the result is a valid box even if the iteration limit is reached.
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "modalbrake/types.hpp"

namespace modalbrake {

/// The box k L with the largest k in (0, 1] such that A (k L) <= c, written to `b`.
/// Computed with L normalised by its largest entry, so that limits near the overflow
/// threshold ("no limit" written as 1e308) give the right box, not an overflowed 0.
/// Real-time safe.
template <class DerivedA, class DerivedC, class DerivedL, class DerivedB>
void scale_box(const Eigen::MatrixBase<DerivedA>& A, const Eigen::MatrixBase<DerivedC>& c,
               const Eigen::MatrixBase<DerivedL>& L, Eigen::MatrixBase<DerivedB>& b) noexcept {
  const double L_max = L.maxCoeff();
  double k = L_max;  // k times L / L_max; k = L_max is the unscaled box
  for (Index r = 0; r < A.rows(); ++r) {
    const double load = A.row(r).dot(L) / L_max;
    if (load > 0.0 && k * load > c[r]) k = c[r] / load;
  }
  b = (L / L_max) * k;
}

/// Settings of the interior-point method. The stop test is a certified duality gap:
/// at exit the log-volume sum log b is within `gap_tolerance` of the optimum.
struct MaxVolumeSettings {
  int max_iterations = 60;
  /// Fixed centring. On 3000 random 3-12 DoF problems (eigenvalues 1e-4..1e2, limits
  /// 1e-3..1e3) 0.01 took 10 iterations on average (at most 19) against 14 for 0.1, none
  /// stalled and none ended worse; Mehrotra's adaptive centring stalled on some of them.
  /// (With the start of `solve`: 8.6 iterations on 20000 such problems, none stalled.)
  double sigma = 0.01;
  double gap_tolerance = 1e-12;  ///< bound on log-volume below the optimum at exit
  double step_to_boundary = 0.99;
};

/// Volume-maximal box `max sum log b  s.t.  A b <= c` for up to `R` rows and `N`
/// variables (`R`, `N` fixed or dynamic; rows used per call may be fewer than `R`).
template <int N, int R>
class MaxVolumeBox {
 public:
  using VectorN = Vector<N>;
  using MatrixN = Matrix<N>;
  static constexpr int kMaxRows = (R == Eigen::Dynamic ? 4 * kMaxDynamicDofs : R);
  using VectorR = Eigen::Matrix<double, R, 1, Eigen::ColMajor, kMaxRows, 1>;
  using MatrixRN = Eigen::Matrix<double, R, N, Eigen::ColMajor, kMaxRows, max_rows<N, 1>>;

  /// Allocates the workspace for `max_rows` rows and `dofs` variables. Not real-time safe.
  MaxVolumeBox(Index max_rows, Index dofs, MaxVolumeSettings settings = {})
      : settings_(settings), A_(max_rows, checked_dofs<N>(dofs)), WA_(max_rows, dofs), c_(max_rows), s_(max_rows), lambda_(max_rows),
        ds_(max_rows), dlambda_(max_rows), w_(max_rows), d_(dofs), u_(dofs), du_(dofs), trial_(dofs),
        rhs_(dofs), H_(dofs, dofs), llt_(dofs) {}

  /// Row block the caller fills before `solve()`: `A()` (entries >= 0) and `c()` (> 0).
  MatrixRN& A() noexcept { return A_; }
  VectorR& c() noexcept { return c_; }

  /// Solves with the first `rows` rows of A and c into `b`. Returns the number of
  /// iterations (>= 0), or -1 if the data were not of the required form (a negative
  /// entry of A, a non-positive c, a variable no row bounds) or so badly scaled that the
  /// box is not representable (then `b` is unspecified). Real-time safe.
  int solve(Index rows, VectorN& b) noexcept {
    converged_ = false;
    const Index n = u_.size();
    auto A = A_.topRows(rows);
    auto c = c_.head(rows);
    if ((A.array() < 0.0).any() || !(c.array() > 0.0).all()) return -1;
    // Scale rows to c = 1 and columns to unit maximum: the optimum is invariant to
    // both, and the scaled problem is well conditioned whatever the units.
    for (Index r = 0; r < rows; ++r) A.row(r) /= c[r];
    d_ = A.colwise().maxCoeff().transpose();
    if (!d_.allFinite() || !(d_.array() > 0.0).all()) return -1;  // overflow, or an unbounded variable
    for (Index i = 0; i < n; ++i) A.col(i) /= d_[i];

    auto s = s_.head(rows);
    auto lambda = lambda_.head(rows);
    auto ds = ds_.head(rows);
    auto dlambda = dlambda_.head(rows);
    auto w = w_.head(rows);

    // Start at 90 % of the largest uniform box (0.5 took 10.2 iterations instead of 8.6).
    u_.setConstant(0.9 / (A.rowwise().sum().maxCoeff()));
    s.noalias() = -(A * u_);
    s.array() += 1.0;
    // Start on the central path's ray: lambda = t / s with t fitting A^T lambda = 1/u.
    lambda = s.cwiseInverse();
    rhs_.noalias() = A.transpose() * lambda;
    lambda *= (u_.cwiseProduct(rhs_)).cwiseInverse().mean();

    int it = 0;
    for (; it < settings_.max_iterations; ++it) {
      const double mu = lambda.dot(s) / double(rows);
      // The gap is at least the complementarity lambda^T s: its logarithms are only
      // worth evaluating once that is below the tolerance.
      if (mu * double(rows) < settings_.gap_tolerance) {
        rhs_.noalias() = A.transpose() * lambda;  // A^T lambda
        if (duality_gap(rhs_, mu * double(rows)) < settings_.gap_tolerance) {
          converged_ = true;
          break;
        }
      }

      // Newton step on  -1/u + A^T lambda = 0,  lambda s = sigma mu,  s = 1 - A u:
      // (diag(1/u^2) + A^T diag(lambda/s) A) du = 1/u - sigma mu A^T (1/s).
      w = lambda.cwiseQuotient(s);
      auto WA = WA_.topRows(rows);
      WA = w.asDiagonal() * A;
      H_.noalias() = A.transpose().lazyProduct(WA);  // coefficient-based: no temporary
      H_.diagonal() += u_.cwiseInverse().cwiseAbs2();
      w = s.cwiseInverse();
      rhs_.noalias() = A.transpose() * w;
      rhs_ = u_.cwiseInverse() - (settings_.sigma * mu) * rhs_;
      llt_.compute(H_);
      if (llt_.info() != Eigen::Success) break;  // keep the current (feasible) iterate
      du_ = llt_.solve(rhs_);
      if (!du_.allFinite()) break;
      ds.noalias() = -(A * du_);
      dlambda = ((settings_.sigma * mu) - lambda.array() * (s.array() + ds.array())) / s.array();

      double alpha_p = settings_.step_to_boundary * std::min(1.0 / settings_.step_to_boundary,
                                                             std::min(max_step(u_, du_), max_step(s, ds)));
      const double alpha_d = settings_.step_to_boundary * std::min(1.0 / settings_.step_to_boundary,
                                                                   max_step(lambda, dlambda));
      // Recompute the slack from u (not s + ds) so that s is the true distance to the
      // constraints; where rounding would put an iterate on the boundary, step back.
      bool inside = false;
      for (int halving = 0; halving < 40 && !inside; ++halving, alpha_p *= 0.5) {
        trial_ = u_ + alpha_p * du_;
        ds.noalias() = A * trial_;
        inside = (trial_.array() > 0.0).all() && (ds.array() < 1.0).all();
      }
      if (!inside) break;
      u_ = trial_;
      s.array() = 1.0 - ds.array();
      lambda += alpha_d * dlambda;
    }
    // Guarantee A u <= 1 exactly in floating point, then undo the column scaling.
    s.noalias() = A * u_;
    const double load = s.maxCoeff();
    if (load > 1.0) u_ /= load;
    b = u_.cwiseQuotient(d_);
    if (!b.allFinite() || !(b.array() > 0.0).all()) return -1;  // never hand out NaN or a zero box
    return it;
  }

  /// Whether the last `solve` ended on its certified gap (the log-volume within
  /// gap_tolerance of the optimum). False after max_iterations or a numerical stall
  /// (a failed Cholesky, a step that cannot stay inside): the box is then feasible but
  /// maybe smaller than the optimum.
  [[nodiscard]] bool converged() const noexcept { return converged_; }

 private:
  /// Certified gap f(u) - g(lambda) >= f(u) - f* of the scaled problem, with the dual
  /// function g(lambda) = sum log(A^T lambda) + n - sum lambda. With r = u (A^T lambda) - 1
  /// and lambda^T s = complementarity: gap = sum (r - log(1 + r)) + complementarity.
  /// It is quadratic in r, so an inexact dual still certifies a tight box.
  double duality_gap(const VectorN& At_lambda, double complementarity) const noexcept {
    double gap = complementarity;
    for (Index i = 0; i < u_.size(); ++i) {
      const double r = u_[i] * At_lambda[i] - 1.0;
      if (!(r > -1.0)) return 1e300;
      gap += r - std::log1p(r);
    }
    return gap;
  }

  /// Largest alpha with x + alpha dx >= 0 (infinity if dx >= 0).
  template <class X, class DX>
  static double max_step(const X& x, const DX& dx) noexcept {
    double alpha = 1e300;
    for (Index i = 0; i < x.size(); ++i)
      if (dx[i] < 0.0) alpha = std::min(alpha, -x[i] / dx[i]);
    return alpha;
  }

  MaxVolumeSettings settings_;
  bool converged_ = false;
  MatrixRN A_, WA_;  // rows of the problem; the same rows weighted by lambda / s
  VectorR c_, s_, lambda_, ds_, dlambda_, w_;
  VectorN d_, u_, du_, trial_, rhs_;
  MatrixN H_;
  Eigen::LLT<MatrixN> llt_;
};

}  // namespace modalbrake
