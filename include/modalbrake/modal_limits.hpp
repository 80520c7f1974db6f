#pragma once
/// Modal limits (paper Sec. 3.3, Alg. 1; docs/modal_limits.md): boxes on the modal velocity,
/// acceleration and jerk whose images under Q stay inside every joint limit of eq. (5),
/// so that each modal coordinate can be braked on its own.
///
/// The joint-space rows that bound a modal box `b` (ddq = Q ddq_Q, tau~ = Q diag(m) ddq_Q):
///   velocity      |Q| b_v <= dq_max
///   acceleration  |Q| diag(m) b_a <= tau~_max,   |Q| b_a <= ddq_max
///   jerk          |Q| diag(m) b_j <= dtau_max - |Mdot Q| b_a,   |Q| b_j <= dddq_max
/// (d/dt (M ddq) = Mdot ddq + M dddq: the torque rate left for jerk is what the Mdot
/// term leaves over, worst case over the acceleration box.)
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "modalbrake/box_volume.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/modal.hpp"

namespace modalbrake {

/// How the modal boxes are chosen.
enum class LimitsMethod : int {
  /// Paper Alg. 1 as intended: the joint limit vector scaled uniformly by the largest
  /// admissible k (closed form, O(n^2)); symmetric torque bound min(tau~_max, -tau~_min).
  Conservative = 0,
  /// Volume-maximal symmetric boxes (Mansfeld et al. 2016, "opt. scaling").
  Optimized = 1,
  /// Volume-maximal acceleration box of the braking orthant only (paper's future
  /// work): mode i may decelerate in sigma_i = -sign(dq_Q,i) up to its bound, and keeps
  /// room for its current acceleration; asymmetric torque bounds [tau_min-n, tau_max-n].
  Orthant = 2,
};

[[nodiscard]] inline const char* to_string(LimitsMethod method) noexcept {
  switch (method) {
    case LimitsMethod::Conservative: return "conservative";
    case LimitsMethod::Optimized: return "optimized";
    case LimitsMethod::Orthant: return "orthant";
  }
  return "unknown";
}

/// Parses "conservative" | "optimized" | "orthant". Returns false on anything else.
[[nodiscard]] inline bool parse(const char* name, LimitsMethod& method) noexcept {
  for (LimitsMethod m : {LimitsMethod::Conservative, LimitsMethod::Optimized, LimitsMethod::Orthant}) {
    if (std::strcmp(name, to_string(m)) == 0) {
      method = m;
      return true;
    }
  }
  return false;
}

/// Modal limits, one entry per modal coordinate (the order of `ModalDecomposition::m()`).
template <int N>
struct ModalLimits {
  using VectorN = Vector<N>;
  VectorN dq_max;    ///< modal velocity half-width [rad/s]
  VectorN ddq_min;   ///< lower modal acceleration bound [rad/s^2] (= -ddq_max unless Orthant)
  VectorN ddq_max;   ///< upper modal acceleration bound [rad/s^2]
  VectorN dddq_max;  ///< modal jerk half-width [rad/s^3]
  VectorN tau_min;   ///< lower modal torque bound m_i ddq_min_i [Nm]
  VectorN tau_max;   ///< upper modal torque bound m_i ddq_max_i [Nm]
  int iterations = 0;  ///< interior-point iterations used (0 for Conservative)
  /// Every interior-point solve ended on its certified gap (MaxVolumeBox::converged);
  /// false: a box is feasible but may be smaller than the optimum. True for Conservative.
  bool converged = true;

  explicit ModalLimits(Index dofs = (N == Dynamic ? 0 : N))
      : dq_max(dofs), ddq_min(dofs), ddq_max(dofs), dddq_max(dofs), tau_min(dofs), tau_max(dofs) {}
};

/// The state-dependent inputs of the modal limits. `Mdot` [kg m^2/s] enters the jerk
/// rows; `n` [Nm] (= C dq + g) shifts the torque bounds; `dq`, `ddq` give the braking
/// orthant (Orthant only). Zero vectors are valid inputs (no Mdot, no compensation).
template <int N>
struct LimitsState {
  Matrix<N> Mdot;
  Vector<N> dq, ddq, n;
  explicit LimitsState(Index dofs = (N == Dynamic ? 0 : N))
      : Mdot(Matrix<N>::Zero(dofs, dofs)), dq(Vector<N>::Zero(dofs)), ddq(Vector<N>::Zero(dofs)),
        n(Vector<N>::Zero(dofs)) {}
};

template <int N>
class ModalLimitsCalculator {
 public:
  using VectorN = Vector<N>;
  using MatrixN = Matrix<N>;
  static constexpr int R = times<N, 4>;  ///< most rows of one box problem (Orthant acceleration)

