// Time per call of a whole braking plan and of sampling it (bench/README.md).
//
//   bench_planner STATES [--repeats R] [--warmup-ms T] [--csv PATH] [--per-state PATH]
//
// STATES is the text file written by bench/planner.py (the format of bench/modal_limits.py):
// blocks of robot states (q, dq, ddq, n, M, Mdot) with the joint limits of one robot, one
// block per DoF count. For every block, the fixed-size instantiation matching its DoF
// count (3 or 7) and the dynamic one are timed on every state:
//
//   plan/<method>   ModalPlanner<N>::plan: validation, decomposition, modal limits,
//                   the per-coordinate profiles and their synchronisation (the whole plan)
//   plan/direct     DirectPlanner<N>::plan: validation, Cholesky check of M, the trapezoid
//   plan/critical   CriticalPlanner<N>::plan: the direct stop, then the critical-joint stop
//                   (its LPs and retries) and the choice between the two
//   sample          BrakePlan<N>::sample(t) of the conservative plan of the state, t spread
//                   over [0, duration] (golden-ratio sequence, a different t every call)
//
// Each call is timed on its own with std::chrono::steady_clock; the states are cycled `R`
// times (state order inside each cycle), so consecutive calls never see the same state.
// Reported in microseconds: median and p99 over all calls, the worst state (largest
// per-state median over the repeats: the algorithm's worst case, free of OS jitter) and
// the slowest single call (OS jitter included).
//
// Untimed, per state and method (fixed size): the planned duration, the flags, the limits
// actually used, and the torque-rate use of the plan, max_t max_j |(M dddq(t))_j| /
// dtau_max_j with M frozen at the trigger, sampled every 1 ms (the same check planner.py
// applies to Ruckig). Nothing here asserts on time: the numbers are for reading.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include "bench_common.hpp"
#include "modalbrake/modalbrake.hpp"

namespace mb = modalbrake;

namespace {

using bench::Block;
using bench::escape;
using bench::State;

constexpr mb::LimitsMethod kMethods[] = {mb::LimitsMethod::Conservative, mb::LimitsMethod::Optimized,
                                         mb::LimitsMethod::Orthant};
constexpr int kModal = 3;  // the modal methods above, then "direct" and "critical"
constexpr int kDirect = kModal, kCritical = kModal + 1, kMethodCount = kModal + 2;
constexpr const char* kMethodNames[] = {"conservative", "optimized", "orthant", "direct", "critical"};
constexpr int kDirectUsed = 100, kCriticalUsed = 101;  // PerMethod::used of a joint-space plan (critical: the structure was used)
constexpr double kCheckStep = 1e-3;  // [s] sampling of the torque-rate check

// ---------------------------------------------------------------------------------------
// Timing.

using Row = bench::TimingRow;

/// Per-state results of one instantiation (untimed), per method.
struct PerMethod {
  std::vector<double> duration, dtau_ratio;
  std::vector<unsigned> flags;
  std::vector<int> used;  // LimitsMethod actually used (orthant may fall back)
  std::vector<int> code;  // Result code of plan()
};
struct Results {
  PerMethod method[kMethodCount];
};

/// max_t max_j |(M dddq(t))_j| / dtau_max_j, sampled every kCheckStep.
template <int N, class Plan>
double torque_rate_use(const Plan& plan, const mb::JointLimits<N>& limits, mb::BrakeSample<N>& out) {
  double worst = 0.0;
  for (double t = 0.0; t < plan.duration; t += kCheckStep) {
    plan.sample(t, out);
    const Eigen::VectorXd rate = plan.M * out.dddq;
    worst = std::max(worst, (rate.cwiseAbs().array() / limits.dtau_max.array()).maxCoeff());
  }
  return worst;
}

/// A time in [0, duration) that differs from call to call (golden-ratio sequence).
inline double sample_time(double duration, std::size_t s, int r, std::size_t count) {
  const double k = double(std::size_t(r) * count + s + 1);
  const double frac = k * 0.6180339887498949 - std::floor(k * 0.6180339887498949);
  return frac * duration;
}

template <int N>
std::vector<Row> run(const Block& block, int repeats, int warmup_ms, Results& results, double& sink) {
  const mb::Index n = block.dofs;
  const std::size_t count = block.states.size();
  const char* size = N == mb::Dynamic ? "dynamic" : "fixed";

  const mb::JointLimits<N> limits(block.limits);

  // Inputs converted to the instantiation's types once, outside the timed region.
  using Input = mb::BrakeInput<N>;
  using Plan = mb::BrakePlan<N>;
  std::vector<Input, Eigen::aligned_allocator<Input>> input(count, Input(n));
  for (std::size_t s = 0; s < count; ++s) {
    const State& st = block.states[s];
    input[s].q = st.q;
    input[s].dq = st.dq;
    input[s].ddq = st.ddq;
    input[s].M = st.M;
    input[s].Mdot = st.Mdot;
    input[s].n = st.n;
  }

  std::vector<mb::ModalPlanner<N>> planners;
  planners.reserve(3);
  for (mb::LimitsMethod m : kMethods) planners.emplace_back(limits, m);
  Plan plan(n);  // the timed calls write here
  std::vector<Plan, Eigen::aligned_allocator<Plan>> sampled;  // conservative plans, for `sample`
  sampled.reserve(count);
  for (std::size_t s = 0; s < count; ++s) sampled.emplace_back(n);
  mb::BrakeSample<N> out(n);
  mb::DirectPlanner<N> direct(limits);
  mb::DirectPlan<N> direct_plan(n);
  mb::CriticalPlanner<N> critical(limits);
  mb::KnotPlan<N> knot_plan(n);

  // Per-state results (untimed): durations, flags, and the torque-rate check.
  // One plan's record; false if the plan was refused.
  const auto record = [&](PerMethod& pm, std::size_t s, const mb::InputError& e, const auto& p, int used) {
    pm.code[s] = int(e.code);
    if (!e) return false;
    pm.duration[s] = p.duration;
    pm.flags[s] = p.flags;
    pm.used[s] = used;
    pm.dtau_ratio[s] = torque_rate_use(p, limits, out);
    return true;
  };
  for (int k = 0; k < kMethodCount; ++k) {
    PerMethod& pm = results.method[k];
    pm.duration.assign(count, NAN);
    pm.dtau_ratio.assign(count, NAN);
    pm.flags.assign(count, 0u);
    pm.used.assign(count, -1);
    pm.code.assign(count, 0);
    for (std::size_t s = 0; s < count; ++s) {
      if (k == kCritical) {
        const mb::InputError e = critical.plan(input[s], knot_plan);
        record(pm, s, e, knot_plan, knot_plan.critical ? kCriticalUsed : kDirectUsed);
      } else if (k == kDirect) {
        record(pm, s, direct.plan(input[s], direct_plan), direct_plan, kDirectUsed);
      } else {
        const mb::InputError e = planners[size_t(k)].plan(input[s], plan);
        if (!record(pm, s, e, plan, int(plan.method))) continue;
        if (k == 0) sampled[s] = plan;
        sink += plan.duration;
      }
    }
  }

  const auto plan_op = [&](int k) {
    return [&, k](std::size_t s, int) {
      const bool ok = planners[size_t(k)].plan(input[s], plan).ok();
      escape(&plan);
      return ok;
    };
  };
  const auto direct_op = [&](std::size_t s, int) {
    const bool ok = direct.plan(input[s], direct_plan).ok();
    escape(&direct_plan);
    return ok;
  };
  const auto critical_op = [&](std::size_t s, int) {
    const bool ok = critical.plan(input[s], knot_plan).ok();
    escape(&knot_plan);
    return ok;
  };
  const auto sample_op = [&](std::size_t s, int r) {
    sampled[s].sample(sample_time(sampled[s].duration, s, r, count), out);
    escape(&out);
    return true;
  };
  struct Named {
    const char* name;
    std::function<bool(std::size_t, int)> op;
  };
  const std::vector<Named> operations = {
      {"plan/conservative", plan_op(0)},
      {"plan/optimized", plan_op(1)},
      {"plan/orthant", plan_op(2)},
      {"plan/direct", direct_op},
      {"plan/critical", critical_op},
      {"sample", sample_op},
  };

  // Warm-up: every operation on every state, then keep going until `warmup_ms` passed.
  bench::warm_up(warmup_ms, [&] {
    for (const auto& o : operations)
      for (std::size_t s = 0; s < count; ++s) o.op(s, 0);
  });

  std::vector<Row> rows;
  for (const auto& o : operations) {
    Row row;
    static_cast<bench::Timing&>(row) = bench::time_calls(count, repeats, o.op);
    row.dofs = block.dofs;
    row.size = size;
    row.operation = o.name;
    rows.push_back(row);
    sink += plan.duration + out.q.sum();
  }
  return rows;
}

// ---------------------------------------------------------------------------------------

double max_relative_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    if (std::isfinite(a[i]) && std::isfinite(b[i])) d = std::max(d, std::abs(a[i] - b[i]) / std::max(1e-300, std::abs(a[i])));
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  bench::program_name = "bench_planner";
  const bench::Args args = bench::parse_args(argc, argv);
  const int repeats = args.repeats, warmup_ms = args.warmup_ms;
  const auto blocks = bench::read_states(args.states_path);
  bench::print_context(repeats);

