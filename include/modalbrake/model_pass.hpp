#pragma once
/// The joint-space stops planned with the robot model: M frozen at the trigger breaks the
/// limits on the real robot, whose M(q), Mdot and n change along the stop, so the stop is
/// planned again with the model evaluated along the plan (StopModel). The limits'
/// torque interface (torque_interface.hpp) says which torque is bounded and whose rate:
/// "the rate of n" below is the rate beyond M ddq's of that torque (rate_beyond_Mddq),
/// and the torque bounds carry n at each instant where the bounded torque carries n.
///
/// - Direct stop: one pass. M and n at the end of the first ramp, the middle of the
///   plateau, the start of the last ramp and rest (for a position-limit split, the later
///   first-ramp end, the start of each group's last ramp and rest: model_instants.hpp),
///   every torque and torque-rate limit held under each; the
///   rate of n kept free, as its largest magnitude at the trigger state with the
///   accelerations it reaches first (ddq0 and the plateau: n's rate is linear in ddq),
///   plus kRateMargin. Where the check (below) finds its torque beyond its bound, it is
///   planned again with the model at that torque's peak as one more instant, at most
///   kMaxTorquePeaks times: along a long plateau gravity is not linear in q, and its peak
///   can lie between the instants.
/// - Critical-joint stop: at its first three inner knots (the entry's end and the
///   middle's ramp ends, where the torque rate peaks at speed) and rest, M, Mdot, n and
///   the rate of n, signed (dn/dq dq and dn/d(dq)), there and at the trigger; each
///   instant's rows then hold the robot there. Those instants move with the plan (the
///   rest position most), so it is planned again from its own plan until it has the
///   kind, instants (within kInstantTolerance of the stop) and rest position (within
///   kRestPositionTolerance) of the plan it came from (the first model pass: the frozen
///   plan; a plan that has them was planned with the model at its own points), at most
///   kMaxSettlingPasses times after the first;
///   where two plans keep taking turns, the one whose rated torque rate just inside its
///   knots is lower is kept.
/// - Both are then checked with the model between the instants (model_check.hpp): at
///   every knot and at kCheckPoints points inside the long segments (more inside one
///   that travels far, within the same bound of evaluations). A critical stop
///   beyond its limits there is planned once more with the excess kept free of the torque
///   rate (backed off), and, still beyond, gives way to the direct stop with the model
///   (its torque peaks held) where that goes less far beyond; a stop still beyond is
///   flagged kModelLimitExceeded.
///
/// The modal stops keep the paper's frozen M and are not planned here.
#include <algorithm>
#include <cmath>

#include "modalbrake/critical_stop.hpp"
#include "modalbrake/direct_stop.hpp"
#include "modalbrake/knot_plan.hpp"
#include "modalbrake/model_check.hpp"
#include "modalbrake/model_instants.hpp"
#include "modalbrake/model/robot_model.hpp"

