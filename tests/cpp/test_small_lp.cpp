// The small dense simplex (small_lp.hpp): optimal solutions, from the two-phase simplex
// and from the dual simplex (c <= 0), are feasible and match the optimum of the dual LP
// (strong duality), infeasible and unbounded problems are told
// apart, a degenerate problem on which the largest-coefficient rule cycles is solved, rows
// dropped by keep_rows are gone, and a problem larger than the workspace is refused.
#include <gtest/gtest.h>

#include <random>

#include "modalbrake/math/small_lp.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

/// max c'x, A x <= b, x >= 0 into `lp`.
LpStatus solve(SmallLp& lp, const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& c) {
  EXPECT_TRUE(lp.reset(A.rows(), A.cols()));
  for (Index i = 0; i < A.rows(); ++i) {
    for (Index j = 0; j < A.cols(); ++j) lp.a(i, j) = A(i, j);
    lp.b(i) = b[i];
  }
  for (Index j = 0; j < A.cols(); ++j) lp.c(j) = c[j];
  return lp.solve();
}

/// Solves LP k in `primal`: optimal, feasible, its objective c'x, and equal to the optimum
/// of its dual (min b'y, A'y >= c, y >= 0, i.e. max -b'y, -A'y <= -c) solved in `dual`.
void expect_optimal_as_its_dual(SmallLp& primal, SmallLp& dual, const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                const Eigen::VectorXd& c, int k) {
  ASSERT_EQ(solve(primal, A, b, c), LpStatus::Optimal) << "LP " << k;
  const Eigen::VectorXd x = primal.x().head(A.cols());
  EXPECT_GE(x.minCoeff(), -1e-9);
  EXPECT_LE((A * x - b).maxCoeff(), 1e-9 * (1.0 + b.cwiseAbs().maxCoeff()));
  EXPECT_NEAR(c.dot(x), primal.objective(), 1e-9 * (1.0 + std::abs(primal.objective())));
  ASSERT_EQ(solve(dual, -A.transpose(), -c, -b), LpStatus::Optimal) << "dual of LP " << k;
  EXPECT_NEAR(primal.objective(), -dual.objective(), 1e-8 * (1.0 + std::abs(primal.objective()))) << "LP " << k;
}

