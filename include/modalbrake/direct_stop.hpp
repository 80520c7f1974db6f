#pragma once
/// The direct stop: a near-time-optimal brake in joint space (issue 6, NOTES.md §3).
///
/// With M frozen at the trigger, decelerating along the current velocity with the
/// largest admissible deceleration is time-optimal for acceleration and torque limits;
/// jerk, torque rate and the boundary conditions (ddq0 and tau0 at the trigger, zero
/// acceleration and torque at rest) add ramps. The direct stop is exactly that, as one
/// vector-valued trapezoid of the joint acceleration:
///
///   ramp   0 <= t < r1:           ddq = ddq0 + (ddq_p - ddq0) t / r1
///   plateau r1 <= t < r1 + h:     ddq = ddq_p
///   ramp   then, for r2:          ddq = ddq_p (1 - (t - r1 - h) / r2)     -> 0 at T = r1 + h + r2
///
/// Rest at T fixes the plateau: ddq_p = -c / D with c = dq0 + ddq0 r1/2 and
/// D = h + (r1 + r2)/2, so the plateau points against the velocity reached after the
/// first ramp (against dq0 itself when ddq0 is along the motion). Acceleration and
/// torque are piecewise linear and the jerk and torque rate piecewise constant (plus
/// the Mdot ddq term, linear): every limit holds everywhere iff it holds at the ramp
/// ends, and the plan checks exactly those. D is the smallest plateau the
/// acceleration, torque and torque-rate limits allow, r2 and r1 the shortest ramps the
/// jerk and torque-rate limits allow; a short fixed-point iteration settles the weak
/// coupling through c(r1). After the first ramp every joint's speed falls monotonically
/// to zero (no sign change); during it a joint accelerating away speeds up first.
///
/// M frozen at the trigger (the paper's Assumption 1) is what breaks the limits in
/// closed loop: the robot needs tau_J = M(q(t)) ddq + n(q, dq), and by the last ramp
/// M(q) has moved (on the Panda the torque rate of joint 1 then reached 1.46 dtau_max),
/// while the rate of n adds up to 7 %. A `DirectModel` carries what the caller's robot
/// model knows (plan once, evaluate it along that plan, plan again): mass matrices at
/// points of the stop, under every one of which the torque and torque-rate limits are
/// then held, and a torque-rate reserve for the rate of n.
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/input_check.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/modal.hpp"
#include "modalbrake/plan_checks.hpp"

namespace modalbrake {

/// A planned direct stop. Sample it like a BrakePlan (the modal fields of BrakeSample
/// are left zero).
template <int N>
class DirectPlan {
 public:
  /// Allocates for `dofs` joints. Not real-time safe.
  explicit DirectPlan(Index dofs = (N == Dynamic ? 0 : N))
      : q0(Vector<N>::Zero(checked_dofs<N>(dofs))), dq0(Vector<N>::Zero(dofs)), ddq0(Vector<N>::Zero(dofs)),
        ddq_p(Vector<N>::Zero(dofs)), q1(Vector<N>::Zero(dofs)), dq1(Vector<N>::Zero(dofs)),
        q2(Vector<N>::Zero(dofs)), dq2(Vector<N>::Zero(dofs)), q_stop(Vector<N>::Zero(dofs)),
        M(Matrix<N>::Identity(dofs, dofs)) {}

  double duration = 0.0;  ///< T = r1 + h + r2, trigger to rest [s]
  unsigned flags = kPlanOk;
  double r1 = 0.0, h = 0.0, r2 = 0.0;  ///< first ramp, plateau, last ramp [s]
  Vector<N> q0, dq0, ddq0;  ///< trigger state
  Vector<N> ddq_p;          ///< plateau acceleration [rad/s^2]
  Vector<N> q1, dq1;        ///< state at the end of the first ramp (t = r1)
  Vector<N> q2, dq2;        ///< state at the start of the last ramp (t = r1 + h)
  Vector<N> q_stop;         ///< predicted rest position [rad]
  Matrix<N> M;              ///< mass matrix frozen at the trigger

  [[nodiscard]] Index dofs() const noexcept { return q0.size(); }
  [[nodiscard]] bool has(PlanFlag flag) const noexcept { return (flags & flag) != 0u; }

