#pragma once
/// The robot's dynamics along a path, precomputed when the path is set: on q(s) with
/// ds/dt = v, d^2s/dt^2 = a, the motor torque is
///     M ddq + C dq + g = (M q') a + (M q'' + C(q, q') q') v^2 + g,
/// since C(q, q' v) q' v = v^2 C(q, q') q'. Each sample keeps the four terms
/// M q', M q'', C(q, q') q', g and their s-derivatives; between samples each term is the
/// cubic that matches it and its derivative at both ends, so the trigger cycle never
/// calls the model. Which of them a limit bounds is the torque interface's
/// (torque_coefficients).
#include "modalbrake/model/robot_model.hpp"
#include "modalbrake/path/joint_path.hpp"
#include "modalbrake/torque_interface.hpp"

namespace modalbrake {

/// The four terms of the torque at one s and their s-derivatives [Nm per path unit^k].
template <int N>
struct PathTerms {
  Vector<N> inertia_dq, inertia_ddq, coriolis, gravity;  ///< M q', M q'', C(q, q') q', g(q)
  Vector<N> d_inertia_dq, d_inertia_ddq, d_coriolis, d_gravity;
  explicit PathTerms(Index dofs = (N == Dynamic ? 0 : N))
      : inertia_dq(Vector<N>::Zero(dofs)), inertia_ddq(Vector<N>::Zero(dofs)), coriolis(Vector<N>::Zero(dofs)),
        gravity(Vector<N>::Zero(dofs)), d_inertia_dq(Vector<N>::Zero(dofs)), d_inertia_ddq(Vector<N>::Zero(dofs)),
        d_coriolis(Vector<N>::Zero(dofs)), d_gravity(Vector<N>::Zero(dofs)) {}
};

/// A torque along the path as tau = A a + B v^2 + C, and its rate
/// d tau/dt = A j + A' v a + 2 B v a + B' v^3 + C' v (j = d^3s/dt^3).
template <int N>
struct TorqueCoefficients {
  Vector<N> A, B, C, dA, dB, dC;
  explicit TorqueCoefficients(Index dofs = (N == Dynamic ? 0 : N))
      : A(Vector<N>::Zero(dofs)), B(Vector<N>::Zero(dofs)), C(Vector<N>::Zero(dofs)), dA(Vector<N>::Zero(dofs)),
        dB(Vector<N>::Zero(dofs)), dC(Vector<N>::Zero(dofs)) {}
};

/// The torque that the limits of `interface` bound (`rate` false: tau_min/tau_max) or
/// whose rate they bound (`rate` true: dtau_max), from the terms at one s. Real-time safe.
template <int N>
void torque_coefficients(TorqueInterface interface, bool rate, const PathTerms<N>& x,
                         TorqueCoefficients<N>& out) noexcept {
  const double coriolis = (rate ? rate_carries_coriolis(interface) : bound_carries_n(interface)) ? 1.0 : 0.0;
  const double gravity = (rate ? rate_carries_gravity(interface) : bound_carries_n(interface)) ? 1.0 : 0.0;
  // One pass over the joints: this runs at every point the stop looks at.
  for (Index j = 0; j < x.inertia_dq.size(); ++j) {
    out.A[j] = x.inertia_dq[j];
    out.dA[j] = x.d_inertia_dq[j];
    out.B[j] = x.inertia_ddq[j] + coriolis * x.coriolis[j];
    out.dB[j] = x.d_inertia_ddq[j] + coriolis * x.d_coriolis[j];
    out.C[j] = gravity * x.gravity[j];
    out.dC[j] = gravity * x.d_gravity[j];
  }
}

template <int N>
class PathDynamics {
 public:
  /// Allocates for `dofs` joints. Not real-time safe.
  explicit PathDynamics(Index dofs = (N == Dynamic ? 0 : N))
      : path_(checked_dofs<N>(dofs)), at_(dofs), zero_(dofs), half_(dofs), point_(dofs), before_(dofs),
        velocity_(Vector<N>::Zero(dofs)) {
    for (int i = 0; i < kMaxPathSamples; ++i) {
      for (Vector<N>* v : {&a_[i], &da_[i], &bm_[i], &dbm_start_[i], &dbm_end_[i], &bc_[i], &dbc_[i], &g_[i], &dg_[i]})
        *v = Vector<N>::Zero(dofs);
    }
  }

  [[nodiscard]] Index dofs() const noexcept { return path_.dofs(); }
  [[nodiscard]] const JointPath<N>& path() const noexcept { return path_; }

