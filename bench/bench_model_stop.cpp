// C++ benchmark of the model-checked critical-joint stop: ModelPass::plan with the
// Pinocchio model of the Panda evaluated at every instant of every pass. Run it through
// bench/model_stop.py, which writes the states file and times the Python path and Ruckig
// in the same run (bench/README.md).
//
// Usage: bench_model_stop STATES PANDA_URDF [--repeats R]
// Prints one CSV row per block: dofs, median_us, p99_us, worst_state_us, max_call_us,
// calls_mean, calls_max, critical (stops that kept the critical structure), failures.
#include <cstdlib>
#include <cstring>

#include "bench_common.hpp"
#include "modalbrake/model_pass.hpp"
#include "modalbrake/pinocchio/pinocchio_model.hpp"

int main(int argc, char** argv) {
  using namespace bench;
  program_name = "bench_model_stop";
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s STATES PANDA_URDF [--repeats R]\n", argv[0]);
    return 2;
  }
  int repeats = 20;
  for (int i = 3; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--repeats") == 0) repeats = std::atoi(argv[i + 1]);
  std::printf("dofs,median_us,p99_us,worst_state_us,max_call_us,calls_mean,calls_max,critical,failures\n");
  for (const Block& block : read_states(argv[1])) {
    mb::pinocchio::ModelSpec spec;
    if (block.dofs == 3) spec.moving_joints = {1, 2, 4};  // the study's robot; 7: every arm joint
    spec.locked_configuration = {0.0, -M_PI / 4, 0.0, -3 * M_PI / 4, 0.0, M_PI / 2, M_PI / 4, 0.0, 0.0};
    spec.ee_frame = "panda_hand_tcp";
    mb::pinocchio::LoadResult loaded = mb::pinocchio::PinocchioModel::from_urdf_file(argv[2], spec);
    if (!loaded) fail(loaded.error);
    mb::pinocchio::PinocchioModel& model = *loaded.model;
    const int n = block.dofs;
    mb::CriticalPlanner<mb::Dynamic> planner(block.limits);
    mb::ModelPass<mb::Dynamic> pass(n);
    mb::KnotPlan<mb::Dynamic> out(n);
    std::vector<mb::BrakeInput<mb::Dynamic>> inputs;
    for (const State& s : block.states) {
      mb::BrakeInput<mb::Dynamic> in(n);
      in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
      inputs.push_back(in);
    }
    std::vector<int> calls(inputs.size());
    int critical = 0;
    auto plan = [&](std::size_t s, int) {
      const bool ok = pass.plan(planner, inputs[s], model, out).ok();
      escape(&out);
      calls[s] = pass.planner_calls();
      return ok;
    };
    warm_up(200, [&] {
      for (std::size_t s = 0; s < inputs.size(); ++s) plan(s, 0);
    });
    const Timing t = time_calls(inputs.size(), repeats, plan);
    double calls_sum = 0.0;
    int calls_max = 0;
    for (std::size_t s = 0; s < inputs.size(); ++s) {
      (void)pass.plan(planner, inputs[s], model, out);
      critical += out.critical;
      calls_sum += calls[s];
      calls_max = std::max(calls_max, calls[s]);
    }
    std::printf("%d,%.3f,%.3f,%.3f,%.3f,%.3f,%d,%d,%zu\n", n, t.median_us, t.p99_us, t.worst_state_us, t.max_call_us,
                calls_sum / double(inputs.size()), calls_max, critical, t.failures);
  }
  return 0;
}
