#pragma once
/// The ramp LPs of the critical-joint stop (critical_stop.hpp, docs/methods/critical.md):
/// for the entry (from ddq0 to the others' end acceleration a) and the exit (from a to
/// rest), the shortest ramp, an LP in (a, t) with the D a term of the torque rate taken
/// at the straight-line plateau, and the a closest to that plateau at a given t, an
/// exact LP. Both have c <= 0 at their origin, a corner of the box of a, and SmallLp's
/// dual simplex solves them from there.
#include <algorithm>
#include <cassert>
#include <cmath>

#include "modalbrake/critical_budget.hpp"
#include "modalbrake/detail/critical_frame.hpp"
#include "modalbrake/detail/critical_rates.hpp"
#include "modalbrake/detail/tolerances.hpp"
#include "modalbrake/math/small_lp.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake::detail {

/// The box of the others' a in an LP, and the LP's origin in it: a_j = origin_j +
/// sign_j y_j with y_j >= 0 (set_box).
template <int N>
struct LpBox {
  Vector<N> lower, upper, origin, sign;
  Vector<N> range;  // of y_j: upper_j - lower_j, and 0 for c
};

/// A row's left side g'a in the variables y of an LpBox (add_row): g o sign, g'origin,
/// and the largest and smallest (g o sign)'y over the box.
template <int N>
struct RowDirection {
  Vector<N> signed_g;
  double at_origin = 0.0, largest = 0.0, smallest = 0.0;
};

/// What add_row did with a row.
enum class RowFate { Kept, Redundant, Infeasible };

template <int N>
class RampLps {
 public:
  /// A jerk limit c's own ramp meets exactly is met within this fraction (rounding).
  static constexpr double kJerkRounding = 1e-12;
  /// A row that holds by this margin (rows scaled to about 1) everywhere in the box of a
  /// is left out of the LP: it cannot bind at the optimum, and most rows are such. A row
  /// that fails by it everywhere in the box makes the LP infeasible before it is solved.
  static constexpr double kRedundantMargin = 1e-9;

  /// Allocates for `dofs` joints. Not real-time safe.
  /// `budget`: what the LPs of each plan may spend (start()).
  RampLps(Index dofs, const CriticalBudget& budget) : lp_(max_rows(dofs), dofs), budget_(budget), left_(budget) {
    for (Vector<N>* v : {&box_.lower, &box_.upper, &box_.origin, &box_.sign, &box_.range, &g_, &md_, &md_target_,
                         &Mddq0_, &change_, &row_, &along_M_.signed_g, &along_exact_.signed_g})
      v->setZero(dofs);
  }

  /// Rows of the largest LP: per mass matrix, torque rate at both ends and torque (2 n
  /// each), plus, when t is a variable, the jerk (2 n - 1) and the held-back joints' speed
  /// (n), and the upper bounds (n - 1).
  static Index max_rows(Index n) { return (1 + StopModel<N>::kMaxInstants) * 6 * n + 4 * n; }

  /// Starts a plan's budget: the LPs after this spend it, and fail once it is spent.
  void start() noexcept {
    left_ = budget_;
    exhausted_ = false;
  }
  /// Whether an LP since start() was refused or cut short by the budget.
  [[nodiscard]] bool exhausted() const noexcept { return exhausted_; }
  /// LP solves and pivots spent since start().
  [[nodiscard]] int lp_solves() const noexcept { return budget_.lp_solves - left_.lp_solves; }
  [[nodiscard]] int pivots() const noexcept { return budget_.pivots - left_.pivots; }