namespace modalbrake {

/// Share of dtau_max kept free besides the rate of n, for what the plan does not model:
/// M, Mdot and n's rate between the instants where it holds them (the direct stop: Mdot
/// at the trigger) and the feedback's correction of tracking errors. A critical stop
/// rides the torque-rate limit for most of its ramps; without it the study's closed loop
/// reached 1.000002 of it.
constexpr double kRateMargin = 1e-3;
/// How far beyond its limits, with the model, a stop may go unflagged
/// (kModelLimitExceeded): the share its torque-rate rows keep free (kRateMargin). A
/// critical stop beyond it (unsettled, at its knots: its instants come from the other
/// plan of the pair; or in the check) is compared with the direct stop with the model.
constexpr double kModelLimitTolerance = kRateMargin;

template <int N>
class ModelPass {
 public:
  /// Passes of the critical-joint stop after its first model pass.
  static constexpr int kMaxSettlingPasses = 3;
  /// Times the direct stop with the model is planned again with a torque peak its check
  /// found as one more instant (hold_torque_peaks).
  static constexpr int kMaxTorquePeaks = StopModel<N>::kMaxInstants - kMaxModelInstants;
  /// Planner calls of the critical-joint stop at most: the frozen plan, the first model
  /// pass, the settling passes, the backed-off pass and the direct stop's two and its
  /// torque peaks'.
  static constexpr int kMaxPlannerCalls = 2 + kMaxSettlingPasses + 1 + 2 + kMaxTorquePeaks;
  /// Points inside each segment at which a stop is checked with the model, and the
  /// check's model evaluations at most (model_check.hpp).
  static constexpr int kCheckPoints = ModelCheck<N>::kCheckPoints;
  static constexpr int kMaxCheckEvaluations = ModelCheck<N>::kMaxEvaluations;
  /// Model evaluations of the direct stop's plan() at most: the trigger, the instants
  /// and the check, and each torque peak's instant and check.
  static constexpr int kMaxDirectModelEvaluations =
      1 + kMaxModelInstants + kMaxCheckEvaluations + kMaxTorquePeaks * (1 + kMaxCheckEvaluations);
  /// Model evaluations of the critical stop's plan() at most: the trigger, each pass's
  /// instants, an unsettled pair's knots, the check, the backed-off pass's instants and
  /// check, and the direct stop's (reached where one plan of the pair keeps the limits at
  /// its knots and the check finds it beyond; where neither does, the pair gives way to
  /// the direct stop with its own check, and nothing is checked or backed off after it).
  static constexpr int kMaxModelEvaluations = 1 + (2 + kMaxSettlingPasses) * kMaxModelInstants +
                                              2 * KnotPlan<N>::kMaxKnots + 2 * kMaxCheckEvaluations +
                                              kMaxDirectModelEvaluations;
  /// Allocates every workspace for `dofs` joints. Not real-time safe.
  explicit ModelPass(Index dofs)
      : direct_model_(checked_dofs<N>(dofs)), critical_model_(dofs), direct_{DirectPlan<N>(dofs), DirectPlan<N>(dofs)},
        knots_{KnotPlan<N>(dofs), KnotPlan<N>(dofs)}, check_(dofs), trigger_(dofs), at_(dofs), sample_(dofs),
        rate_(Vector<N>::Zero(dofs)), shift_(Vector<N>::Zero(dofs)), slope_(Matrix<N>::Zero(dofs, dofs)) {}

  [[nodiscard]] Index dofs() const noexcept { return rate_.size(); }
  /// How many times the planner was called by the last plan().
  [[nodiscard]] int planner_calls() const noexcept { return calls_; }
  /// How many times the last plan() evaluated the model (at most kMaxModelEvaluations,
  /// kMaxDirectModelEvaluations for the direct stop).
  [[nodiscard]] int model_evaluations() const noexcept { return evaluations_ + check_.evaluations(); }

  /// The direct stop from `in` with `model` (the top of this file) into `out`. `in` is
  /// used as given (its M, Mdot and n too); `model` is evaluated at the trigger state and
  /// along the plan. Real-time safe. A refused input or model error leaves `out` untouched.
  /// It is checked with the model just inside the ends of its segments and at
  /// kCheckPoints points inside those longer than ModelCheck::kLongSegmentShare of the
  /// stop (inside every one where the trigger state takes it beyond the velocity or
  /// acceleration limits, as the critical stop); where its torque goes beyond
  /// kModelLimitTolerance there, its torque peaks are held (hold_torque_peaks), and the
  /// stop is flagged kModelLimitExceeded where it is still beyond.
  template <class Model>
  [[nodiscard]] InputError plan(DirectPlanner<N>& planner, const BrakeInput<N>& in, Model& model,
                                DirectPlan<N>& out) noexcept {
    calls_ = 0;
    evaluations_ = 0;
    check_.start();
    if (auto e = check_sizes(planner.limits(), model, out); !e) return e;
    rate_for(planner.limits().torque_interface);
    if (auto e = plan_direct(planner, in, model, direct_[1]); !e) return e;
    if (direct_[1].duration > 0.0) {
      knots_[0].assign(direct_[1], in.dq, sample_);
      double ratio = 0.0;
      if (auto e = check_.checked_ratio(knots_[0], planner.limits(), model, ratio); !e) return e;
      if (auto e = hold_torque_peaks(planner, in, model, ratio); !e) return e;
      if (ratio > 1.0 + kModelLimitTolerance) direct_[1].flags |= kModelLimitExceeded;
    }
    out = direct_[1];
    return {};
  }

