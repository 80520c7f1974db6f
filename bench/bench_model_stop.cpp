// C++ benchmark of the model-checked critical-joint stop: ModelPass::plan with the
// Pinocchio model of the Panda evaluated at every instant of every pass, under the
// Panda's limits and torque interface. Run it through bench/model_stop.py, which writes
// the states file and times the Python path and Ruckig in the same run (bench/README.md).
//
// Usage: bench_model_stop STATES PANDA_URDF [--repeats R]
// Times the two instantiations side by side (they take turns on every state) and prints
// one CSV row per block and instantiation: dofs, size ("fixed": CriticalPlanner<N> and
// ModelPass<N> for the block's N, 3 or 7, as a C++ caller who knows its robot writes
// them; "dynamic": the Eigen::Dynamic ones the Python binding uses), median_us, p99_us,
// worst_state_us, max_call_us, calls_mean, calls_max, critical (stops that kept the
// critical structure), failures, evaluations_mean, evaluations_max (model evaluations per
// stop) and evaluation_us: the median time of one model evaluation at the states, timed
// side by side with the stops, so that the model's share of a stop is read in one run.
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <numeric>

#include "bench_common.hpp"
#include "modalbrake/model_pass.hpp"
#include "modalbrake/pinocchio/pinocchio_model.hpp"

namespace {

using namespace bench;

/// The model-checked critical stop of every state of a block with planners of N joints.
template <int N>
struct ModelStop {
  mb::CriticalPlanner<N> planner;
  mb::ModelPass<N> pass;
  mb::KnotPlan<N> out;
  mb::ModelState<N> at;
  std::vector<mb::BrakeInput<N>, Eigen::aligned_allocator<mb::BrakeInput<N>>> inputs;
  std::vector<int> calls, evaluations, critical;

  explicit ModelStop(const Block& block)
      : planner(mb::JointLimits<N>(block.limits)), pass(block.dofs), out(block.dofs), at(block.dofs),
        calls(block.states.size()), evaluations(block.states.size()), critical(block.states.size()) {
    at.rated_torque = planner.limits().torque_interface;
    for (const State& s : block.states) {
      mb::BrakeInput<N> in(block.dofs);
      in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
      inputs.push_back(in);
    }
  }

  bool plan(std::size_t s, mb::pinocchio::PinocchioModel& model) {
    const bool ok = pass.plan(planner, inputs[s], model, out).ok();
    escape(&out);
    calls[s] = pass.planner_calls();
    evaluations[s] = pass.model_evaluations();
    critical[s] = out.critical;
    return ok;
  }

  /// One model evaluation at state s, as the stop evaluates the model.
  bool evaluate(std::size_t s, mb::pinocchio::PinocchioModel& model) {
    const bool ok = model.dynamics(inputs[s].q, inputs[s].dq, at).ok();
    escape(&at);
    return ok;
  }

  /// Its CSV row: `t`, `evaluation` (one model evaluation), and the planner calls, model
  /// evaluations and stops that kept the critical structure, as the timed calls left them.
  void print(const Timing& t, const Timing& evaluation, const char* size) const {
    const double count = double(inputs.size());
    const auto sum = [](const std::vector<int>& v) { return double(std::accumulate(v.begin(), v.end(), 0)); };
    const auto largest = [](const std::vector<int>& v) { return *std::max_element(v.begin(), v.end()); };
    std::printf("%ld,%s,%.3f,%.3f,%.3f,%.3f,%.3f,%d,%d,%zu,%.3f,%d,%.3f\n", long(out.dofs()), size, t.median_us,
                t.p99_us, t.worst_state_us, t.max_call_us, sum(calls) / count, largest(calls), int(sum(critical)),
                t.failures, sum(evaluations) / count, largest(evaluations), evaluation.median_us);
  }
};

/// Times the block with planners of its fixed joint count N and with Eigen::Dynamic
/// ones, side by side, and prints both rows.
template <int N>
void time_block(const Block& block, mb::pinocchio::PinocchioModel& model, int repeats) {
  ModelStop<N> fixed(block);
  ModelStop<mb::Dynamic> dynamic(block);
  const auto fixed_plan = [&](std::size_t s, int) { return fixed.plan(s, model); };
  const auto dynamic_plan = [&](std::size_t s, int) { return dynamic.plan(s, model); };
  const auto fixed_evaluation = [&](std::size_t s, int) { return fixed.evaluate(s, model); };
  const auto dynamic_evaluation = [&](std::size_t s, int) { return dynamic.evaluate(s, model); };
  warm_up(200, [&] {
    for (std::size_t s = 0; s < fixed.inputs.size(); ++s) fixed_plan(s, 0), dynamic_plan(s, 0);
  });
  const auto [t_fixed, t_dynamic, e_fixed, e_dynamic] = time_calls_side_by_side(
      fixed.inputs.size(), repeats, fixed_plan, dynamic_plan, fixed_evaluation, dynamic_evaluation);
  fixed.print(t_fixed, e_fixed, "fixed");
  dynamic.print(t_dynamic, e_dynamic, "dynamic");
}

}  // namespace

int main(int argc, char** argv) {
  program_name = "bench_model_stop";
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s STATES PANDA_URDF [--repeats R]\n", argv[0]);
    return 2;
  }
  int repeats = 20;
  for (int i = 3; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--repeats") == 0) repeats = std::atoi(argv[i + 1]);
  std::printf("dofs,size,median_us,p99_us,worst_state_us,max_call_us,calls_mean,calls_max,critical,failures,"
              "evaluations_mean,evaluations_max,evaluation_us\n");
  for (const Block& block : read_states(argv[1])) {
    mb::pinocchio::ModelSpec spec;
    if (block.dofs == 3) spec.moving_joints = {1, 2, 4};  // the study's robot; 7: every arm joint
    spec.locked_configuration = {0.0, -M_PI / 4, 0.0, -3 * M_PI / 4, 0.0, M_PI / 2, M_PI / 4, 0.0, 0.0};
    spec.ee_frame = "panda_hand_tcp";
    mb::pinocchio::LoadResult loaded = mb::pinocchio::PinocchioModel::from_urdf_file(argv[2], spec);
    if (!loaded) fail(loaded.error);
    if (block.dofs == 7) {
      time_block<7>(block, *loaded.model, repeats);
    } else if (block.dofs == 3) {
      time_block<3>(block, *loaded.model, repeats);
    } else {
      fail("bench_model_stop times the Panda's 3- and 7-DoF blocks, not " + std::to_string(block.dofs));
    }
  }
  return 0;
}
