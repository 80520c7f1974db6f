#pragma once
/// What a robot model adds to a joint-space stop planned with M frozen at the trigger:
/// the model at instants of the stop (ModelInstant), under each of which the torque and
/// torque-rate limits are then held, and the rate of n = C dq + g at the trigger. The
/// caller's robot model fills it (plan once, evaluate the model along that plan, plan
/// again: model_pass.hpp); the direct and the critical-joint stop read it.
///
/// The torque rate the plan keeps is M dddq + (Mdot + dn_dv) ddq + dtau_shift within
/// [-dtau_max + dtau_reserve, dtau_max - dtau_reserve]: dtau_shift + dn_dv ddq is the
/// rate of n (of the part of n the limits' torque interface rates), signed, so that it
/// takes from one side only, and the reserve is kept free for what the plan does not
/// model.
#include <algorithm>
#include <cmath>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/input_check.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/mass_matrix_check.hpp"
#include "modalbrake/torque_interface.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake {

/// The robot model at one instant of the stop.
template <int N>
struct ModelInstant {
  double t = 0.0;          ///< when along the stop [s]; read where the StopModel is timed
  Matrix<N> M;             ///< mass matrix [kg m^2]
  Matrix<N> Mdot;          ///< dM/dt [kg m^2/s]
  Vector<N> n;             ///< C dq + g [Nm]: the torque bounds carry it where the limits' torque does
  Vector<N> dtau_shift;    ///< the rate of n at zero acceleration, signed [Nm/s]
  Matrix<N> dn_dv;         ///< how the rate of n grows with the acceleration, dn/d(dq) [Nm s/rad]
  Vector<N> dtau_reserve;  ///< torque rate kept free [Nm/s], >= 0

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit ModelInstant(Index dofs = (N == Dynamic ? 0 : N))
      : M(Matrix<N>::Identity(checked_dofs<N>(dofs), dofs)), Mdot(Matrix<N>::Zero(dofs, dofs)),
        n(Vector<N>::Zero(dofs)), dtau_shift(Vector<N>::Zero(dofs)), dn_dv(Matrix<N>::Zero(dofs, dofs)),
        dtau_reserve(Vector<N>::Zero(dofs)) {}
};

/// What a robot model adds to the frozen-M plan: up to kMaxInstants instants, and the
/// rate of n and the reserve at the trigger (where M, Mdot and n are the BrakeInput's).
///
/// - Timed (`timed`, every instant's t set): the critical-joint stop holds each phase
///   under the trigger's rows and those of the instants around it (critical_rates.hpp).
///   Untimed: under every instant's rows everywhere. Either way each instant's rows have
///   all of its own values (M, Mdot + dn_dv, n, shift, reserve).
/// - The direct stop holds every instant's M and n everywhere, and keeps free the largest
///   reserve plus the largest |dtau_shift| of the trigger and the instants, with the
///   trigger's Mdot + dn_dv: its one time scale has no phases to hold them in.
template <int N>
struct StopModel {
  /// The instants of one model pass along a plan (kMaxModelInstants, model_instants.hpp)
  /// and the direct stop's torque peaks that the check finds between them (model_pass.hpp).
  static constexpr int kMaxInstants = 6;
  ModelInstant<N> instant[kMaxInstants];
  int instants = 0;    ///< how many of `instant` are used
  bool timed = false;  ///< whether each instant holds around its t, or anywhere
  Vector<N> dtau_reserve;  ///< at the trigger (the critical stop's entry) [Nm/s], >= 0
  Vector<N> dtau_shift;    ///< at the trigger (zero: no rate of n) [Nm/s]
  Matrix<N> dn_dv;         ///< at the trigger [Nm s/rad]

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit StopModel(Index dofs = (N == Dynamic ? 0 : N))
      : dtau_reserve(Vector<N>::Zero(checked_dofs<N>(dofs))), dtau_shift(Vector<N>::Zero(dofs)),
        dn_dv(Matrix<N>::Zero(dofs, dofs)) {
    for (auto& at : instant) at = ModelInstant<N>(dofs);
  }

  /// Appends an instant at `t` [s] with mass matrix `M`, the trigger's Mdot and n
  /// (`trigger`) and this model's rates and reserve at the trigger as they are now (set
  /// those first); returns it to change more, or nullptr where kMaxInstants are used. The
  /// times are read only where `timed` is set. Real-time safe.
  ModelInstant<N>* add(double t, const Matrix<N>& M, const BrakeInput<N>& trigger) noexcept {
    if (instants < 0 || instants >= kMaxInstants) return nullptr;
    ModelInstant<N>& at = instant[instants++];
    at.t = t;
    at.M = M;
    at.Mdot = trigger.Mdot;
    at.n = trigger.n;
    at.dtau_shift = dtau_shift;
    at.dn_dv = dn_dv;
    at.dtau_reserve = dtau_reserve;
    return &at;
  }
};

/// The largest |dtau_shift| of joint j at the trigger and at the instants of `model` [Nm/s].
template <int N>
[[nodiscard]] double largest_rate_of_n(const StopModel<N>& model, Index j) noexcept {
  double largest = std::abs(model.dtau_shift[j]);
  for (int k = 0; k < model.instants; ++k) largest = std::max(largest, std::abs(model.instant[k].dtau_shift[j]));
  return largest;
}