  /// The critical-joint stop from `in` with `model` (the top of this file) into `out`;
  /// as the direct one, with at most kMaxPlannerCalls planner calls. It is checked with
  /// the model just inside the ends of its segments and at kCheckPoints points inside
  /// those longer than ModelCheck::kLongSegmentShare of the stop, or inside every segment
  /// where the trigger state takes it beyond the velocity or acceleration limits
  /// (ModelCheck::kBeyondLimitsFlags: a joint accelerating along its motion near its
  /// speed limit, where the rate of n peaks between the instants the rows hold it at). Where it goes
  /// beyond kModelLimitTolerance there, it is planned once more backed off (backed_off)
  /// and checked again; still beyond, the direct stop with the model, checked the same
  /// way and its torque peaks held (hold_torque_peaks), is kept where it goes less far
  /// beyond (where an unsettled pair keeps neither plan within the limits at its knots,
  /// against the better of the pair there, and that choice is final: the direct stop is
  /// planned and checked once per plan); flagged
  /// kModelLimitExceeded where the stop kept is beyond. A direct stop refused with the
  /// model (its reserve of the rate of n at its largest leaves no torque rate) or a model
  /// error along it leaves the critical stop, flagged.
  template <class Model>
  [[nodiscard]] InputError plan(CriticalPlanner<N>& planner, const BrakeInput<N>& in, Model& model,
                                KnotPlan<N>& out) noexcept {
    calls_ = 0;
    evaluations_ = 0;
    check_.start();
    direct_planned_ = false;
    if (auto e = check_sizes(planner.limits(), model, out); !e) return e;
    rate_for(planner.limits().torque_interface);
    if (auto e = plan_critical(planner, in, model, out); !e) return e;
    if (out.duration == 0.0 || (out.flags & kModelLimitExceeded) || direct_planned_) return {};
    double ratio = 0.0;
    if (auto e = check_.checked_ratio(out, planner.limits(), model, ratio); !e) return e;
    if (ratio <= 1.0 + kModelLimitTolerance) return {};
    if (out.critical) {
      if (auto e = backed_off(planner, in, model, out, ratio); !e) return e;
      if (ratio <= 1.0 + kModelLimitTolerance) return {};
    }
    double ratio_direct = 0.0;
    if (direct_with_model(planner, in, model, ratio_direct).ok() && ratio_direct < ratio) {
      out = knots_[0];
      ratio = ratio_direct;
    }
    if (ratio > 1.0 + kModelLimitTolerance) out.flags |= kModelLimitExceeded;
    return {};
  }

 private:
  /// plan(DirectPlanner) once the sizes are checked.
  template <class Model>
  [[nodiscard]] InputError plan_direct(DirectPlanner<N>& planner, const BrakeInput<N>& in, Model& model,
                                       DirectPlan<N>& out) noexcept {
    DirectPlan<N>& frozen = direct_[0];
    if (auto e = call(planner, in, frozen); !e) return e;
    if (frozen.duration == 0.0) {
      out = frozen;
      return {};
    }
    if (auto e = evaluate(model, in, trigger_); !e) return e;
    // The rate beyond M ddq's at ddq0 and at the plateau, largest magnitude per joint,
    // kept free everywhere: the model has no signed rate of n (dtau_shift, dn_dv zero).
    Vector<N>& reserve = direct_model_.dtau_reserve;
    rate_beyond_Mddq(trigger_, shift_, slope_);
    rate_ = shift_;
    rate_.noalias() += slope_ * in.ddq;
    reserve = rate_.cwiseAbs();
    sample_.ddq = frozen.group[0].ddq_p;
    if (frozen.groups > 1) sample_.ddq += frozen.group[1].ddq_p;
    rate_ = shift_;
    rate_.noalias() += slope_ * sample_.ddq;
    reserve = reserve.cwiseMax(rate_.cwiseAbs());
    reserve += kRateMargin * planner.limits().dtau_max;
    if (auto e = model_along(frozen, in, model, false, direct_model_); !e) return e;
    if (auto e = call(planner, in, direct_model_, direct_[1]); !e) return e;
    out = direct_[1];
    return {};
  }

