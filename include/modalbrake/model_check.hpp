#pragma once
/// The check of a joint-space stop with the robot model (model_pass.hpp): how far the
/// stop goes beyond its torque and torque-rate limits on the real, changing M(q), Mdot
/// and n, between the instants its rows hold them at. The limits' torque interface
/// (torque_interface.hpp) says which torque is bounded and whose rate is limited.
#include <algorithm>
#include <cmath>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/knot_plan.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/model/robot_model.hpp"
#include "modalbrake/torque_interface.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake {

/// The rate of the torque that dtau_max bounds (torque_interface.hpp) beyond M dddq +
/// Mdot ddq, as shift + slope ddq at `at`, evaluated for that torque (at.rated_torque):
/// the rate of n (Actuator), of C dq (WithoutGravity), or none (Compensated). Real-time safe.
template <int N>
void rate_beyond_Mddq(const ModelState<N>& at, Vector<N>& shift, Matrix<N>& slope) noexcept {
  if (!rate_carries_coriolis(at.rated_torque)) {
    shift.setZero();
    slope.setZero();
    return;
  }
  shift = at.dn_dq_dq;
  slope = at.dn_dv;
}

template <int N>
class ModelCheck {
 public:
  /// Points inside each long segment at which a stop is checked with the model, at least.
  static constexpr int kCheckPoints = 5;
  /// A segment longer than this share of the stop is checked inside too, in every stop
  /// with the model: the instants hold the limits at points of the stop, and along a
  /// long plateau gravity (with a payload, most) can peak between them.
  static constexpr double kLongSegmentShare = 0.1;
  /// Along a segment that travels far, the points inside it are as many more as keep each
  /// joint within this much motion of the next point [rad]: gravity and M change with q,
  /// and a torque peak between two points 0.1 rad apart is missed by about 1 - cos(0.05),
  /// 0.1 % of gravity's amplitude.
  static constexpr double kCheckTravel = 0.1;
  /// Model evaluations of the check of one stop at most: one per knot, and kCheckPoints
  /// per segment of the longest plan inside its segments (interior_points).
  static constexpr int kMaxEvaluations = KnotPlan<N>::kMaxKnots + kCheckPoints * (KnotPlan<N>::kMaxKnots - 1);
  /// The flags of a stop that its trigger state takes beyond the velocity or acceleration limits.
  static constexpr unsigned kBeyondLimitsFlags =
      kStartAboveVelocityLimit | kStartAboveAccelerationLimit | kVelocityLimitExceeded;

  /// Allocates every workspace for `dofs` joints. Not real-time safe.
  explicit ModelCheck(Index dofs)
      : at_(checked_dofs<N>(dofs)), sample_(dofs), before_(dofs), rate_(Vector<N>::Zero(dofs)),
        shift_(Vector<N>::Zero(dofs)), slope_(Matrix<N>::Zero(dofs, dofs)) {}

  [[nodiscard]] Index dofs() const noexcept { return rate_.size(); }
  /// Starts counting the model evaluations anew.
  void start() noexcept { evaluations_ = 0; }
  /// How many times the model was evaluated since start().
  [[nodiscard]] int evaluations() const noexcept { return evaluations_; }
  /// Of the last ratio_with_model: the largest ratio of the bounded torque alone to its
  /// limit, and when along the stop it was found [s].
  [[nodiscard]] double torque_ratio() const noexcept { return torque_ratio_; }
  [[nodiscard]] double torque_peak_time() const noexcept { return torque_peak_time_; }

  /// The largest ratio to its limit, with the model, of the bounded torque and of the
  /// rate of the rate-limited torque (torque_interface.hpp; for the actuator torque
  /// M(q) ddq + n(q, dq) and its rate) of `p` at its knots, with the jerk on either side
  /// (the model once per knot, just inside the segment after it: 1e-9 of the stop), and
  /// at `interior` points inside each segment longer than `longer_than` [s] (more where it
  /// travels far: interior_points), into `ratio`. The points are Chebyshev-spaced,
  /// closer together near the segment's ends:
  /// the rows hold the plan at the knots, and where the rate of n moves fast after one
  /// (an accelerating trigger's entry) the peak lies a tenth into the segment. Real-time
  /// safe.
  template <class Model>
  [[nodiscard]] InputError ratio_with_model(const KnotPlan<N>& p, const JointLimits<N>& limits, Model& model,
                                            double& ratio, int interior = 0, double longer_than = -1.0) noexcept {
    ratio = 0.0;
    torque_ratio_ = 0.0;
    torque_peak_time_ = 0.0;
    at_.rated_torque = limits.torque_interface;
    const double eps = 1e-9 * p.duration;
    int points[KnotPlan<N>::kMaxKnots] = {};
    interior_points(p, interior, longer_than, points);
    // At time t: p sampled into x, the model evaluated there unless `evaluated` (at_ is).
    const auto at = [&](double t, BrakeSample<N>& x, bool evaluated) {
      p.sample(t, x);
      if (!evaluated) {
        if (auto e = evaluate(model, x); !e) return e;
      }
      ratio = std::max(ratio, ratio_here(limits, x, t));
      return InputError{};
    };
    for (int k = 0; k < p.knots; ++k) {
      const bool after = k + 1 < p.knots;
      if (auto e = at(after ? p.t[k] + eps : p.t[k] - eps, sample_, false); !e) return e;
      if (k > 0 && after) (void)at(p.t[k] - eps, before_, true);  // the segment before ends here with its own jerk
      if (!after) continue;
      for (int i = 1; i <= points[k]; ++i) {
        const double share = 0.5 * (1.0 - std::cos(kPi * double(i) / double(points[k] + 1)));
        if (auto e = at(p.t[k] + (p.t[k + 1] - p.t[k]) * share, sample_, false); !e) return e;
      }
    }
    return {};
  }