  /// The shortest ramp of `phase` on which every joint goes straight from the phase's
  /// start (ddq0 for the entry, rest for the exit) to f.target: the jerk and torque rate
  /// (both ends, every mass matrix of the phase) of all joints together.
  double line_ramp(const CriticalFrame<N>& f, Phase phase) noexcept {
    const JointLimits<N>& L = f.limits;
    const Index n = L.dofs();
    const PhaseRows<N>& phase_rows = f.rates.rows(phase);
    if (phase == Phase::Entry) {
      change_ = f.target - f.in.ddq;
    } else {
      change_ = f.target;
    }
    double t = 0.0;
    for (Index j = 0; j < n; ++j) t = std::max(t, std::abs(change_[j]) / L.dddq_max[j]);
    for (int k = 0; k < phase_rows.count; ++k) {
      if (!phase_rows.used[k]) continue;
      // D ddq at the ramp's ends: f.target and the start (for the entry ddq0 where the
      // rows hold at the trigger, for the exit rest).
      const RateRows<N>& rows = phase_rows.rows[k];
      g_.noalias() = *rows.D * f.target;
      if (phase == Phase::Exit) {
        md_.setZero();
      } else if (f.rates.at_trigger(k)) {
        md_.noalias() = *rows.D * f.in.ddq;
      } else {
        md_ = g_;
      }
      row_.noalias() = *rows.M * change_;
      for (Index i = 0; i < n; ++i)
        t = std::max(t, f.rates.rate_time(rows, i, row_[i], std::min(md_[i], g_[i]), std::max(md_[i], g_[i])));
    }
    return t;
  }

  /// The shortest ramp of `phase` (an LP in the others' a and t), or infinity; `found`:
  /// whether closest() found the a there (or at a ramp longer by the search's
  /// tolerance, then returned), into `a`.
  double shortest(const CriticalFrame<N>& f, Phase phase, Vector<N>& a, bool& found) noexcept {
    const JointLimits<N>& L = f.limits;
    const Index free = L.dofs() - 1;
    // No ramp is shorter than c's own at its jerk limit; where the others fit into it,
    // that is the ramp (one exact LP, from the ramp's start, instead of two).
    if (phase == Phase::Entry) {
      a = f.in.ddq;
    } else {
      a.setZero();
    }
    const double t_c = std::abs(f.a_c - a[f.c]) / L.dddq_max[f.c];
    if ((found = closest(f, phase, t_c, a))) return t_c;
    if (!set_box(f, phase, 0.0, a, box_)) return kInf;
    if (!lp_.reset(count_rows(f, phase, -1.0) + free, free + 1)) return kInf;
    // t from t_c on: the simplex starts nearer the optimum than from t = 0.
    Index r = 0;
    const auto row = [&](const RowDirection<N>& g, double s, double h, double d, double scale) {
      return keep(add_row(f, r, g, s, h, d, scale, free, t_c), r);
    };
    const bool feasible = ramp_rows(f, phase, -1.0, row);
    if (!feasible) return kInf;
    assert(r <= count_rows(f, phase, -1.0));
    add_upper_rows(f, box_, r);
    lp_.keep_rows(r);
    lp_.c(free) = -1.0;  // maximise -t
    if (solve() != LpStatus::Optimal) return kInf;
    const double t = t_c + lp_.x()[free] * f.t_ref;
    read_solution(f, box_, a);
    if ((found = closest(f, phase, t, a))) return t;
    // The LP takes the D a term at f.target, so its t can be a little short for the exact
    // rows: then a ramp longer by the search's tolerance on the stop (about
    // |dq0_c| / |a_c| long) nearly always holds.
    const double longer = t + kBisectionTolerance * std::abs(f.in.dq[f.c] / f.a_c);
    if ((found = closest(f, phase, longer, a))) return longer;
    return t;
  }

