#pragma once
/// The critical-joint stop: the structure of the frozen-M time-optimal stop, planned in
/// real time (docs/methods/critical.md derives it). With M frozen at the trigger the
/// time-optimal stop holds the critical joint c = argmax |dq0_j| / ddq_max_j at its
/// acceleration limit from a few ms after the trigger to a few ms before rest, and the
/// other joints spend their slack on making c's two ramps short. The critical-joint
/// stop builds exactly that, a piecewise-linear acceleration with six knots:
///
///   0 -> t_in:             entry, constant jerk; ddq_c goes from ddq0_c to a_c = -sign(dq0_c) ddq_max_c
///   t_in -> T - t_out:     middle; c holds a_c, every other joint ramps to one plateau b_j and on
///   T - t_out -> T:        exit, constant jerk from a_pre (a_pre_c = a_c) to rest
///
/// Its parts are in detail/: the torque-rate rows of each mass matrix (critical_rates),
/// the entry's and exit's LPs (critical_ramps), the middle's fixed point
/// (critical_middle), the search over levels and ramp lengths (critical_search) and the
/// exact check at the knots (critical_check). The direct stop is planned too, and kept
/// where it is shorter, where the critical-joint stop crosses a position or speed limit
/// that the direct stop does not, or where no critical-joint stop was found. Every plan
/// is a KnotPlan. The search's LPs spend a budget fixed at construction
/// (critical_budget.hpp), so a plan's worst case is bounded.
#include "modalbrake/brake_io.hpp"
#include "modalbrake/critical_budget.hpp"
#include "modalbrake/detail/critical_frame.hpp"
#include "modalbrake/detail/critical_middle.hpp"
#include "modalbrake/detail/critical_search.hpp"
#include "modalbrake/direct_stop.hpp"
#include "modalbrake/knot_plan.hpp"
#include "modalbrake/mass_matrix_check.hpp"
#include "modalbrake/stop_model.hpp"
#include "modalbrake/trigger_check.hpp"

namespace modalbrake {

template <int N>
class CriticalPlanner {
 public:
  /// Fractions of ddq_max_c that c holds, tried in turn.
  static constexpr auto& kLevels = detail::CriticalSearch<N>::kLevels;
  /// Bisection between the shortest ramps and straight-line ramps: at most this many
  /// steps, until the stop's duration is known within this fraction.
  static constexpr int kBisections = detail::CriticalSearch<N>::kBisections;
  static constexpr double kBisectionTolerance = detail::kBisectionTolerance;
  /// Fixed-point steps of the middle's ramps.
  static constexpr int kMiddleIterations = detail::CriticalMiddle<N>::kIterations;

  /// Allocates every workspace for `limits.dofs()` joints; `budget`: the work each plan
  /// may do (critical_budget.hpp). Not real-time safe.
  explicit CriticalPlanner(const JointLimits<N>& limits, const CriticalBudget& budget = {})
      : limits_(limits), limits_check_(validate(limits)), direct_(limits), frozen_(limits.dofs()),
        mass_check_(limits.dofs()), trigger_(limits.dofs()),
        direct_plan_(limits.dofs()), search_(limits.dofs(), budget), sample_(limits.dofs()) {}

  [[nodiscard]] const JointLimits<N>& limits() const noexcept { return limits_; }
  /// The direct stop's planner this planner falls back to (same limits).
  [[nodiscard]] DirectPlanner<N>& direct_planner() noexcept { return direct_; }
  /// LP solves and simplex pivots the last plan spent of its budget.
  [[nodiscard]] int last_lp_solves() const noexcept { return search_.lp_solves(); }
  [[nodiscard]] int last_pivots() const noexcept { return search_.pivots(); }

  /// Plans the stop from `raw` into `out`, M frozen at the trigger. Real-time safe: no
  /// allocation, no exception. The limits, the state (admit_trigger) and the model
  /// (validate) are checked before anything is planned, and the plan before it is
  /// returned (finite, at rest at its end: else ErrorNumerical). A refused input leaves
  /// `out` untouched; after an ErrorNumerical it is unspecified.
  [[nodiscard]] InputError plan(const BrakeInput<N>& raw, KnotPlan<N>& out) noexcept { return plan(raw, frozen_, out); }

  /// The same, every torque and torque-rate limit held under the instants of `model` as
  /// well, each with its own M, Mdot, n, rate of n and reserve (timed: each phase under
  /// those around it; stop_model.hpp).
  [[nodiscard]] InputError plan(const BrakeInput<N>& raw, const StopModel<N>& model, KnotPlan<N>& out) noexcept {
    if (!limits_check_) return limits_check_;
    if (auto e = admit_trigger(raw, limits_.dofs(), mass_check_, trigger_); !e) return e;
    if (auto e = validate(model, limits_, mass_check_); !e) return e;
    if (out.dofs() != limits_.dofs())
      return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(out.dofs()), double(limits_.dofs()));
    const BrakeInput<N>& in = trigger_;
    if (auto e = direct_.plan_admitted(in, model, direct_plan_); !e) return e;
    out.assign(direct_plan_, in.dq, sample_);
    if (search_.plan(limits_, in, model) && better(search_.candidate(), out)) out = search_.candidate();
    if (search_.budget_exhausted()) out.flags |= kWorkBudgetExhausted;
    if (!out.finite_and_at_rest()) return make_error(Result::ErrorNumerical, Field::dq, -1, -1, 0.0, 0.0);
    return {};
  }

 private:
  /// Whether plan `a` should replace `b`: fewer position and speed flags, then shorter.
  static bool better(const KnotPlan<N>& a, const KnotPlan<N>& b) noexcept {
    auto count = [](unsigned f) { return int((f & kPositionLimitCrossed) != 0u) + int((f & kVelocityLimitExceeded) != 0u); };
    const int fa = count(a.flags), fb = count(b.flags);
    return fa != fb ? fa < fb : a.duration < b.duration;
  }

  JointLimits<N> limits_;
  InputError limits_check_;  // validate(limits_), once: the limits never change
  DirectPlanner<N> direct_;
  StopModel<N> frozen_;
  MassMatrixCheck<N> mass_check_;
  BrakeInput<N> trigger_;  // the admitted trigger state (admit_trigger)
  DirectPlan<N> direct_plan_;
  detail::CriticalSearch<N> search_;
  BrakeSample<N> sample_;
};

}  // namespace modalbrake