  /// The planned state t after the trigger (t <= 0: the trigger state, with the first
  /// ramp's jerk; t >= duration: rest at q_stop). Real-time safe.
  void sample(double t, BrakeSample<N>& out) const noexcept {
    out.p_Q.setZero();
    out.v_Q.setZero();
    out.a_Q.setZero();
    out.j_Q.setZero();
    t = std::max(t, 0.0);
    if (t >= duration) {
      out.q = q_stop;
      out.dq.setZero();
      out.ddq.setZero();
      out.dddq.setZero();
    } else if (t < r1) {  // cubic in q: ddq from ddq0 to ddq_p
      out.dddq = (ddq_p - ddq0) / r1;
      out.ddq = ddq0 + out.dddq * t;
      out.dq = dq0 + ddq0 * t + out.dddq * (0.5 * t * t);
      out.q = q0 + dq0 * t + ddq0 * (0.5 * t * t) + out.dddq * (t * t * t / 6.0);
    } else if (t < r1 + h) {
      const double s = t - r1;
      out.dddq.setZero();
      out.ddq = ddq_p;
      out.dq = dq1 + ddq_p * s;
      out.q = q1 + dq1 * s + ddq_p * (0.5 * s * s);
    } else {  // ddq from ddq_p to 0
      const double s = t - r1 - h;
      out.dddq = ddq_p * (-1.0 / r2);
      out.ddq = ddq_p + out.dddq * s;
      out.dq = dq2 + ddq_p * s + out.dddq * (0.5 * s * s);
      out.q = q2 + dq2 * s + ddq_p * (0.5 * s * s) + out.dddq * (s * s * s / 6.0);
    }
    out.tau.noalias() = M * out.ddq;
  }
};

/// What a robot model adds to the frozen-M plan (see the top of this file).
template <int N>
struct DirectModel {
  static constexpr int kMaxMassMatrices = 4;
  /// Mass matrices at points of the stop besides the trigger (e.g. the end of the first
  /// ramp, the start of the last, the rest position of a first plan) [kg m^2].
  Matrix<N> M[kMaxMassMatrices];
  int mass_matrices = 0;  ///< how many of M are used
  /// Torque rate kept free for the rate of n = C dq + g along the stop [Nm/s], >= 0.
  Vector<N> dtau_reserve;

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit DirectModel(Index dofs = (N == Dynamic ? 0 : N)) : dtau_reserve(Vector<N>::Zero(checked_dofs<N>(dofs))) {
    for (auto& m : M) m = Matrix<N>::Identity(dofs, dofs);
  }
};

/// Plans direct stops for fixed joint limits (see the top of this file).
template <int N>
class DirectPlanner {
 public:
  /// Allocates every workspace for `limits.dofs()` joints. Not real-time safe.
  explicit DirectPlanner(const JointLimits<N>& limits)
      : limits_(limits), frozen_(limits.dofs()), llt_(limits.dofs()), modal_(limits.dofs()), lo_(limits.dofs()),
        hi_(limits.dofs()), R_(limits.dofs()), c_(limits.dofs()), Mdc_(limits.dofs()),
        delta_(limits.dofs()), Mdelta_(limits.dofs()), Md_e0_(limits.dofs()), Md_e1_(limits.dofs()),
        ddq_p_(limits.dofs()), sample_(limits.dofs()) {
    for (auto& v : Mc_all_) v = Vector<N>::Zero(limits.dofs());
  }

  [[nodiscard]] const JointLimits<N>& limits() const noexcept { return limits_; }

  /// Iterations of the r1 fixed point before giving up (ErrorNumerical; not seen in testing).
  static constexpr int kMaxIterations = 30;
  /// Bisection steps for a stop too short for a plateau (relative precision 2^-50).
  static constexpr int kBisections = 50;

  /// Plans the direct stop from `in` into `out`, M frozen at the trigger. Real-time
  /// safe: no allocation, no exception. A refused input leaves `out` untouched.
  [[nodiscard]] InputError plan(const BrakeInput<N>& in, DirectPlan<N>& out) noexcept { return plan(in, frozen_, out); }