  /// ratio_with_model of `p` as a stop is checked: kCheckPoints inside the segments
  /// checked_longer_than picks.
  template <class Model>
  [[nodiscard]] InputError checked_ratio(const KnotPlan<N>& p, const JointLimits<N>& limits, Model& model,
                                         double& ratio) noexcept {
    return ratio_with_model(p, limits, model, ratio, kCheckPoints, checked_longer_than(p));
  }

  /// The segments of `p` the check looks inside: those longer than kLongSegmentShare of
  /// the stop, or every one where the trigger state takes it beyond the velocity or
  /// acceleration limits (kBeyondLimitsFlags) [s].
  [[nodiscard]] static double checked_longer_than(const KnotPlan<N>& p) noexcept {
    return (p.flags & kBeyondLimitsFlags) ? 0.0 : kLongSegmentShare * p.duration;
  }

 private:
  static constexpr double kPi = 3.14159265358979323846;

  /// How many points inside segment k of `p` the check evaluates, into points[k]: none in
  /// a segment not longer than `longer_than`, at least `interior` in the others, and in a
  /// segment that travels far (a joint's largest speed over it times its length, the
  /// largest gap between Chebyshev points pi / (2 (m + 1)) of it) as many as keep the
  /// gaps within kCheckTravel, the extra points shared out in proportion to the need
  /// within a budget of `interior` per segment of the longest plan, so that the check's
  /// evaluations stay within kMaxEvaluations.
  void interior_points(const KnotPlan<N>& p, int interior, double longer_than,
                       int points[KnotPlan<N>::kMaxKnots]) const noexcept {
    const double most = double(interior * (KnotPlan<N>::kMaxKnots - 1));
    int base = 0;
    double wanted = 0.0;  // extra points the far-travelling segments would take
    double extra[KnotPlan<N>::kMaxKnots] = {};
    for (int k = 0; k + 1 < p.knots; ++k) {
      const double length = p.t[k + 1] - p.t[k];
      points[k] = 0;
      if (!(length > longer_than) || interior <= 0) continue;
      points[k] = interior;
      base += interior;
      const double speed = p.dq[k].cwiseAbs().cwiseMax(p.dq[k + 1].cwiseAbs()).maxCoeff() +
                           0.5 * length * p.ddq[k].cwiseAbs().cwiseMax(p.ddq[k + 1].cwiseAbs()).maxCoeff();
      const double needed = std::ceil(0.5 * kPi * speed * length / kCheckTravel) - 1.0;
      extra[k] = std::min(std::max(0.0, needed - double(interior)), most);  // 0 for a NaN need
      wanted += extra[k];
    }
    const double budget = most - double(base);
    if (!(wanted > 0.0)) return;
    const double share = std::min(1.0, budget / wanted);
    for (int k = 0; k + 1 < p.knots; ++k) points[k] += int(std::floor(extra[k] * share));
  }

  template <class Model>
  [[nodiscard]] InputError evaluate(Model& model, const BrakeSample<N>& x) noexcept {
    ++evaluations_;
    return model.dynamics(x.q, x.dq, at_);
  }

  /// The largest ratio to its limit of the bounded torque and of the rated torque rate at
  /// `x`, time t of the stop, with the model evaluated into at_ there; the torque's peak
  /// kept (torque_ratio).
  [[nodiscard]] double ratio_here(const JointLimits<N>& limits, const BrakeSample<N>& x, double t) noexcept {
    double ratio = 0.0;
    const bool carries_n = bound_carries_n(limits.torque_interface);
    for (Index j = 0; j < dofs(); ++j) {
      const double torque = at_.M.row(j).dot(x.ddq) + (carries_n ? at_.n[j] : 0.0);
      ratio = std::max(ratio, torque >= 0.0 ? torque / limits.tau_max[j] : torque / limits.tau_min[j]);
    }
    if (ratio > torque_ratio_) {
      torque_ratio_ = ratio;
      torque_peak_time_ = t;
    }
    rate_beyond_Mddq(at_, shift_, slope_);
    rate_ = shift_;
    rate_.noalias() += slope_ * x.ddq;
    rate_.noalias() += at_.M * x.dddq;
    rate_.noalias() += at_.Mdot * x.ddq;
    return std::max(ratio, (rate_.cwiseAbs().cwiseQuotient(limits.dtau_max)).maxCoeff());
  }

  ModelState<N> at_;
  BrakeSample<N> sample_, before_;
  Vector<N> rate_, shift_;
  Matrix<N> slope_;
  int evaluations_ = 0;
  double torque_ratio_ = 0.0, torque_peak_time_ = 0.0;
};

}  // namespace modalbrake
