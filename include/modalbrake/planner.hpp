#pragma once
/// The paper's modal planner (Sec. 3, Fig. 2): at the trigger, decouple M(q0) into modal
/// coordinates, bound each by the modal limits, plan each coordinate's stop (profile.hpp)
/// and stretch all to the slowest, so that every joint comes to rest at the same instant
/// (eq. 13). The result, `BrakePlan`, is the whole predicted stop: sample it at any t.
#include <array>
#include <type_traits>
#include <vector>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/modal.hpp"
#include "modalbrake/modal_limits.hpp"
#include "modalbrake/plan_checks.hpp"
#include "modalbrake/profile.hpp"
#include "modalbrake/trigger_check.hpp"

namespace modalbrake {

template <int N>
class BrakePlan {
 public:
  using Profiles = std::conditional_t<N == Dynamic, std::vector<ModalProfile>, std::array<ModalProfile, size_t(N > 0 ? N : 1)>>;

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit BrakePlan(Index dofs = (N == Dynamic ? 0 : N))
      : q0(checked_dofs<N>(dofs)), q_stop(dofs), Q(dofs, dofs), M(dofs, dofs), m(dofs), dq_Q0(dofs), ddq_Q0(dofs),
        limits_Q(dofs) {
    if constexpr (N == Dynamic) profiles.resize(size_t(dofs));
  }

  double duration = 0.0;  ///< trigger to rest [s]
  unsigned flags = kPlanOk;
  LimitsMethod method = LimitsMethod::Conservative;  ///< limits actually used
  Vector<N> q0;       ///< position at the trigger [rad]
  Vector<N> q_stop;   ///< predicted rest position [rad]
  Matrix<N> Q, M;     ///< decomposition and mass matrix frozen at the trigger
  Vector<N> m;        ///< modal masses [kg m^2]
  Vector<N> dq_Q0, ddq_Q0;  ///< modal velocity and acceleration at the trigger
  ModalLimits<N> limits_Q;
  Profiles profiles;  ///< one per modal coordinate

  [[nodiscard]] Index dofs() const noexcept { return q0.size(); }
  [[nodiscard]] bool has(PlanFlag flag) const noexcept { return (flags & flag) != 0u; }

  /// Whether the plan is finite throughout and every modal coordinate comes to rest by
  /// its end with a continuous velocity (what ModalPlanner checks before it returns a
  /// plan). Real-time safe.
  [[nodiscard]] bool finite_and_at_rest() const noexcept {
    if (!(std::isfinite(duration) && duration >= 0.0 && q_stop.allFinite() && Q.allFinite())) return false;
    for (Index i = 0; i < dofs(); ++i) {
      const ModalProfile& p = profiles[size_t(i)];
      for (double x : {p.v0, p.a0, p.a_b, p.t1, p.t2, p.t_f, p.p_f, p.v1, p.p1, p.p2, p.first.h, p.first.v_start,
                       p.first.a_in, p.first.a_out, p.last.t_start, p.last.h, p.last.v_start, p.last.a_in,
                       p.last.a_out})
        if (!std::isfinite(x)) return false;
      if (!(p.t_f <= duration * (1.0 + kRestTolerance))) return false;
      const double scale = std::abs(p.v0) + std::max(std::abs(p.a0), std::abs(p.a_b)) * p.t_f;
      // Where the braking line meets the final blend (the only join the profile rounds),
      // and the blend's end at rest.
      if (!is_rounding(p.v1 + p.a_b * (p.t2 - p.t1) - p.last.v_start, scale)) return false;
      if (!is_rounding(p.last.v_end(), scale)) return false;
    }
    return true;
  }

  /// The planned state at time t after the trigger (t <= 0: the trigger state exactly;
  /// t >= duration: rest at q_stop). Real-time safe; `out` must be sized for dofs().
  void sample(double t, BrakeSample<N>& out) const noexcept {
    for (Index i = 0; i < dofs(); ++i)
      profiles[size_t(i)].at(t, out.p_Q[i], out.v_Q[i], out.a_Q[i], out.j_Q[i]);
    out.q.noalias() = Q * out.p_Q;
    out.q += q0;
    out.dq.noalias() = Q * out.v_Q;
    out.ddq.noalias() = Q * out.a_Q;
    out.dddq.noalias() = Q * out.j_Q;
    out.tau.noalias() = M * out.ddq;
  }
};

/// Interior-point settings of the planner: a log-volume within 1e-9 of the optimum is a
/// box within 1e-9 relative of the volume-maximal one, far below anything a stop can
/// notice (`modal_limits` keeps 1e-12).
inline MaxVolumeSettings planning_settings() noexcept {
  MaxVolumeSettings s;
  s.gap_tolerance = 1e-9;
  return s;
}

/// Plans the paper's modal stop for fixed joint limits and a method of modal limits
/// (in Python, `BrakePlanner` takes it for the modal methods beside the direct and the
/// critical-joint stop).
template <int N>
class ModalPlanner {
 public:
  /// Allocates every workspace for `limits.dofs()` joints. Not real-time safe.
  explicit ModalPlanner(const JointLimits<N>& limits, LimitsMethod method = LimitsMethod::Conservative,
                        MaxVolumeSettings settings = planning_settings())
      : limits_(limits), limits_check_(validate(limits)), method_(method), mass_check_(limits.dofs()),
        trigger_(limits.dofs()), modal_(limits.dofs()), calculator_(limits.dofs(), settings),
        state_(limits.dofs()), limits_Q_(limits.dofs()), sample_(limits.dofs()) {}