  /// The a of `phase` with duration t closest (L1, scaled by ddq_max) to the straight-line
  /// plateau f.target (an exact LP), into `a`; false if there is none. From the side of
  /// `a` (the last solution), |a_j - target_j| = s_j (target_j - a_j) until a_j reaches
  /// target_j: kept from crossing it (set_box), the L1 distance is linear.
  bool closest(const CriticalFrame<N>& f, Phase phase, double t, Vector<N>& a) noexcept {
    const JointLimits<N>& L = f.limits;
    const Index free = L.dofs() - 1;
    if (!(t > 0.0) || !set_box(f, phase, t, a, box_)) return false;
    if (!lp_.reset(count_rows(f, phase, t) + free, free)) return false;
    Index r = 0;
    const auto row = [&](const RowDirection<N>& g, double s, double h, double d, double scale) {
      return keep(add_row(f, r, g, s, h, d, scale, -1, t), r);
    };
    const bool feasible = ramp_rows(f, phase, t, row);
    if (!feasible) return false;
    assert(r <= count_rows(f, phase, t));
    add_upper_rows(f, box_, r);
    lp_.keep_rows(r);
    for (Index j = 0; j < L.dofs(); ++j)
      if (j != f.c) lp_.c(column(f.c, j)) = -1.0 / L.ddq_max[j];  // the distance grows with y_j
    if (solve() != LpStatus::Optimal) return false;
    read_solution(f, box_, a);
    return true;
  }

 private:
  /// lp_ solved within what is left of the budget, which it spends.
  LpStatus solve() noexcept {
    if (left_.lp_solves <= 0 || left_.pivots <= 0) {
      exhausted_ = true;
      return LpStatus::IterationLimit;
    }
    --left_.lp_solves;
    const LpStatus status = lp_.solve(left_.pivots);
    left_.pivots -= lp_.pivots();
    if (status == LpStatus::IterationLimit && left_.pivots <= 0) exhausted_ = true;
    return status;
  }

  /// Emits the rows of a ramp in (a, t) as row(g, s, h, d, scale): s g'a + h t <= d,
  /// with g a RowDirection (direction()) and s = +1 or -1; stops when row returns false,
  /// and returns whether it went through. For the entry a is the acceleration at its
  /// end (ramp from ddq0 to a), for the exit the acceleration at its start (ramp from a
  /// to rest); a_c = f.a_c is fixed. With t_known > 0 the rows are exact at that t;
  /// otherwise the D a term of the torque rate (D: Mdot and n's rate, CriticalRates) is
  /// taken at the straight-line plateau f.target (it is bilinear in a and t).
  template <class Row>
  bool ramp_rows(const CriticalFrame<N>& f, Phase phase, double t_known, Row&& row) noexcept {
    const JointLimits<N>& L = f.limits;
    const BrakeInput<N>& in = f.in;
    const Index n = L.dofs();
    const bool exact = t_known > 0.0;
    const PhaseRows<N>& phase_rows = f.rates.rows(phase);
    for (int k = 0; k < phase_rows.count; ++k) {
      if (!phase_rows.used[k]) continue;
      const RateRows<N>& rows = phase_rows.rows[k];
      // M symmetric: its columns are its rows (contiguous); Dt's columns are D's rows
      // (7 % of the plan time against strided rows).
      const Matrix<N>& M = *rows.M;
      const Matrix<N>& Dt = *rows.Dt;  // the torque rate's ddq term (Mdot, and n's rate)
      const bool at_trigger = phase == Phase::Entry && f.rates.at_trigger(k);
      if (phase == Phase::Entry) Mddq0_.noalias() = M * in.ddq;
      if (at_trigger) md_.noalias() = *rows.D * in.ddq;
      if (!exact) md_target_.noalias() = *rows.D * f.target;
      for (Index i = 0; i < n; ++i) {
        // Every row of joint i is +-M_i, but the exact torque rate at the ramp's far end:
        // M_i + t Dt_i (entry), -M_i + t Dt_i (exit).
        direction(M.col(i), along_M_);
        if (exact) {
          g_ = (phase == Phase::Entry ? 1.0 : -1.0) * M.col(i);
          g_ += t_known * Dt.col(i);
          direction(g_, along_exact_);
        }
        for (double s : {1.0, -1.0}) {
          const double R = s > 0.0 ? (*rows.up)[i] : (*rows.down)[i];  // the side s of the torque rate
          if (phase == Phase::Entry) {
            // Trigger end: s [M_i (a - ddq0) + (D ddq0)_i t] <= R t.
            if (at_trigger && !row(along_M_, s, s * md_[i] - R, s * Mddq0_[i], R)) return false;
            // Entry's end: s [M_i (a - ddq0) + t (D a)_i] <= R t.
            if (!(exact ? row(along_exact_, s, -R, s * Mddq0_[i], R)
                        : row(along_M_, s, s * md_target_[i] - R, s * Mddq0_[i], R)))
              return false;
          } else {
            // Exit's start: s [-M_i a + t (D a)_i] <= R t; at rest: s [-M_i a] <= R t.
            if (!row(along_M_, -s, -R, 0.0, R)) return false;
            if (!(exact ? row(along_exact_, s, -R, 0.0, R) : row(along_M_, -s, s * md_target_[i] - R, 0.0, R)))
              return false;
          }
        }
        // Torque at a (the entry's end, the exit's start): lo <= M_i a <= hi.
        const double lo = (*rows.lo)[i], hi = (*rows.hi)[i];
        if (!row(along_M_, 1.0, 0.0, hi, hi) || !row(along_M_, -1.0, 0.0, -lo, -lo)) return false;
      }
    }
    if (exact) return true;  // the jerk and a held-back joint's speed are then bounds on each a_j (set_box)
    if (phase == Phase::Entry) {
      for (Index j = 0; j < n; ++j) {
        if (!speeds_up_held_back(f, j)) continue;
        // Its speed peaks within its limit: s a_j + per_second t <= bound, s the motion's sign.
        const SpeedRoom room = speed_room(L, in, j);
        if (room.per_second == 0.0) continue;  // the box's s a_j <= 0 is all
        g_.setZero();
        g_[j] = 1.0;
        direction(g_, along_exact_);
        if (!row(along_exact_, in.dq[j] > 0.0 ? 1.0 : -1.0, room.per_second, room.bound, L.ddq_max[j])) return false;
      }
    }
    for (Index j = 0; j < n; ++j) {
      // Jerk: |a_j - start_j| <= J_j t (start: ddq0 for the entry, rest for the exit).
      const double start = phase == Phase::Entry ? in.ddq[j] : 0.0;
      g_.setZero();
      if (j == f.c) {
        direction(g_, along_exact_);
        if (!row(along_exact_, 1.0, -L.dddq_max[j], -std::abs(f.a_c - start), L.dddq_max[j])) return false;
        continue;
      }
      g_[j] = 1.0;
      direction(g_, along_exact_);
      for (double s : {1.0, -1.0})
        if (!row(along_exact_, s, -L.dddq_max[j], s * start, L.dddq_max[j])) return false;
    }
    return true;
  }

