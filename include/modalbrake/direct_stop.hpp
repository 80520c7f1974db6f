#pragma once
/// The direct stop: a near-time-optimal brake in joint space, one vector-valued
/// trapezoid of the joint acceleration (docs/methods/direct.md derives it):
///
///   ramp   0 <= t < r1:           ddq = ddq0 + (ddq_p - ddq0) t / r1
///   plateau r1 <= t < r1 + h:     ddq = ddq_p
///   ramp   then, for r2:          ddq = ddq_p (1 - (t - r1 - h) / r2)     -> 0 at T = r1 + h + r2
///
/// Rest at T fixes the plateau, ddq_p = -(dq0 + ddq0 r1/2) / (h + (r1 + r2)/2): against
/// the velocity after the first ramp. Acceleration and torque are piecewise linear and
/// jerk and torque rate piecewise constant (plus the Mdot ddq term, linear), so every
/// limit holds everywhere iff it holds at the ramp ends, which the plan checks; after
/// the first ramp every speed falls monotonically to zero, so the speed peaks and the
/// position range are known in closed form (DirectRamps). The limits hold under M at
/// the trigger and the mass matrices of a StopModel. A stop that carries joints past
/// a position limit is split in two groups that share the torque and torque-rate limits
/// (phi for the crossing joints, the smallest phi that keeps them inside); where no
/// split keeps every joint inside, the stop stays flagged `kPositionLimitCrossed`.
#include <algorithm>
#include <cmath>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/detail/direct_group.hpp"
#include "modalbrake/detail/direct_ramps.hpp"
#include "modalbrake/detail/tolerances.hpp"
#include "modalbrake/input_check.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/mass_matrix_check.hpp"
#include "modalbrake/plan_checks.hpp"
#include "modalbrake/stop_model.hpp"
#include "modalbrake/trigger_check.hpp"

namespace modalbrake {

/// A planned direct stop: one trapezoid for every joint, or two groups of joints (a
/// position-limit split, see above). Sample it like a BrakePlan (the
/// modal fields of BrakeSample are left zero).
template <int N>
class DirectPlan {
 public:
  static constexpr int kMaxGroups = 2;

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit DirectPlan(Index dofs = (N == Dynamic ? 0 : N))
      : q0(Vector<N>::Zero(checked_dofs<N>(dofs))), q_stop(Vector<N>::Zero(dofs)), M(Matrix<N>::Identity(dofs, dofs)),
        group{DirectRamps<N>(dofs), DirectRamps<N>(dofs)} {}

  double duration = 0.0;  ///< trigger to rest of the last group [s]
  unsigned flags = kPlanOk;
  int groups = 1;         ///< 1, or 2 for a position-limit split (group 1: the joints that crossed)
  double share = 1.0;     ///< group 0's share of the torque and torque-rate limits (1 - phi)
  Vector<N> q0;             ///< position at the trigger [rad] (each group holds its part of dq0, ddq0)
  Vector<N> q_stop;         ///< predicted rest position [rad]
  Matrix<N> M;              ///< mass matrix frozen at the trigger
  DirectRamps<N> group[kMaxGroups];

  [[nodiscard]] Index dofs() const noexcept { return q0.size(); }
  [[nodiscard]] bool has(PlanFlag flag) const noexcept { return (flags & flag) != 0u; }

  /// The lowest and highest position of every joint over the stop, exact
  /// (DirectRamps::add_displacement_range; a joint moves in one group only, so the
  /// groups' ranges add up exactly). `lo`, `hi` must have dofs() entries. Real-time safe.
  void position_range(Vector<N>& lo, Vector<N>& hi) const noexcept {
    lo = q0;
    hi = q0;
    for (int g = 0; g < groups; ++g) group[g].add_displacement_range(lo, hi);
  }

  /// Whether the plan is finite throughout and every group comes to rest at its end
  /// with a continuous velocity (what DirectPlanner checks before it returns a plan).
  /// Real-time safe.
  [[nodiscard]] bool finite_and_at_rest() const noexcept {
    if (!(std::isfinite(duration) && duration >= 0.0 && q_stop.allFinite())) return false;
    for (int g = 0; g < groups; ++g) {
      const DirectRamps<N>& r = group[g];
      if (!(r.r1 >= 0.0 && r.h >= 0.0 && r.r2 >= 0.0 && std::isfinite(r.duration()))) return false;
      for (const Vector<N>* v : {&r.ddq_p, &r.p1, &r.dq1, &r.p2, &r.dq2, &r.p_stop})
        if (!v->allFinite()) return false;
      const double scale = r.dq0.cwiseAbs().maxCoeff() +
                           std::max(r.ddq0.cwiseAbs().maxCoeff(), r.ddq_p.cwiseAbs().maxCoeff()) * r.duration();
      for (Index j = 0; j < dofs(); ++j)  // the velocity at the end of the last ramp
        if (!is_rounding(r.dq2[j] + 0.5 * r.ddq_p[j] * r.r2, scale)) return false;
    }
    return true;
  }

