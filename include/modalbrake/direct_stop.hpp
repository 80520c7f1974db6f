#pragma once
/// The direct stop: a near-time-optimal brake in joint space (docs/lower_bounds.md).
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
/// jerk and torque-rate limits allow; a short root search (fixed-point and secant
/// steps) settles the weak coupling through c(r1). After the first ramp every joint's
/// speed falls monotonically to zero (no sign change); during it a joint accelerating
/// away speeds up first, and one nearly at rest may reverse. So the speed peaks and the
/// position range of the whole stop are known in closed form, and the flags use them.
///
/// M frozen at the trigger (the paper's Assumption 1) is what breaks the limits in
/// closed loop: the robot needs tau_J = M(q(t)) ddq + n(q, dq), and by the last ramp
/// M(q) has moved (on the Panda the torque rate of joint 1 then reached 1.46 dtau_max),
/// while the rate of n adds up to 7 %. A `DirectModel` carries what the caller's robot
/// model knows (plan once, evaluate it along that plan, plan again): mass matrices at
/// points of the stop, under every one of which the torque and torque-rate limits are
/// then held, and a torque-rate reserve for the rate of n.
///
/// Position limits. A direct stop that carries joints past a position limit
/// is split in two groups: the crossing joints get their own trapezoid, which is no
/// longer tied to the slowest joint of the whole arm, and the others keep one. The two
/// share the torque and torque-rate limits: the crossing group gets the share `phi`,
/// the others 1 - phi, so that by linearity (M frozen, and every model matrix) the sum
/// of the two stops stays within every limit (the torque and torque rate are checked on
/// the sum as well: the trigger state is given, not shared). The planner takes the smallest phi
/// (bisection) with which the crossing joints stay inside, so that the others lose as
/// little as possible. Where no split keeps every joint inside (a crossing joint that
/// does not stop in time even with 99 % of the limits, or the others then crossing), the
/// direct stop is kept and stays flagged `kPositionLimitCrossed`.
#include <algorithm>
#include <cmath>
#include <limits>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/input_check.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/mass_matrix_check.hpp"
#include "modalbrake/math/quadratic_roots.hpp"
#include "modalbrake/plan_checks.hpp"
#include "modalbrake/trigger_check.hpp"

namespace modalbrake {

/// One group's acceleration trapezoid (the top of this file): the trigger state of its
/// joints (zero for the others) and displacements from the trigger position.
template <int N>
struct DirectRamps {
  double r1 = 0.0, h = 0.0, r2 = 0.0;  ///< first ramp, plateau, last ramp [s]
  Vector<N> dq0, ddq0;      ///< this group's part of the trigger state
  Vector<N> ddq_p;          ///< plateau acceleration [rad/s^2]
  Vector<N> p1, dq1;        ///< displacement and velocity at the end of the first ramp (t = r1)
  Vector<N> p2, dq2;        ///< the same at the start of the last ramp (t = r1 + h)
  Vector<N> p_stop;         ///< displacement at rest [rad]

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit DirectRamps(Index dofs = (N == Dynamic ? 0 : N))
      : dq0(Vector<N>::Zero(dofs)), ddq0(Vector<N>::Zero(dofs)), ddq_p(Vector<N>::Zero(dofs)),
        p1(Vector<N>::Zero(dofs)), dq1(Vector<N>::Zero(dofs)), p2(Vector<N>::Zero(dofs)), dq2(Vector<N>::Zero(dofs)),
        p_stop(Vector<N>::Zero(dofs)) {}

  [[nodiscard]] double duration() const noexcept { return r1 + h + r2; }

