// Example 2 (C++): plan a stop at the trigger, then sample it every control cycle.
#include <cstdio>

#include "modalbrake/modalbrake.hpp"

int main() {
  using namespace modalbrake;
  constexpr int N = 3;
  JointLimits<N> limits;
  limits.q_min << -2.8973, -1.7628, -3.0718;
  limits.q_max << 2.8973, 1.7628, -0.0698;
  limits.dq_max.setConstant(2.175);
  limits.ddq_max << 15.0, 7.5, 12.5;
  limits.dddq_max << 7500.0, 3750.0, 6250.0;
  limits.tau_max.setConstant(87.0);
  limits.tau_min = -limits.tau_max;
  limits.dtau_max.setConstant(1000.0);

  ModalPlanner<N> planner(limits, LimitsMethod::Conservative);  // allocates here, once
  BrakePlan<N> plan;
  BrakeSample<N> command;

  BrakeInput<N> trigger;  // from your robot: q, dq, ddq, M(q), Mdot(q, dq), n(q, dq)
  trigger.q << 0.0, -0.7854, -2.3562;
  trigger.dq << 1.0875, 1.0875, 1.0875;
  trigger.M << 0.6330, 0.0, 0.0, 0.0, 1.6970, -0.7100, 0.0, -0.7100, 0.7100;

  if (InputError e = planner.plan(trigger, plan); !e) {  // real-time safe
    std::printf("refused: %s\n", message(e).c_str());
    return 1;
  }
  std::printf("stop in %.4f s, flags %u\n", plan.duration, plan.flags);
  for (double t = 0.0; t < plan.duration + 0.001; t += 0.05) {  // every cycle: sample, command
    plan.sample(t, command);
    std::printf("t = %.3f s  dq = [% .4f % .4f % .4f]  tau~ = [% .3f % .3f % .3f] Nm\n", t, command.dq[0],
                command.dq[1], command.dq[2], command.tau[0], command.tau[1], command.tau[2]);
  }
  std::printf("rest at q = [% .4f % .4f % .4f]\n", plan.q_stop[0], plan.q_stop[1], plan.q_stop[2]);
  return 0;
}
