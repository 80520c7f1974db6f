#pragma once
/// The search of the critical-joint stop (critical_stop.hpp, docs/methods/critical.md):
/// the critical joint c, the level of its limit it holds, and the entry and exit, as
/// short as the ramp LPs allow or lengthened towards straight-line ramps by bisection,
/// until a candidate keeps every limit; then once more with the joints the entry speeds
/// past their velocity limit held back.
#include <algorithm>
#include <cmath>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/detail/critical_check.hpp"
#include "modalbrake/detail/critical_frame.hpp"
#include "modalbrake/detail/critical_middle.hpp"
#include "modalbrake/detail/critical_ramps.hpp"
#include "modalbrake/detail/critical_rates.hpp"
#include "modalbrake/detail/tolerances.hpp"
#include "modalbrake/knot_plan.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/stop_model.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake::detail {

template <int N>
class CriticalSearch {
 public:
  /// Fractions of ddq_max_c that c holds, tried in turn.
  static constexpr double kLevels[] = {1.0, 0.97, 0.93, 0.85, 0.7};
  /// Bisection between the shortest ramps and straight-line ramps: at most this many
  /// steps, until the stop's duration is known within kBisectionTolerance.
  static constexpr int kBisections = 6;

  /// Allocates for `dofs` joints; `budget`: what each plan may spend on its LPs. Not
  /// real-time safe.
  explicit CriticalSearch(Index dofs, const CriticalBudget& budget = {})
      : rates_(dofs), ramps_(dofs, budget), middle_(dofs), check_(dofs), candidate_(dofs), best_(dofs), first_(dofs),
        target_(Vector<N>::Zero(dofs)), a_in_(Vector<N>::Zero(dofs)), a_pre_(Vector<N>::Zero(dofs)),
        short_in_(Vector<N>::Zero(dofs)), short_pre_(Vector<N>::Zero(dofs)) {
    middle_ramps_.b = Vector<N>::Zero(dofs);
  }

  /// The critical-joint stop from the admitted trigger `in` under `model` into
  /// candidate(), if one is found. Real-time safe.
  bool plan(const JointLimits<N>& L, const BrakeInput<N>& in, const StopModel<N>& model) noexcept {
    const Index n = L.dofs();
    ramps_.start();
    rates_.set(L, in, model);
    double t_ref = 0.0;  // time scale of the LPs: a full acceleration ramp at the jerk limit
    for (Index j = 0; j < n; ++j) t_ref = std::max(t_ref, L.ddq_max[j] / L.dddq_max[j]);
    Index c = 0;
    for (Index j = 1; j < n; ++j)
      if (std::abs(in.dq[j]) / L.ddq_max[j] > std::abs(in.dq[c]) / L.ddq_max[c]) c = j;
    if (in.dq[c] == 0.0) return false;
    // A joint that the entry speeds up past its velocity limit (it helps c's ramp by
    // accelerating along its motion, or the trigger accelerates it so) is held back in a
    // second search: its acceleration at the entry's end may not point along its motion,
    // and brakes it enough that its speed peaks within the limit (RampLps::speed_room).
    if (!search(L, in, t_ref, c, 0u)) return false;
    if (speeding_ == 0u) return true;
    // The first candidate stays where none holds those joints back, or where the one
    // found still speeds and is not shorter.
    first_ = candidate_;
    if (!search(L, in, t_ref, c, speeding_) || (speeding_ != 0u && candidate_.duration >= first_.duration))
      candidate_ = first_;
    return true;
  }

  [[nodiscard]] const KnotPlan<N>& candidate() const noexcept { return candidate_; }
  /// Whether the last plan() ran out of its budget (candidate() is then the best found).
  [[nodiscard]] bool budget_exhausted() const noexcept { return ramps_.exhausted(); }
  /// LP solves and pivots the last plan() spent.
  [[nodiscard]] int lp_solves() const noexcept { return ramps_.lp_solves(); }
  [[nodiscard]] int pivots() const noexcept { return ramps_.pivots(); }

