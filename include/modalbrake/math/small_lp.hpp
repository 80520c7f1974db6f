#pragma once
/// A dense simplex for the small linear programs of the critical-joint stop
/// (critical_stop.hpp): maximise c'x subject to A x <= b and x >= 0, with a few tens of
/// rows and at most a few tens of columns.
///
/// Where c <= 0 the origin's reduced costs are already optimal, and a dual simplex from
/// there pivots about once per binding row (the critical-joint stop sets its LPs up so;
/// the closest-point LP's origin is the box corner nearest the wanted point). Otherwise a two-phase tableau
/// simplex with one auxiliary variable for phase 1 (the textbook "initialise by the most
/// violated row" start). Both break ties by variable index, and after m + n pivots (far
/// more than a solve takes unless degenerate pivots cycle) both choose by Bland's rule:
/// the lowest-indexed eligible variable, which cannot cycle. The tableau is allocated
/// once, for the largest problem, so solving allocates nothing; the pivot count is
/// capped so that a solve has a bounded worst case.
/// Rows should be scaled to comparable magnitudes (the tolerance is absolute).
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

namespace modalbrake {

enum class LpStatus { Optimal, Infeasible, Unbounded, IterationLimit };

class SmallLp {
 public:
  /// Tolerance on reduced costs, pivots and feasibility (rows scaled to about 1).
  static constexpr double kEpsilon = 1e-11;

  /// Allocates for up to `max_rows` rows and `max_cols` columns. Not real-time safe.
  SmallLp(Eigen::Index max_rows, Eigen::Index max_cols, int max_pivots = 400)
      : D_(max_rows + 2, padded(max_cols + 2)), basis_(max_rows), nonbasis_(max_cols + 1), x_(max_cols),
        max_rows_(max_rows), max_cols_(max_cols), max_pivots_(max_pivots), limit_(max_pivots) {}

  /// Starts a problem of `rows` x `cols` (all coefficients, bounds and costs zero).
  /// Returns false if it does not fit. Real-time safe.
  bool reset(Eigen::Index rows, Eigen::Index cols) noexcept {
    if (rows > max_rows_ || cols > max_cols_ || rows < 0 || cols < 0) return false;
    m_ = rows;
    n_ = cols;
    D_.topRows(m_ + 2).setZero();  // whole rows, one contiguous block: faster than the corner
    return true;
  }

  /// Shrinks the problem to its first `rows` rows (at most those of reset()), before any
  /// cost is set. The two rows after them become the cost rows and are cleared; a solve
  /// reads no row past those. Real-time safe.
  void keep_rows(Eigen::Index rows) noexcept {
    rows = std::clamp<Eigen::Index>(rows, 0, m_);
    D_.middleRows(rows, 2).setZero();
    m_ = rows;
  }

  /// Row i of A (contiguous, `cols` entries), coefficient A(i, j), bound b(i) and cost
  /// c(j) of the current problem.
  double* row(Eigen::Index i) noexcept { return &D_(i, 0); }
  double& a(Eigen::Index i, Eigen::Index j) noexcept { return D_(i, j); }
  double& b(Eigen::Index i) noexcept { return D_(i, n_ + 1); }
  double& c(Eigen::Index j) noexcept { return cost_(j); }

  /// Solves max c'x, A x <= b, x >= 0, with at most `max_pivots` pivots (and at most
  /// the constructor's). Real-time safe. The solution is x() (valid only for Optimal),
  /// the objective objective().
  LpStatus solve(int max_pivots) noexcept {
    limit_ = std::min(max_pivots, max_pivots_);
    return run();
  }
  LpStatus solve() noexcept { return solve(max_pivots_); }

  [[nodiscard]] const Eigen::VectorXd& x() const noexcept { return x_; }
  [[nodiscard]] double objective() const noexcept { return D_(m_, n_ + 1); }
  [[nodiscard]] int pivots() const noexcept { return pivots_; }

 private:
  LpStatus run() noexcept {
    const Eigen::Index m = m_, n = n_;
    for (Eigen::Index i = 0; i < m; ++i) basis_[i] = int(n + i);
    for (Eigen::Index j = 0; j < n; ++j) {
      nonbasis_[j] = int(j);
      D_(m, j) = -D_(m, j);  // c was stored in row m by c()
    }
    nonbasis_[n] = -1;
    pivots_ = 0;
    bool dual_feasible = true;  // c <= 0: the origin's reduced costs are optimal
    for (Eigen::Index j = 0; j < n; ++j) dual_feasible &= D_(m, j) >= 0.0;
    rows_ = dual_feasible ? m + 1 : m + 2;  // the dual simplex has no phase-1 row
    if (dual_feasible) return dual_simplex();  // (no auxiliary variable: its column stays zero)
    for (Eigen::Index i = 0; i < m; ++i) D_(i, n) = -1.0;  // the auxiliary variable of phase 1
    D_(m + 1, n) = 1.0;
    Eigen::Index r = 0;
    for (Eigen::Index i = 1; i < m; ++i)
      if (D_(i, n + 1) < D_(r, n + 1)) r = i;
    if (m > 0 && D_(r, n + 1) < -kEpsilon) {
      pivot(r, n);
      const LpStatus phase1 = simplex(2);
      if (phase1 == LpStatus::IterationLimit) return phase1;
      if (phase1 != LpStatus::Optimal || D_(m + 1, n + 1) < -kEpsilon) return LpStatus::Infeasible;
      for (Eigen::Index i = 0; i < m; ++i) {
        if (basis_[i] != -1) continue;  // drive the auxiliary variable out of the basis
        Eigen::Index s = 0;
        for (Eigen::Index j = 1; j <= n; ++j)
          if (less(D_(i, j), nonbasis_[j], D_(i, s), nonbasis_[s])) s = j;
        pivot(i, s);
      }
    }
    const LpStatus phase2 = simplex(1);
    read_x();
    return phase2;
  }