  /// Adds to [lo, hi] the range of this group's displacement over the whole stop, joint
  /// by joint. Exact: after the first ramp every speed falls monotonically to zero (the
  /// top of this file), so the position is monotone from p1 to p_stop; in the first ramp
  /// the speed is quadratic, and its roots are the only extremes inside. Real-time safe.
  void add_displacement_range(Vector<N>& lo, Vector<N>& hi) const noexcept {
    for (Index j = 0; j < lo.size(); ++j) {
      double min = std::min({0.0, p1[j], p_stop[j]}), max = std::max({0.0, p1[j], p_stop[j]});
      if (r1 > 0.0) {
        const double g = (ddq_p[j] - ddq0[j]) / r1;  // dq = dq0 + ddq0 t + g t^2 / 2
        double roots[2];
        const int count = quadratic_roots(0.5 * g, ddq0[j], dq0[j], roots);
        for (int k = 0; k < count; ++k) {
          const double t = roots[k];
          if (!(t > 0.0 && t < r1)) continue;
          const double x = dq0[j] * t + ddq0[j] * (0.5 * t * t) + g * (t * t * t / 6.0);
          min = std::min(min, x);
          max = std::max(max, x);
        }
      }
      lo[j] += min;
      hi[j] += max;
    }
  }

  /// Adds this group's displacement (to out.q), velocity, acceleration and jerk t after
  /// the trigger (t <= 0: the trigger state, with the first ramp's jerk). Real-time safe.
  void add_to(double t, BrakeSample<N>& out) const noexcept {
    t = std::max(t, 0.0);
    if (t >= duration()) {
      out.q += p_stop;
    } else if (t < r1) {  // cubic in q: ddq from ddq0 to ddq_p
      const double g = 1.0 / r1;
      out.dddq += (ddq_p - ddq0) * g;
      out.ddq += ddq0 + (ddq_p - ddq0) * (g * t);
      out.dq += dq0 + ddq0 * t + (ddq_p - ddq0) * (g * 0.5 * t * t);
      out.q += dq0 * t + ddq0 * (0.5 * t * t) + (ddq_p - ddq0) * (g * t * t * t / 6.0);
    } else if (t < r1 + h) {
      const double s = t - r1;
      out.ddq += ddq_p;
      out.dq += dq1 + ddq_p * s;
      out.q += p1 + dq1 * s + ddq_p * (0.5 * s * s);
    } else {  // ddq from ddq_p to 0
      const double s = t - r1 - h, g = -1.0 / r2;
      out.dddq += ddq_p * g;
      out.ddq += ddq_p * (1.0 + g * s);
      out.dq += dq2 + ddq_p * s + ddq_p * (g * 0.5 * s * s);
      out.q += p2 + dq2 * s + ddq_p * (0.5 * s * s) + ddq_p * (g * s * s * s / 6.0);
    }
  }
};

/// A planned direct stop: one trapezoid for every joint, or two groups of joints (a
/// position-limit split, see the top of this file). Sample it like a BrakePlan (the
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

/// What a robot model adds to the frozen-M plan (see the top of this file).
template <int N>
struct DirectModel {
  static constexpr int kMaxMassMatrices = 4;
  /// Mass matrices at points of the stop besides the trigger (e.g. the end of the first
  /// ramp, the start of the last, the rest position of a first plan) [kg m^2].
  Matrix<N> M[kMaxMassMatrices];
  int mass_matrices = 0;  ///< how many of M are used
  /// When along the stop each M holds [s] (from the first plan), or NaN: anywhere. The
  /// direct stop holds every M everywhere; the critical-joint stop, when every time is
  /// given, holds each limit under the matrices of the nearest instants around it.
  double t[kMaxMassMatrices];
  /// Torque rate kept free for the rate of n = C dq + g along the stop [Nm/s], >= 0.
  Vector<N> dtau_reserve;
  /// With the times: the torque rate kept free at each instant [Nm/s] (the rate of n
  /// there, small near rest), or NaN: dtau_reserve. The critical-joint stop keeps free in
  /// each phase the largest of its instants' (and dtau_reserve in the entry); the direct
  /// stop keeps dtau_reserve everywhere.
  Vector<N> dtau_reserve_path[kMaxMassMatrices];
  /// The rate of n itself, signed, where it is known [Nm/s]: at the trigger (zero by
  /// default), and with the times at each instant (NaN: the trigger's). The plan keeps
  /// -dtau_max + reserve <= M dddq + Mdot ddq + dtau_shift <= dtau_max - reserve: the
  /// critical-joint stop per phase between the smallest and largest shift of its
  /// instants, so that n's rate takes from one side only; the direct stop keeps the
  /// largest magnitude of all of them free on both sides.
  Vector<N> dtau_shift;
  Vector<N> dtau_shift_path[kMaxMassMatrices];
  /// How the rate of n grows with the acceleration, dn/d(dq) [Nm s/rad] (Pinocchio's
  /// RNEA derivative dtau/dv at zero acceleration): at the trigger (zero by default), and
  /// with the times at each instant (NaN throughout: the trigger's). n's rate is then
  /// dtau_shift + dn_dv ddq, and the torque rate M dddq + (Mdot + dn_dv) ddq + dtau_shift.
  /// The critical-joint stop holds each instant's rows with its own; the direct stop
  /// uses the trigger's everywhere.
  Matrix<N> dn_dv;
  Matrix<N> dn_dv_path[kMaxMassMatrices];
  /// With the times: Mdot at each instant [kg m^2/s], or NaN throughout: Mdot at the
  /// trigger. Read by the critical-joint stop only.
  Matrix<N> Mdot_path[kMaxMassMatrices];
  /// n = C dq + g at each instant [Nm], or NaN throughout: n at the trigger. Where the
  /// limits bound a torque that carries n, the torque bounds hold with the n of each
  /// instant: the critical-joint stop under that instant's matrix, the direct stop under
  /// every matrix (the n that leaves the least room, per joint and side).
  Vector<N> n_path[kMaxMassMatrices];

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit DirectModel(Index dofs = (N == Dynamic ? 0 : N))
      : dtau_reserve(Vector<N>::Zero(checked_dofs<N>(dofs))), dtau_shift(Vector<N>::Zero(dofs)),
        dn_dv(Matrix<N>::Zero(dofs, dofs)) {
    constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
    for (auto& m : M) m = Matrix<N>::Identity(dofs, dofs);
    for (double& x : t) x = kNaN;
    for (auto& r : dtau_reserve_path) r = Vector<N>::Constant(dofs, kNaN);
    for (auto& r : dtau_shift_path) r = Vector<N>::Constant(dofs, kNaN);
    for (auto& m : dn_dv_path) m = Matrix<N>::Constant(dofs, dofs, kNaN);
    for (auto& m : Mdot_path) m = Matrix<N>::Constant(dofs, dofs, kNaN);
    for (auto& v : n_path) v = Vector<N>::Constant(dofs, kNaN);
  }
};

/// The largest |rate of n| of joint j the model gives, at the trigger and at its
/// instants (NaN there: the trigger's) [Nm/s].
template <int N>
[[nodiscard]] double largest_rate_of_n(const DirectModel<N>& model, Index j) noexcept {
  double largest = std::abs(model.dtau_shift[j]);
  for (int k = 0; k < model.mass_matrices; ++k)
    if (!std::isnan(model.dtau_shift_path[k][j])) largest = std::max(largest, std::abs(model.dtau_shift_path[k][j]));
  return largest;
}

/// Checks every input of `model` for planners with limits `L`, before anything of it is
/// read past its count: mass_matrices within [0, kMaxMassMatrices]; then for each used
/// instant its mass matrix (MassMatrixCheck, field M_path), its time (NaN, or within
/// [0, kMaxDuration]), and its path entries (sizes; NaN or finite; Mdot_path and
/// dn_dv_path NaN throughout or finite throughout, within kMaxInertiaRate; reserves NaN
/// or in [0, dtau_max)); dtau_reserve >= 0 and dtau_shift, dn_dv finite; and the reserve
/// plus the largest |shift| below dtau_max. Real-time safe.
template <int N>
[[nodiscard]] InputError validate(const DirectModel<N>& model, const JointLimits<N>& L,
                                  MassMatrixCheck<N>& mass) noexcept {
  const Index n = L.dofs();
  const int count = model.mass_matrices;
  if (count < 0 || count > DirectModel<N>::kMaxMassMatrices)
    return make_error(Result::ErrorWrongSize, Field::M_path, -1, -1, count, DirectModel<N>::kMaxMassMatrices);
  for (int k = 0; k < count; ++k) {
    if (auto e = mass.check(model.M[k], Field::M_path); !e) return e;
    const double t = model.t[k];
    if (std::isinf(t)) return make_error(Result::ErrorNotFinite, Field::M_path_times, k, -1, t, 0.0);
    if (!std::isnan(t) && !(t >= 0.0 && t <= kMaxDuration))
      return make_error(Result::ErrorOutOfRange, Field::M_path_times, k, -1, t, kMaxDuration);
  }
  if (auto e = check_vector(model.dtau_reserve, n, kMaxTorqueRate, Field::dtau_reserve); !e) return e;
  if (auto e = check_vector(model.dtau_shift, n, kMaxTorqueRate, Field::dtau_shift); !e) return e;
  for (Index j = 0; j < n; ++j)
    if (!(model.dtau_reserve[j] >= 0.0))
      return make_error(Result::ErrorNonPositiveLimit, Field::dtau_reserve, int(j), -1, model.dtau_reserve[j], 0.0);
  // The rate of n along the stop, NaN (the trigger's) or finite: its largest magnitude
  // with the reserve must leave some of the torque rate.
  for (int k = 0; k < count; ++k) {
    const Vector<N>& path = model.dtau_shift_path[k];
    if (path.size() != n)
      return make_error(Result::ErrorWrongSize, Field::dtau_shift, -1, k, double(path.size()), double(n));
    for (Index j = 0; j < n; ++j)
      if (std::isinf(path[j])) return make_error(Result::ErrorNotFinite, Field::dtau_shift, int(j), k, path[j], 0.0);
  }
  for (Index j = 0; j < n; ++j) {
    const double left = L.dtau_max[j] - model.dtau_reserve[j] - largest_rate_of_n(model, j);
    if (!(left > 0.0)) return make_error(Result::ErrorInfeasibleLimits, Field::dtau_reserve, int(j), -1, left, 0.0);
  }
  // The reserves at the instants (read by the critical-joint stop): NaN, or in [0, dtau_max).
  for (int k = 0; k < count; ++k) {
    const Vector<N>& path = model.dtau_reserve_path[k];
    if (path.size() != n)
      return make_error(Result::ErrorWrongSize, Field::dtau_reserve, -1, k, double(path.size()), double(n));
    for (Index j = 0; j < n; ++j) {
      const double r = path[j];
      if (std::isnan(r)) continue;
      if (std::isinf(r)) return make_error(Result::ErrorNotFinite, Field::dtau_reserve, int(j), k, r, 0.0);
      if (!(r >= 0.0)) return make_error(Result::ErrorNonPositiveLimit, Field::dtau_reserve, int(j), k, r, 0.0);
      if (!(r < L.dtau_max[j]))
        return make_error(Result::ErrorInfeasibleLimits, Field::dtau_reserve, int(j), k, L.dtau_max[j] - r, 0.0);
    }
  }
  if (auto e = check_matrix(model.dn_dv, n, kMaxInertiaRate, Field::dn_dv); !e) return e;
  for (int k = 0; k < count; ++k) {
    if (auto e = check_optional_matrix(model.dn_dv_path[k], n, Field::dn_dv); !e) return e;
    if (auto e = check_range(model.dn_dv_path[k], kMaxInertiaRate, Field::dn_dv); !e) return e;
    if (auto e = check_optional_matrix(model.Mdot_path[k], n, Field::Mdot_path); !e) return e;
    if (auto e = check_range(model.Mdot_path[k], kMaxInertiaRate, Field::Mdot_path); !e) return e;
    if (auto e = check_size(model.n_path[k], n, Field::n_path); !e) return e;
    if (!model.n_path[k].array().isNaN().all())
      if (auto e = check_vector(model.n_path[k], n, kMaxTorque, Field::n_path); !e) return e;
  }
  return {};
}

/// Narrows the bounds [lo, hi] on M ddq (bounds_on_Mddq at the trigger) so that they hold
/// with the n of every instant of `model` too, per joint and side, where the limits bound
/// a torque that carries n; a side that would then exclude zero (the robot could not
/// hold itself there) keeps the trigger's bound. Real-time safe.
template <int N>
void narrow_to_n_path(const JointLimits<N>& L, const DirectModel<N>& model, Vector<N>& lo, Vector<N>& hi) noexcept {
  if (!bound_carries_n(L.torque_interface)) return;
  for (int k = 0; k < model.mass_matrices; ++k) {
    const Vector<N>& n_k = model.n_path[k];
    if (std::isnan(n_k[0])) continue;
    for (Index j = 0; j < L.dofs(); ++j) {
      const double up = L.tau_max[j] - n_k[j], down = L.tau_min[j] - n_k[j];
      if (up > 0.0) hi[j] = std::min(hi[j], up);
      if (down < 0.0) lo[j] = std::max(lo[j], down);
    }
  }
}

/// Plans direct stops for fixed joint limits (see the top of this file).
template <int N>
class DirectPlanner {
 public:
  /// Allocates every workspace for `limits.dofs()` joints. Not real-time safe.
  explicit DirectPlanner(const JointLimits<N>& limits)
      : limits_(limits), limits_check_(validate(limits)), frozen_(limits.dofs()), mass_check_(limits.dofs()),
        trigger_(limits.dofs()),
        Mdot_(Matrix<N>::Zero(limits.dofs(), limits.dofs())), lo_(limits.dofs()),
        hi_(limits.dofs()), R_(limits.dofs()), c_(limits.dofs()), Mdc_(limits.dofs()),
        delta_(limits.dofs()), Mdelta_(limits.dofs()), Md_e0_(limits.dofs()), Md_e1_(limits.dofs()),
        ddq_p_(limits.dofs()), lo_base_(limits.dofs()), hi_base_(limits.dofs()), R_base_(limits.dofs()),
        q_lo_(limits.dofs()), q_hi_(limits.dofs()), crossing_(limits.dofs()), jerk_(limits.dofs()), rate_(limits.dofs()), crossing_in_(limits.dofs()),
        others_in_(limits.dofs()), split_(limits.dofs()), sample_(limits.dofs()) {
    for (auto& v : Mc_all_) v = Vector<N>::Zero(limits.dofs());
  }

