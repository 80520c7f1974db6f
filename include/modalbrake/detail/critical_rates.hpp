#pragma once
/// The torque-rate rows of the critical-joint stop (critical_stop.hpp): for each mass
/// matrix the limits are held under (M at the trigger, then the model's), the matrix
/// D = Mdot + dn/d(dq) that multiplies the acceleration in the torque rate
/// M dddq + D ddq + shift, the torque-rate limits above and below less the reserve and
/// the shift, and the bounds on M ddq; and which of them each phase of the stop holds.
#include <algorithm>
#include <cmath>

#include "modalbrake/brake_io.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/stop_model.hpp"
#include "modalbrake/types.hpp"

namespace modalbrake::detail {

/// The stop's parts: the entry, the middle's first ramp (the lead, still at nearly the
/// trigger's speed), the rest of the middle, the exit.
enum class Phase { Entry, Lead, Middle, Exit };

/// The torque-rate rows of one mass matrix: M dddq + D ddq within [-down, up] (Dt:
/// D transposed, whose columns are D's rows), and the bounds lo, hi on M ddq.
template <int N>
struct RateRows {
  const Matrix<N>* M = nullptr;
  const Matrix<N>* D = nullptr;
  const Matrix<N>* Dt = nullptr;
  const Vector<N>* up = nullptr;
  const Vector<N>* down = nullptr;
  const Vector<N>* lo = nullptr;
  const Vector<N>* hi = nullptr;
};

/// The rows one phase is held under: `used[k]` for each mass matrix k < count.
template <int N>
struct PhaseRows {
  static constexpr int kSlots = 1 + StopModel<N>::kMaxInstants;
  int count = 0;
  bool used[kSlots] = {};
  RateRows<N> rows[kSlots];
};

/// The rows of every mass matrix for one plan (set once per plan, then read by every part).
template <int N>
class CriticalRates {
 public:
  static constexpr int kSlots = PhaseRows<N>::kSlots;

  /// Allocates for `dofs` joints. Not real-time safe.
  explicit CriticalRates(Index dofs) : Mdot_t_(Matrix<N>::Zero(dofs, dofs)) {
    for (int k = 0; k < kSlots; ++k) {
      D_[k].setZero(dofs, dofs);
      Dt_[k].setZero(dofs, dofs);
      R_up_[k].setZero(dofs);
      R_down_[k].setZero(dofs);
      lo_[k].setZero(dofs);
      hi_[k].setZero(dofs);
    }
  }

  /// The rows of the trigger (k = 0: `in` with the rates of `model`) and of each instant
  /// k - 1 of `model`: D_[k] (Mdot + dn_dv, n's rate growing with ddq), the limits above
  /// and below, R_up_[k] and R_down_[k], less the reserve and the rest of n's rate
  /// (dtau_shift), and the bounds on M ddq with that n. Keeps references to all three.
  /// Real-time safe.
  void set(const JointLimits<N>& limits, const BrakeInput<N>& in, const StopModel<N>& model) noexcept {
    limits_ = &limits;
    in_ = &in;
    model_ = &model;
    Mdot_t_ = in.Mdot.transpose();
    timed_ = model.timed && model.instants > 0;
    for (int k = 0; k < count(); ++k) {
      const ModelInstant<N>* at = k > 0 ? &model.instant[k - 1] : nullptr;
      D_[k] = at ? at->Mdot + at->dn_dv : in.Mdot + model.dn_dv;
      Dt_[k] = D_[k].transpose();
      const Vector<N>& reserve = at ? at->dtau_reserve : model.dtau_reserve;
      const Vector<N>& shift = at ? at->dtau_shift : model.dtau_shift;
      R_up_[k] = limits.dtau_max - reserve - shift;
      R_down_[k] = limits.dtau_max - reserve + shift;
      bounds_on_Mddq(limits, at ? at->n : in.n, lo_[k], hi_[k]);
    }
    for (Phase phase : {Phase::Entry, Phase::Lead, Phase::Middle, Phase::Exit})
      set_rows(phase, phase_rows_[int(phase)]);
  }

