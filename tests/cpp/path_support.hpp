#pragma once
// Random curved joint paths for the path-stop tests: q_j(s) = c_j + alpha_j s +
// beta_j sin(omega_j s + phi_j), known exactly with its derivatives, sampled into a
// JointPath; and the check of a planned stop against every limit with the robot model.
#include <algorithm>
#include <cmath>
#include <random>

#include "modalbrake/path/path_plan.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/model/robot_model.hpp"

namespace modalbrake::test {

struct CurvedPath {
  Eigen::VectorXd c, alpha, beta, omega, phi;
  double length = 2.0;

  void at(double s, Eigen::VectorXd& q, Eigen::VectorXd& dq, Eigen::VectorXd& ddq) const {
    const Eigen::ArrayXd arg = omega.array() * s + phi.array();
    q = c.array() + alpha.array() * s + beta.array() * arg.sin();
    dq = alpha.array() + beta.array() * omega.array() * arg.cos();
    ddq = -beta.array() * omega.array().square() * arg.sin();
  }

  template <int N>
  JointPath<N> sampled(int samples) const {
    JointPath<N> p(c.size());
    p.samples = samples;
    Eigen::VectorXd q, dq, ddq;
    for (int i = 0; i < samples; ++i) {
      p.s[i] = length * double(i) / double(samples - 1);
      at(p.s[i], q, dq, ddq);
      p.q[i] = q;
      p.dq[i] = dq;
      p.ddq[i] = ddq;
    }
    return p;
  }
};

/// A path with |q'| about 1 rad per path unit and curvature up to about 1.
inline CurvedPath random_curved_path(std::mt19937& rng, int dofs) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  CurvedPath p;
  p.c = p.alpha = p.beta = p.omega = p.phi = Eigen::VectorXd(dofs);
  for (int j = 0; j < dofs; ++j) {
    p.c[j] = 0.3 * u(rng);
    p.alpha[j] = u(rng) / std::sqrt(double(dofs));
    p.beta[j] = 0.3 * u(rng);
    p.omega[j] = 1.5 + u(rng);
    p.phi[j] = 3.0 * u(rng);
  }
  return p;
}

/// Largest ratios to their limits along `plan`, with `model` at the sampled states.
struct LimitRatios {
  double speed = 0.0, acceleration = 0.0, jerk = 0.0, torque = 0.0, torque_rate = 0.0;
};

/// Samples `plan` every `dt` and measures each limited quantity with `model` (the torque
/// rate by its derivatives; gravity's rate, for TorqueInterface::WithoutGravity, by a
/// central difference).
template <class Plan, class Model>
LimitRatios measure(const Plan& plan, Model& model, const JointLimits<Dynamic>& L, double dt) {
  const Index n = L.dofs();
  LimitRatios r;
  BrakeSample<Dynamic> x(n), y(n);
  ModelState<Dynamic> at(n), g_plus(n), g_minus(n);
  const Vector<Dynamic> zero = Vector<Dynamic>::Zero(n);
  for (double t = 0.0; t <= plan.duration + dt; t += dt) {
    plan.sample(t, x);
    EXPECT_TRUE(model.dynamics(x.q, x.dq, at).ok());
    Vector<Dynamic> inertial = at.M * x.ddq;
    Vector<Dynamic> inertial_rate = at.M * x.dddq + at.Mdot * x.ddq;
    Vector<Dynamic> tau = inertial + at.n;
    Vector<Dynamic> rate = inertial_rate + at.dn_dq_dq + at.dn_dv * x.ddq;
    if (L.torque_interface == TorqueInterface::Compensated) {
      tau = inertial;
      rate = inertial_rate;
    } else if (L.torque_interface == TorqueInterface::WithoutGravity) {
      const double h = 1e-6, back = std::min(h, t);  // one-sided at the trigger
      plan.sample(t + h, y);
      EXPECT_TRUE(model.dynamics(y.q, zero, g_plus).ok());
      plan.sample(t - back, y);
      EXPECT_TRUE(model.dynamics(y.q, zero, g_minus).ok());
      rate -= (g_plus.n - g_minus.n) / (h + back);
    }
    for (Index j = 0; j < n; ++j) {
      r.speed = std::max(r.speed, std::abs(x.dq[j]) / L.dq_max[j]);
      r.acceleration = std::max(r.acceleration, std::abs(x.ddq[j]) / L.ddq_max[j]);
      r.jerk = std::max(r.jerk, std::abs(x.dddq[j]) / L.dddq_max[j]);
      r.torque = std::max({r.torque, tau[j] / L.tau_max[j], tau[j] / L.tau_min[j]});
      r.torque_rate = std::max(r.torque_rate, std::abs(rate[j]) / L.dtau_max[j]);
    }
  }
  return r;
}

}  // namespace modalbrake::test
