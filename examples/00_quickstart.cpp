// Quickstart (C++): the critical-joint stop of three Panda joints, planned once, sampled every cycle.
// README.md shows the lines between the two markers.
// quickstart begin
#include <cstdio>
#include "modalbrake/modalbrake.hpp"
using namespace modalbrake;

int main() {
  JointLimits<3> limits;  // Panda joints 1, 2, 4 [rad, s, Nm]
  limits.q_min << -2.8973, -1.7628, -3.0718;
  limits.q_max << 2.8973, 1.7628, -0.0698;
  limits.dq_max.setConstant(2.175);
  limits.ddq_max << 15.0, 7.5, 12.5;
  limits.dddq_max << 7500.0, 3750.0, 6250.0;
  limits.tau_max.setConstant(87.0);
  limits.tau_min = -limits.tau_max;
  limits.dtau_max.setConstant(1000.0);
  CriticalPlanner<3> planner(limits);  // allocates here, once

  BrakeInput<3> trigger;  // from your robot: q, dq, ddq, M(q), Mdot(q, dq), n(q, dq)
  trigger.q << 0.0, -0.7854, -2.3562;
  trigger.dq << 1.0875, 1.0875, 1.0875;
  trigger.M << 0.6330, 0.0, 0.0, 0.0, 1.6970, -0.7100, 0.0, -0.7100, 0.7100;
  KnotPlan<3> plan;
  BrakeSample<3> command;
  if (InputError e = planner.plan(trigger, plan); !e) return std::printf("refused: %s\n", message(e).c_str()), 1;
  std::printf("stop in %.4f s, flags %u\n", plan.duration, plan.flags);
  for (double t = 0.0; t < plan.duration + 0.025; t += 0.025) {  // every cycle: no allocation, no exception
    plan.sample(t, command);
    std::printf("t = %.3f s  dq = [% .3f % .3f % .3f] rad/s\n", t, command.dq[0], command.dq[1], command.dq[2]);
  }
  return 0;
}
// quickstart end
