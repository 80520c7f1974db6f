#pragma once
/// The stop on the path: s(t) from the trigger state (s, ds/dt, d^2s/dt^2) to rest, with
/// every joint limit (path_constraints.hpp) kept along q(s(t)), planned from the path's
/// precomputed dynamics (path_dynamics.hpp) without calling the robot model.
///
/// Braking: d^2s/dt^2 follows the lowest value the limits allow at each step of a time
/// grid (kTargetSteps steps over the estimated stop by default), at the steepest jerk the jerk and
/// torque-rate limits allow towards it. Exit: from a braking state the jerk rises at
/// once to the largest the limits allow, until d^2s/dt^2 is back at zero; the speed left
/// then, v - a^2 / (2 j) over the last step, falls as the switch comes later, and the
/// switch is where it is zero: bracketed over the grid's knots, then kSwitchIterations of
/// regula falsi. The last step lands at
/// rest with the constant jerk a^2 / (2 v). The planned s(t) is then checked at every
/// step's length (peak_ratio); above 1 it is planned again with the limits scaled by the
/// excess, at most kAttempts times. Where the path is too short for an exit within the
/// limits, the stop that ends on it with the least common scaling of the limits is
/// returned, flagged kPathEndsBeforeRest.
#include <algorithm>
#include <cmath>

#include "modalbrake/detail/path_knots.hpp"
#include "modalbrake/path/path_constraints.hpp"
#include "modalbrake/path/path_plan.hpp"
#include "modalbrake/path/path_plan_check.hpp"
#include "modalbrake/path/path_state.hpp"

namespace modalbrake {

template <int N>
class PathStopPlanner {
 public:
  static constexpr int kTargetSteps = 48;
  /// Braking grids tried until one fits the stop.
  static constexpr int kGridAttempts = 4;
  /// Root-finding steps of the switch from braking to the exit.
  static constexpr int kSwitchIterations = 6;
  /// The braking goes on until the exit would need this many times the largest jerk.
  static constexpr double kLookAhead = 2.0;
  /// Most points at which verify() looks inside one segment.
  static constexpr int kMaxVerifyPoints = 64;
  static constexpr int kAttempts = 4;
  /// Steps of the least scaling of the limits that lets a stop end on a short path.
  static constexpr int kPathEndSteps = 8;
  /// Share of each limit the braking leaves unused, for what the knots do not see.
  static constexpr double kMargin = 2e-4;

  /// Copies the limits and allocates the workspace; `target_steps`: the braking grid's
  /// steps over the estimated stop (more: closer to the limits, slower). Not real-time safe.
  explicit PathStopPlanner(const JointLimits<N>& limits, int target_steps = kTargetSteps)
      : limits_(limits), per_(limits), c_(limits.dofs()), target_steps_(std::clamp(target_steps, 8, PathPlan<N>::kMaxKnots / 3)) {}

  [[nodiscard]] const JointLimits<N>& limits() const noexcept { return limits_; }

  /// The stop from `x0` on the path of `dynamics` into `out`. Real-time safe. A refused
  /// input leaves `out` untouched.
  [[nodiscard]] InputError plan(const PathDynamics<N>& dynamics, const PathState& x0, PathPlan<N>& out) noexcept {
    if (auto e = check(dynamics, x0, out); !e) return e;
    dyn_ = &dynamics;
    double scale = 1.0 - kMargin;
    if (stop(x0, scale, out) == Ending::PathEnd) return plan_to_path_end(x0, out);
    double peak = verify(out);
    for (int attempt = 1; attempt < kAttempts && peak > 1.0; ++attempt) {
      const double next = scale * (1.0 - kMargin) / peak;
      if (stop(x0, next, out) != Ending::Fits) {
        (void)stop(x0, scale, out);
        peak = verify(out);
        break;
      }
      scale = next;
      peak = verify(out);
    }
    finish(x0, peak, out);
    return {};
  }

 private:
  using State = detail::PathKnot;

  [[nodiscard]] InputError check(const PathDynamics<N>& dynamics, const PathState& x0,
                                 const PathPlan<N>& out) const noexcept {
    const Index n = limits_.dofs();
    if (dynamics.dofs() != n || out.dofs() != n)
      return make_error(Result::ErrorWrongSize, Field::path_q, -1, -1,
                        double(dynamics.dofs() != n ? dynamics.dofs() : out.dofs()), double(n));
    if (auto e = validate(limits_); !e) return e;
    return validate(x0, dynamics.path());
  }

  void load(double s) noexcept { c_.load(*dyn_, limits_.torque_interface, s); }