  [[nodiscard]] const JointLimits<N>& limits() const noexcept { return limits_; }

  /// Steps of the r1 root search before giving up (ErrorNumerical; not seen since the
  /// secant step, on 1000 Panda states and 20000 random ones).
  static constexpr int kMaxIterations = 30;

  /// Plans the direct stop from `raw` into `out`, M frozen at the trigger. Real-time
  /// safe: no allocation, no exception. The limits, the state (admit_trigger) and the
  /// model (validate) are checked before anything is planned, and the plan before it is
  /// returned (finite, at rest at its end: else ErrorNumerical). A refused input leaves
  /// `out` untouched; after an ErrorNumerical it is unspecified.
  [[nodiscard]] InputError plan(const BrakeInput<N>& raw, DirectPlan<N>& out) noexcept { return plan(raw, frozen_, out); }

  /// The same, with every torque and torque-rate limit held under the mass matrices of
  /// `model` as well as M, and `model.dtau_reserve` (and the largest |dtau_shift|) kept
  /// free of the torque rate.
  [[nodiscard]] InputError plan(const BrakeInput<N>& raw, const DirectModel<N>& model, DirectPlan<N>& out) noexcept {
    const Index n = limits_.dofs();
    if (!limits_check_) return limits_check_;
    if (auto e = admit_trigger(raw, n, mass_check_, trigger_); !e) return e;
    if (auto e = validate(model, limits_, mass_check_); !e) return e;
    if (out.dofs() != n) return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(out.dofs()), double(n));
    const BrakeInput<N>& in = trigger_;
    for (Index j = 0; j < n; ++j) R_base_[j] = limits_.dtau_max[j] - model.dtau_reserve[j] - largest_rate_of_n(model, j);
    mass_ = MassMatrices{&in.M, model.M, model.mass_matrices};
    Mdot_ = in.Mdot + model.dn_dv;
    bounds_on_Mddq(limits_, in.n, lo_base_, hi_base_);
    for (Index k = 0; k < n; ++k) {
      if (!(hi_base_[k] > 0.0))
        return make_error(Result::ErrorTorqueBoundsExcludeZero, Field::tau_max, int(k), -1, hi_base_[k], 0.0);
      if (!(lo_base_[k] < 0.0))
        return make_error(Result::ErrorTorqueBoundsExcludeZero, Field::tau_min, int(k), -1, lo_base_[k], 0.0);
    }
    narrow_to_n_path(limits_, model, lo_base_, hi_base_);
    if (auto e = plan_group(in, 1.0, out.group[0]); !e) return e;
    finish(in, 1, 1.0, out);
    if (out.has(kPositionLimitCrossed)) split_at_position_limits(in, out);
    if (!out.finite_and_at_rest()) return make_error(Result::ErrorNumerical, Field::dq, -1, -1, 0.0, 0.0);
    return {};
  }

