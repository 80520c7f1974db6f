// Example 1 (C++): modal decomposition and modal limits inside a control loop.
// Feed M, Mdot, n from your model (libfranka's franka::Model, Pinocchio, ...); here
// a fixed 3-DoF mass matrix stands in for the Panda's joints 1, 2, 4 at the ready pose.
#include <cstdio>

#include "modalbrake/modalbrake.hpp"

int main() {
  using namespace modalbrake;
  constexpr int N = 3;

  // Construct once, outside the loop: this allocates nothing later.
  ModalDecomposition<N> modal;
  ModalLimitsCalculator<N> calculator;
  ModalLimits<N> limits_Q;
  LimitsState<N> state;
  JointLimits<N> limits;
  limits.q_min << -2.8973, -1.7628, -3.0718;
  limits.q_max << 2.8973, 1.7628, -0.0698;
  limits.dq_max.setConstant(2.175);
  limits.ddq_max << 15.0, 7.5, 12.5;
  limits.dddq_max << 7500.0, 3750.0, 6250.0;
  limits.tau_max.setConstant(87.0);
  limits.tau_min = -limits.tau_max;
  limits.dtau_max.setConstant(1000.0);

  Matrix<N> M;
  M << 0.6330, 0.0000, 0.0000,   // [kg m^2]
       0.0000, 1.6970, -0.7100,
       0.0000, -0.7100, 0.7100;
  state.dq << 1.0875, 1.0875, 1.0875;  // [rad/s]

  // In the control cycle: real-time safe, returns a report instead of throwing.
  InputError error = modal.compute(M);
  if (error) error = calculator.compute(modal, limits, LimitsMethod::Optimized, state, limits_Q);
  if (!error) {
    char text[256];
    format_message(error, text, sizeof(text));
    std::printf("refused: %s\n", text);
    return 1;
  }
  std::printf("modalbrake %s\n", MODALBRAKE_VERSION);
  for (int i = 0; i < N; ++i)
    std::printf("mode %d: m = %.4f kg m^2, |ddq_Q| <= %.4f rad/s^2, |tau_Q| <= %.4f Nm\n", i, modal.m()[i],
                limits_Q.ddq_max[i], limits_Q.tau_max[i]);
  return 0;
}