TEST(SmallLp, RandomLpsMeetTheirDualsOptimum) {
  std::mt19937 rng(options().seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  SmallLp primal(40, 12), dual(12, 40);
  for (int k = 0; k < std::max(200, options().count / 10); ++k) {
    const int n = 1 + k % 12, m = n + int(u(rng) * 28);
    // Feasible (b = A x0 + slack, x0 >= 0) and bounded (the last n rows: x <= 1 + u).
    Eigen::MatrixXd A(m, n);
    for (int i = 0; i < A.size(); ++i) A(i) = normal(rng);
    A.bottomRows(n).setIdentity();
    Eigen::VectorXd x0(n), c(n), b(m);
    for (int j = 0; j < n; ++j) x0[j] = u(rng), c[j] = normal(rng);
    for (int i = 0; i < m; ++i) b[i] = A.row(i).dot(x0) + u(rng);
    expect_optimal_as_its_dual(primal, dual, A, b, c, k);
  }
}

// c <= 0 takes the dual simplex from the origin (what the critical-joint stop's LPs use).
TEST(SmallLp, DualSimplexFromTheOriginMeetsTheDualsOptimum) {
  std::mt19937 rng(options().seed + 1);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  SmallLp primal(40, 12), dual(12, 40);
  int binding = 0;
  for (int k = 0; k < std::max(200, options().count / 10); ++k) {
    const int n = 1 + k % 12, m = n + int(u(rng) * 28);
    Eigen::MatrixXd A(m, n);
    for (int i = 0; i < A.size(); ++i) A(i) = normal(rng);
    Eigen::VectorXd x0(n), c(n), b(m);
    for (int j = 0; j < n; ++j) x0[j] = 0.5 * u(rng), c[j] = -std::abs(normal(rng));
    for (int i = 0; i < m; ++i) b[i] = A.row(i).dot(x0) + 0.1 * u(rng);  // the origin is often infeasible
    binding += (b.array() < 0.0).any();
    expect_optimal_as_its_dual(primal, dual, A, b, c, k);  // the dual (-c >= 0) starts feasible: the primal simplex
  }
  EXPECT_GT(binding, 100);  // most LPs had to pivot
}

// Rows written past keep_rows(k) are gone: the LP is the one of the first k rows, even
// where a dropped row would have bound (x_0 <= 0.1 against the kept x_0 <= 1).
TEST(SmallLp, KeepRowsSolvesTheLpOfTheFirstRows) {
  SmallLp lp(4, 2);
  ASSERT_TRUE(lp.reset(4, 2));
  const double rows[4][3] = {{1.0, 0.0, 1.0}, {0.0, 1.0, 2.0}, {1.0, 0.0, 0.1}, {1.0, 1.0, 0.5}};
  for (int i = 0; i < 4; ++i) {
    lp.a(i, 0) = rows[i][0];
    lp.a(i, 1) = rows[i][1];
    lp.b(i) = rows[i][2];
  }
  lp.keep_rows(2);
  lp.c(0) = 1.0;
  lp.c(1) = 1.0;
  ASSERT_EQ(lp.solve(), LpStatus::Optimal);
  EXPECT_NEAR(lp.x()[0], 1.0, 1e-12);
  EXPECT_NEAR(lp.x()[1], 2.0, 1e-12);
  EXPECT_NEAR(lp.objective(), 3.0, 1e-12);
}

TEST(SmallLp, ACyclingExampleIsSolved) {
  // Chvatal, Linear Programming (1983), ch. 3: the largest-coefficient rule with ties to
  // the lowest index cycles here through six degenerate bases; Bland's rule, taken after
  // m + n pivots, ends at the optimum 1 at x = (1, 0, 1, 0).
  Eigen::MatrixXd A(3, 4);
  A << 0.5, -5.5, -2.5, 9.0, 0.5, -1.5, -0.5, 1.0, 1.0, 0.0, 0.0, 0.0;
  const Eigen::VectorXd b = (Eigen::VectorXd(3) << 0.0, 0.0, 1.0).finished();
  const Eigen::VectorXd c = (Eigen::VectorXd(4) << 10.0, -57.0, -9.0, -24.0).finished();
  SmallLp lp(3, 4, 400), dual(4, 3, 400);
  expect_optimal_as_its_dual(lp, dual, A, b, c, 0);
  EXPECT_NEAR(lp.objective(), 1.0, 1e-12);
  EXPECT_LT(lp.pivots(), 20);
}

TEST(SmallLp, InfeasibleAndUnboundedAreToldApart) {
  SmallLp lp(4, 4);
  Eigen::MatrixXd A(2, 2);
  A << 1, 1, -1, -1;  // x1 + x2 <= 1 and x1 + x2 >= 2
  EXPECT_EQ(solve(lp, A, Eigen::Vector2d(1, -2), Eigen::Vector2d(1, 0)), LpStatus::Infeasible);
  EXPECT_EQ(solve(lp, A, Eigen::Vector2d(1, -2), Eigen::Vector2d(-1, 0)), LpStatus::Infeasible);  // the dual simplex
  A << 1, -1, 0, -1;  // x1 - x2 <= 1, x2 >= 0.5: x1 grows with x2
  EXPECT_EQ(solve(lp, A, Eigen::Vector2d(1, -0.5), Eigen::Vector2d(1, 0)), LpStatus::Unbounded);
  EXPECT_EQ(solve(lp, A, Eigen::Vector2d(1, -0.5), Eigen::Vector2d(-1, -1)), LpStatus::Optimal);
  EXPECT_NEAR(lp.objective(), -0.5, 1e-12);  // x = (0, 0.5)
  EXPECT_FALSE(lp.reset(5, 2));
  EXPECT_FALSE(lp.reset(2, 5));
}

}  // namespace
}  // namespace modalbrake::test