  /// A joint that the trigger accelerates along its motion, ramped linearly from ddq0 to
  /// a over the entry's t: its speed peaks where the acceleration crosses zero, by
  /// ddq0^2 t / (2 (ddq0 - a)) (along the motion, s = sign(dq0)), and stays within
  /// dq_max while s a <= bound - per_second t, bound = s ddq0 and per_second =
  /// ddq0^2 / (2 (dq_max - |dq0|)): linear in (a, t). A joint at or beyond its limit has
  /// no room: then s a <= 0 alone (per_second 0).
  struct SpeedRoom {
    double bound, per_second;
  };
  /// Whether joint j is held back and the trigger accelerates it along its motion.
  [[nodiscard]] static bool speeds_up_held_back(const CriticalFrame<N>& f, Index j) noexcept {
    return (f.held_back & (1u << j)) && f.in.ddq[j] * f.in.dq[j] > 0.0;
  }
  static SpeedRoom speed_room(const JointLimits<N>& L, const BrakeInput<N>& in, Index j) noexcept {
    const double room = L.dq_max[j] - std::abs(in.dq[j]);
    if (!(room > 0.0)) return {0.0, 0.0};
    return {std::abs(in.ddq[j]), in.ddq[j] * in.ddq[j] / (2.0 * room)};
  }

