#pragma once
/// The middle of the critical-joint stop (critical_stop.hpp, docs/methods/critical.md):
/// between the entry's end and the exit's start c holds a_c, and every other joint
/// ramps to one plateau b_j and on, both ramps shared by all joints and as short as the
/// jerk and the torque-rate rows allow. The ramps and b depend on each other weakly: a
/// fixed point settles them.
#include <algorithm>
#include <cmath>

#include "modalbrake/detail/critical_frame.hpp"
#include "modalbrake/detail/critical_rates.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake::detail {

/// The middle's ramps: u1 from the entry's end to the plateau b, u2 from b to the
/// exit's start [s]; b [rad/s^2], with b_c = a_c.
template <int N>
struct MiddleRamps {
  double u1 = 0.0, u2 = 0.0;
  Vector<N> b;
};

template <int N>
class CriticalMiddle {
 public:
  /// Fixed-point steps of the middle's ramps.
  static constexpr int kIterations = 60;
  /// The first guess of each ramp, as a fraction of the middle.
  static constexpr double kStart = 0.05;
  /// Settled when the ramps move by less than this fraction of the middle (the exact
  /// check at the knots decides): the same stops as 1e-12 on the bench states, in fewer
  /// steps.
  static constexpr double kSettled = 1e-10;
  /// The shortest ramp [s], so that the knots stay ordered.
  static constexpr double kShortestRamp = 1e-12;
  /// Aitken's jump is taken only for a ratio of steps below this: nearer 1 the jump is
  /// too far to trust.
  static constexpr double kAitkenRatio = 0.95;

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit CriticalMiddle(Index dofs) : area_(Vector<N>::Zero(dofs)) {
    for (auto& v : at_b_) v = Vector<N>::Zero(dofs);
    for (auto& p : products_)
      for (auto& v : p) v = Vector<N>::Zero(dofs);
  }

  /// The middle between the entry (ends at a_in after t_in) and the exit (starts at
  /// a_pre, lasts t_out) of `length` into `out`: every joint ramps from a_in to its
  /// plateau b in u1 and on to a_pre in u2, both ramps shared by all joints and as short
  /// as the jerk and the torque rate (D ddq at both ends, every mass matrix) allow; b
  /// keeps each joint's area (b_c = a_c). False if the ramps do not fit (out.b is then
  /// unchanged).
  bool settle(const CriticalFrame<N>& f, const Vector<N>& a_in, const Vector<N>& a_pre, double t_in, double t_out,
              double length, MiddleRamps<N>& out) noexcept {
    double& u1 = out.u1;
    double& u2 = out.u2;
    const JointLimits<N>& L = f.limits;
    const BrakeInput<N>& in = f.in;
    const Index n = L.dofs();
    area_ = -in.dq - (in.ddq + a_in) * (0.5 * t_in) - a_pre * (0.5 * t_out);
    // b = (area - a_in u1 / 2 - a_pre u2 / 2) / (length - (u1 + u2) / 2): b, and each
    // M b and D b (operators 1 + 2 m and 2 + 2 m, pair m of rows) are that combination of
    // the products below, taken once. The lead (u1) and the rest of the middle (u2) are
    // held under the rows of their phases; the rows they share are one pair.
    products_[0][0] = area_;
    products_[0][1] = a_in;
    products_[0][2] = a_pre;
    int pairs = 0;
    for (const Phase phase : {Phase::Lead, Phase::Middle}) {
      const PhaseRows<N>& phase_rows = f.rates.rows(phase);
      for (int k = 0; k < phase_rows.count; ++k) {
        if (!phase_rows.used[k]) continue;
        const RateRows<N>& rows = phase_rows.rows[k];
        int m = 0;
        while (m < pairs && !(pairs_[m].rows.D == rows.D && pairs_[m].rows.up == rows.up)) ++m;
        if (m == pairs) {
          pairs_[pairs++] = {rows, false, false};
          for (int o : {2 * m + 1, 2 * m + 2}) {
            const Matrix<N>& A = o % 2 == 1 ? *rows.M : *rows.D;
            products_[o][0].noalias() = A * area_;
            products_[o][1].noalias() = A * a_in;
            products_[o][2].noalias() = A * a_pre;
          }
        }
        (phase == Phase::Lead ? pairs_[m].lead : pairs_[m].rest) = true;
      }
    }
    const int operators = 1 + 2 * pairs;
    u1 = u2 = kStart * length;
    double step1 = 0.0, step2 = 0.0;  // the last step's change of u1, u2
    for (int it = 0; it < kIterations; ++it) {
      const double w = 1.0 / (length - 0.5 * u1 - 0.5 * u2);
      for (int o = 0; o < operators; ++o) {
        const Vector<N>* p = products_[o];
        at_b_[o] = (p[0] - p[1] * (0.5 * u1) - p[2] * (0.5 * u2)) * w;
      }
      at_b_[0][f.c] = f.a_c;
      double n1 = 0.0, n2 = 0.0;
      for (Index j = 0; j < n; ++j) {
        n1 = std::max(n1, std::abs(at_b_[0][j] - a_in[j]) / L.dddq_max[j]);
        n2 = std::max(n2, std::abs(a_pre[j] - at_b_[0][j]) / L.dddq_max[j]);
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
            n1 = std::max(n1, f.rates.rate_time(pair.rows, i, at_b_[o][i] - M_products[1][i],
                                                std::min(md_in, md_b), std::max(md_in, md_b)));
          if (pair.rest)
            n2 = std::max(n2, f.rates.rate_time(pair.rows, i, M_products[2][i] - at_b_[o][i],
                                                std::min({0.0, md_pre, md_b}), std::max({0.0, md_pre, md_b})));
        }
      }
      if (n1 + n2 > length) return false;
      const bool settled = std::abs(n1 - u1) + std::abs(n2 - u2) < kSettled * length;
      if (settled) {
        u1 = std::max(n1, kShortestRamp);
        u2 = std::max(n2, kShortestRamp);
        break;
      }
      // The steps shrink by a steady ratio q (the map contracts), so every third step
      // jumps to where they would end, u + d / (1 - q) (Aitken); the next steps check it.
      const double d1 = n1 - u1, d2 = n2 - u2;
      if (it % 3 == 2) {
        const double q1 = d1 / step1, q2 = d2 / step2;
        if (q1 > 0.0 && q1 < kAitkenRatio) n1 += d1 * q1 / (1.0 - q1);
        if (q2 > 0.0 && q2 < kAitkenRatio) n2 += d2 * q2 / (1.0 - q2);
      }
      step1 = d1;
      step2 = d2;
      u1 = std::max(n1, kShortestRamp);
      u2 = std::max(n2, kShortestRamp);
    }
    out.b = at_b_[0];
    return true;
  }

 private:
  static constexpr int kSlots = PhaseRows<N>::kSlots;
  // The middle's rows: the lead's and the rest's (the trigger's differ with the times).
  struct Pair {
    RateRows<N> rows;
    bool lead, rest;  // whether they hold u1, u2
  };
  Pair pairs_[kSlots + 1];
  // The middle's b, M b and D b (each pair of rows), and the products they are made of.
  static constexpr int kOperators = 1 + 2 * (kSlots + 1);
  Vector<N> area_;
  Vector<N> at_b_[kOperators];
  Vector<N> products_[kOperators][3];  // times area_, a_in, a_pre
};

}  // namespace modalbrake::detail