 private:
  /// The shortest candidate that keeps every limit with joint c critical and the joints
  /// of `held_back` held back, into candidate_: at the first level where one is found,
  /// the entry and exit as short as the LPs allow or, if the middle does not fit,
  /// lengthened towards straight-line ramps (where every joint goes straight to the
  /// target, and the middle is the plateau target, which always fits) by bisection.
  bool search(const JointLimits<N>& L, const BrakeInput<N>& in, double t_ref, Index c, unsigned held_back) noexcept {
    for (double level : kLevels) {
      const double a_c = (in.dq[c] > 0.0 ? -1.0 : 1.0) * level * L.ddq_max[c];
      target_ = in.dq * (a_c / in.dq[c]);
      const CriticalFrame<N> f{L, in, rates_, t_ref, c, held_back, a_c, target_};
      bool entry_found = false, exit_found = false;
      const double entry = ramps_.shortest(f, Phase::Entry, a_in_, entry_found);
      const double exit = ramps_.shortest(f, Phase::Exit, a_pre_, exit_found);
      if (!(entry < kInf && exit < kInf)) continue;
      if (entry_found && exit_found && try_candidate(f, entry, exit)) return true;
      // Lengthened by a fraction of the way to the straight-line ramps, each LP from
      // the side of the target of the shortest ramps' accelerations.
      const double entry_line = std::max(ramps_.line_ramp(f, Phase::Entry), entry);
      const double exit_line = std::max(ramps_.line_ramp(f, Phase::Exit), exit);
      short_in_ = a_in_;
      short_pre_ = a_pre_;
      const auto lengthened = [&](double fraction) {
        const double t_in = entry + fraction * (entry_line - entry), t_out = exit + fraction * (exit_line - exit);
        a_in_ = short_in_;
        a_pre_ = short_pre_;
        return ramps_.closest(f, Phase::Entry, t_in, a_in_) && ramps_.closest(f, Phase::Exit, t_out, a_pre_) &&
               try_candidate(f, t_in, t_out);
      };
      if (!lengthened(1.0)) continue;
      best_ = candidate_;
      best_speeding_ = speeding_;
      double f_fails = 0.0, f_holds = 1.0;
      // Until the stop is known within kBisectionTolerance (T grows by half the ramps' growth).
      const double growth = 0.5 * (entry_line - entry + exit_line - exit);
      for (int k = 0; k < kBisections && (f_holds - f_fails) * growth > kBisectionTolerance * best_.duration; ++k) {
        const double fraction = 0.5 * (f_fails + f_holds);
        if (lengthened(fraction)) {
          f_holds = fraction;
          best_ = candidate_;
          best_speeding_ = speeding_;
        } else {
          f_fails = fraction;
        }
      }
      candidate_ = best_;
      speeding_ = best_speeding_;
      return true;
    }
    return false;
  }

  /// The candidate with an entry of t_in and an exit of t_out (their accelerations
  /// a_in_, a_pre_ planned) into candidate_; false if none keeps every limit.
  bool try_candidate(const CriticalFrame<N>& f, double t_in, double t_out) noexcept {
    const double length = plateau_length(f, t_in, t_out);
    if (!(length > 0.0 && middle_.settle(f, a_in_, a_pre_, t_in, t_out, length, middle_ramps_))) return false;
    // Most lengthened candidates that fail have the middle's plateau beyond an
    // acceleration limit: known before the knots are integrated (the check has it too).
    for (Index j = 0; j < f.limits.dofs(); ++j)
      if (std::abs(middle_ramps_.b[j]) > kLimitSlack * f.limits.ddq_max[j]) return false;
    return check_.assemble(f, CriticalPhases<N>{t_in, t_out, length, a_in_, a_pre_, middle_ramps_}, candidate_,
                           speeding_);
  }

  /// How long c holds a_c between an entry of t_in and an exit of t_out: its area.
  [[nodiscard]] static double plateau_length(const CriticalFrame<N>& f, double t_in, double t_out) noexcept {
    const BrakeInput<N>& in = f.in;
    return (-in.dq[f.c] - (in.ddq[f.c] + f.a_c) * (0.5 * t_in) - f.a_c * (0.5 * t_out)) / f.a_c;
  }

  CriticalRates<N> rates_;
  RampLps<N> ramps_;
  CriticalMiddle<N> middle_;
  CriticalCheck<N> check_;
  KnotPlan<N> candidate_, best_, first_;  // first_: the candidate of the search that holds no joint back
  unsigned speeding_ = 0u, best_speeding_ = 0u;  // bit masks of joints: candidate_'s, best_'s
  Vector<N> target_, a_in_, a_pre_, short_in_, short_pre_;
  MiddleRamps<N> middle_ramps_;
};

}  // namespace modalbrake::detail