  /// The box [lower, upper] of the others' a in the LPs of `phase` into `box`: the
  /// acceleration limits, and a held-back joint's sign (and, with t > 0, its speed). With t > 0 also the jerk over a ramp of t
  /// (and c's own, which no a can change), and, from the side of `a` (the last
  /// solution), f.target (see closest()). False if it is empty.
  static bool set_box(const CriticalFrame<N>& f, Phase phase, double t, const Vector<N>& a, LpBox<N>& box) noexcept {
    const JointLimits<N>& L = f.limits;
    const BrakeInput<N>& in = f.in;
    for (Index j = 0; j < L.dofs(); ++j) {
      const double start = phase == Phase::Entry ? in.ddq[j] : 0.0;
      if (t > 0.0 && j == f.c && std::abs(f.a_c - start) > L.dddq_max[j] * t * (1.0 + kJerkRounding)) return false;
      double lo = -L.ddq_max[j], hi = L.ddq_max[j];
      // A held-back joint's entry ends not accelerating along its motion, and where the
      // trigger accelerates it along its motion, braking enough that its speed peaks
      // within its limit (speed_room).
      if (phase == Phase::Entry && (f.held_back & (1u << j)) && in.dq[j] != 0.0) {
        double along = 0.0;  // the bound on a_j along the motion
        if (t > 0.0 && speeds_up_held_back(f, j)) {
          const SpeedRoom room = speed_room(L, in, j);
          along = std::min(along, room.bound - room.per_second * t);
        }
        if (in.dq[j] > 0.0) hi = std::min(hi, along); else lo = std::max(lo, -along);
        // c's own a is fixed: its speed bounds the entry's length instead.
        if (j == f.c && (in.dq[j] > 0.0 ? f.a_c > hi : f.a_c < lo)) return false;
      }
      if (t > 0.0) {
        lo = std::max(lo, start - L.dddq_max[j] * t);
        hi = std::min(hi, start + L.dddq_max[j] * t);
        if (a[j] < f.target[j]) {
          hi = std::min(hi, f.target[j]);
        } else {
          lo = std::max(lo, f.target[j]);
        }
      }
      if (j != f.c && !(lo <= hi)) return false;
      box.lower[j] = lo;
      box.upper[j] = hi;
      // The LPs' origin (y = 0): the box's corner nearest f.target once t is known, where
      // closest() is optimal if it is feasible, so it pivots only for the rows that bind;
      // for the shortest ramp the corner nearest the ramp's start (the others move
      // little in a short ramp).
      const bool from_above = t > 0.0 ? a[j] < f.target[j] : start > 0.5 * (lo + hi);
      box.origin[j] = from_above ? hi : lo;
      box.sign[j] = from_above ? -1.0 : 1.0;
    }
    box.origin[f.c] = f.a_c;  // fixed (add_row)
    box.range = box.upper - box.lower;
    box.range[f.c] = 0.0;
    return true;
  }

  /// Column of a_j in the LPs (-1 for c, whose a is fixed): the others in order.
  [[nodiscard]] static Index column(Index c, Index j) noexcept { return j == c ? -1 : (j < c ? j : j - 1); }

  /// g in the variables y of box_ (the LP's, set_box), for the rows s g'a + ... of
  /// add_row: g o sign, g'origin, and the largest and smallest (g o sign)'y over the box.
  void direction(const Vector<N>& g, RowDirection<N>& out) const noexcept {
    out.signed_g = g.cwiseProduct(box_.sign);
    out.at_origin = g.dot(box_.origin);  // origin_c = a_c
    out.largest = out.signed_g.cwiseMax(0.0).dot(box_.range);
    out.smallest = out.signed_g.cwiseMin(0.0).dot(box_.range);
  }

