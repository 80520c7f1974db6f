#pragma once
/// Where a stop planned with the model evaluates the robot model (model_pass.hpp): the
/// instants along a direct and along a knot plan, and when two critical-joint stops have
/// the same ones (the settling rule).
#include <algorithm>
#include <cmath>

#include "modalbrake/direct_stop.hpp"
#include "modalbrake/knot_plan.hpp"
#include "modalbrake/stop_model.hpp"

namespace modalbrake {

/// Most instants along one stop.
constexpr int kMaxModelInstants = 4;
static_assert(kMaxModelInstants <= StopModel<Dynamic>::kMaxInstants);
/// How far apart the model instants (share of the stop) and rest positions [rad] of a
/// critical-joint stop and of the plan it was planned from may be for it to be kept.
constexpr double kInstantTolerance = 1e-3;
constexpr double kRestPositionTolerance = 1e-3;

/// Where the model is evaluated along a direct stop (model_pass.hpp), into `t`
/// [s]; returns how many (4). One group: the plateau's ends and middle (gravity is not
/// linear along a long plateau) and rest.
template <int N>
int model_instants(const DirectPlan<N>& p, double t[kMaxModelInstants]) noexcept {
  const DirectRamps<N>& a = p.group[0];
  if (p.groups == 1) {
    t[0] = a.r1;
    t[1] = a.r1 + 0.5 * a.h;
    t[2] = a.r1 + a.h;
    t[3] = p.duration;
    return 4;
  }
  const DirectRamps<N>& b = p.group[1];
  t[0] = std::max(a.r1, b.r1);
  t[1] = a.r1 + a.h;
  t[2] = b.r1 + b.h;
  t[3] = p.duration;
  return 4;
}

/// Where the model is evaluated along a knot plan: its first three inner knots and
/// rest, into `t` [s]; with two inner knots (a direct stop's shape) the middle of the
/// plateau between them too. Returns how many.
template <int N>
int model_instants(const KnotPlan<N>& p, double t[kMaxModelInstants]) noexcept {
  const int inner = std::clamp(p.knots - 2, 0, kMaxModelInstants - 1);
  int count = 0;
  for (int k = 0; k < inner; ++k) {
    t[count++] = p.t[k + 1];
    if (inner == 2 && k == 0) t[count++] = 0.5 * (p.t[1] + p.t[2]);
  }
  t[count] = p.duration;
  return count + 1;
}

/// Whether two critical stops have the same kind, model instants and rest position
/// (within kInstantTolerance of `plan`'s duration and kRestPositionTolerance).
template <int N>
bool same_model_points(const KnotPlan<N>& plan, const KnotPlan<N>& other) noexcept {
  double a[kMaxModelInstants], b[kMaxModelInstants];
  const int na = model_instants(plan, a), nb = model_instants(other, b);
  if (plan.critical != other.critical || na != nb) return false;
  double apart = 0.0;
  for (int k = 0; k < na; ++k) apart = std::max(apart, std::abs(a[k] - b[k]));
  return apart <= kInstantTolerance * plan.duration &&
         (plan.q_stop - other.q_stop).cwiseAbs().maxCoeff() <= kRestPositionTolerance;
}

}  // namespace modalbrake