  std::vector<Row> rows;
  double sink = 0;
  FILE* per_state = bench::open_output(args.per_state_path);
  if (per_state) std::fprintf(per_state, "dofs,state,method,code,duration,flags,method_used,dtau_ratio\n");
  for (const auto& block : blocks) {
    Results fixed, dynamic;
    bench::run_block(block, rows, fixed, dynamic, [&](auto N, Results& results) {
      return run<decltype(N)::value>(block, repeats, warmup_ms, results, sink);
    });
    const bool have_fixed = !fixed.method[0].duration.empty();
    const Results& ref = have_fixed ? fixed : dynamic;
    if (have_fixed)
      std::printf("dofs %d: fixed vs dynamic, max relative duration difference %.2e / %.2e / %.2e "
                  "(conservative / optimized / orthant)\n",
                  block.dofs, max_relative_difference(fixed.method[0].duration, dynamic.method[0].duration),
                  max_relative_difference(fixed.method[1].duration, dynamic.method[1].duration),
                  max_relative_difference(fixed.method[2].duration, dynamic.method[2].duration));
    if (per_state)
      for (int k = 0; k < kMethodCount; ++k)
        for (std::size_t s = 0; s < block.states.size(); ++s) {
          const PerMethod& pm = ref.method[k];
          const char* used = pm.used[s] < 0 ? "-"
                             : pm.used[s] == kDirectUsed   ? "direct"
                             : pm.used[s] == kCriticalUsed ? "critical"
                                                           : mb::to_string(mb::LimitsMethod(pm.used[s]));
          std::fprintf(per_state, "%d,%zu,%s,%d,%.17g,%u,%s,%.17g\n", block.dofs, s, kMethodNames[k], pm.code[s],
                       pm.duration[s], pm.flags[s], used, pm.dtau_ratio[s]);
        }
  }
  if (per_state) std::fclose(per_state);

  bench::report_rows(rows, args.csv_path);
  std::printf("(checksum %.6g)\n", sink);
  return 0;
}