  /// Allocates the workspace for `dofs` joints. Not real-time safe.
  explicit ModalLimitsCalculator(Index dofs = (N == Dynamic ? 0 : N), MaxVolumeSettings settings = {})
      : box_(4 * dofs, dofs, settings), absQ_(dofs, dofs), P_(dofs, dofs), work_(dofs, dofs),
        hi_(dofs), lo_(dofs), mdot_ddq_(dofs), sigma_(dofs), keep_(dofs), dq_Q_(dofs), ddq_Q_(dofs),
        b_(dofs) {}

  /// Computes `out` for the decomposition `modal` (already computed from M), the joint
  /// limits and the state. Validates every input first. Real-time safe.
  /// `optimize_velocity = false` takes the closed-form (conservative) velocity box
  /// whatever the method: the braking planner never uses it, and it saves one
  /// interior-point solve.
  [[nodiscard]] InputError compute(const ModalDecomposition<N>& modal, const JointLimits<N>& limits,
                                   LimitsMethod method, const LimitsState<N>& state,
                                   ModalLimits<N>& out, bool optimize_velocity = true) noexcept {
    return compute_boxes(modal, limits, method, state, out, optimize_velocity, nullptr);
  }

  /// The symmetric boxes of `given` (e.g. a braking map's, computed at a nearby
  /// configuration) scaled down to hold at `modal` and `state`: the velocity, acceleration
  /// and jerk box each by the largest k <= 1 that the Conservative rows allow, into `out`,
  /// and the three k into `scale`. Validates every input first. Real-time safe.
  [[nodiscard]] InputError fit(const ModalDecomposition<N>& modal, const JointLimits<N>& limits,
                               const LimitsState<N>& state, const ModalLimits<N>& given, ModalLimits<N>& out,
                               double scale[3]) noexcept {
    const Index n = modal.dofs();
    for (auto [box, field] : {std::pair{&given.dq_max, Field::dq_max}, {&given.ddq_max, Field::ddq_max},
                              {&given.dddq_max, Field::dddq_max}}) {
      if (auto e = check_size(*box, n, field); !e) return e;
      if (auto e = usable(*box, field); !e) return e;
    }
    if (auto e = compute_boxes(modal, limits, LimitsMethod::Conservative, state, out, false, &given); !e) return e;
    scale[0] = factor(out.dq_max, given.dq_max);
    scale[1] = factor(out.ddq_max, given.ddq_max);
    scale[2] = factor(out.dddq_max, given.dddq_max);
    return {};
  }