  /// The planned state t after the trigger (t <= 0: the trigger state, with the first
  /// ramp's jerk; t >= duration: rest at q_stop). Real-time safe.
  void sample(double t, BrakeSample<N>& out) const noexcept {
    out.p_Q.setZero();
    out.v_Q.setZero();
    out.a_Q.setZero();
    out.j_Q.setZero();
    out.q = q0;
    out.dq.setZero();
    out.ddq.setZero();
    out.dddq.setZero();
    for (int g = 0; g < groups; ++g) group[g].add_to(t, out);
    out.tau.noalias() = M * out.ddq;
  }
};

/// Plans direct stops for fixed joint limits (see above).
template <int N>
class DirectPlanner {
 public:
  /// Allocates every workspace for `limits.dofs()` joints. Not real-time safe.
  explicit DirectPlanner(const JointLimits<N>& limits)
      : limits_(limits), limits_check_(validate(limits)), frozen_(limits.dofs()), mass_check_(limits.dofs()),
        trigger_(limits.dofs()), bounds_(limits.dofs()), group_planner_(limits.dofs()), q_lo_(limits.dofs()),
        q_hi_(limits.dofs()), crossing_(limits.dofs()), jerk_(limits.dofs()), rate_(limits.dofs()),
        crossing_in_(limits.dofs()), others_in_(limits.dofs()), split_(limits.dofs()), sample_(limits.dofs()) {}

  [[nodiscard]] const JointLimits<N>& limits() const noexcept { return limits_; }

  /// Plans the direct stop from `raw` into `out`, M frozen at the trigger. Real-time
  /// safe: no allocation, no exception. The limits, the state (admit_trigger) and the
  /// model (validate) are checked before anything is planned, and the plan before it is
  /// returned (finite, at rest at its end: else ErrorNumerical). A refused input leaves
  /// `out` untouched; after an ErrorNumerical it is unspecified.
  [[nodiscard]] InputError plan(const BrakeInput<N>& raw, DirectPlan<N>& out) noexcept { return plan(raw, frozen_, out); }

  /// The same, with every torque and torque-rate limit held under the mass matrix and n
  /// of every instant of `model` as well as at the trigger, and the largest reserve and
  /// the largest |dtau_shift| of all kept free of the torque rate (stop_model.hpp).
  [[nodiscard]] InputError plan(const BrakeInput<N>& raw, const StopModel<N>& model, DirectPlan<N>& out) noexcept {
    const Index n = limits_.dofs();
    if (!limits_check_) return limits_check_;
    if (auto e = admit_trigger(raw, n, mass_check_, trigger_); !e) return e;
    if (auto e = validate(model, limits_, mass_check_); !e) return e;
    return plan_admitted(trigger_, model, out);
  }

  /// Largest share of the limits the crossing group of a split may take: the others
  /// keep at least 1 % (a zero share would stop them never).
  static constexpr double kMaxShare = 0.99;
  /// Bisection steps for the share (resolution 0.99 / 2^12, 2.4e-4).
  static constexpr int kShareBisections = 12;

 private:
  template <int>
  friend class CriticalPlanner;  // plans its fallback from the trigger and model it has checked

