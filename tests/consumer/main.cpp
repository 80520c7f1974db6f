// Plans one direct stop through the installed package: a symbol of the library
// (format_message) and the headers, version.hpp included, must all be found.
#include <cstdio>

#include "modalbrake/modalbrake.hpp"
#include "modalbrake/version.hpp"

int main() {
  using namespace modalbrake;
  JointLimits<2> limits;
  limits.q_min.setConstant(-2.0);
  limits.q_max.setConstant(2.0);
  limits.dq_max.setConstant(2.0);
  limits.ddq_max.setConstant(10.0);
  limits.dddq_max.setConstant(5000.0);
  limits.tau_max.setConstant(80.0);
  limits.tau_min = -limits.tau_max;
  limits.dtau_max.setConstant(1000.0);

  DirectPlanner<2> planner(limits);
  DirectPlan<2> plan;
  BrakeInput<2> trigger;
  trigger.q.setZero();
  trigger.dq << 1.0, -0.5;
  trigger.M << 1.0, 0.1, 0.1, 0.5;
  const InputError error = planner.plan(trigger, plan);
  if (!error) {
    char text[256];
    format_message(error, text, sizeof(text));
    std::printf("refused: %s\n", text);
    return 1;
  }
  std::printf("modalbrake %s: direct stop in %.4f s\n", MODALBRAKE_VERSION, plan.duration);
  return plan.duration > 0.0 ? 0 : 1;
}
