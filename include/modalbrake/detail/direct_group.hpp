#pragma once
/// One group's trapezoid of the direct stop (direct_stop.hpp, docs/methods/direct.md):
/// the shortest plateau D and last ramp r2 for the velocity c = dq0 + ddq0 r1 / 2 that
/// the first ramp r1 leaves, and a root search for the r1 that its own plateau needs.
#include <algorithm>
#include <cmath>
#include <limits>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/detail/direct_ramps.hpp"
#include "modalbrake/detail/tolerances.hpp"
#include "modalbrake/input_check.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/math/quadratic_roots.hpp"
#include "modalbrake/stop_model.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake::detail {

/// The mass matrices the limits are held under: M at the trigger, then the model's.
template <int N>
struct MassMatrices {
  const Matrix<N>* trigger = nullptr;
  const ModelInstant<N>* extra = nullptr;
  int count = 0;
  [[nodiscard]] int size() const noexcept { return 1 + count; }
  [[nodiscard]] const Matrix<N>& operator[](int k) const noexcept { return k == 0 ? *trigger : extra[k - 1].M; }
};

/// What every group of one direct stop is held under, at the whole share of the limits:
/// the mass matrices, the torque rate's ddq term and the bounds on M ddq and on the
/// torque rate.
template <int N>
struct DirectBounds {
  explicit DirectBounds(Index dofs)
      : Mdot(Matrix<N>::Zero(dofs, dofs)), lo(dofs), hi(dofs), R(dofs) {}
  MassMatrices<N> mass;
  Matrix<N> Mdot;  ///< what the torque rate's ddq term is multiplied with: Mdot + dn_dv at the trigger
  Vector<N> lo, hi, R;
};

/// A group's bounds at its share and the rows of its plateau for one c, what the
/// plateau and the last ramp are found from.
template <int N>
struct PlateauRows {
  const JointLimits<N>& limits;
  const MassMatrices<N>& mass;
  const Vector<N>& lo;   ///< bounds on M ddq at the share
  const Vector<N>& hi;
  const Vector<N>& R;    ///< torque-rate bound at the share
  const Vector<N>& c;    ///< dq0 + ddq0 r1 / 2: the plateau is -c / D
  const Vector<N>& Mdc;  ///< Mdot c
  const Vector<N>* Mc;   ///< M c for every mass matrix
};

/// Smallest D with |c|/D <= ddq_max, M c / D inside the torque bounds (every M) and
/// |Mdot c| / D <= dtau_max - reserve (the plateau's torque rate).
template <int N>
[[nodiscard]] double shortest_plateau(const PlateauRows<N>& rows) noexcept {
  const JointLimits<N>& L = rows.limits;
  double D = 0.0;
  for (Index j = 0; j < L.dofs(); ++j) {
    D = std::max(D, std::abs(rows.c[j]) / L.ddq_max[j]);
    D = std::max(D, std::abs(rows.Mdc[j]) / rows.R[j]);
  }
  for (int k = 0; k < rows.mass.size(); ++k) {
    const Vector<N>& Mc = rows.Mc[k];
    // tau_p = -Mc / D must stay inside [lo, hi] (lo < 0 < hi).
    for (Index j = 0; j < L.dofs(); ++j) D = std::max(D, Mc[j] > 0.0 ? Mc[j] / -rows.lo[j] : -Mc[j] / rows.hi[j]);
  }
  return D;
}

/// Shortest last ramp for plateau D: jerk c/(D r2) within dddq_max, and torque rate
/// M c/(D r2) - Mdot c/D (at the ramp's start) and M c/(D r2) (at rest) within
/// dtau_max - reserve, for every M.
template <int N>
[[nodiscard]] double shortest_last_ramp(const PlateauRows<N>& rows, double D) noexcept {
  const JointLimits<N>& L = rows.limits;
  const Vector<N>& R = rows.R;
  double x = kInf;  // 1 / r2
  for (Index j = 0; j < L.dofs(); ++j)
    if (rows.c[j] != 0.0) x = std::min(x, L.dddq_max[j] * D / std::abs(rows.c[j]));
  for (int k = 0; k < rows.mass.size(); ++k) {
    for (Index j = 0; j < L.dofs(); ++j) {
      const double Mc = rows.Mc[k][j];
      if (Mc == 0.0) continue;
      const double s = Mc > 0.0 ? 1.0 : -1.0;
      x = std::min(x, R[j] * D / std::abs(Mc));
      x = std::min(x, std::max(R[j] * D + s * rows.Mdc[j], 0.0) / std::abs(Mc));
    }
  }
  if (x == kInf) return 0.0;
  return 1.0 / std::max(x, std::numeric_limits<double>::min());
}