  [[nodiscard]] const JointLimits<N>& limits() const noexcept { return limits_; }
  [[nodiscard]] LimitsMethod method() const noexcept { return method_; }

  /// Plans the synchronised modal stop from `raw` into `out`. Real-time safe: no
  /// allocation, no exception. The limits and the state (admit_trigger) are checked
  /// before anything is planned, and the plan before it is returned (finite, at rest at
  /// its end: else ErrorNumerical). A refused input leaves `out` untouched; after an
  /// ErrorNumerical it is unspecified.
  [[nodiscard]] InputError plan(const BrakeInput<N>& raw, BrakePlan<N>& out) noexcept {
    const Index n = limits_.dofs();
    if (!limits_check_) return limits_check_;
    if (auto e = admit_trigger(raw, n, mass_check_, trigger_); !e) return e;
    if (out.dofs() != n) return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(out.dofs()), double(n));
    const BrakeInput<N>& in = trigger_;
    if (auto e = modal_.compute(in.M); !e) return e;
    state_.Mdot = in.Mdot;
    state_.dq = in.dq;
    state_.ddq = in.ddq;
    state_.n = in.n;
    unsigned flags = kPlanOk;
    LimitsMethod used = method_;
    // The profiles use the acceleration and jerk boxes only: the velocity box is taken
    // in closed form (see ModalLimitsCalculator::compute).
    constexpr bool optimize_velocity = false;
    InputError e = calculator_.compute(modal_, limits_, used, state_, limits_Q_, optimize_velocity);
    if (e.code == Result::ErrorInfeasibleLimits && used == LimitsMethod::Orthant) {
      used = LimitsMethod::Optimized;  // the symmetric box needs no room for ddq0
      flags |= kOrthantFallback;
      e = calculator_.compute(modal_, limits_, used, state_, limits_Q_, optimize_velocity);
    }
    if (!e) return e;
    out.limits_Q = limits_Q_;  // from here on only numerical failures remain

    const auto& Q = modal_.Q();
    out.q0 = in.q;
    out.Q = Q;
    out.M = in.M;
    out.m = modal_.m();
    out.method = used;
    out.dq_Q0.noalias() = Q.transpose() * in.dq;
    out.ddq_Q0.noalias() = Q.transpose() * in.ddq;
    // Each coordinate as fast as its bound allows, then all stretched to the slowest.
    double T = 0.0;
    for (Index i = 0; i < n; ++i) {
      ModalProfile& p = out.profiles[size_t(i)];
      const double A = braking_bound(out, i);
      if (!plan_fastest(out.dq_Q0[i], out.ddq_Q0[i], A, out.limits_Q.dddq_max[i], p))
        return make_error(Result::ErrorNumerical, Field::dq, int(i), -1, out.dq_Q0[i], A);
      T = std::max(T, p.t_f);
    }
    for (Index i = 0; i < n; ++i) {
      ModalProfile& p = out.profiles[size_t(i)];
      if (!plan_with_duration(out.dq_Q0[i], out.ddq_Q0[i], braking_bound(out, i), out.limits_Q.dddq_max[i], T, p))
        return make_error(Result::ErrorNumerical, Field::dq, int(i), -1, out.dq_Q0[i], T);
    }
    out.duration = T;
    for (Index i = 0; i < n; ++i) {
      // The acceleration moves monotonically through a0, a_b and 0: inside the box iff both are.
      const double lo = out.limits_Q.ddq_min[i], hi = out.limits_Q.ddq_max[i];
      const double a0 = out.ddq_Q0[i], a_b = out.profiles[size_t(i)].a_b;
      if (a0 < lo || a0 > hi || a_b < lo || a_b > hi) flags |= kModalBoxExceeded;
    }
    for (Index i = 0; i < n; ++i) sample_.p_Q[i] = out.profiles[size_t(i)].p_f;
    out.q_stop.noalias() = Q * sample_.p_Q;
    out.q_stop += in.q;
    flags |= start_flags(in, limits_);
    flags |= stop_flags(out, in.dq, limits_, sample_);
    out.flags = flags;
    if (!out.finite_and_at_rest()) return make_error(Result::ErrorNumerical, Field::dq, -1, -1, 0.0, 0.0);
    return {};
  }

 private:
  /// A coordinate at rest stays at rest whatever the bound; give it the larger side.
  static double braking_bound(const BrakePlan<N>& out, Index i) noexcept {
    const double v = out.dq_Q0[i] != 0.0 ? out.dq_Q0[i] : out.ddq_Q0[i];
    if (v == 0.0) return std::max(out.limits_Q.ddq_max[i], -out.limits_Q.ddq_min[i]);
    return v > 0.0 ? -out.limits_Q.ddq_min[i] : out.limits_Q.ddq_max[i];
  }

  JointLimits<N> limits_;
  InputError limits_check_;  // validate(limits_), once: the limits never change
  LimitsMethod method_;
  MassMatrixCheck<N> mass_check_;
  BrakeInput<N> trigger_;  // the admitted trigger state (admit_trigger)
  ModalDecomposition<N> modal_;
  ModalLimitsCalculator<N> calculator_;
  LimitsState<N> state_;
  ModalLimits<N> limits_Q_;
  BrakeSample<N> sample_;
};

}  // namespace modalbrake
