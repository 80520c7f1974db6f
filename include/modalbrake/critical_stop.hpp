#pragma once
/// The critical-joint stop: the structure of the frozen-M time-optimal stop, planned in
/// real time (bench/critical_first.py is its prototype).
///
/// With M frozen at the trigger, the time-optimal stop holds one joint at its
/// acceleration limit from a few ms after the trigger to a few ms before rest: the
/// critical joint c = argmax |dq0_j| / ddq_max_j, whose own limit sets the shortest
/// stop (docs/lower_bounds.md). The other joints spend their slack on making the two ramps of c
/// short. The critical-joint stop builds exactly that, as a piecewise-linear
/// acceleration with knots
///
///   0 -> t_in:             entry, constant jerk; ddq_c goes from ddq0_c to a_c = -sign(dq0_c) ddq_max_c
///   t_in -> T - t_out:     middle; c holds a_c, every other joint ramps to one plateau b_j and on
///   T - t_out -> T:        exit, constant jerk from a_pre (a_pre_c = a_c) to rest
///
/// Entry: t_in is the shortest entry for which some jerk of the others keeps the torque
/// rate M dddq + D ddq (at both ends; D is Mdot and the rate of n, below), the jerk, and
/// the acceleration and torque at its end within the limits: one linear program in the
/// others' end acceleration and t_in (the end's D ddq term, bilinear, taken at the
/// straight-line plateau). A second LP, at that t_in and exact, takes the end
/// acceleration closest (L1, scaled by ddq_max) to the straight-line plateau
/// dq0 a_c / dq0_c, which the others have to reach anyway. No entry is shorter than c's
/// own ramp at its jerk limit, so the second LP is tried there first, and the first is
/// solved only if the others do not fit. The exit is the same, backwards from a_pre.
/// Both LPs are small (at most n columns, about 6 n rows per mass matrix) and solved by
/// SmallLp's dual simplex (both have c <= 0); the second from the box corner nearest the
/// straight-line plateau, its optimum when feasible. Joint c's area then gives T in
/// closed form, and each other joint's area its plateau b_j: the middle's two
/// ramps are as short as the jerk and torque-rate rows of all joints together allow (a
/// fixed point, like the direct stop's r1).
///
/// Every candidate is checked at its knots, where the piecewise-linear acceleration,
/// torque and torque rate peak, under M at the trigger and the mass matrices of the
/// model (DirectModel: all of them, or with their times those around each phase), and
/// for rest at T. If the shortest ramps give none, they are lengthened towards
/// straight-line ramps (every joint straight from its start to target_, so that the middle
/// is the plateau target_, which always fits) by bisection on the fraction of the way
/// (kBisections); if even those break a limit, c is held below its limit (kLevels). A
/// joint that the entry speeds up past its velocity limit (accelerating along its
/// motion, to help c's ramp) is held back in a second search: its entry may not end
/// accelerating along its motion. The torque rate is M dddq + D ddq + shift under each
/// mass matrix, with D = Mdot + dn/d(dq) and shift = dn/dq dq (the rate of n,
/// DirectModel) of its instant, held above and below separately (n's rate takes from one
/// side), and on the last two segments, near rest where D (linear in dq) vanishes, also
/// with D = 0. Speeds and positions are then known exactly (KnotPlan). The direct stop
/// is planned too, and is kept where it is shorter, where the critical-joint stop
/// crosses a position or speed limit that the direct stop does not, or where no
/// critical-joint stop was found (so position limits get the direct stop's split).
/// Every plan is a KnotPlan.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "modalbrake/direct_stop.hpp"
#include "modalbrake/knot_plan.hpp"
#include "modalbrake/math/small_lp.hpp"

namespace modalbrake {

template <int N>
class CriticalPlanner {
 public:
  /// Fractions of ddq_max_c that c holds, tried in turn.
  static constexpr double kLevels[] = {1.0, 0.97, 0.93, 0.85, 0.7};
  /// Bisection between the shortest ramps and straight-line ramps (search()): at most
  /// this many steps, until the stop's duration is known within this fraction.
  static constexpr int kBisections = 6;
  static constexpr double kBisectionTolerance = 2e-3;
  /// Fixed-point steps of the middle's ramps.
  static constexpr int kMiddleIterations = 60;

  /// Allocates every workspace for `limits.dofs()` joints. Not real-time safe.
  explicit CriticalPlanner(const JointLimits<N>& limits)
      : limits_(limits), limits_check_(validate(limits)), direct_(limits), frozen_(limits.dofs()),
        fallback_model_(limits.dofs()), mass_check_(limits.dofs()), trigger_(limits.dofs()),
        direct_plan_(limits.dofs()), candidate_(limits.dofs()), best_(limits.dofs()),
        lp_(max_lp_rows(limits.dofs()), limits.dofs()), sample_(limits.dofs()) {
    for (Vector<N>* v : {&target_, &md_target_, &lower_, &upper_, &origin_, &sign_, &g_, &md_, &a_in_,
                         &a_pre_, &short_in_, &short_pre_, &b_, &Mddq0_, &area_, &change_, &row_, &q_lo_, &q_hi_})
      v->setZero(limits.dofs());
    Mdot_t_.setZero(limits.dofs(), limits.dofs());
    for (int k = 0; k < kSlots; ++k) {
      D_[k].setZero(limits.dofs(), limits.dofs());
      Dt_[k].setZero(limits.dofs(), limits.dofs());
      R_up_[k].setZero(limits.dofs());
      R_down_[k].setZero(limits.dofs());
      lo_[k].setZero(limits.dofs());
      hi_[k].setZero(limits.dofs());
    }
    for (auto& v : at_b_) v = Vector<N>::Zero(limits.dofs());
    for (auto& p : products_)
      for (auto& v : p) v = Vector<N>::Zero(limits.dofs());
  }