/// The smallest D with 2 D - r1 >= r2(D) = 1 / x(D), for a stop with no plateau. Every
/// bound of shortest_last_ramp is x <= alpha D + beta (alpha > 0), so each gives
/// (2 D - r1)(alpha D + beta) >= 1, a quadratic whose larger root is above r1 / 2 (the
/// product is -1 there and grows): D is the largest of those roots. Closed form, so the
/// plan time stays bounded.
template <int N>
[[nodiscard]] double shortest_plateau_without_hold(const PlateauRows<N>& rows, double r1) noexcept {
  const JointLimits<N>& L = rows.limits;
  const Vector<N>& R = rows.R;
  double D = 0.5 * r1;
  auto bound = [&](double alpha, double beta) {  // larger root of 2a D^2 + (2b - a r1) D - (b r1 + 1)
    double roots[2];
    const int count = quadratic_roots(2.0 * alpha, 2.0 * beta - alpha * r1, -(beta * r1 + 1.0), roots);
    for (int k = 0; k < count; ++k) D = std::max(D, roots[k]);
  };
  for (Index j = 0; j < L.dofs(); ++j)
    if (rows.c[j] != 0.0) bound(L.dddq_max[j] / std::abs(rows.c[j]), 0.0);
  for (int k = 0; k < rows.mass.size(); ++k) {
    for (Index j = 0; j < L.dofs(); ++j) {
      const double Mc = rows.Mc[k][j];
      if (Mc == 0.0) continue;
      const double s = Mc > 0.0 ? 1.0 : -1.0;
      bound(R[j] / std::abs(Mc), 0.0);
      bound(R[j] / std::abs(Mc), s * rows.Mdc[j] / std::abs(Mc));
    }
  }
  return D;
}

/// Plans the trapezoid of one group of joints, within a share of the limits.
template <int N>
class DirectGroupPlanner {
 public:
  /// Steps of the r1 root search before giving up (ErrorNumerical): 1000 Panda states
  /// and 20000 random ones settle well within.
  static constexpr int kMaxIterations = 30;
  /// r1 settles when it is long enough and at most this fraction longer than needed.
  static constexpr double kSettled = 1e-9;
  /// ... or this fraction of the rest of the stop longer, absolute: a plateau already at
  /// ddq_p needs a ramp of zero, which rounding only approaches.
  static constexpr double kSettledOfStop = 1e-12;
  /// Nearer the root than this fraction of r1 the plain step r1 <- needed lands inside
  /// the window (kSettled): no secant step.
  static constexpr double kPlainStep = 1e-10;
  /// Each step's r1 is lengthened by this fraction, so that rounding leaves it long enough.
  static constexpr double kLengthen = 1e-12;
  /// A trigger state whose Mdot ddq0 alone breaks the torque-rate limit keeps this
  /// fraction of the limit as margin: the first ramp is then slow, and the excess at
  /// t = 0 is the caller's.
  static constexpr double kRateFloor = 1e-3;

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit DirectGroupPlanner(Index dofs)
      : lo_(dofs), hi_(dofs), R_(dofs), c_(dofs), Mdc_(dofs), delta_(dofs), Mdelta_(dofs), Md_e0_(dofs),
        Md_e1_(dofs), ddq_p_(dofs) {
    for (auto& v : Mc_) v = Vector<N>::Zero(dofs);
  }