  /// The same, with every torque and torque-rate limit held under the mass matrices of
  /// `model` as well as M, and `model.dtau_reserve` kept free of the torque rate.
  [[nodiscard]] InputError plan(const BrakeInput<N>& in, const DirectModel<N>& model, DirectPlan<N>& out) noexcept {
    const Index n = limits_.dofs();
    if (auto e = check_vector(in.q, n, Field::q); !e) return e;
    if (auto e = check_vector(in.dq, n, Field::dq); !e) return e;
    if (auto e = check_vector(in.ddq, n, Field::ddq); !e) return e;
    if (auto e = check_mass_matrix(in.M, Field::M); !e) return e;
    if (model.mass_matrices < 0 || model.mass_matrices > DirectModel<N>::kMaxMassMatrices)
      return make_error(Result::ErrorWrongSize, Field::M_path, -1, -1, model.mass_matrices,
                        DirectModel<N>::kMaxMassMatrices);
    for (int k = 0; k < model.mass_matrices; ++k)
      if (auto e = check_mass_matrix(model.M[k], Field::M_path); !e) return e;
    if (auto e = check_vector(model.dtau_reserve, n, Field::dtau_reserve); !e) return e;
    for (Index j = 0; j < n; ++j) {
      if (!(model.dtau_reserve[j] >= 0.0))
        return make_error(Result::ErrorNonPositiveLimit, Field::dtau_reserve, int(j), -1, model.dtau_reserve[j], 0.0);
      if (!(model.dtau_reserve[j] < limits_.dtau_max[j]))
        return make_error(Result::ErrorInfeasibleLimits, Field::dtau_max, int(j), -1,
                          limits_.dtau_max[j] - model.dtau_reserve[j], 0.0);
    }
    R_ = limits_.dtau_max - model.dtau_reserve;
    mass_ = MassMatrices{&in.M, model.M, model.mass_matrices};
    if (auto e = check_matrix(in.Mdot, n, Field::Mdot); !e) return e;
    if (auto e = check_vector(in.n, n, Field::n); !e) return e;
    if (out.dofs() != n) return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(out.dofs()), double(n));
    lo_ = limits_.tau_min - in.n;  // compensated torque bounds, n frozen at the trigger
    hi_ = limits_.tau_max - in.n;
    for (Index k = 0; k < n; ++k) {
      if (!(hi_[k] > 0.0)) return make_error(Result::ErrorTorqueBoundsExcludeZero, Field::tau_max, int(k), -1, hi_[k], 0.0);
      if (!(lo_[k] < 0.0)) return make_error(Result::ErrorTorqueBoundsExcludeZero, Field::tau_min, int(k), -1, lo_[k], 0.0);
    }

    double r1 = 0.0, D = 0.0, r2 = 0.0;
    const bool moving = !(in.dq.array() == 0.0).all() || !(in.ddq.array() == 0.0).all();
    if (moving) {
      // Start from the ramp that only removes ddq0, then iterate r1 <- the ramp the
      // resulting plateau needs. c(r1) depends on r1 only weakly, so this contracts
      // fast; stop when r1 is long enough and at most 1e-9 longer than needed.
      ddq_p_.setZero();
      r1 = shortest_first_ramp(in, ddq_p_);
      bool settled = false;
      for (int it = 0; it < kMaxIterations && !settled; ++it) {
        c_ = in.dq + in.ddq * (0.5 * r1);
        Mdc_.noalias() = in.Mdot * c_;
        mass_rows();
        D = shortest_plateau();
        r2 = shortest_last_ramp(D);
        if (D < 0.5 * (r1 + r2)) {
          // No room for a plateau: the smallest D with D >= (r1 + r2(D)) / 2, by
          // bisection (r2 falls as D grows; the upper end is feasible for that reason).
          double lo = D, hi = 0.5 * (r1 + r2);
          for (int k = 0; k < kBisections; ++k) {
            const double mid = 0.5 * (lo + hi);
            (mid < 0.5 * (r1 + shortest_last_ramp(mid)) ? lo : hi) = mid;
          }
          D = hi;
          r2 = shortest_last_ramp(D);
        }
        ddq_p_ = c_ * (D > 0.0 ? -1.0 / D : 0.0);
        const double needed = shortest_first_ramp(in, ddq_p_);
        // (1e-12 of the stop absolute: a plateau already at ddq_p needs a ramp of zero,
        // which rounding only approaches.)
        settled = needed <= r1 && r1 <= needed * (1.0 + 1e-9) + 1e-12 * (D + r2);
        if (!settled) r1 = needed * (1.0 + 1e-12);
      }
      if (!settled) return make_error(Result::ErrorNumerical, Field::dq, -1, -1, r1, D);
    }