  [[nodiscard]] const JointLimits<N>& limits() const noexcept { return limits_; }

  /// Plans the stop from `raw` into `out`, M frozen at the trigger. Real-time safe: no
  /// allocation, no exception. The limits, the state (admit_trigger) and the model
  /// (validate) are checked before anything is planned, and the plan before it is
  /// returned (finite, at rest at its end: else ErrorNumerical). A refused input leaves
  /// `out` untouched; after an ErrorNumerical it is unspecified.
  [[nodiscard]] InputError plan(const BrakeInput<N>& raw, KnotPlan<N>& out) noexcept { return plan(raw, frozen_, out); }

  /// The same, every torque and torque-rate limit held under the mass matrices of
  /// `model` as well (with their times, each phase under those around it, each with
  /// its own Mdot, rate of n and reserve), and `model.dtau_reserve` kept free.
  [[nodiscard]] InputError plan(const BrakeInput<N>& raw, const DirectModel<N>& model, KnotPlan<N>& out) noexcept {
    if (!limits_check_) return limits_check_;
    if (auto e = admit_trigger(raw, limits_.dofs(), mass_check_, trigger_); !e) return e;
    if (auto e = validate(model, limits_, mass_check_); !e) return e;
    if (out.dofs() != limits_.dofs())
      return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(out.dofs()), double(limits_.dofs()));
    // The direct fallback keeps the largest of the reserves along the stop (only this
    // planner reads them) and dtau_reserve everywhere.
    bool larger = false;
    for (int k = 0; k < model.mass_matrices; ++k)
      for (Index j = 0; j < limits_.dofs(); ++j) larger |= model.dtau_reserve_path[k][j] > model.dtau_reserve[j];
    const DirectModel<N>* fallback = &model;
    if (larger) {
      fallback_model_ = model;
      for (int k = 0; k < model.mass_matrices; ++k)
        for (Index j = 0; j < limits_.dofs(); ++j)
          if (model.dtau_reserve_path[k][j] > fallback_model_.dtau_reserve[j])
            fallback_model_.dtau_reserve[j] = model.dtau_reserve_path[k][j];
      fallback = &fallback_model_;
    }
    const BrakeInput<N>& in = trigger_;
    if (auto e = direct_.plan(in, *fallback, direct_plan_); !e) return e;
    out.assign(direct_plan_, in.dq, sample_);
    if (plan_critical(in, model) && better(candidate_, out)) out = candidate_;
    if (!out.finite_and_at_rest()) return make_error(Result::ErrorNumerical, Field::dq, -1, -1, 0.0, 0.0);
    return {};
  }

 private:
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  static constexpr double kSlack = 1.0 + 1e-9;  // rounding of limits held exactly (within_limits)

  /// The stop's parts: the entry, the middle's first ramp (the lead, still at nearly the
  /// trigger's speed), the rest of the middle, the exit.
  enum class Phase { Entry, Lead, Middle, Exit };

  /// The torque-rate rows of one mass matrix: M dddq + D ddq within [-down, up] (Dt:
  /// D transposed, whose columns are D's rows).
  struct RateRows {
    const Matrix<N>* M = nullptr;
    const Matrix<N>* D = nullptr;
    const Matrix<N>* Dt = nullptr;
    const Vector<N>* up = nullptr;
    const Vector<N>* down = nullptr;
    const Vector<N>* lo = nullptr;  // bounds on M ddq under M
    const Vector<N>* hi = nullptr;
  };

  /// Rows of the largest LP: per mass matrix, torque rate at both ends and torque (2 n
  /// each), plus the jerk (2 n - 1, when t is a variable) and the upper bounds (n - 1).
  static Index max_lp_rows(Index n) { return (1 + DirectModel<N>::kMaxMassMatrices) * 6 * n + 3 * n; }

  /// Whether plan `a` should replace `b`: fewer position and speed flags, then shorter.
  static bool better(const KnotPlan<N>& a, const KnotPlan<N>& b) noexcept {
    auto count = [](unsigned f) { return int((f & kPositionLimitCrossed) != 0u) + int((f & kVelocityLimitExceeded) != 0u); };
    const int fa = count(a.flags), fb = count(b.flags);
    return fa != fb ? fa < fb : a.duration < b.duration;
  }

  /// The critical-joint stop into candidate_, if one is found.
  bool plan_critical(const BrakeInput<N>& in, const DirectModel<N>& model) noexcept {
    const JointLimits<N>& L = limits_;
    const Index n = L.dofs();
    in_ = &in;
    model_ = &model;
    set_rates();
    t_ref_ = 0.0;  // time scale of the LPs: a full acceleration ramp at the jerk limit
    for (Index j = 0; j < n; ++j) t_ref_ = std::max(t_ref_, L.ddq_max[j] / L.dddq_max[j]);
    Index c = 0;
    for (Index j = 1; j < n; ++j)
      if (std::abs(in.dq[j]) / L.ddq_max[j] > std::abs(in.dq[c]) / L.ddq_max[c]) c = j;
    return in.dq[c] != 0.0 && plan_with_critical(c);
  }

  /// The stop with joint c critical into candidate_, if one is found. A joint that the
  /// entry speeds up past its velocity limit (it helps c's ramp by accelerating along its
  /// motion) is held back in a second search: its acceleration at the entry's end may
  /// not point along its motion.
  bool plan_with_critical(Index c) noexcept {
    c_ = c;
    held_back_ = 0u;
    if (!search()) return false;
    if (speeding_ == 0u) return true;
    held_back_ = speeding_;
    return search();
  }