  /// plan() from a trigger that admit_trigger admitted and a model that validate passed,
  /// for limits that validate passed: what plan() does after its checks.
  [[nodiscard]] InputError plan_admitted(const BrakeInput<N>& in, const StopModel<N>& model, DirectPlan<N>& out) noexcept {
    const Index n = limits_.dofs();
    if (out.dofs() != n) return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(out.dofs()), double(n));
    for (Index j = 0; j < n; ++j)
      bounds_.R[j] = limits_.dtau_max[j] - largest_reserve(model, j) - largest_rate_of_n(model, j);
    bounds_.mass = detail::MassMatrices<N>{&in.M, model.instant, model.instants};
    bounds_.Mdot = in.Mdot + model.dn_dv;
    bounds_on_Mddq(limits_, in.n, bounds_.lo, bounds_.hi);
    for (Index k = 0; k < n; ++k) {
      if (!(bounds_.hi[k] > 0.0))
        return make_error(Result::ErrorTorqueBoundsExcludeZero, Field::tau_max, int(k), -1, bounds_.hi[k], 0.0);
      if (!(bounds_.lo[k] < 0.0))
        return make_error(Result::ErrorTorqueBoundsExcludeZero, Field::tau_min, int(k), -1, bounds_.lo[k], 0.0);
    }
    narrow_to_instants_n(limits_, model, bounds_.lo, bounds_.hi);
    if (auto e = plan_group(in, 1.0, out.group[0]); !e) return e;
    finish(in, 1, 1.0, out);
    if (out.has(kPositionLimitCrossed)) split_at_position_limits(in, out);
    if (!out.finite_and_at_rest()) return make_error(Result::ErrorNumerical, Field::dq, -1, -1, 0.0, 0.0);
    return {};
  }

  /// The trapezoid of the joints that move in `in`, within `share` of the limits.
  [[nodiscard]] InputError plan_group(const BrakeInput<N>& in, double share, DirectRamps<N>& out) noexcept {
    return group_planner_.plan(limits_, bounds_, in, share, out);
  }

  /// The rest of `out` from its first `groups` groups (group 0 with `share`): the
  /// trigger position and M, duration, rest position and flags.
  void finish(const BrakeInput<N>& in, int groups, double share, DirectPlan<N>& out) noexcept {
    out.groups = groups;
    out.share = share;
    out.q0 = in.q;
    out.M = in.M;
    out.duration = 0.0;
    out.q_stop = out.q0;
    for (int g = 0; g < out.groups; ++g) {
      out.duration = std::max(out.duration, out.group[g].duration());
      out.q_stop += out.group[g].p_stop;
    }
    // Positions and speeds in closed form (the sampled instants of stop_flags could
    // miss a joint that passes its limit inside the first ramp and comes back).
    unsigned flags = start_flags(in, limits_);
    out.position_range(q_lo_, q_hi_);
    for (Index j = 0; j < limits_.dofs(); ++j)
      if (!range_inside(q_lo_, q_hi_, j)) flags |= kPositionLimitCrossed;
    for (int g = 0; g < out.groups; ++g)
      if (first_ramp_speeds_up(out.group[g], in.dq)) flags |= kVelocityLimitExceeded;
    out.flags = flags;
  }

  /// The position-limit split (see above): replaces `out` by a split stop that
  /// keeps every joint inside its position limits, where one is found.
  void split_at_position_limits(const BrakeInput<N>& in, DirectPlan<N>& out) noexcept {
    const Index n = limits_.dofs();
    // The crossing joints: beyond a limit anywhere along the stop (exact range).
    out.position_range(q_lo_, q_hi_);
    for (Index j = 0; j < n; ++j) crossing_[j] = range_inside(q_lo_, q_hi_, j) ? 0.0 : 1.0;
    bool others_move = false;
    for (Index j = 0; j < n; ++j) others_move |= crossing_[j] == 0.0 && (in.dq[j] != 0.0 || in.ddq[j] != 0.0);
    if (!others_move) return;  // nothing to take the limits from
    crossing_in_ = in;
    others_in_ = in;
    for (Index j = 0; j < n; ++j) {
      BrakeInput<N>& zeroed = crossing_[j] != 0.0 ? others_in_ : crossing_in_;
      zeroed.dq[j] = 0.0;
      zeroed.ddq[j] = 0.0;
    }
    // Larger shares stop the crossing joints sooner; the smallest that keeps them inside
    // leaves the most to the others. hi always holds a share with which they stay inside.
    DirectRamps<N>& crossing = split_.group[1];
    auto inside = [&](double phi) {
      return plan_group(crossing_in_, phi, crossing).ok() && group_inside(crossing, in.q);
    };
    if (!inside(kMaxShare)) return;
    double lo = 0.0, hi = kMaxShare;
    for (int k = 0; k < kShareBisections; ++k) {
      const double mid = 0.5 * (lo + hi);
      (inside(mid) ? hi : lo) = mid;
    }
    if (!plan_group(crossing_in_, hi, crossing).ok()) return;
    if (!plan_group(others_in_, 1.0 - hi, split_.group[0]).ok()) return;
    finish(in, 2, 1.0 - hi, split_);
    if (!split_.has(kPositionLimitCrossed) && split_within_limits(split_)) out = split_;
  }

