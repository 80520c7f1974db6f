#pragma once
// An analytic robot model for the core's tests (Eigen only): M(q) = M0 + sum_j cos(q_j) S_j
// with small rank-one S_j (SPD for every q), n = g sin(q) + c dq^2 per joint (a few Nm, so
// the torque bounds of test_support.hpp's random limits keep room around it). Its
// derivatives are exact, so the model pass sees a robot whose M and n change along the stop.
#include <cmath>
#include <random>

#include "modalbrake/input_check.hpp"
#include "modalbrake/model/robot_model.hpp"

namespace modalbrake::test {

template <int N>
class ToyModel final : public RobotModel<N> {
 public:
  /// M0 SPD with smallest eigenvalue `lowest`; each S_j of norm lowest / (2 dofs).
  ToyModel(const Matrix<N>& M0, double lowest, std::mt19937& rng) : M0_(M0), g_(M0.rows()), c_(M0.rows()) {
    const Index n = M0.rows();
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (Index j = 0; j < n; ++j) {
      Vector<N> e(n);
      for (Index i = 0; i < n; ++i) e[i] = u(rng);
      e.normalize();
      S_[j] = (lowest / (2.0 * double(n))) * e * e.transpose();
      g_[j] = 2.0 * u(rng);
      c_[j] = 0.2 * u(rng);
    }
  }

  [[nodiscard]] Index dofs() const noexcept override { return M0_.rows(); }

  [[nodiscard]] InputError dynamics(const Vector<N>& q, const Vector<N>& dq, ModelState<N>& out) noexcept override {
    if (auto e = check_vector(q, dofs(), Field::q); !e) return e;
    if (auto e = check_vector(dq, dofs(), Field::dq); !e) return e;
    out.M = M0_;
    out.Mdot.setZero();
    out.dn_dv.setZero();
    for (Index j = 0; j < dofs(); ++j) {
      out.M += std::cos(q[j]) * S_[j];
      out.Mdot -= (std::sin(q[j]) * dq[j]) * S_[j];
      out.n[j] = g_[j] * std::sin(q[j]) + c_[j] * dq[j] * dq[j];
      out.dn_dq_dq[j] = g_[j] * std::cos(q[j]) * dq[j];
      out.dn_dv(j, j) = 2.0 * c_[j] * dq[j];
    }
    return {};
  }

  [[nodiscard]] InputError end_effector(const Vector<N>& q, ModelState<N>& out) noexcept override {
    if (auto e = check_vector(q, dofs(), Field::q); !e) return e;
    out.ee_position << q.sum(), 0.0, 0.0;
    out.ee_jacobian.setZero();
    out.ee_jacobian.row(0).setOnes();
    return {};
  }

 private:
  Matrix<N> M0_;
  Matrix<N> S_[max_rows<N, 1>];
  Vector<N> g_, c_;
};

}  // namespace modalbrake::test
