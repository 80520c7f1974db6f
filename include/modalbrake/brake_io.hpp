#pragma once
/// What every braking planner takes and gives: the state at the trigger, the flags a
/// plan carries, and the joint-space sample of a plan at one instant.
#include "modalbrake/types.hpp"

namespace modalbrake {

/// The state at the trigger. `M` = M(q0) [kg m^2], `Mdot` = Mdot(q0, dq0) [kg m^2/s]
/// (zero if unknown), `n` = C dq0 + g [Nm] (shifts the torque bounds; zero if the caller
/// gives compensated bounds).
template <int N>
struct BrakeInput {
  Vector<N> q, dq, ddq;  ///< [rad], [rad/s], [rad/s^2]
  Matrix<N> M, Mdot;
  Vector<N> n;
  explicit BrakeInput(Index dofs = (N == Dynamic ? 0 : N))
      : q(Vector<N>::Zero(dofs)), dq(Vector<N>::Zero(dofs)), ddq(Vector<N>::Zero(dofs)),
        M(Matrix<N>::Identity(dofs, dofs)), Mdot(Matrix<N>::Zero(dofs, dofs)), n(Vector<N>::Zero(dofs)) {}
};

/// What the plan predicts beyond the limits (bit flags; the plan is still the safest stop).
enum PlanFlag : unsigned {
  kPlanOk = 0,
  kStartAboveVelocityLimit = 1u << 0,      ///< some |dq0_j| > dq_max_j
  kStartAboveAccelerationLimit = 1u << 1,  ///< some |ddq0_j| > ddq_max_j
  kModalBoxExceeded = 1u << 2,             ///< the stop leaves a modal acceleration box (ddq0 beyond it, or a
                                           ///< reversal beyond the along-motion bound): joint limits may be exceeded
  kPositionLimitCrossed = 1u << 3,         ///< a joint beyond [q_min, q_max]: at rest or at one of 16 instants
                                           ///< of a modal stop, anywhere along a direct stop (exact range)
  kOrthantFallback = 1u << 4,              ///< orthant box infeasible here; optimized used instead
  kVelocityLimitExceeded = 1u << 5,        ///< a joint's speed along the stop rises above max(dq_max_j, |dq0_j|)
  kModelLimitExceeded = 1u << 8,           ///< with the model, the bounded torque or the rated torque rate beyond
                                           ///< its limit by more than kModelLimitTolerance (a critical stop whose
                                           ///< model passes did not settle, or beyond the limits: ModelPass)
  kWorkBudgetExhausted = 1u << 11,         ///< the critical-joint search spent its budget (critical_budget.hpp): the
                                           ///< plan is the best stop found by then, or the direct stop
  // Bits 6 and 7 are the path stop's (path/path_plan.hpp); 9 and 10 the Python start policy's.
};

/// Output of one modal stop and its samples. Allocates at construction only.
template <int N>
struct BrakeSample {
  Vector<N> q, dq, ddq, dddq, tau;  ///< joint space; tau = M(q0) ddq, the compensated torque [Nm]
  Vector<N> p_Q, v_Q, a_Q, j_Q;     ///< modal displacement, velocity, acceleration, jerk
  explicit BrakeSample(Index dofs = (N == Dynamic ? 0 : N))
      : q(dofs), dq(dofs), ddq(dofs), dddq(dofs), tau(dofs), p_Q(dofs), v_Q(dofs), a_Q(dofs), j_Q(dofs) {}
};

}  // namespace modalbrake