  /// plan(CriticalPlanner) once the sizes are checked.
  template <class Model>
  [[nodiscard]] InputError plan_critical(CriticalPlanner<N>& planner, const BrakeInput<N>& in, Model& model,
                                         KnotPlan<N>& out) noexcept {
    KnotPlan<N>* made_from = &knots_[0];
    KnotPlan<N>* plan = &knots_[1];
    if (auto e = call(planner, in, *made_from); !e) return e;
    if (made_from->duration == 0.0) {
      out = *made_from;
      return {};
    }
    if (auto e = evaluate(model, in, trigger_); !e) return e;
    critical_model_.timed = true;
    critical_model_.dtau_reserve = kRateMargin * planner.limits().dtau_max;
    rate_beyond_Mddq(trigger_, critical_model_.dtau_shift, critical_model_.dn_dv);
    // The first model pass from the frozen plan, then at most kMaxSettlingPasses more.
    for (int pass = 0;; ++pass) {
      if (auto e = critical_pass(planner, in, model, *made_from, *plan); !e) return e;
      if (same_model_points(*plan, *made_from)) {
        out = *plan;
        return {};
      }
      if (pass == kMaxSettlingPasses) break;
      std::swap(made_from, plan);
    }
    double ratio_plan = 0.0, ratio_made_from = 0.0;
    if (auto e = check_.ratio_with_model(*plan, planner.limits(), model, ratio_plan); !e) return e;
    if (auto e = check_.ratio_with_model(*made_from, planner.limits(), model, ratio_made_from); !e) return e;
    const double ratio = std::min(ratio_plan, ratio_made_from);
    out = ratio_plan < ratio_made_from ? *plan : *made_from;
    if (ratio <= 1.0 + kModelLimitTolerance) return {};
    // Neither keeps the limits at its own knots: the direct stop with the model, whose
    // one pass holds the rate of n everywhere, checked as a stop is and its torque peaks
    // held, where it does better. The stop kept is then final: the direct stop is
    // checked, and the pair's plan beyond its limits is flagged.
    double ratio_direct = 0.0;
    const bool direct = direct_with_model(planner, in, model, ratio_direct).ok();
    if (direct && ratio_direct < ratio) out = knots_[0];
    const double kept = direct ? std::min(ratio, ratio_direct) : ratio;
    if (kept > 1.0 + kModelLimitTolerance) out.flags |= kModelLimitExceeded;
    return {};
  }

  /// The critical stop `out`, which the check finds `ratio` of its limits, planned once
  /// more from itself with that excess (and kRateMargin) kept free of the torque rate at
  /// every instant: between the instants the robot's torque rate departs from the rows'
  /// by about as much as at the peak the check found. Kept in `out`, with its checked
  /// ratio in `ratio`, where it goes less far beyond.
  template <class Model>
  [[nodiscard]] InputError backed_off(CriticalPlanner<N>& planner, const BrakeInput<N>& in, Model& model,
                                      KnotPlan<N>& out, double& ratio) noexcept {
    critical_model_.dtau_reserve += (ratio - 1.0 + kRateMargin) * planner.limits().dtau_max;
    knots_[0] = out;
    if (auto e = critical_pass(planner, in, model, knots_[0], knots_[1]); !e) return e;
    double ratio_backed_off = 0.0;
    if (auto e = check_.checked_ratio(knots_[1], planner.limits(), model, ratio_backed_off); !e) return e;
    if (ratio_backed_off < ratio) {
      out = knots_[1];
      ratio = ratio_backed_off;
    }
    return {};
  }

  /// The direct stop with the model as a knot plan into knots_[0], and its ratio with
  /// the model as a stop is checked (ModelCheck::checked_ratio) into `ratio`, its torque
  /// peaks held (hold_torque_peaks).
  template <class Model>
  [[nodiscard]] InputError direct_with_model(CriticalPlanner<N>& planner, const BrakeInput<N>& in, Model& model,
                                             double& ratio) noexcept {
    direct_planned_ = true;
    if (auto e = plan_direct(planner.direct_planner(), in, model, direct_[1]); !e) return e;
    knots_[0].assign(direct_[1], in.dq, sample_);
    if (auto e = check_.checked_ratio(knots_[0], planner.limits(), model, ratio); !e) return e;
    return hold_torque_peaks(planner.direct_planner(), in, model, ratio);
  }

  /// The direct stop with the model in direct_[1] and its knots in knots_[0], which the
  /// check (checked_ratio) found `ratio` of its limits: while its torque is
  /// beyond its bound there, planned again with the model at the torque's peak as one more
  /// instant of direct_model_ (the instants hold M and n where they are; gravity is not
  /// linear in q between them), at most kMaxTorquePeaks times. The plan that goes least far
  /// beyond is kept in both, its ratio in `ratio`; a peak the planner refuses ends the search.
  template <class Model>
  [[nodiscard]] InputError hold_torque_peaks(DirectPlanner<N>& planner, const BrakeInput<N>& in, Model& model,
                                             double& ratio) noexcept {
    const KnotPlan<N>* checked = &knots_[0];  // the plan the check ran on last
    for (int peak = 0; peak < kMaxTorquePeaks; ++peak) {
      if (ratio <= 1.0 + kModelLimitTolerance || check_.torque_ratio() <= 1.0 + kModelLimitTolerance) return {};
      // kMaxModelInstants + kMaxTorquePeaks fit
      if (auto e = add_instant(*checked, check_.torque_peak_time(), in, model, false, direct_model_); !e) return e;
      if (!call(planner, in, direct_model_, direct_[0]).ok()) return {};
      knots_[1].assign(direct_[0], in.dq, sample_);
      double candidate = 0.0;
      if (auto e = check_.checked_ratio(knots_[1], planner.limits(), model, candidate); !e) return e;
      checked = &knots_[1];
      if (candidate < ratio) {
        ratio = candidate;
        direct_[1] = direct_[0];
        knots_[0] = knots_[1];
      }
    }
    return {};
  }