 private:
  /// compute(), with Conservative boxes scaled from `given`'s where it is not null (fit())
  /// and from the joint limits where it is.
  [[nodiscard]] InputError compute_boxes(const ModalDecomposition<N>& modal, const JointLimits<N>& limits,
                                         LimitsMethod method, const LimitsState<N>& state, ModalLimits<N>& out,
                                         bool optimize_velocity, const ModalLimits<N>* given) noexcept {
    const Index n = modal.dofs();
    if (auto e = validate(limits); !e) return e;
    if (auto e = check_size(limits.dq_max, n, Field::dq_max); !e) return e;
    if (auto e = check_matrix(state.Mdot, n, Field::Mdot); !e) return e;
    if (auto e = check_vector(state.dq, n, Field::dq); !e) return e;
    if (auto e = check_vector(state.ddq, n, Field::ddq); !e) return e;
    if (auto e = check_vector(state.n, n, Field::n); !e) return e;
    // Compensated torque bounds (eq. 3): what is left for braking after n is paid.
    bounds_on_Mddq(limits, state.n, lo_, hi_);
    for (Index j = 0; j < n; ++j) {
      if (!(hi_[j] > 0.0)) return make_error(Result::ErrorTorqueBoundsExcludeZero, Field::tau_max, int(j), -1, hi_[j], 0.0);
      if (!(lo_[j] < 0.0)) return make_error(Result::ErrorTorqueBoundsExcludeZero, Field::tau_min, int(j), -1, lo_[j], 0.0);
    }
    const auto& Q = modal.Q();
    const auto& m = modal.m();
    absQ_ = Q.cwiseAbs();
    out.iterations = 0;
    out.converged = true;

    // Velocity: |Q| b <= dq_max.
    box_.A().topRows(n) = absQ_;
    box_.c().head(n) = limits.dq_max;
    const LimitsMethod velocity_method = optimize_velocity ? method : LimitsMethod::Conservative;
    if (auto e = choose_box(velocity_method, n, given ? given->dq_max : limits.dq_max, Field::dq_max, out.dq_max, out);
        !e)
      return e;

    // Acceleration (and torque).
    if (method == LimitsMethod::Orthant) {
      if (auto e = orthant_acceleration(modal, limits, state, out); !e) return e;
    } else {
      box_.A().topRows(n) = absQ_ * m.asDiagonal();
      box_.c().head(n) = hi_.cwiseMin(-lo_);
      box_.A().middleRows(n, n) = absQ_;
      box_.c().segment(n, n) = limits.ddq_max;
      if (auto e = choose_box(method, 2 * n, given ? given->ddq_max : limits.ddq_max, Field::ddq_max, out.ddq_max,
                              out);
          !e)
        return e;
      out.ddq_min = -out.ddq_max;
    }

    // Jerk (and torque rate, less the Mdot ddq term).
    b_ = out.ddq_max.cwiseMax(-out.ddq_min);
    work_.noalias() = state.Mdot.lazyProduct(Q);
    mdot_ddq_.noalias() = work_.cwiseAbs().lazyProduct(b_);  // |Mdot Q| b_a: worst Mdot ddq [Nm/s]
    for (Index j = 0; j < n; ++j)
      if (!(mdot_ddq_[j] < limits.dtau_max[j]))
        return make_error(Result::ErrorInfeasibleLimits, Field::dtau_max, int(j), -1,
                          limits.dtau_max[j] - mdot_ddq_[j], 0.0);
    box_.A().topRows(n) = absQ_ * m.asDiagonal();
    box_.c().head(n) = limits.dtau_max - mdot_ddq_;
    box_.A().middleRows(n, n) = absQ_;
    box_.c().segment(n, n) = limits.dddq_max;
    if (auto e = choose_box(method, 2 * n, given ? given->dddq_max : limits.dddq_max, Field::dddq_max, out.dddq_max,
                            out);
        !e)
      return e;

    out.tau_min = m.cwiseProduct(out.ddq_min);
    out.tau_max = m.cwiseProduct(out.ddq_max);
    return {};
  }

  /// k of the box b = k L that scale_box gave: read along L's largest entry, where it is exact.
  static double factor(const VectorN& b, const VectorN& L) noexcept {
    Index largest = 0;
    L.maxCoeff(&largest);
    return b[largest] / L[largest];
  }

  /// The box for the rows already in box_: uniform scaling of `L` (Conservative) or
  /// volume-maximal.
  /// `field` names the limit the box is for, in the report if no usable box exists.
  InputError choose_box(LimitsMethod method, Index rows, const VectorN& L, Field field, VectorN& b,
                        ModalLimits<N>& out) noexcept {
    if (method == LimitsMethod::Conservative) {
      scale_box(box_.A().topRows(rows), box_.c().head(rows), L, b);
    } else {
      const int it = box_.solve(rows, b);
      if (it < 0) return make_error(Result::ErrorNumerical, field, -1, -1, 0.0, 0.0);
      out.iterations += it;
      out.converged = out.converged && box_.converged();
    }
    return usable(b, field);
  }

