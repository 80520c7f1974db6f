#pragma once
// Seeded random inputs shared by the C++ tests. The count and seed come from the
// command line (--count=N --seed=S) or MODALBRAKE_TEST_COUNT / MODALBRAKE_TEST_SEED.
#include <cmath>
#include <random>

#include <Eigen/Core>
#include <Eigen/QR>

#include "modalbrake/brake_io.hpp"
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

/// A random state at a braking trigger: SPD M, symmetric Mdot, dq within the velocity
/// limits, a small ddq whose torque M ddq fits half the compensated torque box.
struct RandomState {
  Eigen::MatrixXd M, Mdot;
  Eigen::VectorXd q, dq, ddq, n;
  JointLimits<Eigen::Dynamic> L{0};
};

inline RandomState random_state(std::mt19937& rng, int dofs) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  RandomState c;
  c.M = random_spd(rng, dofs);
  c.L = random_limits(rng, dofs);
  c.Mdot = Eigen::MatrixXd(dofs, dofs);
  for (int i = 0; i < c.Mdot.size(); ++i) c.Mdot(i) = u(rng);
  c.Mdot = 0.5 * (c.Mdot + c.Mdot.transpose());
  c.q = Eigen::VectorXd(dofs);
  c.dq = Eigen::VectorXd(dofs);
  c.ddq = Eigen::VectorXd(dofs);
  c.n = Eigen::VectorXd(dofs);
  for (int j = 0; j < dofs; ++j) {
    c.q[j] = 0.5 * (c.L.q_min[j] + c.L.q_max[j]) + 0.4 * u(rng) * (c.L.q_max[j] - c.L.q_min[j]);
    c.dq[j] = u(rng) * c.L.dq_max[j];
    c.ddq[j] = 0.05 * u(rng) * c.L.ddq_max[j];
    c.n[j] = 0.3 * u(rng) * c.L.tau_max[j];
  }
  const Eigen::VectorXd tau = c.M * c.ddq;
  double k = 1.0;
  for (int j = 0; j < dofs; ++j) {
    const double room = tau[j] > 0 ? c.L.tau_max[j] - c.n[j] : c.L.tau_min[j] - c.n[j];
    if (tau[j] != 0.0) k = std::min(k, 0.5 * room / tau[j]);
  }
  c.ddq *= k;
  return c;
}

/// The trigger state of a random state, as the planners take it.
inline BrakeInput<Eigen::Dynamic> trigger_input(const RandomState& s) {
  BrakeInput<Eigen::Dynamic> in(s.M.rows());
  in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
  return in;
}

/// The Panda's limits on joints 1, 2 and 4 (Limits.panda, python/modalbrake/limits.py),
/// in the actuator torque's interface unless `torque_interface` says otherwise.
inline JointLimits<Eigen::Dynamic> panda3_limits(TorqueInterface torque_interface = TorqueInterface::Actuator) {
  JointLimits<Eigen::Dynamic> L(3);
  L.q_min << -2.8973, -1.7628, -3.0718;
  L.q_max << 2.8973, 1.7628, -0.0698;
  L.dq_max.setConstant(2.175);
  L.ddq_max << 15, 7.5, 12.5;
  L.dddq_max << 7500, 3750, 6250;
  L.tau_min.setConstant(-87);
  L.tau_max.setConstant(87);
  L.dtau_max.setConstant(1000);
  L.torque_interface = torque_interface;
  return L;
}

}  // namespace modalbrake::test