  template <class Model, class Plan>
  [[nodiscard]] InputError check_sizes(const JointLimits<N>& limits, const Model& model, const Plan& out) const noexcept {
    const Index n = limits.dofs();
    if (model.dofs() != n) return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(model.dofs()), double(n));
    if (dofs() != n || out.dofs() != n)
      return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(out.dofs() != n ? out.dofs() : dofs()),
                        double(n));
    return {};
  }

  /// Has the model evaluated for the rate of the torque that `torque` rate-limits (ModelState::rated_torque).
  void rate_for(TorqueInterface torque) noexcept { trigger_.rated_torque = at_.rated_torque = torque; }

  /// The model at the state `x` (a BrakeInput or a BrakeSample), counted.
  template <class Model, class State>
  [[nodiscard]] InputError evaluate(Model& model, const State& x, ModelState<N>& out) noexcept {
    ++evaluations_;
    return model.dynamics(x.q, x.dq, out);
  }

  template <class Planner, class... Args>
  [[nodiscard]] InputError call(Planner& planner, Args&&... args) noexcept {
    ++calls_;
    return planner.plan(args...);
  }

  /// `plan`: the critical stop with the model taken along `from` (the trigger's terms set).
  template <class Model>
  [[nodiscard]] InputError critical_pass(CriticalPlanner<N>& planner, const BrakeInput<N>& in, Model& model,
                                         const KnotPlan<N>& from, KnotPlan<N>& plan) noexcept {
    if (auto e = model_along(from, in, model, true, critical_model_); !e) return e;
    return call(planner, in, critical_model_, plan);
  }

  /// The instants of `p` (model_instants) into `m`, with M, Mdot and n there from the
  /// model and, with `signed_rates`, the signed rate of n there (else the rates and
  /// reserve of `m` at the trigger).
  template <class Model, class Plan>
  [[nodiscard]] InputError model_along(const Plan& p, const BrakeInput<N>& in, Model& model, bool signed_rates,
                                       StopModel<N>& m) noexcept {
    double t[kMaxModelInstants];
    const int count = model_instants(p, t);
    m.instants = 0;
    for (int k = 0; k < count; ++k)  // count <= kMaxModelInstants
      if (auto e = add_instant(p, t[k], in, model, signed_rates, m); !e) return e;
    return {};
  }

  /// The model at time t of `p` appended to `m` as an instant: M, Mdot and n there and,
  /// with `signed_rates`, the signed rate of n there (else the rates and reserve of `m`
  /// at the trigger). `m` has room for it.
  template <class Model, class Plan>
  [[nodiscard]] InputError add_instant(const Plan& p, double t, const BrakeInput<N>& in, Model& model,
                                       bool signed_rates, StopModel<N>& m) noexcept {
    p.sample(t, sample_);
    if (auto e = evaluate(model, sample_, at_); !e) return e;
    ModelInstant<N>& at = *m.add(t, at_.M, in);
    at.Mdot = at_.Mdot;
    at.n = at_.n;
    if (signed_rates) rate_beyond_Mddq(at_, at.dtau_shift, at.dn_dv);
    return {};
  }

  StopModel<N> direct_model_, critical_model_;
  DirectPlan<N> direct_[2];
  KnotPlan<N> knots_[2];
  ModelCheck<N> check_;
  ModelState<N> trigger_, at_;
  BrakeSample<N> sample_;
  Vector<N> rate_, shift_;
  Matrix<N> slope_;
  int calls_ = 0;
  int evaluations_ = 0;
  bool direct_planned_ = false;  // whether this plan() has planned (and checked) the direct stop with the model
};

}  // namespace modalbrake
