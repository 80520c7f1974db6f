#pragma once
/// The check of a critical-joint stop (critical_stop.hpp): its six knots from the
/// phases, and every limit at those knots, where the piecewise-linear acceleration,
/// torque and torque rate peak, under the mass matrices of each phase; then rest at the
/// end, and the positions and speeds, exact (KnotPlan).
#include <algorithm>
#include <cmath>

#include "modalbrake/detail/critical_frame.hpp"
#include "modalbrake/detail/critical_middle.hpp"
#include "modalbrake/detail/critical_rates.hpp"
#include "modalbrake/detail/tolerances.hpp"
#include "modalbrake/knot_plan.hpp"
#include "modalbrake/plan_checks.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake::detail {

/// A candidate's phases: an entry of t_in to the others' a_in, the middle (length, its
/// ramps and plateau), an exit of t_out from a_pre.
template <int N>
struct CriticalPhases {
  double t_in, t_out, length;
  const Vector<N>& a_in;
  const Vector<N>& a_pre;
  const MiddleRamps<N>& middle;
};

template <int N>
class CriticalCheck {
 public:
  /// The speed at rest may be this fraction of the trigger's (plus 1 rad/s) from zero:
  /// the rounding of the knots' integration.
  static constexpr double kRestTolerance = 1e-9;

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit CriticalCheck(Index dofs)
      : row_(Vector<N>::Zero(dofs)), change_(Vector<N>::Zero(dofs)), q_lo_(Vector<N>::Zero(dofs)),
        q_hi_(Vector<N>::Zero(dofs)) {}

  /// The stop of `phases` into `p`, its flags and the bit mask of the joints it speeds
  /// past their velocity limit into `speeding`; false if it breaks a limit (`p` is then
  /// unspecified and `speeding` unchanged).
  bool assemble(const CriticalFrame<N>& f, const CriticalPhases<N>& phases, KnotPlan<N>& p,
                unsigned& speeding) noexcept {
    const JointLimits<N>& L = f.limits;
    const BrakeInput<N>& in = f.in;
    const double t_in = phases.t_in, t_out = phases.t_out, length = phases.length;
    const double u1 = phases.middle.u1, u2 = phases.middle.u2;
    const double knots[] = {0.0, t_in, t_in + u1, t_in + length - u2, t_in + length, t_in + length + t_out};
    const Vector<N>* accelerations[] = {&in.ddq, &phases.a_in, &phases.middle.b, &phases.middle.b, &phases.a_pre,
                                        nullptr};
    p.knots = 6;
    for (int k = 0; k < 6; ++k) {
      p.t[k] = knots[k];
      if (accelerations[k]) p.ddq[k] = *accelerations[k]; else p.ddq[k].setZero();
    }
    p.dq[0] = in.dq;
    p.q0 = in.q;
    p.M = in.M;
    p.integrate();
    if (!within_limits(f, p)) return false;
    p.critical = true;
    p.critical_joint = f.c;
    p.flags = start_flags(in, L);
    p.position_range(q_lo_, q_hi_);
    for (Index j = 0; j < L.dofs(); ++j)
      if (q_lo_[j] < L.q_min[j] || q_hi_[j] > L.q_max[j]) p.flags |= kPositionLimitCrossed;
    speeding = p.speeding(in.dq, L);
    if (speeding != 0u) p.flags |= kVelocityLimitExceeded;
    return true;
  }

  /// Acceleration, torque, jerk and torque rate (M dddq + D ddq) at the knots of `p`
  /// under the mass matrices of each phase, and rest at the last knot (the acceleration
  /// and torque at the trigger are the caller's).
  [[nodiscard]] bool within_limits(const CriticalFrame<N>& f, const KnotPlan<N>& p) noexcept {
    const JointLimits<N>& L = f.limits;
    const BrakeInput<N>& in = f.in;
    for (int k = 0; k < p.knots; ++k) {
      const Vector<N>& a = p.ddq[k];
      if (k > 0) {
        if ((a.cwiseAbs().array() > kLimitSlack * L.ddq_max.array()).any()) return false;
        const PhaseRows<N>& knot = f.rates.rows(phase_of_knot(p, k));
        for (int m = 0; m < knot.count; ++m) {
          if (!knot.used[m]) continue;
          row_.noalias() = f.rates.mass(m) * a;
          const Vector<N>& hi = *knot.rows[m].hi;
          const Vector<N>& lo = *knot.rows[m].lo;
          if ((row_.array() > kLimitSlack * hi.array()).any() || (row_.array() < kLimitSlack * lo.array()).any())
            return false;
        }
      }
      if (k + 1 == p.knots || !(p.t[k + 1] > p.t[k])) continue;
      change_ = (p.ddq[k + 1] - a) / (p.t[k + 1] - p.t[k]);  // the segment's jerk
      if ((change_.cwiseAbs().array() > kLimitSlack * L.dddq_max.array()).any()) return false;
      const PhaseRows<N>& segment =
          f.rates.rows(k == 0 ? Phase::Entry : k == 1 ? Phase::Lead : k + 2 == p.knots ? Phase::Exit : Phase::Middle);
      // The last two segments end near rest, where Mdot and n's rate (linear in dq)
      // nearly vanish: also with D = 0 (the rows are linear in D).
      const bool near_rest = k + 3 >= p.knots;
      for (int m = 0; m < segment.count; ++m) {
        if (!segment.used[m]) continue;
        for (int end = k; end <= k + 1 + int(near_rest); ++end) {
          if (end == 0 && !f.rates.at_trigger(m)) continue;
          const RateRows<N>& rows = segment.rows[m];
          row_.noalias() = *rows.M * change_;
          if (end <= k + 1) row_.noalias() += *rows.D * p.ddq[end];
          if ((row_.array() > kLimitSlack * rows.up->array()).any() ||
              (-row_.array() > kLimitSlack * rows.down->array()).any())
            return false;
        }
      }
    }
    const double scale = 1.0 + in.dq.cwiseAbs().maxCoeff();
    return p.dq[p.knots - 1].cwiseAbs().maxCoeff() <= kRestTolerance * scale;
  }

 private:
  /// The phase whose mass matrices hold the torque at knot k of `p`: the entry's end,
  /// the exit's start, or the middle.
  static Phase phase_of_knot(const KnotPlan<N>& p, int k) noexcept {
    return k == 1 ? Phase::Entry : k + 2 == p.knots ? Phase::Exit : Phase::Middle;
  }

  Vector<N> row_, change_, q_lo_, q_hi_;
};

}  // namespace modalbrake::detail