/// The largest dtau_reserve of joint j at the trigger and at the instants of `model` [Nm/s].
template <int N>
[[nodiscard]] double largest_reserve(const StopModel<N>& model, Index j) noexcept {
  double largest = model.dtau_reserve[j];
  for (int k = 0; k < model.instants; ++k) largest = std::max(largest, model.instant[k].dtau_reserve[j]);
  return largest;
}

namespace detail {

/// The rates and reserve of one instant (or the trigger's): sizes, finite, within range,
/// the reserve >= 0.
template <int N>
[[nodiscard]] InputError check_rates(const Vector<N>& reserve, const Vector<N>& shift, const Matrix<N>& dn_dv,
                                     const JointLimits<N>& L) noexcept {
  const Index n = L.dofs();
  if (auto e = check_vector(reserve, n, kMaxTorqueRate, Field::dtau_reserve); !e) return e;
  if (auto e = check_vector(shift, n, kMaxTorqueRate, Field::dtau_shift); !e) return e;
  if (auto e = check_matrix(dn_dv, n, kMaxInertiaRate, Field::dn_dv); !e) return e;
  for (Index j = 0; j < n; ++j) {
    if (!(reserve[j] >= 0.0))
      return make_error(Result::ErrorNonPositiveLimit, Field::dtau_reserve, int(j), -1, reserve[j], 0.0);
  }
  return {};
}

/// One instant of a StopModel; `timed`: its t within [0, kMaxDuration].
template <int N>
[[nodiscard]] InputError check_instant(const ModelInstant<N>& at, bool timed, const JointLimits<N>& L,
                                       MassMatrixCheck<N>& mass) noexcept {
  const Index n = L.dofs();
  if (timed) {
    if (!std::isfinite(at.t)) return make_error(Result::ErrorNotFinite, Field::t, -1, -1, at.t, 0.0);
    if (!(at.t >= 0.0 && at.t <= kMaxDuration)) return make_error(Result::ErrorOutOfRange, Field::t, -1, -1, at.t, kMaxDuration);
  }
  if (auto e = mass.check(at.M, Field::M); !e) return e;
  if (auto e = check_matrix(at.Mdot, n, kMaxInertiaRate, Field::Mdot); !e) return e;
  if (auto e = check_vector(at.n, n, kMaxTorque, Field::n); !e) return e;
  return check_rates(at.dtau_reserve, at.dtau_shift, at.dn_dv, L);
}

}  // namespace detail

/// Checks every input of `model` for planners with limits `L`, before anything of it is
/// read past its count: `instants` within [0, kMaxInstants]; the trigger's rates; then
/// each instant (field named, `instant` its number): t (where timed), M (MassMatrixCheck),
/// Mdot, n, its rates; and the largest reserve with the largest |dtau_shift| of all
/// leaving some of dtau_max (the direct stop keeps both on both sides).
/// Real-time safe.
template <int N>
[[nodiscard]] InputError validate(const StopModel<N>& model, const JointLimits<N>& L, MassMatrixCheck<N>& mass) noexcept {
  const int count = model.instants;
  if (count < 0 || count > StopModel<N>::kMaxInstants)
    return make_error(Result::ErrorWrongSize, Field::instants, -1, -1, count, StopModel<N>::kMaxInstants);
  if (auto e = detail::check_rates(model.dtau_reserve, model.dtau_shift, model.dn_dv, L); !e) return e;
  for (int k = 0; k < count; ++k)
    if (auto e = detail::check_instant(model.instant[k], model.timed, L, mass); !e) {
      e.instant = k;
      return e;
    }
  for (Index j = 0; j < L.dofs(); ++j) {
    const double left = L.dtau_max[j] - largest_reserve(model, j) - largest_rate_of_n(model, j);
    if (!(left > 0.0)) return make_error(Result::ErrorInfeasibleLimits, Field::dtau_reserve, int(j), -1, left, 0.0);
  }
  return {};
}

/// Narrows the bounds [lo, hi] on M ddq (bounds_on_Mddq at the trigger) so that they hold
/// with the n of every instant of `model` too, per joint and side, where the limits bound
/// a torque that carries n; a side that would then exclude zero (the robot could not
/// hold itself there) keeps the trigger's bound. Real-time safe.
template <int N>
void narrow_to_instants_n(const JointLimits<N>& L, const StopModel<N>& model, Vector<N>& lo, Vector<N>& hi) noexcept {
  if (!bound_carries_n(L.torque_interface)) return;
  for (int k = 0; k < model.instants; ++k) {
    const Vector<N>& n_k = model.instant[k].n;
    for (Index j = 0; j < L.dofs(); ++j) {
      const double up = L.tau_max[j] - n_k[j], down = L.tau_min[j] - n_k[j];
      if (up > 0.0) hi[j] = std::min(hi[j], up);
      if (down < 0.0) lo[j] = std::max(lo[j], down);
    }
  }
}

}  // namespace modalbrake