  /// The trapezoid of the joints that move in `in` (the others have dq = ddq = 0 there),
  /// within `share` of `bounds`, into `out`. Real-time safe.
  [[nodiscard]] InputError plan(const JointLimits<N>& L, const DirectBounds<N>& bounds, const BrakeInput<N>& in,
                                double share, DirectRamps<N>& out) noexcept {
    const Index n = L.dofs();
    R_ = bounds.R * share;
    lo_ = bounds.lo * share;
    hi_ = bounds.hi * share;
    const PlateauRows<N> rows{L, bounds.mass, lo_, hi_, R_, c_, Mdc_, Mc_};
    double r1 = 0.0, D = 0.0, r2 = 0.0;
    const bool moving = !(in.dq.array() == 0.0).all() || !(in.ddq.array() == 0.0).all();
    if (moving) {
      // r1 must be the ramp its own plateau needs: a root of f(r1) = needed(r1) - r1.
      // Start from the ramp that only removes ddq0 and step r1 <- needed(r1); c(r1)
      // depends on r1 only weakly, so f falls with r1 and the step mostly contracts,
      // but it can oscillate slowly (factor -0.6 on some Panda states, more than 30
      // steps), so once two values are known the step is the secant, kept inside the
      // bracket of the root.
      ddq_p_.setZero();
      r1 = shortest_first_ramp(L, bounds, in, ddq_p_);
      bool settled = false;
      double lo = 0.0, hi = kInf;  // f > 0 (too short) at lo, f <= 0 at hi
      double r_prev = 0.0, f_prev = 0.0;
      for (int it = 0; it < kMaxIterations && !settled; ++it) {
        c_ = in.dq + in.ddq * (0.5 * r1);
        Mdc_.noalias() = bounds.Mdot * c_;
        // M c for every mass matrix, once per c: the plateau and the last ramp read them.
        for (int k = 0; k < bounds.mass.size(); ++k) Mc_[k].noalias() = bounds.mass[k] * c_;
        D = shortest_plateau(rows);
        r2 = shortest_last_ramp(rows, D);
        if (D < 0.5 * (r1 + r2)) {
          // No room for a plateau: the smallest D with D >= (r1 + r2(D)) / 2.
          D = std::max(D, shortest_plateau_without_hold(rows, r1));
          r2 = shortest_last_ramp(rows, D);
        }
        ddq_p_ = c_ * (D > 0.0 ? -1.0 / D : 0.0);
        const double needed = shortest_first_ramp(L, bounds, in, ddq_p_);
        settled = needed <= r1 && r1 <= needed * (1.0 + kSettled) + kSettledOfStop * (D + r2);
        if (settled) break;
        const double f = needed - r1;
        (f > 0.0 ? lo : hi) = r1;
        double next = needed;
        if (std::abs(f) > kPlainStep * needed) {
          if (it > 0 && f != f_prev) next = r1 - f * (r1 - r_prev) / (f - f_prev);
          if (!(next > lo && next < hi)) next = hi < kInf ? 0.5 * (lo + hi) : needed;
        }
        r_prev = r1;
        f_prev = f;
        r1 = next * (1.0 + kLengthen);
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

 private:
  /// Shortest first ramp from ddq0 to `target`: jerk within dddq_max and torque rate
  /// M (target - ddq0)/r1 + Mdot ddq (ddq at either end) within dtau_max - reserve, for
  /// every M.
  [[nodiscard]] double shortest_first_ramp(const JointLimits<N>& L, const DirectBounds<N>& bounds,
                                           const BrakeInput<N>& in, const Vector<N>& target) noexcept {
    delta_ = target - in.ddq;
    Md_e0_.noalias() = bounds.Mdot * in.ddq;
    Md_e1_.noalias() = bounds.Mdot * target;
    double x = kInf;  // 1 / r1
    for (Index j = 0; j < L.dofs(); ++j)
      if (delta_[j] != 0.0) x = std::min(x, L.dddq_max[j] / std::abs(delta_[j]));
    for (int k = 0; k < bounds.mass.size(); ++k) {
      Mdelta_.noalias() = bounds.mass[k] * delta_;
      for (Index j = 0; j < L.dofs(); ++j) {
        if (Mdelta_[j] == 0.0) continue;
        const double s = Mdelta_[j] > 0.0 ? 1.0 : -1.0;
        const double floor = kRateFloor * R_[j];
        x = std::min(x, std::max(R_[j] - s * Md_e0_[j], floor) / std::abs(Mdelta_[j]));
        x = std::min(x, std::max(R_[j] - s * Md_e1_[j], floor) / std::abs(Mdelta_[j]));
      }
    }
    if (x == kInf) return 0.0;
    return 1.0 / x;
  }

  Vector<N> lo_, hi_, R_;  // the bounds at the group's share
  Vector<N> c_, Mdc_, delta_, Mdelta_, Md_e0_, Md_e1_, ddq_p_;
  Vector<N> Mc_[1 + StopModel<N>::kMaxInstants];
};

}  // namespace modalbrake::detail