  /// Whether a split stop's torque and torque rate stay within the limits under every
  /// mass matrix: each group holds its share at its ramp ends, but the trigger state is
  /// given, not shared (where the groups' trigger torques cancel, their sum can leave the
  /// bounds). The jerk is constant between the groups' ramp ends, so the segment ends are
  /// where to look (the torque at t = 0 is the caller's).
  [[nodiscard]] bool split_within_limits(const DirectPlan<N>& plan) noexcept {
    using detail::kLimitSlack;
    double knots[1 + 3 * DirectPlan<N>::kMaxGroups] = {0.0};
    int count = 1;
    for (int g = 0; g < plan.groups; ++g) {
      const DirectRamps<N>& r = plan.group[g];
      for (double t : {r.r1, r.r1 + r.h, r.duration()}) knots[count++] = t;
    }
    std::sort(knots, knots + count);
    for (int i = 0; i + 1 < count; ++i) {
      if (!(knots[i + 1] > knots[i])) continue;
      plan.sample(knots[i], sample_);  // the segment's jerk, and its start
      jerk_ = sample_.dddq;
      for (int end = 0; end < 2; ++end) {
        if (end == 1) plan.sample(knots[i + 1], sample_);
        rate_.noalias() = bounds_.Mdot * sample_.ddq;
        for (int k = 0; k < bounds_.mass.size(); ++k) {
          sample_.tau.noalias() = bounds_.mass[k] * sample_.ddq;
          if (end == 1 && ((sample_.tau.array() > kLimitSlack * bounds_.hi.array()).any() ||
                           (sample_.tau.array() < kLimitSlack * bounds_.lo.array()).any()))
            return false;
          sample_.tau.noalias() = bounds_.mass[k] * jerk_;  // (reused for the torque rate)
          sample_.tau += rate_;
          if ((sample_.tau.cwiseAbs().array() > kLimitSlack * bounds_.R.array()).any()) return false;
        }
      }
    }
    return true;
  }

  /// Whether the joints of `group` stay inside their position limits from q0 all along
  /// the group's stop (exact range).
  [[nodiscard]] bool group_inside(const DirectRamps<N>& group, const Vector<N>& q0) noexcept {
    q_lo_ = q0;
    q_hi_ = q0;
    group.add_displacement_range(q_lo_, q_hi_);
    for (Index j = 0; j < limits_.dofs(); ++j)
      if (!range_inside(q_lo_, q_hi_, j)) return false;
    return true;
  }

  /// Whether joint j's range [q_lo, q_hi] lies within its position limits.
  [[nodiscard]] bool range_inside(const Vector<N>& q_lo, const Vector<N>& q_hi, Index j) const noexcept {
    return q_lo[j] >= limits_.q_min[j] && q_hi[j] <= limits_.q_max[j];
  }

  /// Whether some joint's speed peaks inside the first ramp above its bound (a joint
  /// accelerating away at the trigger). Closed form: dq_j is quadratic there.
  [[nodiscard]] bool first_ramp_speeds_up(const DirectRamps<N>& group, const Vector<N>& dq0) const noexcept {
    if (group.r1 <= 0.0) return false;
    for (Index j = 0; j < dq0.size(); ++j) {
      const double g = (group.ddq_p[j] - group.ddq0[j]) / group.r1;
      if (g == 0.0) continue;
      const double t = -group.ddq0[j] / g;  // where ddq_j crosses zero
      if (t <= 0.0 || t >= group.r1) continue;
      const double peak = group.dq0[j] + group.ddq0[j] * t + 0.5 * g * t * t;
      if (std::abs(peak) > speed_bound(dq0, limits_, j)) return true;
    }
    return false;
  }

  JointLimits<N> limits_;
  InputError limits_check_;  // validate(limits_), once: the limits never change
  StopModel<N> frozen_;  // no model: M frozen at the trigger, no reserve
  MassMatrixCheck<N> mass_check_;
  BrakeInput<N> trigger_;  // the admitted trigger state (admit_trigger)
  detail::DirectBounds<N> bounds_;  // the current plan's, at the whole share
  detail::DirectGroupPlanner<N> group_planner_;
  Vector<N> q_lo_, q_hi_;                // a plan's or a group's position range
  Vector<N> crossing_;                   // split: 1 for a joint that crossed a position limit, else 0
  Vector<N> jerk_, rate_;                // split: a segment's jerk, Mdot ddq
  BrakeInput<N> crossing_in_, others_in_;  // split: the trigger state of each group
  DirectPlan<N> split_;                   // split: the candidate stop
  BrakeSample<N> sample_;
};

}  // namespace modalbrake
