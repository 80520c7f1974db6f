#pragma once
/// What a robot model adds to a stop planned with M frozen at the trigger: mass matrices
/// at points of the stop, under every one of which the torque and torque-rate limits
/// are then held, and the rate of n = C dq + g (a reserve kept free of the torque rate,
/// its signed value, and how it grows with the acceleration). The caller's robot model
/// fills it (plan once, evaluate the model along that plan, plan again: model_pass.hpp);
/// the direct and the critical-joint stop read it.
#include <algorithm>
#include <cmath>
#include <limits>

#include "modalbrake/input_check.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/mass_matrix_check.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake {

/// What a robot model adds to the frozen-M plan.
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

}  // namespace modalbrake