    out.r1 = r1;
    out.r2 = r2;
    out.h = std::max(0.0, D - 0.5 * (r1 + r2));
    out.duration = r1 + out.h + r2;
    out.q0 = in.q;
    out.dq0 = in.dq;
    out.ddq0 = in.ddq;
    out.M = in.M;
    out.ddq_p = moving ? ddq_p_ : Vector<N>::Zero(n);
    const Vector<N>& a = out.ddq_p;
    if (r1 > 0.0) {
      out.q1 = in.q + in.dq * r1 + in.ddq * (r1 * r1 / 3.0) + a * (r1 * r1 / 6.0);
      out.dq1 = in.dq + (in.ddq + a) * (0.5 * r1);
    } else {
      out.q1 = in.q;
      out.dq1 = in.dq;
    }
    out.q2 = out.q1 + out.dq1 * out.h + a * (0.5 * out.h * out.h);
    out.dq2 = out.dq1 + a * out.h;
    out.q_stop = out.q2 + out.dq2 * r2 + a * (r2 * r2 / 3.0);
    unsigned flags = start_flags(in, limits_) | stop_flags(out, in.dq, limits_, sample_);
    if (first_ramp_speeds_up(out)) flags |= kVelocityLimitExceeded;
    out.flags = flags;
    return {};
  }

 private:
  static constexpr double kInf = std::numeric_limits<double>::infinity();

  /// Size, finiteness, symmetry and positive definiteness (Cholesky; on failure the
  /// eigen-decomposition names the offending eigenvalue, as the modal planner does).
  [[nodiscard]] InputError check_mass_matrix(const Matrix<N>& M, Field field) noexcept {
    if (auto e = check_matrix(M, limits_.dofs(), field); !e) return e;
    if (auto e = check_symmetric(M, field); !e) return e;
    llt_.compute(M);
    if (llt_.info() == Eigen::Success) return {};
    InputError e = modal_.compute(M);
    if (e.ok()) e = make_error(Result::ErrorNotPositiveDefinite, field, 0, -1, modal_.m()[0], 0.0);
    e.field = field;
    return e;
  }

  /// The mass matrices the limits are held under: M at the trigger, then the model's.
  struct MassMatrices {
    const Matrix<N>* trigger = nullptr;
    const Matrix<N>* extra = nullptr;
    int count = 0;
    [[nodiscard]] int size() const noexcept { return 1 + count; }
    [[nodiscard]] const Matrix<N>& operator[](int k) const noexcept { return k == 0 ? *trigger : extra[k - 1]; }
  };

  /// Smallest D with |c|/D <= ddq_max, M c / D inside the torque bounds (every M) and
  /// |Mdot c| / D <= dtau_max - reserve (the plateau's torque rate).
  [[nodiscard]] double shortest_plateau() const noexcept {
    const JointLimits<N>& L = limits_;
    double D = 0.0;
    for (Index j = 0; j < L.dofs(); ++j) {
      D = std::max(D, std::abs(c_[j]) / L.ddq_max[j]);
      D = std::max(D, std::abs(Mdc_[j]) / R_[j]);
    }
    for (int k = 0; k < mass_.size(); ++k) {
      const Vector<N>& Mc = Mc_all_[k];
      // tau_p = -Mc / D must stay inside [lo, hi] (lo < 0 < hi).
      for (Index j = 0; j < L.dofs(); ++j) D = std::max(D, Mc[j] > 0.0 ? Mc[j] / -lo_[j] : -Mc[j] / hi_[j]);
    }
    return D;
  }