  /// A box every later division can use: finite, and no half-width below the smallest
  /// normal double (extreme ratios between limits can underflow it).
  static InputError usable(const VectorN& b, Field field) noexcept {
    for (Index i = 0; i < b.size(); ++i)
      if (!std::isfinite(b[i]) || !(b[i] >= std::numeric_limits<double>::min()))
        return make_error(Result::ErrorNumerical, field, int(i), -1, b[i], std::numeric_limits<double>::min());
    return {};
  }

  /// Orthant acceleration box: mode i brakes along sigma_i; in the rotated coordinates
  /// x_i = sigma_i ddq_Q,i the box is [-keep_i, b_i], keep_i >= 0 the part of the current
  /// modal acceleration pointing away from braking. With P = Q diag(sigma) diag(m),
  /// P+ = max(P, 0), P- = max(-P, 0), the joint rows are (docs/modal_limits.md)
  ///   P+ b <= hi - P- keep,   P- b <= -lo - P+ keep   (torque; same with Q diag(sigma) for ddq).
  InputError orthant_acceleration(const ModalDecomposition<N>& modal, const JointLimits<N>& limits,
                                  const LimitsState<N>& state, ModalLimits<N>& out) noexcept {
    const Index n = modal.dofs();
    const auto& Q = modal.Q();
    const auto& m = modal.m();
    dq_Q_.noalias() = Q.transpose() * state.dq;
    ddq_Q_.noalias() = Q.transpose() * state.ddq;
    for (Index i = 0; i < n; ++i) {
      // Brake against the velocity; a mode at rest takes the side of its acceleration.
      const double v = dq_Q_[i] != 0.0 ? dq_Q_[i] : ddq_Q_[i];
      sigma_[i] = v > 0.0 ? -1.0 : 1.0;
      P_.col(i) = sigma_[i] * Q.col(i);
      keep_[i] = std::max(0.0, -sigma_[i] * ddq_Q_[i]);
    }
    auto& A = box_.A();
    auto& c = box_.c();
    for (int block = 0; block < 2; ++block) {  // block 0: torque rows, block 1: acceleration rows
      const Index r0 = 2 * n * block;
      if (block == 0) {
        work_ = P_ * m.asDiagonal();
      } else {
        work_ = P_;
      }
      A.middleRows(r0, n) = work_.cwiseMax(0.0);
      A.middleRows(r0 + n, n) = (-work_).cwiseMax(0.0);
      if (block == 0) {
        c.segment(r0, n) = hi_;
        c.segment(r0 + n, n) = -lo_;
      } else {
        c.segment(r0, n) = limits.ddq_max;
        c.segment(r0 + n, n) = limits.ddq_max;
      }
      c.segment(r0, n).noalias() -= A.middleRows(r0 + n, n) * keep_;
      c.segment(r0 + n, n).noalias() -= A.middleRows(r0, n) * keep_;
      for (Index k = r0; k < r0 + 2 * n; ++k)
        if (!(c[k] > 0.0))
          return make_error(Result::ErrorInfeasibleLimits, block == 0 ? (k < r0 + n ? Field::tau_max : Field::tau_min)
                                                                      : Field::ddq_max,
                            int((k - r0) % n), -1, c[k], 0.0);
    }
    const int it = box_.solve(4 * n, b_);
    if (it < 0) return make_error(Result::ErrorNumerical, Field::ddq_max, -1, -1, 0.0, 0.0);
    if (auto e = usable(b_, Field::ddq_max); !e) return e;
    out.iterations += it;
    out.converged = out.converged && box_.converged();
    for (Index i = 0; i < n; ++i) {
      const bool positive = sigma_[i] > 0.0;
      out.ddq_max[i] = positive ? b_[i] : keep_[i];
      out.ddq_min[i] = positive ? -keep_[i] : -b_[i];
    }
    return {};
  }

  MaxVolumeBox<N, R> box_;
  MatrixN absQ_, P_, work_;
  VectorN hi_, lo_;      // compensated torque bounds tau_max - n, tau_min - n [Nm]
  VectorN mdot_ddq_;     // worst |Mdot ddq| over the acceleration box [Nm/s]
  VectorN sigma_, keep_;  // Orthant: braking direction per mode, kept current acceleration
  VectorN dq_Q_, ddq_Q_, b_;
};

}  // namespace modalbrake