  /// Validates `path` and evaluates `model` three times per sample, at (q, q'), (q, q'/2)
  /// and (q, 0): g's derivative g_q q' is (8 D(q'/2) - D(q'))/3 of D(v) = dn/dq v, as n
  /// is quadratic in the velocity. No allocation; not meant for the control cycle.
  template <class Model>
  [[nodiscard]] InputError assign(const JointPath<N>& path, Model& model) noexcept {
    if (path.dofs() != dofs() || model.dofs() != dofs())
      return make_error(Result::ErrorWrongSize, Field::path_q, -1, -1,
                        double(path.dofs() != dofs() ? path.dofs() : model.dofs()), double(dofs()));
    if (auto e = validate(path); !e) return e;
    path_ = path;
    const int last = path.samples - 1;
    for (int i = 0; i <= last; ++i) {
      const Vector<N>& dq = path.dq[i];
      const Vector<N>& ddq = path.ddq[i];
      velocity_.setZero();
      if (auto e = model.dynamics(path.q[i], velocity_, zero_); !e) return e;
      velocity_ = 0.5 * dq;
      if (auto e = model.dynamics(path.q[i], velocity_, half_); !e) return e;
      if (auto e = model.dynamics(path.q[i], dq, at_); !e) return e;
      g_[i] = zero_.n;
      dg_[i] = (8.0 * half_.dn_dq_dq - at_.dn_dq_dq) / 3.0;
      a_[i].noalias() = at_.M * dq;
      da_[i].noalias() = at_.Mdot * dq;
      da_[i].noalias() += at_.M * ddq;
      bm_[i].noalias() = at_.M * ddq;
      bc_[i] = at_.n - g_[i];
      dbc_[i] = at_.dn_dq_dq - dg_[i];
      dbc_[i].noalias() += at_.dn_dv * ddq;
      // q''' jumps at a sample: the piece after it and the one before it each keep their own.
      path.evaluate(std::min(i, last - 1), path.s[i], point_);
      path.evaluate(std::max(i - 1, 0), path.s[i], before_);
      dbm_start_[i].noalias() = at_.Mdot * ddq;
      dbm_end_[i] = dbm_start_[i];
      dbm_start_[i].noalias() += at_.M * point_.dddq;
      dbm_end_[i].noalias() += at_.M * before_.dddq;
    }
    return {};
  }

  /// The terms at `at` on piece `i` of the path into `out`. Real-time safe.
  void evaluate(int i, double at, PathTerms<N>& out) const noexcept {
    const double h = path_.s[i + 1] - path_.s[i], u = (at - path_.s[i]) / h;
    const double u2 = u * u, u3 = u2 * u;
    const double h00 = 2.0 * u3 - 3.0 * u2 + 1.0, h10 = (u3 - 2.0 * u2 + u) * h, h01 = 3.0 * u2 - 2.0 * u3,
                 h11 = (u3 - u2) * h;
    const double d00 = (6.0 * u2 - 6.0 * u) / h, d10 = 3.0 * u2 - 4.0 * u + 1.0, d01 = -d00, d11 = 3.0 * u2 - 2.0 * u;
    // One pass over the joints for all eight outputs: this runs at every point the stop looks at.
    for (Index j = 0; j < dofs(); ++j) {
      auto cubic = [&](const Vector<N>* f, const Vector<N>* df0, const Vector<N>* df1, double& value, double& slope) {
        const double f0 = f[i][j], f1 = f[i + 1][j], s0 = df0[i][j], s1 = df1[i + 1][j];
        value = h00 * f0 + h10 * s0 + h01 * f1 + h11 * s1;
        slope = d00 * f0 + d10 * s0 + d01 * f1 + d11 * s1;
      };
      cubic(a_, da_, da_, out.inertia_dq[j], out.d_inertia_dq[j]);
      cubic(bm_, dbm_start_, dbm_end_, out.inertia_ddq[j], out.d_inertia_ddq[j]);
      cubic(bc_, dbc_, dbc_, out.coriolis[j], out.d_coriolis[j]);
      cubic(g_, dg_, dg_, out.gravity[j], out.d_gravity[j]);
    }
  }

 private:
  JointPath<N> path_;
  Vector<N> a_[kMaxPathSamples], da_[kMaxPathSamples];                    // M q' and its s-derivative
  Vector<N> bm_[kMaxPathSamples], dbm_start_[kMaxPathSamples], dbm_end_[kMaxPathSamples];  // M q''
  Vector<N> bc_[kMaxPathSamples], dbc_[kMaxPathSamples];                  // C(q, q') q'
  Vector<N> g_[kMaxPathSamples], dg_[kMaxPathSamples];                    // g(q)
  ModelState<N> at_, zero_, half_;
  PathPoint<N> point_, before_;
  Vector<N> velocity_;
};

}  // namespace modalbrake