  /// The mass matrices the limits are held under: M at the trigger (at t = 0), then the
  /// model's instants'.
  [[nodiscard]] int count() const noexcept { return 1 + model_->instants; }
  [[nodiscard]] const Matrix<N>& mass(int k) const noexcept { return k == 0 ? in_->M : model_->instant[k - 1].M; }
  [[nodiscard]] double time(int k) const noexcept { return k == 0 ? 0.0 : model_->instant[k - 1].t; }

  /// Whether the rows of mass matrix k hold at the trigger (t = 0): the trigger's, and
  /// in an untimed model every one (an untimed instant holds anywhere).
  [[nodiscard]] bool at_trigger(int k) const noexcept { return k == 0 || !timed_; }

  /// The matrices the limits of `phase` are held under, with their torque-rate rows: M
  /// at the trigger always (the plan keeps its frozen-M promise), and, in a timed model
  /// (the first plan's instants: entry's end, the middle's ramp ends, rest),
  /// those of the instants around the phase: the first for the entry, the last two for
  /// the exit, all for the middle (between two points of the stop M moves from one to
  /// the other, and every limit is linear in M); untimed, all of them. Timed, the
  /// trigger's rows after the lead are the frozen-M promise alone (Mdot at
  /// the trigger, the whole limit): the robot there is the instants'.
  [[nodiscard]] const PhaseRows<N>& rows(Phase phase) const noexcept { return phase_rows_[int(phase)]; }

  /// The shortest time over which torque-rate row i of `rows` may change by `change`
  /// (M times the acceleration's change) with (D ddq)_i within [md_lo, md_hi] at the
  /// ramp's ends; a row with no room left keeps kRoomFloor of its limit.
  [[nodiscard]] double rate_time(const RateRows<N>& rows, Index i, double change, double md_lo,
                                 double md_hi) const noexcept {
    const double room = change >= 0.0 ? (*rows.up)[i] - md_hi : (*rows.down)[i] + md_lo;
    return std::abs(change) / std::max(room, kRoomFloor * limits_->dtau_max[i]);
  }

  /// Fraction of dtau_max a row with no room keeps: its ramp is then long, not infinite.
  static constexpr double kRoomFloor = 1e-12;

 private:
  /// rows(phase) of the plan set() starts, into `out`.
  void set_rows(Phase phase, PhaseRows<N>& out) const noexcept {
    out.count = count();
    for (int k = 0; k < count(); ++k) {
      int rank = 0;  // of the matrix by time (0: the trigger)
      for (int m = 0; m < count(); ++m) rank += time(m) < time(k) || (time(m) == time(k) && m < k);
      const bool near = phase == Phase::Middle || phase == Phase::Lead ||
                        (phase == Phase::Entry ? rank <= 1 : rank >= count() - 2);
      out.used[k] = !timed_ || near || k == 0;
      const bool promise = timed_ && k == 0 && (phase == Phase::Middle || phase == Phase::Exit);
      out.rows[k] = promise ? RateRows<N>{&in_->M, &in_->Mdot, &Mdot_t_, &limits_->dtau_max, &limits_->dtau_max,
                                          &lo_[0], &hi_[0]}
                            : RateRows<N>{&mass(k), &D_[k], &Dt_[k], &R_up_[k], &R_down_[k], &lo_[k], &hi_[k]};
    }
  }

  const JointLimits<N>* limits_ = nullptr;
  const BrakeInput<N>* in_ = nullptr;
  const StopModel<N>* model_ = nullptr;
  bool timed_ = false;  // the instants hold around their times
  Matrix<N> D_[kSlots], Dt_[kSlots], Mdot_t_;
  Vector<N> R_up_[kSlots], R_down_[kSlots];
  Vector<N> lo_[kSlots], hi_[kSlots];  // bounds on M ddq, with each instant's n
  PhaseRows<N> phase_rows_[4];  // rows(phase), by Phase
};

}  // namespace modalbrake::detail