  /// `cols` rounded up to a multiple of four doubles (aligned row starts).
  static constexpr Eigen::Index padded(Eigen::Index cols) noexcept { return (cols + 3) / 4 * 4; }

  /// The cost row lives in D_(m, :) while the problem is set up.
  double& cost_(Eigen::Index j) noexcept { return D_(m_, j); }

  static bool less(double v, int i, double w, int k) noexcept { return v < w || (v == w && i < k); }

  /// Whether the solve has pivoted long enough to choose by Bland's rule from now on.
  [[nodiscard]] bool by_bland() const noexcept { return pivots_ > m_ + n_; }

  void pivot(Eigen::Index r, Eigen::Index s) noexcept {
    // The problem's columns padded to whole SIMD widths (the padding stays zero).
    const Eigen::Index rows = rows_, width = padded(n_ + 2);
    const double inv = 1.0 / D_(r, s);
    double* pivot_row = &D_(r, 0);  // row-major: rows are contiguous
    for (Eigen::Index i = 0; i < rows; ++i) {
      double* row = &D_(i, 0);
      if (i == r) continue;
      if (std::abs(row[s]) <= kEpsilon) {
        row[s] *= -inv;
        continue;
      }
      const double f = row[s] * inv;
      for (Eigen::Index j = 0; j < width; ++j) row[j] -= f * pivot_row[j];
      row[s] = (pivot_row[s] * f) * -inv;
    }
    for (Eigen::Index j = 0; j < width; ++j) pivot_row[j] *= inv;
    D_(r, s) = inv;
    std::swap(basis_[r], nonbasis_[s]);
    ++pivots_;
  }

  void read_x() noexcept {
    x_.head(n_).setZero();
    for (Eigen::Index i = 0; i < m_; ++i)
      if (basis_[i] >= 0 && basis_[i] < n_) x_[basis_[i]] = D_(i, n_ + 1);
  }

  /// The dual simplex from the origin, whose reduced costs are already optimal (c <= 0):
  /// each pivot takes the most violated row out of the basis and keeps the reduced costs
  /// optimal, so it pivots about once per binding row and needs no phase 1.
  LpStatus dual_simplex() noexcept {
    const Eigen::Index m = m_, n = n_;
    for (;;) {
      const bool bland = by_bland();
      Eigen::Index r = -1;
      for (Eigen::Index i = 0; i < m; ++i) {
        if (!(D_(i, n + 1) < -kEpsilon)) continue;
        if (r == -1 || (bland ? basis_[i] < basis_[r] : D_(i, n + 1) < D_(r, n + 1))) r = i;
      }
      if (r == -1) break;
      // Entering: the smallest ratio of reduced cost to -D(r, j) over D(r, j) < 0.
      Eigen::Index s = -1;
      for (Eigen::Index j = 0; j < n; ++j) {
        if (D_(r, j) >= -kEpsilon) continue;
        if (s == -1) {
          s = j;
          continue;
        }
        // D(m, j) / -D(r, j) against D(m, s) / -D(r, s), both denominators positive.
        const double ratio = -D_(m, j) * D_(r, s), best = -D_(m, s) * D_(r, j);
        if (ratio < best || (ratio == best && nonbasis_[j] < nonbasis_[s])) s = j;
      }
      if (s == -1) return LpStatus::Infeasible;
      if (pivots_ >= limit_) return LpStatus::IterationLimit;
      pivot(r, s);
    }
    read_x();
    return LpStatus::Optimal;
  }

  LpStatus simplex(int phase) noexcept {
    const Eigen::Index m = m_, n = n_, x = m + phase - 1;
    for (;;) {
      const bool bland = by_bland();
      Eigen::Index s = -1;
      for (Eigen::Index j = 0; j <= n; ++j) {
        if (nonbasis_[j] == -phase) continue;  // phase 2 never brings the auxiliary back
        if (bland && !(D_(x, j) < -kEpsilon)) continue;
        if (s == -1 || (bland ? nonbasis_[j] < nonbasis_[s] : less(D_(x, j), nonbasis_[j], D_(x, s), nonbasis_[s])))
          s = j;
      }
      if (s == -1 || D_(x, s) >= -kEpsilon) return LpStatus::Optimal;
      Eigen::Index r = -1;
      for (Eigen::Index i = 0; i < m; ++i) {
        if (D_(i, s) <= kEpsilon) continue;
        if (r == -1) {
          r = i;
          continue;
        }
        // D(i, n+1) / D(i, s) against D(r, n+1) / D(r, s), both pivots positive.
        const double ratio = D_(i, n + 1) * D_(r, s), best = D_(r, n + 1) * D_(i, s);
        if (ratio < best || (ratio == best && basis_[i] < basis_[r])) r = i;
      }
      if (r == -1) return LpStatus::Unbounded;
      if (pivots_ >= limit_) return LpStatus::IterationLimit;
      pivot(r, s);
    }
  }

  // Row-major: a pivot updates whole rows. Rows padded to a multiple of four doubles
  // (aligned row starts: 5 % faster on the critical-joint stop's LPs).
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> D_;  // tableau: rows 0..m-1 constraints, m cost, m+1 phase-1 cost
  Eigen::VectorXi basis_, nonbasis_;
  Eigen::VectorXd x_;
  Eigen::Index max_rows_, max_cols_, m_ = 0, n_ = 0, rows_ = 0;  // rows_: the tableau rows pivots update
  int max_pivots_, limit_, pivots_ = 0;  // limit_: this solve's cap (solve())
};

}  // namespace modalbrake