  /// Shortest last ramp for plateau D: jerk c/(D r2) within dddq_max, and torque rate
  /// M c/(D r2) - Mdot c/D (at the ramp's start) and M c/(D r2) (at rest) within
  /// dtau_max - reserve, for every M (rows from mass_rows()).
  [[nodiscard]] double shortest_last_ramp(double D) const noexcept {
    const JointLimits<N>& L = limits_;
    double x = kInf;  // 1 / r2
    for (Index j = 0; j < L.dofs(); ++j)
      if (c_[j] != 0.0) x = std::min(x, L.dddq_max[j] * D / std::abs(c_[j]));
    for (int k = 0; k < mass_.size(); ++k) {
      for (Index j = 0; j < L.dofs(); ++j) {
        const double Mc = Mc_all_[k][j];
        if (Mc == 0.0) continue;
        const double s = Mc > 0.0 ? 1.0 : -1.0;
        x = std::min(x, R_[j] * D / std::abs(Mc));
        x = std::min(x, std::max(R_[j] * D + s * Mdc_[j], 0.0) / std::abs(Mc));
      }
    }
    if (x == kInf) return 0.0;
    return 1.0 / std::max(x, std::numeric_limits<double>::min());
  }

  /// M c for every mass matrix, once per c: the plateau and the last ramp (bisected,
  /// so called many times per c) both read them.
  void mass_rows() noexcept {
    for (int k = 0; k < mass_.size(); ++k) Mc_all_[k].noalias() = mass_[k] * c_;
  }

  /// Shortest first ramp from ddq0 to `target`: jerk within dddq_max and torque rate
  /// M (target - ddq0)/r1 + Mdot ddq (ddq at either end) within dtau_max - reserve, for
  /// every M.
  [[nodiscard]] double shortest_first_ramp(const BrakeInput<N>& in, const Vector<N>& target) noexcept {
    const JointLimits<N>& L = limits_;
    delta_ = target - in.ddq;
    Md_e0_.noalias() = in.Mdot * in.ddq;
    Md_e1_.noalias() = in.Mdot * target;
    double x = kInf;  // 1 / r1
    for (Index j = 0; j < L.dofs(); ++j)
      if (delta_[j] != 0.0) x = std::min(x, L.dddq_max[j] / std::abs(delta_[j]));
    for (int k = 0; k < mass_.size(); ++k) {
      Mdelta_.noalias() = mass_[k] * delta_;
      for (Index j = 0; j < L.dofs(); ++j) {
        if (Mdelta_[j] == 0.0) continue;
        const double s = Mdelta_[j] > 0.0 ? 1.0 : -1.0;
        // A trigger state whose Mdot ddq0 alone breaks the torque-rate limit keeps a
        // thin margin: the ramp is then slow, and the excess at t = 0 is the caller's.
        const double floor = 1e-3 * R_[j];
        x = std::min(x, std::max(R_[j] - s * Md_e0_[j], floor) / std::abs(Mdelta_[j]));
        x = std::min(x, std::max(R_[j] - s * Md_e1_[j], floor) / std::abs(Mdelta_[j]));
      }
    }
    if (x == kInf) return 0.0;
    return 1.0 / x;
  }

  /// Whether some joint's speed peaks inside the first ramp above its bound (a joint
  /// accelerating away at the trigger). Closed form: dq_j is quadratic there.
  [[nodiscard]] bool first_ramp_speeds_up(const DirectPlan<N>& plan) const noexcept {
    if (plan.r1 <= 0.0) return false;
    for (Index j = 0; j < plan.dofs(); ++j) {
      const double g = (plan.ddq_p[j] - plan.ddq0[j]) / plan.r1;
      if (g == 0.0) continue;
      const double t = -plan.ddq0[j] / g;  // where ddq_j crosses zero
      if (t <= 0.0 || t >= plan.r1) continue;
      const double peak = plan.dq0[j] + plan.ddq0[j] * t + 0.5 * g * t * t;
      if (std::abs(peak) > speed_bound(plan.dq0, limits_, j)) return true;
    }
    return false;
  }

  JointLimits<N> limits_;
  DirectModel<N> frozen_;  // no model: M frozen at the trigger, no reserve
  Eigen::LLT<Matrix<N>> llt_;
  ModalDecomposition<N> modal_;  // only to report a mass matrix that is not positive definite
  MassMatrices mass_;
  Vector<N> lo_, hi_, R_, c_, Mdc_, delta_, Mdelta_, Md_e0_, Md_e1_, ddq_p_;
  Vector<N> Mc_all_[1 + DirectModel<N>::kMaxMassMatrices];
  BrakeSample<N> sample_;
};

}  // namespace modalbrake