  /// The shortest candidate that keeps every limit, into candidate_: at the first level
  /// (top of this file) where one is found, the entry and exit as short as the LPs allow
  /// or, if the middle does not fit, lengthened towards straight-line ramps (where every
  /// joint goes straight to target_, and the middle is the plateau target_) by bisection.
  bool search() noexcept {
    const BrakeInput<N>& in = *in_;
    for (double level : kLevels) {
      a_c_ = (in.dq[c_] > 0.0 ? -1.0 : 1.0) * level * limits_.ddq_max[c_];
      target_ = in.dq * (a_c_ / in.dq[c_]);
      bool entry_found = false, exit_found = false;
      const double entry = shortest(Phase::Entry, a_in_, entry_found);
      const double exit = shortest(Phase::Exit, a_pre_, exit_found);
      if (!(entry < kInf && exit < kInf)) continue;
      if (entry_found && exit_found && try_candidate(entry, exit)) return true;
      // Lengthened by a fraction f of the way to the straight-line ramps, each LP from
      // the side of target_ of the shortest ramps' accelerations.
      const double entry_line = std::max(line_ramp(Phase::Entry), entry);
      const double exit_line = std::max(line_ramp(Phase::Exit), exit);
      short_in_ = a_in_;
      short_pre_ = a_pre_;
      const auto lengthened = [&](double f) {
        const double t_in = entry + f * (entry_line - entry), t_out = exit + f * (exit_line - exit);
        a_in_ = short_in_;
        a_pre_ = short_pre_;
        return closest(Phase::Entry, t_in, a_in_) && closest(Phase::Exit, t_out, a_pre_) && try_candidate(t_in, t_out);
      };
      if (!lengthened(1.0)) continue;
      best_ = candidate_;
      best_speeding_ = speeding_;
      double f_fails = 0.0, f_holds = 1.0;
      // Until the stop is known within kBisectionTolerance (T grows by half the ramps' growth).
      const double growth = 0.5 * (entry_line - entry + exit_line - exit);
      for (int k = 0; k < kBisections && (f_holds - f_fails) * growth > kBisectionTolerance * best_.duration; ++k) {
        const double f = 0.5 * (f_fails + f_holds);
        if (lengthened(f)) {
          f_holds = f;
          best_ = candidate_;
          best_speeding_ = speeding_;
        } else {
          f_fails = f;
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
  bool try_candidate(double t_in, double t_out) noexcept {
    const double length = plateau_length(t_in, t_out);
    double u1 = 0.0, u2 = 0.0;
    if (!(length > 0.0 && middle(t_in, t_out, length, u1, u2))) return false;
    // Most lengthened candidates that fail have the middle's plateau beyond an
    // acceleration limit: known before the knots are integrated (within_limits checks it too).
    for (Index j = 0; j < limits_.dofs(); ++j)
      if (std::abs(b_[j]) > kSlack * limits_.ddq_max[j]) return false;
    return assemble(t_in, t_out, length, u1, u2);
  }

  /// The shortest ramp of `phase` on which every joint goes straight from the phase's
  /// start (ddq0 for the entry, rest for the exit) to target_: the jerk and torque rate
  /// (both ends, every mass matrix of the phase) of all joints together.
  double line_ramp(Phase phase) noexcept {
    const JointLimits<N>& L = limits_;
    const Index n = L.dofs();
    use_masses(phase);
    if (phase == Phase::Entry) {
      change_ = target_ - in_->ddq;
    } else {
      change_ = target_;
    }
    double t = 0.0;
    for (Index j = 0; j < n; ++j) t = std::max(t, std::abs(change_[j]) / L.dddq_max[j]);
    for (int k = 0; k < mass_count(); ++k) {
      if (!used_[k]) continue;
      // D ddq at the ramp's ends: target_ and the start (for the entry ddq0 where the
      // rows hold at the trigger, for the exit rest).
      const RateRows& rows = rows_[k];
      g_.noalias() = *rows.D * target_;
      if (phase == Phase::Exit) {
        md_.setZero();
      } else if (at_trigger(k)) {
        md_.noalias() = *rows.D * in_->ddq;
      } else {
        md_ = g_;
      }
      row_.noalias() = *rows.M * change_;
      for (Index i = 0; i < n; ++i)
        t = std::max(t, rate_time(rows, i, row_[i], std::min(md_[i], g_[i]), std::max(md_[i], g_[i])));
    }
    return t;
  }

  /// How long c holds a_c_ between an entry of t_in and an exit of t_out: its area.
  [[nodiscard]] double plateau_length(double t_in, double t_out) const noexcept {
    const BrakeInput<N>& in = *in_;
    return (-in.dq[c_] - (in.ddq[c_] + a_c_) * (0.5 * t_in) - a_c_ * (0.5 * t_out)) / a_c_;
  }

  /// candidate_ from the phases; false if it breaks a limit.
  bool assemble(double t_in, double t_out, double length, double u1, double u2) noexcept {
    const JointLimits<N>& L = limits_;
    const BrakeInput<N>& in = *in_;
    KnotPlan<N>& p = candidate_;
    const double knots[] = {0.0, t_in, t_in + u1, t_in + length - u2, t_in + length, t_in + length + t_out};
    const Vector<N>* accelerations[] = {&in.ddq, &a_in_, &b_, &b_, &a_pre_, nullptr};
    p.knots = 6;
    for (int k = 0; k < 6; ++k) {
      p.t[k] = knots[k];
      if (accelerations[k]) p.ddq[k] = *accelerations[k]; else p.ddq[k].setZero();
    }
    p.dq[0] = in.dq;
    p.q0 = in.q;
    p.M = in.M;
    p.integrate();
    if (!within_limits(p)) return false;
    p.critical = true;
    p.critical_joint = c_;
    p.flags = start_flags(in, L);
    p.position_range(q_lo_, q_hi_);
    for (Index j = 0; j < L.dofs(); ++j)
      if (q_lo_[j] < L.q_min[j] || q_hi_[j] > L.q_max[j]) p.flags |= kPositionLimitCrossed;
    speeding_ = p.speeding(in.dq, L);
    if (speeding_ != 0u) p.flags |= kVelocityLimitExceeded;
    return true;
  }

  /// The mass matrices the limits are held under: M at the trigger (at t = 0), then the
  /// model's (at model.t).
  [[nodiscard]] int mass_count() const noexcept { return 1 + model_->mass_matrices; }
  [[nodiscard]] const Matrix<N>& mass(int k) const noexcept { return k == 0 ? in_->M : model_->M[k - 1]; }
  [[nodiscard]] double mass_time(int k) const noexcept { return k == 0 ? 0.0 : model_->t[k - 1]; }

  /// The torque-rate rows of each mass matrix k, once per plan: the matrix D_[k] that
  /// multiplies the acceleration (Mdot + dn_dv, n's rate growing with ddq) and the limits
  /// above and below, R_up_[k] and R_down_[k], less the reserve and the rest of n's rate
  /// (dtau_shift). With every model time given each instant has its own (NaN: the
  /// trigger's); without, the trigger's hold under every matrix.
  void set_rates() noexcept {
    const DirectModel<N>& model = *model_;
    const BrakeInput<N>& in = *in_;
    Mdot_t_ = in.Mdot.transpose();
    timed_ = mass_count() > 1;  // without instants, the trigger's everywhere
    for (int k = 1; k < mass_count(); ++k) timed_ &= std::isfinite(mass_time(k));
    for (int k = 0; k < mass_count(); ++k) {
      const int p = timed_ ? k - 1 : -1;  // the instant's own values, if any
      const bool own_Mdot = p >= 0 && !std::isnan(model.Mdot_path[p](0, 0));
      const bool own_dn_dv = p >= 0 && !std::isnan(model.dn_dv_path[p](0, 0));
      D_[k] = (own_Mdot ? model.Mdot_path[p] : in.Mdot) + (own_dn_dv ? model.dn_dv_path[p] : model.dn_dv);
      Dt_[k] = D_[k].transpose();
      for (Index j = 0; j < limits_.dofs(); ++j) {
        const double r = p >= 0 ? model.dtau_reserve_path[p][j] : model.dtau_reserve[j];
        const double s = p >= 0 ? model.dtau_shift_path[p][j] : model.dtau_shift[j];
        const double free = limits_.dtau_max[j] - (std::isnan(r) ? model.dtau_reserve[j] : r);
        const double shift = std::isnan(s) ? model.dtau_shift[j] : s;
        R_up_[k][j] = free - shift;
        R_down_[k][j] = free + shift;
      }
      const bool own_n = k > 0 && !std::isnan(model.n_path[k - 1][0]);
      bounds_on_Mddq(limits_, own_n ? model.n_path[k - 1] : in.n, lo_[k], hi_[k]);
    }
  }

  /// Whether the rows of mass matrix k hold at the trigger (t = 0): the trigger's, and
  /// without times every one (a matrix without a time holds anywhere).
  [[nodiscard]] bool at_trigger(int k) const noexcept { return k == 0 || !timed_; }

  /// Marks in used_ the matrices the limits of `phase` are held under, and sets their
  /// torque-rate rows in rows_: M at the trigger always (the plan keeps its frozen-M
  /// promise), and, with every model time given (the first plan's instants: entry's end,
  /// the middle's ramp ends, rest), those of the instants around the phase: the first
  /// for the entry, the last two for the exit, all for the middle (between two points of
  /// the stop M moves from one to the other, and every limit is linear in M); without
  /// times, all of them. With the times, the trigger's rows after the lead are the
  /// frozen-M promise alone (Mdot at the trigger, the whole limit): the robot there is
  /// the instants'.
  void use_masses(Phase phase) noexcept {
    for (int k = 0; k < mass_count(); ++k) {
      int rank = 0;  // of the matrix by time (0: the trigger)
      for (int m = 0; m < mass_count(); ++m)
        rank += mass_time(m) < mass_time(k) || (mass_time(m) == mass_time(k) && m < k);
      const bool near = phase == Phase::Middle || phase == Phase::Lead ||
                        (phase == Phase::Entry ? rank <= 1 : rank >= mass_count() - 2);
      used_[k] = !timed_ || near || k == 0;
      const bool promise = timed_ && k == 0 && (phase == Phase::Middle || phase == Phase::Exit);
      rows_[k] = promise ? RateRows{&in_->M, &in_->Mdot, &Mdot_t_, &limits_.dtau_max, &limits_.dtau_max, &lo_[0], &hi_[0]}
                         : RateRows{&mass(k), &D_[k], &Dt_[k], &R_up_[k], &R_down_[k], &lo_[k], &hi_[k]};
    }
  }

  /// The shortest time over which torque-rate row i of `rows` may change by `change`
  /// (M times the acceleration's change) with (D ddq)_i within [md_lo, md_hi] at the
  /// ramp's ends.
  [[nodiscard]] double rate_time(const RateRows& rows, Index i, double change, double md_lo,
                                 double md_hi) const noexcept {
    const double room = change >= 0.0 ? (*rows.up)[i] - md_hi : (*rows.down)[i] + md_lo;
    return std::abs(change) / std::max(room, 1e-12 * limits_.dtau_max[i]);
  }

  /// Emits the rows of a ramp in (a, t) as row(g, h, d, scale): g'a + h t <= d. For the
  /// entry a is the acceleration at its end (ramp from ddq0 to a), for the exit the
  /// acceleration at its start (ramp from a to rest); a_c = a_c_ is fixed. With
  /// t_known > 0 the rows are exact at that t; otherwise the D a term of the torque
  /// rate (D: Mdot and n's rate, set_rates) is taken at the straight-line plateau
  /// target_ (it is bilinear in a and t).
  template <class Row>
  void ramp_rows(Phase phase, double t_known, Row&& row) noexcept {
    const JointLimits<N>& L = limits_;
    const BrakeInput<N>& in = *in_;
    const Index n = L.dofs();
    const bool exact = t_known > 0.0;
    use_masses(phase);
    for (int k = 0; k < mass_count(); ++k) {
      if (!used_[k]) continue;
      // M symmetric: its columns are its rows (contiguous); Dt's columns are D's rows
      // (7 % of the plan time against strided rows).
      const Matrix<N>& M = *rows_[k].M;
      const Matrix<N>& Dt = *rows_[k].Dt;  // the torque rate's ddq term (Mdot, and n's rate)
      if (phase == Phase::Entry) {
        Mddq0_.noalias() = M * in.ddq;
        if (at_trigger(k)) md_.noalias() = *rows_[k].D * in.ddq;
      }
      if (!exact) md_target_.noalias() = *rows_[k].D * target_;
      for (Index i = 0; i < n; ++i) {
        for (double s : {1.0, -1.0}) {
          const double R = s > 0.0 ? (*rows_[k].up)[i] : (*rows_[k].down)[i];  // the side s of the torque rate
          if (phase == Phase::Entry) {
            // Trigger end: s [M_i (a - ddq0) + (D ddq0)_i t] <= R t.
            g_ = s * M.col(i);
            if (at_trigger(k)) row(g_, s * md_[i] - R, s * Mddq0_[i], R);
            // Entry's end: s [M_i (a - ddq0) + t (D a)_i] <= R t.
            if (exact) {
              g_ += (s * t_known) * Dt.col(i);
              row(g_, -R, s * Mddq0_[i], R);
            } else {
              row(g_, s * md_target_[i] - R, s * Mddq0_[i], R);
            }
          } else {
            // Exit's start: s [-M_i a + t (D a)_i] <= R t; at rest: s [-M_i a] <= R t.
            g_ = -s * M.col(i);
            row(g_, -R, 0.0, R);
            if (exact) {
              g_ += (s * t_known) * Dt.col(i);
              row(g_, -R, 0.0, R);
            } else {
              row(g_, s * md_target_[i] - R, 0.0, R);
            }
          }
        }
        // Torque at a (the entry's end, the exit's start): lo <= M_i a <= hi.
        const Vector<N>& lo = *rows_[k].lo;
        const Vector<N>& hi = *rows_[k].hi;
        g_ = M.col(i);
        row(g_, 0.0, hi[i], hi[i]);
        g_ = -g_;
        row(g_, 0.0, -lo[i], -lo[i]);
      }
    }
    if (exact) return;  // the jerk is then a bound on each a_j (set_box)
    for (Index j = 0; j < n; ++j) {
      // Jerk: |a_j - start_j| <= J_j t (start: ddq0 for the entry, rest for the exit).
      const double start = phase == Phase::Entry ? in.ddq[j] : 0.0;
      g_.setZero();
      if (j == c_) {
        row(g_, -L.dddq_max[j], -std::abs(a_c_ - start), L.dddq_max[j]);
        continue;
      }
      for (double s : {1.0, -1.0}) {
        g_[j] = s;
        row(g_, -L.dddq_max[j], s * start, L.dddq_max[j]);
      }
    }
  }

  /// The box [lower_, upper_] of the others' a in the LPs of `phase`: the acceleration
  /// limits, and a held-back joint's sign. With t > 0 also the jerk over a ramp of t
  /// (and c's own, which no a can change), and, from the side of `a` (the last
  /// solution), target_ (see closest()). False if it is empty.
  bool set_box(Phase phase, double t, const Vector<N>& a) noexcept {
    const JointLimits<N>& L = limits_;
    const BrakeInput<N>& in = *in_;
    for (Index j = 0; j < L.dofs(); ++j) {
      const double start = phase == Phase::Entry ? in.ddq[j] : 0.0;
      if (t > 0.0 && j == c_ && std::abs(a_c_ - start) > L.dddq_max[j] * t * (1.0 + 1e-12)) return false;
      double lo = -L.ddq_max[j], hi = L.ddq_max[j];
      // A held-back joint's entry ends not accelerating along its motion.
      if (phase == Phase::Entry && (held_back_ & (1u << j)) && in.dq[j] != 0.0) (in.dq[j] > 0.0 ? hi : lo) = 0.0;
      if (t > 0.0) {
        lo = std::max(lo, start - L.dddq_max[j] * t);
        hi = std::min(hi, start + L.dddq_max[j] * t);
        if (a[j] < target_[j]) {
          hi = std::min(hi, target_[j]);
        } else {
          lo = std::max(lo, target_[j]);
        }
      }
      if (j != c_ && !(lo <= hi)) return false;
      lower_[j] = lo;
      upper_[j] = hi;
      // The LPs' origin (y = 0): the box's corner nearest target_ once t is known, where
      // closest() is optimal if it is feasible, so it pivots only for the rows that bind;
      // for the shortest ramp the corner nearest the ramp's start (the others move
      // little in a short ramp).
      const bool from_above = t > 0.0 ? a[j] < target_[j] : start > 0.5 * (lo + hi);
      origin_[j] = from_above ? hi : lo;
      sign_[j] = from_above ? -1.0 : 1.0;
    }
    origin_[c_] = a_c_;  // fixed (add_row)
    return true;
  }

  /// Column of a_j in the LPs (-1 for c, whose a is fixed): the others in order.
  [[nodiscard]] Index column(Index j) const noexcept { return j == c_ ? -1 : (j < c_ ? j : j - 1); }

  /// Adds row g'a + h t <= d to lp_ in the variables y_j >= 0 of a_j = origin_j +
  /// sign_j y_j and t = t_known, plus t_ref_ * x[t_column] if t_column >= 0.
  void add_row(Index r, const Vector<N>& g, double h, double d, double scale, Index t_column, double t_known) noexcept {
    const Index n = limits_.dofs();
    const double inv = 1.0 / scale;
    double* coefficients = lp_.row(r);
    for (Index j = 0, col = 0; j < n; ++j)
      if (j != c_) coefficients[col++] = g[j] * sign_[j] * inv;
    if (t_column >= 0) coefficients[t_column] = h * t_ref_ * inv;
    lp_.b(r) = (d - g.dot(origin_) - h * t_known) * inv;  // origin_c = a_c_
  }

  /// Number of rows of ramp_rows: per mass matrix used, 2 n torque-rate rows at each
  /// end (the entry's trigger end only where at_trigger) and 2 n torque rows, and
  /// without t_known the jerk's 2 n - 1.
  Index count_rows(Phase phase, double t_known) noexcept {
    const Index n = limits_.dofs();
    use_masses(phase);
    Index rows = t_known > 0.0 ? 0 : 2 * n - 1;
    for (int k = 0; k < mass_count(); ++k)
      if (used_[k]) rows += (phase == Phase::Entry && !at_trigger(k) ? 4 : 6) * n;
    return rows;
  }

  /// The shortest ramp of `phase` (an LP in the others' a and t), or infinity; `found`:
  /// whether closest() found the a there (or at a ramp longer by the search's
  /// tolerance, then returned), into `a`.
  double shortest(Phase phase, Vector<N>& a, bool& found) noexcept {
    const JointLimits<N>& L = limits_;
    const Index free = L.dofs() - 1;
    // No ramp is shorter than c's own at its jerk limit; where the others fit into it,
    // that is the ramp (one exact LP, from the ramp's start, instead of two).
    if (phase == Phase::Entry) {
      a = in_->ddq;
    } else {
      a.setZero();
    }
    const double t_c = std::abs(a_c_ - a[c_]) / L.dddq_max[c_];
    if ((found = closest(phase, t_c, a))) return t_c;
    if (!set_box(phase, 0.0, a)) return kInf;
    if (!lp_.reset(count_rows(phase, -1.0) + free, free + 1)) return kInf;
    // t from t_c on: the simplex starts nearer the optimum than from t = 0.
    Index r = 0;
    ramp_rows(phase, -1.0, [&](const Vector<N>& g, double h, double d, double scale) {
      add_row(r++, g, h, d, scale, free, t_c);
    });
    assert(r == count_rows(phase, -1.0));
    add_upper_rows(r);
    lp_.c(free) = -1.0;  // maximise -t
    if (lp_.solve() != LpStatus::Optimal) return kInf;
    const double t = t_c + lp_.x()[free] * t_ref_;
    read_solution(a);
    if ((found = closest(phase, t, a))) return t;
    // The LP takes the D a term at target_, so its t can be a little short for the exact
    // rows: then a ramp longer by the search's tolerance on the stop (about
    // |dq0_c| / |a_c| long) nearly always holds.
    const double longer = t + kBisectionTolerance * std::abs(in_->dq[c_] / a_c_);
    if ((found = closest(phase, longer, a))) return longer;
    return t;
  }

  /// The a of `phase` with duration t closest (L1, scaled by ddq_max) to the straight-line
  /// plateau target_ (an exact LP), into `a`; false if there is none. From the side of
  /// `a` (the last solution), |a_j - target_j| = s_j (target_j - a_j) until a_j reaches
  /// target_j: kept from crossing it (set_box), the L1 distance is linear.
  bool closest(Phase phase, double t, Vector<N>& a) noexcept {
    const JointLimits<N>& L = limits_;
    const Index free = L.dofs() - 1;
    if (!(t > 0.0) || !set_box(phase, t, a)) return false;
    if (!lp_.reset(count_rows(phase, t) + free, free)) return false;
    Index r = 0;
    ramp_rows(phase, t, [&](const Vector<N>& g, double h, double d, double scale) {
      add_row(r++, g, h, d, scale, -1, t);
    });
    assert(r == count_rows(phase, t));
    add_upper_rows(r);
    for (Index j = 0; j < L.dofs(); ++j)
      if (j != c_) lp_.c(column(j)) = -1.0 / L.ddq_max[j];  // the distance grows with y_j
    if (lp_.solve() != LpStatus::Optimal) return false;
    read_solution(a);
    return true;
  }

  /// y_j <= upper_j - lower_j for the others (y_j >= 0 is the box's other side), from row r on.
  void add_upper_rows(Index& r) noexcept {
    for (Index j = 0; j < limits_.dofs(); ++j) {
      if (j == c_) continue;
      lp_.a(r, column(j)) = 1.0 / limits_.ddq_max[j];
      lp_.b(r++) = (upper_[j] - lower_[j]) / limits_.ddq_max[j];
    }
  }

  /// a from the LP's solution (a_c = a_c_).
  void read_solution(Vector<N>& a) const noexcept {
    for (Index j = 0; j < limits_.dofs(); ++j) a[j] = j == c_ ? a_c_ : origin_[j] + sign_[j] * lp_.x()[column(j)];
  }

  /// The middle between the entry (ends at a_in_ after t_in) and the exit (starts at
  /// a_pre_, lasts t_out) of `length`: every joint ramps from a_in_ to its plateau b_
  /// in u1 and on to a_pre_ in u2, both ramps shared by all joints and as short as the
  /// jerk and the torque rate (D ddq at both ends, every mass matrix) allow; b_ keeps
  /// each joint's area (b_c = a_c). u1, u2 and b_ depend on each other weakly: a fixed
  /// point settles them. False if the ramps do not fit.
  bool middle(double t_in, double t_out, double length, double& u1, double& u2) noexcept {
    const JointLimits<N>& L = limits_;
    const BrakeInput<N>& in = *in_;
    const Index n = L.dofs();
    area_ = -in.dq - (in.ddq + a_in_) * (0.5 * t_in) - a_pre_ * (0.5 * t_out);
    // b = (area - a_in u1 / 2 - a_pre u2 / 2) / (length - (u1 + u2) / 2): b, and each
    // M b and D b (operators 1 + 2 m and 2 + 2 m, pair m of rows) are that combination of
    // the products below, taken once. The lead (u1) and the rest of the middle (u2) are
    // held under the rows of their phases; the rows they share are one pair.
    products_[0][0] = area_;
    products_[0][1] = a_in_;
    products_[0][2] = a_pre_;
    int pairs = 0;
    for (const Phase phase : {Phase::Lead, Phase::Middle}) {
      use_masses(phase);
      for (int k = 0; k < mass_count(); ++k) {
        if (!used_[k]) continue;
        const RateRows& rows = rows_[k];
        int m = 0;
        while (m < pairs && !(pairs_[m].rows.D == rows.D && pairs_[m].rows.up == rows.up)) ++m;
        if (m == pairs) {
          pairs_[pairs++] = {rows, false, false};
          for (int o : {2 * m + 1, 2 * m + 2}) {
            const Matrix<N>& A = o % 2 == 1 ? *rows.M : *rows.D;
            products_[o][0].noalias() = A * area_;
            products_[o][1].noalias() = A * a_in_;
            products_[o][2].noalias() = A * a_pre_;
          }
        }
        (phase == Phase::Lead ? pairs_[m].lead : pairs_[m].rest) = true;
      }
    }
    const int operators = 1 + 2 * pairs;
    u1 = u2 = 0.05 * length;
    double step1 = 0.0, step2 = 0.0;  // the last step's change of u1, u2
    for (int it = 0; it < kMiddleIterations; ++it) {
      const double w = 1.0 / (length - 0.5 * u1 - 0.5 * u2);
      for (int o = 0; o < operators; ++o) {
        const Vector<N>* p = products_[o];
        at_b_[o] = (p[0] - p[1] * (0.5 * u1) - p[2] * (0.5 * u2)) * w;
      }
      at_b_[0][c_] = a_c_;
      double n1 = 0.0, n2 = 0.0;
      for (Index j = 0; j < n; ++j) {
        n1 = std::max(n1, std::abs(at_b_[0][j] - a_in_[j]) / L.dddq_max[j]);
        n2 = std::max(n2, std::abs(a_pre_[j] - at_b_[0][j]) / L.dddq_max[j]);
      }
      // Torque rate M change / u + D e at both ends e of each ramp; the second ramp
      // ends near rest, where Mdot and n's rate (linear in dq) nearly vanish: also with D = 0.
      for (int m = 0; m < pairs; ++m) {
        const int o = 1 + 2 * m;
        const Pair& pair = pairs_[m];
        const Vector<N>* M_products = products_[o];
        const Vector<N>* D_products = products_[o + 1];
        for (Index i = 0; i < n; ++i) {
          const double md_b = at_b_[o + 1][i], md_in = D_products[1][i], md_pre = D_products[2][i];
          if (pair.lead)
            n1 = std::max(n1, rate_time(pair.rows, i, at_b_[o][i] - M_products[1][i], std::min(md_in, md_b),
                                        std::max(md_in, md_b)));
          if (pair.rest)
            n2 = std::max(n2, rate_time(pair.rows, i, M_products[2][i] - at_b_[o][i], std::min({0.0, md_pre, md_b}),
                                        std::max({0.0, md_pre, md_b})));
        }
      }
      if (n1 + n2 > length) return false;
      // Settled to 1e-10 of the plateau (the exact check at the knots decides): the same
      // stops as 1e-12 on the bench states, in fewer steps.
      const bool settled = std::abs(n1 - u1) + std::abs(n2 - u2) < 1e-10 * length;
      if (settled) {
        u1 = std::max(n1, 1e-12);
        u2 = std::max(n2, 1e-12);
        break;
      }
      // The steps shrink by a steady ratio q (the map contracts), so every third step
      // jumps to where they would end, u + d / (1 - q) (Aitken); the next steps check it.
      const double d1 = n1 - u1, d2 = n2 - u2;
      if (it % 3 == 2) {
        const double q1 = d1 / step1, q2 = d2 / step2;
        if (q1 > 0.0 && q1 < 0.95) n1 += d1 * q1 / (1.0 - q1);
        if (q2 > 0.0 && q2 < 0.95) n2 += d2 * q2 / (1.0 - q2);
      }
      step1 = d1;
      step2 = d2;
      u1 = std::max(n1, 1e-12);
      u2 = std::max(n2, 1e-12);
    }
    b_ = at_b_[0];
    return true;
  }

  /// The phase whose mass matrices hold the torque at knot k of `p`: the entry's end,
  /// the exit's start, or the middle.
  static Phase phase_of_knot(const KnotPlan<N>& p, int k) noexcept {
    return k == 1 ? Phase::Entry : k + 2 == p.knots ? Phase::Exit : Phase::Middle;
  }

  /// Acceleration, torque, jerk and torque rate (M dddq + D ddq) at the knots of `p`
  /// under the mass matrices of each phase (use_masses), and rest at the last knot (the acceleration and torque
  /// at the trigger are the caller's).
  [[nodiscard]] bool within_limits(const KnotPlan<N>& p) noexcept {
    const JointLimits<N>& L = limits_;
    const BrakeInput<N>& in = *in_;
    for (int k = 0; k < p.knots; ++k) {
      const Vector<N>& a = p.ddq[k];
      if (k > 0) {
        if ((a.cwiseAbs().array() > kSlack * L.ddq_max.array()).any()) return false;
        use_masses(phase_of_knot(p, k));
        for (int m = 0; m < mass_count(); ++m) {
          if (!used_[m]) continue;
          row_.noalias() = mass(m) * a;
          if ((row_.array() > kSlack * hi_[m].array()).any() || (row_.array() < kSlack * lo_[m].array()).any())
            return false;
        }
      }
      if (k + 1 == p.knots || !(p.t[k + 1] > p.t[k])) continue;
      change_ = (p.ddq[k + 1] - a) / (p.t[k + 1] - p.t[k]);  // the segment's jerk
      if ((change_.cwiseAbs().array() > kSlack * L.dddq_max.array()).any()) return false;
      use_masses(k == 0 ? Phase::Entry : k == 1 ? Phase::Lead : k + 2 == p.knots ? Phase::Exit : Phase::Middle);
      // The last two segments end near rest, where Mdot and n's rate (linear in dq)
      // nearly vanish: also with D = 0 (the rows are linear in D).
      const bool near_rest = k + 3 >= p.knots;
      for (int m = 0; m < mass_count(); ++m) {
        if (!used_[m]) continue;
        for (int end = k; end <= k + 1 + int(near_rest); ++end) {
          if (end == 0 && !at_trigger(m)) continue;
          const RateRows& rows = rows_[m];
          row_.noalias() = *rows.M * change_;
          if (end <= k + 1) row_.noalias() += *rows.D * p.ddq[end];
          if ((row_.array() > kSlack * rows.up->array()).any() || (-row_.array() > kSlack * rows.down->array()).any())
            return false;
        }
      }
    }
    const double scale = 1.0 + in.dq.cwiseAbs().maxCoeff();
    return p.dq[p.knots - 1].cwiseAbs().maxCoeff() <= 1e-9 * scale;
  }

  JointLimits<N> limits_;
  InputError limits_check_;  // validate(limits_), once: the limits never change
  DirectPlanner<N> direct_;
  DirectModel<N> frozen_;
  DirectModel<N> fallback_model_;  // the model with every reserve along the stop, for the direct stop
  MassMatrixCheck<N> mass_check_;
  BrakeInput<N> trigger_;  // the admitted trigger state (admit_trigger)
  DirectPlan<N> direct_plan_;
  KnotPlan<N> candidate_, best_;
  unsigned best_speeding_ = 0u;
  SmallLp lp_;
  const BrakeInput<N>* in_ = nullptr;
  const DirectModel<N>* model_ = nullptr;
  Index c_ = 0;
  unsigned speeding_ = 0u, held_back_ = 0u;  // bit masks of joints
  double a_c_ = 0.0, t_ref_ = 1.0;
  Vector<N> target_, md_target_, lower_, upper_, origin_, sign_, g_, md_, a_in_, a_pre_, short_in_,
      short_pre_, b_, area_, Mddq0_, change_, row_, q_lo_, q_hi_;
  // Per mass matrix (set_rates): D = Mdot + dn_dv and the torque-rate limits above and
  // below; and those the current phase holds it under (use_masses).
  static constexpr int kSlots = 1 + DirectModel<N>::kMaxMassMatrices;
  bool timed_ = false;  // every model instant has its time
  bool used_[kSlots] = {};  // mass matrices a row is held under
  Matrix<N> D_[kSlots], Dt_[kSlots], Mdot_t_;
  Vector<N> R_up_[kSlots], R_down_[kSlots];
  Vector<N> lo_[kSlots], hi_[kSlots];  // bounds on M ddq, with each instant's n (set_rates)
  RateRows rows_[kSlots];
  // The middle's rows: the lead's and the rest's (the trigger's differ with the times).
  struct Pair {
    RateRows rows;
    bool lead, rest;  // whether they hold u1, u2
  };
  Pair pairs_[kSlots + 1];
  // The middle's b, M b and D b (each pair of rows), and the products they are made of.
  static constexpr int kOperators = 1 + 2 * (kSlots + 1);
  Vector<N> at_b_[kOperators];
  Vector<N> products_[kOperators][3];  // times area_, a_in_, a_pre_
  BrakeSample<N> sample_;
};

}  // namespace modalbrake