  /// Largest share of the limits the crossing group of a split may take: the others
  /// keep at least 1 % (a zero share would stop them never).
  static constexpr double kMaxShare = 0.99;
  /// Bisection steps for the share (resolution 0.99 / 2^12, 2.4e-4).
  static constexpr int kShareBisections = 12;

 private:
  static constexpr double kInf = std::numeric_limits<double>::infinity();

  /// The trapezoid of the joints that move in `in` (the others have dq = ddq = 0 there),
  /// within `share` of the torque and torque-rate limits.
  [[nodiscard]] InputError plan_group(const BrakeInput<N>& in, double share, DirectRamps<N>& out) noexcept {
    const Index n = limits_.dofs();
    R_ = R_base_ * share;
    lo_ = lo_base_ * share;
    hi_ = hi_base_ * share;
    double r1 = 0.0, D = 0.0, r2 = 0.0;
    const bool moving = !(in.dq.array() == 0.0).all() || !(in.ddq.array() == 0.0).all();
    if (moving) {
      // r1 must be the ramp its own plateau needs: a root of f(r1) = needed(r1) - r1.
      // Start from the ramp that only removes ddq0 and step r1 <- needed(r1); c(r1)
      // depends on r1 only weakly, so f falls with r1 and the step mostly contracts,
      // but it can oscillate slowly (factor -0.6 on some Panda states, more than 30
      // steps), so once two values are known the step is the secant, kept inside the
      // bracket of the root. Stop when r1 is long enough and at most 1e-9 longer than
      // needed.
      ddq_p_.setZero();
      r1 = shortest_first_ramp(in, ddq_p_);
      bool settled = false;
      double lo = 0.0, hi = kInf;  // f > 0 (too short) at lo, f <= 0 at hi
      double r_prev = 0.0, f_prev = 0.0;
      for (int it = 0; it < kMaxIterations && !settled; ++it) {
        c_ = in.dq + in.ddq * (0.5 * r1);
        Mdc_.noalias() = Mdot_ * c_;
        mass_rows();
        D = shortest_plateau();
        r2 = shortest_last_ramp(D);
        if (D < 0.5 * (r1 + r2)) {
          // No room for a plateau: the smallest D with D >= (r1 + r2(D)) / 2.
          D = std::max(D, shortest_plateau_without_hold(r1));
          r2 = shortest_last_ramp(D);
        }
        ddq_p_ = c_ * (D > 0.0 ? -1.0 / D : 0.0);
        const double needed = shortest_first_ramp(in, ddq_p_);
        // (1e-12 of the stop absolute: a plateau already at ddq_p needs a ramp of zero,
        // which rounding only approaches.)
        settled = needed <= r1 && r1 <= needed * (1.0 + 1e-9) + 1e-12 * (D + r2);
        if (settled) break;
        const double f = needed - r1;
        (f > 0.0 ? lo : hi) = r1;
        double next = needed;
        if (std::abs(f) > 1e-10 * needed) {
          if (it > 0 && f != f_prev) next = r1 - f * (r1 - r_prev) / (f - f_prev);
          if (!(next > lo && next < hi)) next = hi < kInf ? 0.5 * (lo + hi) : needed;
        }
        // (Within 1e-10 of the root the plain step lands inside the stop window.)
        r_prev = r1;
        f_prev = f;
        r1 = next * (1.0 + 1e-12);
      }
      if (!settled) return make_error(Result::ErrorNumerical, Field::dq, -1, -1, r1, D);
    }

    out.r1 = r1;
    out.r2 = r2;
    out.h = std::max(0.0, D - 0.5 * (r1 + r2));
    out.dq0 = in.dq;
    out.ddq0 = in.ddq;
    if (moving) {
      out.ddq_p = ddq_p_;
    } else {
      out.ddq_p.setZero(n);
    }
    const Vector<N>& a = out.ddq_p;
    if (r1 > 0.0) {
      out.p1 = in.dq * r1 + in.ddq * (r1 * r1 / 3.0) + a * (r1 * r1 / 6.0);
      out.dq1 = in.dq + (in.ddq + a) * (0.5 * r1);
    } else {
      out.p1.setZero(n);
      out.dq1 = in.dq;
    }
    out.p2 = out.p1 + out.dq1 * out.h + a * (0.5 * out.h * out.h);
    out.dq2 = out.dq1 + a * out.h;
    out.p_stop = out.p2 + out.dq2 * r2 + a * (r2 * r2 / 3.0);
    return {};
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
      if (!range_inside(j)) flags |= kPositionLimitCrossed;
    for (int g = 0; g < out.groups; ++g)
      if (first_ramp_speeds_up(out.group[g], in.dq)) flags |= kVelocityLimitExceeded;
    out.flags = flags;
  }

