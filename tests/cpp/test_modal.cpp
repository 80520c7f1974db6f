// Modal decomposition: reconstruction, orthogonality, ordering, deterministic signs.
#include <gtest/gtest.h>

#include "modalbrake/instantiations.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

TEST(ModalDecomposition, ReconstructsOrthogonalSortedDeterministic) {
  std::mt19937 rng(options().seed);
  for (int trial = 0; trial < options().count; ++trial) {
    const int n = 1 + trial % 10;
    const Eigen::MatrixXd M = random_spd(rng, n);
    ModalDecomposition<Dynamic> modal(n);
    ASSERT_TRUE(modal.compute(M).ok());
    const auto& Q = modal.Q();
    const auto& m = modal.m();
    EXPECT_LT((Q * m.asDiagonal() * Q.transpose() - M).norm(), 1e-13 * M.norm());
    EXPECT_LT((Q.transpose() * Q - Eigen::MatrixXd::Identity(n, n)).norm(), 1e-13);
    for (int i = 1; i < n; ++i) EXPECT_LE(m[i - 1], m[i]);
    for (int i = 0; i < n; ++i) {
      Eigen::Index k;
      Q.col(i).cwiseAbs().maxCoeff(&k);
      EXPECT_GT(Q(k, i), 0.0);
    }
  }
}

}  // namespace
}  // namespace modalbrake::test