  /// The exit from `x` at the largest jerk the limits allow: the speed left when
  /// d^2s/dt^2 is back at zero (negative: the speed it lacks). With `record`, its knots
  /// after `x` and the landing at rest are appended to it.
  [[nodiscard]] double exit_speed(State x, double scale, PathPlan<N>* record) noexcept {
    const double h = step_;
    load(x.s);  // then each step's end as first predicted, as brake_step does
    for (int i = 0; i < PathPlan<N>::kMaxKnots; ++i) {
      if (!(x.a < 0.0)) {
        if (record) detail::land(x, *record);
        return x.v;
      }
      double j = std::max(c_.jerk(limits_, x.v, x.a, scale).hi, 1e-12);
      const bool last = -x.a <= j * h || x.v <= 0.0 || (record && record->knots + 2 >= PathPlan<N>::kMaxKnots);
      if (last) {
        if (record) detail::land(x, *record);
        return x.v - x.a * x.a / (2.0 * j);
      }
      load(detail::advance(x, j, h).s);
      j = std::max(std::min(j, c_.step_jerk(limits_, detail::advance(x, j, h).v, x.a, h, scale).hi), 1e-12);
      x = detail::advance(x, j, h);
      if (record) detail::store(x, record->knots++, *record);
    }
    return x.v;
  }

  /// The braking step of length h from `x` (loaded at x.s); leaves the constraints
  /// loaded at its end as first predicted (h^3 / 6 times the jerk's correction off).
  [[nodiscard]] State brake_step(const State& x, double h, double scale) noexcept {
    const Interval J0 = c_.jerk(limits_, x.v, x.a, scale);
    const double j0 = J0.clamp((lowest(c_.acceleration(limits_, x.v, scale)) - x.a) / h);
    const State y = detail::advance(x, j0, h);
    load(y.s);
    Interval J = c_.step_jerk(limits_, y.v, x.a, h, scale);  // at the end, whatever jerk is taken
    J.lo = std::max(J.lo, J0.lo);
    J.hi = std::min(J.hi, J0.hi);
    return detail::advance(x, J.clamp((lowest(c_.acceleration(limits_, y.v, scale)) - x.a) / h), h);
  }

  /// The braking's target acceleration: the lowest the limits allow; where they conflict
  /// (a path too fast for its curvature), the lower end, which slows the motion.
  [[nodiscard]] static double lowest(const Interval& A) noexcept { return std::min(A.lo, A.hi); }

  /// How a planned s(t) ends.
  enum class Ending { Fits, PathEnd, Limits };

  /// Plans s(t) with the limits scaled by `scale` into `out`: Fits; PathEnd where it
  /// ends beyond the path; Limits where even the first braking state's exit lacks speed.
  [[nodiscard]] Ending stop(const PathState& x0, double scale, PathPlan<N>& out) noexcept {
    out.knots = 1;
    out.t[0] = 0.0;
    out.s[0] = x0.s;
    out.v[0] = x0.ds;
    out.a[0] = x0.dds;
    out.duration = 0.0;
    if (x0.ds == 0.0 && x0.dds <= 0.0) {
      out.a[0] = 0.0;
      return Ending::Fits;
    }
    step_ = step_estimate(x0, scale);
    int first = -1, jerk_fits = -1;  // the first braking knot; the last whose exit jerk fits at its start
    bool ran_off = false;  // the braking reached the path's end
    for (int attempt = 0; attempt < kGridAttempts; ++attempt) {
      first = jerk_fits = -1;
      out.knots = 1;
      State x{0.0, x0.s, x0.ds, x0.dds};
      bool more = true;
      ran_off = false;
      load(x.s);
      while (more && out.knots + 3 < PathPlan<N>::kMaxKnots) {
        if (x.a < 0.0 && x.v > 0.0) {
          if (first < 0) first = out.knots - 1;
          const double needed = x.a * x.a / (2.0 * x.v), largest = c_.jerk(limits_, x.v, x.a, scale).hi;
          if (needed <= largest) jerk_fits = out.knots - 1;
          if (needed > kLookAhead * largest) break;
        }
        const State y = brake_step(x, step_, scale);
        ran_off = y.s > dyn_->path().end();
        more = y.v > 0.0 && !ran_off;
        if (more) detail::store(x = y, out.knots++, out);
      }
      // The grid fits the stop when the braking took about target_steps_ steps.
      const int steps = out.knots - 1;
      if (out.knots + 3 >= PathPlan<N>::kMaxKnots) {
        step_ *= 3.0;
      } else if (2 * steps < target_steps_ && !ran_off) {
        step_ *= std::max(double(steps), 1.0) / double(target_steps_);
      } else {
        break;
      }
    }
    const int last = out.knots - 1;
    if (first < 0) first = last;
    // The exit's leftover speed f: bracketed over the knots from where the braking's own
    // jerk first ran short (searching out by doubling steps), then regula falsi in time.
    auto f_at = [&](int k) { return exit_speed(detail::knot(out, k), scale, nullptr); };
    int lo = first, hi = -1;
    double f_lo = f_at(first), f_hi = -1.0;
    Ending ending = Ending::Fits;
    if (f_lo < 0.0) {
      ending = Ending::Limits;
    } else {
      const int guess = std::clamp(jerk_fits, first, last);
      if (guess > first) {
        const double f = f_at(guess);
        (f >= 0.0 ? lo : hi) = guess;
        (f >= 0.0 ? f_lo : f_hi) = f;
      }
      for (int step = 1; hi < 0 && lo < last; step *= 2) {  // forward from lo
        const int k = std::min(lo + step, last);
        const double f = f_at(k);
        (f >= 0.0 ? lo : hi) = k;
        (f >= 0.0 ? f_lo : f_hi) = f;
      }
      for (int step = 1; hi >= 0 && hi - lo > 1; step *= 2) {  // backward from hi
        const int k = std::max(hi - step, lo + 1);
        const double f = f_at(k);
        (f >= 0.0 ? lo : hi) = k;
        (f >= 0.0 ? f_lo : f_hi) = f;
        if (f >= 0.0) break;
      }
    }
    double t_lo = out.t[lo];
    if (hi >= 0) {
      double t_hi = out.t[hi];
      int side = 0;  // Illinois: halve the end that stays
      for (int r = 0; r < kSwitchIterations; ++r) {
        const double t_mid = t_lo + (t_hi - t_lo) * f_lo / (f_lo - f_hi);
        const double f = exit_speed(detail::state_at(out, last, t_mid), scale, nullptr);
        if (f >= 0.0) {
          t_lo = t_mid, f_lo = f;
          if (side == 1) f_hi *= 0.5;
          side = 1;
        } else {
          t_hi = t_mid, f_hi = f;
          if (side == -1) f_lo *= 0.5;
          side = -1;
        }
      }
    }
    const State x = detail::state_at(out, last, t_lo);
    out.knots = out.segment_of(t_lo, last) + 1;
    if (x.t > out.t[out.knots - 1]) detail::store(x, out.knots++, out);
    (void)exit_speed(x, scale, &out);
    if (ran_off || out.s_stop() > dyn_->path().end()) ending = Ending::PathEnd;
    return ending;
  }

