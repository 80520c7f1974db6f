#pragma once
// Seeded random inputs shared by the C++ tests. The count and seed come from the
// command line (--count=N --seed=S) or MODALBRAKE_TEST_COUNT / MODALBRAKE_TEST_SEED.
#include <cmath>
#include <random>

#include <Eigen/Core>
#include <Eigen/QR>

#include "modalbrake/limits.hpp"

namespace modalbrake::test {

struct Options {
  int count = 2000;
  unsigned seed = 42;
};
Options& options();

inline Eigen::MatrixXd random_orthogonal(std::mt19937& rng, int n) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < A.size(); ++i) A(i) = normal(rng);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
  return qr.householderQ();
}

/// Random SPD matrix with eigenvalues log-uniform in [1e-2, 1e1] kg m^2 (Panda-like spread).
inline Eigen::MatrixXd random_spd(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> u(std::log(1e-2), std::log(1e1));
  Eigen::MatrixXd R = random_orthogonal(rng, n);
  Eigen::VectorXd e(n);
  for (int i = 0; i < n; ++i) e[i] = std::exp(u(rng));
  Eigen::MatrixXd M = R * e.asDiagonal() * R.transpose();
  return 0.5 * (M + M.transpose());
}

/// Random limits mixing large and small joints, e.g. torque 87 / 12 Nm as on the Panda.
inline JointLimits<Eigen::Dynamic> random_limits(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  JointLimits<Eigen::Dynamic> L(n);
  for (int j = 0; j < n; ++j) {
    L.q_max[j] = 1.0 + 2.0 * u(rng);
    L.q_min[j] = -1.0 - 2.0 * u(rng);
    L.dq_max[j] = 1.0 + 2.0 * u(rng);
    L.ddq_max[j] = 5.0 + 15.0 * u(rng);
    L.dddq_max[j] = 500.0 * L.ddq_max[j] * (0.5 + u(rng));
    L.tau_max[j] = u(rng) < 0.5 ? 87.0 : 12.0;
    L.tau_min[j] = -L.tau_max[j] * (0.5 + u(rng));
    L.dtau_max[j] = 200.0 + 1000.0 * u(rng);
  }
  return L;
}

}  // namespace modalbrake::test