  /// Writes row s g'a + h t <= d (g: direction()) as row r of lp_, scaled by 1 / |scale|,
  /// in the variables y_j >= 0 of a_j = origin_j + sign_j y_j (box_) and t = t_known,
  /// plus t_ref * x[t_column] if t_column >= 0: Kept. A row that holds by
  /// kRedundantMargin on the whole box (and for every t >= t_known) is left out
  /// (Redundant), one that fails by it on the whole box (and for every t >= t_known) is
  /// Infeasible.
  RowFate add_row(const CriticalFrame<N>& f, Index r, const RowDirection<N>& g, double s, double h, double d,
                  double scale, Index t_column, double t_known) noexcept {
    const Index n = f.limits.dofs(), c = f.c;
    // By its magnitude: a limit the state already passes (a negative room) keeps the
    // inequality's direction; an empty one is written unscaled.
    const double inv = scale != 0.0 ? 1.0 / std::abs(scale) : 1.0;
    const double bound = (d - s * g.at_origin - h * t_known) * inv;
    const double t_coefficient = h * f.t_ref * inv;
    const double largest = (s > 0.0 ? g.largest : -g.smallest) * inv;  // of the left side over the box
    const double smallest = (s > 0.0 ? g.smallest : -g.largest) * inv;
    if ((t_column < 0 || t_coefficient <= 0.0) && largest <= bound - kRedundantMargin) return RowFate::Redundant;
    if ((t_column < 0 || t_coefficient >= 0.0) && smallest >= bound + kRedundantMargin) return RowFate::Infeasible;
    double* coefficients = lp_.row(r);
    for (Index j = 0; j < c; ++j) coefficients[j] = (s * g.signed_g[j]) * inv;
    for (Index j = c + 1; j < n; ++j) coefficients[j - 1] = (s * g.signed_g[j]) * inv;
    if (t_column >= 0) coefficients[t_column] = t_coefficient;
    lp_.b(r) = bound;
    return RowFate::Kept;
  }

  /// ramp_rows' row callback's answer for a row of `fate` written (or not) as row r:
  /// the next row's index in r, and whether to go on.
  static bool keep(RowFate fate, Index& r) noexcept {
    r += fate == RowFate::Kept;
    return fate != RowFate::Infeasible;
  }

  /// Number of rows of ramp_rows at most: per mass matrix used, 2 n torque-rate rows at
  /// each end (the entry's trigger end only where at_trigger) and 2 n torque rows, and
  /// without t_known the jerk's 2 n - 1 and, for the entry, a held-back joint's speed.
  Index count_rows(const CriticalFrame<N>& f, Phase phase, double t_known) noexcept {
    const Index n = f.limits.dofs();
    const PhaseRows<N>& phase_rows = f.rates.rows(phase);
    Index rows = t_known > 0.0 ? 0 : 2 * n - 1;
    if (!(t_known > 0.0) && phase == Phase::Entry)
      for (Index j = 0; j < n; ++j) rows += speeds_up_held_back(f, j);
    for (int k = 0; k < phase_rows.count; ++k)
      if (phase_rows.used[k]) rows += (phase == Phase::Entry && !f.rates.at_trigger(k) ? 4 : 6) * n;
    return rows;
  }

  /// y_j <= upper_j - lower_j for the others (y_j >= 0 is the box's other side), from
  /// row r on.
  void add_upper_rows(const CriticalFrame<N>& f, const LpBox<N>& box, Index& r) noexcept {
    for (Index j = 0; j < f.limits.dofs(); ++j) {
      if (j == f.c) continue;
      lp_.a(r, column(f.c, j)) = 1.0 / f.limits.ddq_max[j];
      lp_.b(r++) = (box.upper[j] - box.lower[j]) / f.limits.ddq_max[j];
    }
  }

  /// a from the LP's solution (a_c = f.a_c).
  void read_solution(const CriticalFrame<N>& f, const LpBox<N>& box, Vector<N>& a) const noexcept {
    for (Index j = 0; j < f.limits.dofs(); ++j)
      a[j] = j == f.c ? f.a_c : box.origin[j] + box.sign[j] * lp_.x()[column(f.c, j)];
  }

  SmallLp lp_;
  CriticalBudget budget_, left_;  // each plan's, and what is left of it since start()
  bool exhausted_ = false;
  LpBox<N> box_;  // the box of the LP in lp_ (workspace: set_box writes it, the rows and the solution read it)
  Vector<N> g_, md_, md_target_, Mddq0_, change_, row_;
  RowDirection<N> along_M_, along_exact_;  // ramp_rows' rows of one joint
};

}  // namespace modalbrake::detail