  /// The braking step: the estimated stop over target_steps_.
  [[nodiscard]] double step_estimate(const PathState& x0, double scale) noexcept {
    load(x0.s);
    const double decel = std::max(-c_.acceleration(limits_, x0.ds, scale).lo, 1e-9);
    const double jerk = std::max(-c_.jerk(limits_, x0.ds, x0.dds, scale).lo, 1e-9);
    const double ramp = std::min(decel / jerk, std::sqrt(x0.ds / jerk));
    const double T = x0.ds / decel + 2.0 * ramp + std::max(x0.dds, 0.0) / jerk;
    return std::clamp(T / double(target_steps_), 1e-7, 1.0);
  }

  /// peak_ratio and kPositionLimitCrossed of `p` (path_plan_check.hpp); returns the peak.
  [[nodiscard]] double verify(PathPlan<N>& p) noexcept {
    check_path_plan(p, *dyn_, limits_, per_, 0.5 * step_, kMaxVerifyPoints, c_);
    return p.peak_ratio;
  }

  /// Where no exit ends on the path: the limits scaled up until one does, by bisection.
  [[nodiscard]] InputError plan_to_path_end(const PathState& x0, PathPlan<N>& out) noexcept {
    double fits = 2.0, fails = 1.0;
    while (stop(x0, fits, out) == Ending::PathEnd && fits < 1e6) fails = fits, fits *= 4.0;
    for (int r = 0; r < kPathEndSteps; ++r) {
      const double mid = std::sqrt(fits * fails);
      (stop(x0, mid, out) != Ending::PathEnd ? fits : fails) = mid;
    }
    (void)stop(x0, fits, out);
    finish(x0, verify(out), out);
    out.flags |= kPathEndsBeforeRest;
    return {};
  }

  /// The joint-space ends and the flags of a planned s(t).
  void finish(const PathState& x0, double peak, PathPlan<N>& out) noexcept {
    const JointPath<N>& p = dyn_->path();
    const int first = p.piece(out.s[0]), last = std::min(p.piece(out.s_stop()) + 1, p.samples - 1);
    out.path.assign(p, first, last);
    PathPoint<N>& at = c_.point;
    p.evaluate(out.s[0], at);
    out.q0 = at.q;
    unsigned flags = out.flags;
    for (Index j = 0; j < limits_.dofs(); ++j) {
      if (std::abs(at.dq[j] * x0.ds) > limits_.dq_max[j]) flags |= kStartAboveVelocityLimit;
      if (std::abs(at.dq[j] * x0.dds + at.ddq[j] * x0.ds * x0.ds) > limits_.ddq_max[j])
        flags |= kStartAboveAccelerationLimit;
    }
    p.evaluate(out.s_stop(), at);
    out.q_stop = at.q;
    if (peak > 1.0 + kPathLimitTolerance) flags |= kPathLimitExceeded;
    out.flags = flags;
  }

  JointLimits<N> limits_;
  LimitReciprocals<N> per_;  // of limits_, for the plan's check
  PathConstraints<N> c_;
  const PathDynamics<N>* dyn_ = nullptr;
  int target_steps_;
  double step_ = 1.0;  // the braking step of the last stop() [s]
};

}  // namespace modalbrake