  /// The position-limit split (top of this file): replaces `out` by a split stop that
  /// keeps every joint inside its position limits, where one is found.
  void split_at_position_limits(const BrakeInput<N>& in, DirectPlan<N>& out) noexcept {
    const Index n = limits_.dofs();
    // The crossing joints: beyond a limit anywhere along the stop (exact range).
    out.position_range(q_lo_, q_hi_);
    for (Index j = 0; j < n; ++j) crossing_[j] = range_inside(j) ? 0.0 : 1.0;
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
  /// mass matrix. Each group holds its share at its ramp ends, but the trigger state is
  /// given, not shared: where the groups' trigger torques cancel, their sum can leave
  /// the bounds on the way, and a group whose Mdot ddq0 exceeds its share of the torque
  /// rate keeps only the thin margin of shortest_first_ramp. Between the groups' ramp
  /// ends the jerk is constant and the acceleration linear, so the segment ends are
  /// where to look (the torque at t = 0 is the caller's).
  [[nodiscard]] bool split_within_limits(const DirectPlan<N>& plan) noexcept {
    constexpr double kSlack = 1.0 + 1e-9;  // rounding of limits held exactly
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
        rate_.noalias() = Mdot_ * sample_.ddq;
        for (int k = 0; k < mass_.size(); ++k) {
          sample_.tau.noalias() = mass_[k] * sample_.ddq;
          if (end == 1 && ((sample_.tau.array() > kSlack * hi_base_.array()).any() ||
                           (sample_.tau.array() < kSlack * lo_base_.array()).any()))
            return false;
          sample_.tau.noalias() = mass_[k] * jerk_;  // (reused for the torque rate)
          sample_.tau += rate_;
          if ((sample_.tau.cwiseAbs().array() > kSlack * R_base_.array()).any()) return false;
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
      if (!range_inside(j)) return false;
    return true;
  }

  /// Whether joint j's range [q_lo_, q_hi_] lies within its position limits.
  [[nodiscard]] bool range_inside(Index j) const noexcept {
    return q_lo_[j] >= limits_.q_min[j] && q_hi_[j] <= limits_.q_max[j];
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

  /// The smallest D with 2 D - r1 >= r2(D) = 1 / x(D), for a stop with no plateau. Every
  /// bound of shortest_last_ramp is x <= alpha D + beta (alpha > 0), so each gives
  /// (2 D - r1)(alpha D + beta) >= 1, a quadratic whose larger root is above r1 / 2 (the
  /// product is -1 there and grows): D is the largest of those roots. Closed form; it
  /// replaced a 50-step bisection that made some plans take 30 us.
  [[nodiscard]] double shortest_plateau_without_hold(double r1) const noexcept {
    const JointLimits<N>& L = limits_;
    double D = 0.5 * r1;
    auto bound = [&](double alpha, double beta) {  // larger root of 2a D^2 + (2b - a r1) D - (b r1 + 1)
      double roots[2];
      const int count = quadratic_roots(2.0 * alpha, 2.0 * beta - alpha * r1, -(beta * r1 + 1.0), roots);
      for (int k = 0; k < count; ++k) D = std::max(D, roots[k]);
    };
    for (Index j = 0; j < L.dofs(); ++j)
      if (c_[j] != 0.0) bound(L.dddq_max[j] / std::abs(c_[j]), 0.0);
    for (int k = 0; k < mass_.size(); ++k) {
      for (Index j = 0; j < L.dofs(); ++j) {
        const double Mc = Mc_all_[k][j];
        if (Mc == 0.0) continue;
        const double s = Mc > 0.0 ? 1.0 : -1.0;
        bound(R_[j] / std::abs(Mc), 0.0);
        bound(R_[j] / std::abs(Mc), s * Mdc_[j] / std::abs(Mc));
      }
    }
    return D;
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
    Md_e0_.noalias() = Mdot_ * in.ddq;
    Md_e1_.noalias() = Mdot_ * target;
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
  DirectModel<N> frozen_;  // no model: M frozen at the trigger, no reserve
  MassMatrixCheck<N> mass_check_;
  BrakeInput<N> trigger_;  // the admitted trigger state (admit_trigger)
  MassMatrices mass_;
  Matrix<N> Mdot_;  // what the torque rate's ddq term is multiplied with: Mdot + dn_dv at the trigger
  Vector<N> lo_, hi_, R_, c_, Mdc_, delta_, Mdelta_, Md_e0_, Md_e1_, ddq_p_;
  Vector<N> lo_base_, hi_base_, R_base_;  // bounds on M ddq and torque rate, whole share
  Vector<N> Mc_all_[1 + DirectModel<N>::kMaxMassMatrices];
  Vector<N> q_lo_, q_hi_;                // a plan's or a group's position range
  Vector<N> crossing_;                   // split: 1 for a joint that crossed a position limit, else 0
  Vector<N> jerk_, rate_;                // split: a segment's jerk, Mdot ddq
  BrakeInput<N> crossing_in_, others_in_;  // split: the trigger state of each group
  DirectPlan<N> split_;                   // split: the candidate stop
  BrakeSample<N> sample_;
};

}  // namespace modalbrake
