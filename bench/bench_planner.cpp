// Time per call of a whole braking plan and of sampling it (bench/README.md).
//
//   bench_planner STATES [--repeats R] [--warmup-ms T] [--csv PATH] [--per-state PATH]
//
// STATES is the text file written by bench/planner.py (the format of bench/modal_limits.py):
// blocks of robot states (q, dq, ddq, n, M, Mdot) with the joint limits of one robot, one
// block per DoF count. For every block, the fixed-size instantiation matching its DoF
// count (3 or 7) and the dynamic one are timed on every state:
//
//   plan/<method>   BrakePlanner<N>::plan: validation, decomposition, modal limits,
//                   the per-coordinate profiles and their synchronisation (the whole plan)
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
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include "modalbrake/modalbrake.hpp"

namespace mb = modalbrake;

namespace {

using Clock = std::chrono::steady_clock;

/// Keeps the compiler from discarding or reordering work whose result is only read
/// through `p` (Google Benchmark's DoNotOptimize idiom).
inline void escape(const void* p) { asm volatile("" : : "g"(p) : "memory"); }

constexpr mb::LimitsMethod kMethods[] = {mb::LimitsMethod::Conservative, mb::LimitsMethod::Optimized,
                                         mb::LimitsMethod::Orthant};
constexpr double kCheckStep = 1e-3;  // [s] sampling of the torque-rate check

// ---------------------------------------------------------------------------------------
// The states file (same format as bench_modal_limits.cpp).

struct State {
  Eigen::VectorXd q, dq, ddq, n;
  Eigen::MatrixXd M, Mdot;
};

struct Block {
  int dofs = 0;
  mb::JointLimits<mb::Dynamic> limits;
  std::vector<State> states;
};

[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "bench_planner: %s\n", what.c_str());
  std::exit(2);
}

void expect(std::istream& in, const char* word) {
  std::string got;
  if (!(in >> got) || got != word) fail(std::string("states file: expected '") + word + "', got '" + got + "'");
}

Eigen::VectorXd read_vector(std::istream& in, const char* label, int n) {
  expect(in, label);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i)
    if (!(in >> v[i])) fail(std::string("states file: bad number in '") + label + "'");
  return v;
}

Eigen::MatrixXd read_matrix(std::istream& in, const char* label, int n) {
  expect(in, label);
  Eigen::MatrixXd A(n, n);
  for (int r = 0; r < n; ++r)  // row-major in the file
    for (int c = 0; c < n; ++c)
      if (!(in >> A(r, c))) fail(std::string("states file: bad number in '") + label + "'");
  return A;
}

std::vector<Block> read_states(const char* path) {
  std::ifstream in(path);
  if (!in) fail(std::string("cannot open ") + path);
  expect(in, "modalbrake-bench-states");
  int version = 0;
  if (!(in >> version) || version != 1) fail("states file: unsupported version");
  std::vector<Block> blocks;
  std::string word;
  while (in >> word) {
    if (word != "block") fail("states file: expected 'block', got '" + word + "'");
    Block b;
    std::size_t count = 0;
    expect(in, "dofs");
    in >> b.dofs;
    expect(in, "states");
    in >> count;
    if (!in || b.dofs <= 0 || count == 0) fail("states file: bad block header");
    b.limits = mb::JointLimits<mb::Dynamic>(b.dofs);
    b.limits.q_min = read_vector(in, "q_min", b.dofs);
    b.limits.q_max = read_vector(in, "q_max", b.dofs);
    b.limits.dq_max = read_vector(in, "dq_max", b.dofs);
    b.limits.ddq_max = read_vector(in, "ddq_max", b.dofs);
    b.limits.dddq_max = read_vector(in, "dddq_max", b.dofs);
    b.limits.tau_min = read_vector(in, "tau_min", b.dofs);
    b.limits.tau_max = read_vector(in, "tau_max", b.dofs);
    b.limits.dtau_max = read_vector(in, "dtau_max", b.dofs);
    b.states.resize(count);
    for (auto& s : b.states) {
      expect(in, "state");
      std::size_t index;
      in >> index;
      s.q = read_vector(in, "q", b.dofs);
      s.dq = read_vector(in, "dq", b.dofs);
      s.ddq = read_vector(in, "ddq", b.dofs);
      s.n = read_vector(in, "n", b.dofs);
      s.M = read_matrix(in, "M", b.dofs);
      s.Mdot = read_matrix(in, "Mdot", b.dofs);
    }
    blocks.push_back(std::move(b));
  }
  if (blocks.empty()) fail("states file: no blocks");
  return blocks;
}

// ---------------------------------------------------------------------------------------
// Timing.

struct Row {
  int dofs = 0;
  std::string size;       // "fixed" | "dynamic"
  std::string operation;  // "plan/conservative", ..., "sample"
  std::size_t calls = 0;
  double median_us = 0, p99_us = 0, worst_state_us = 0, max_call_us = 0;
  std::size_t failures = 0;
};

double percentile(std::vector<double> v, double p) {  // nearest rank
  std::sort(v.begin(), v.end());
  const std::size_t k = std::size_t(std::ceil(p * double(v.size())));
  return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
}

/// Times `op(s, r)` for every state s, `repeats` cycles r over all states. `op` returns
/// false on a failed call.
template <class Op>
Row time_operation(std::size_t count, int repeats, Op&& op) {
  std::vector<double> samples(count * std::size_t(repeats));
  std::size_t failures = 0;
  for (int r = 0; r < repeats; ++r) {
    for (std::size_t s = 0; s < count; ++s) {
      const auto t0 = Clock::now();
      const bool ok = op(s, r);
      const auto t1 = Clock::now();
      samples[s * std::size_t(repeats) + std::size_t(r)] = std::chrono::duration<double, std::micro>(t1 - t0).count();
      if (!ok) ++failures;
    }
  }
  Row row;
  row.calls = samples.size();
  row.failures = failures;
  row.median_us = percentile(samples, 0.5);
  row.p99_us = percentile(samples, 0.99);
  row.max_call_us = *std::max_element(samples.begin(), samples.end());
  for (std::size_t s = 0; s < count; ++s) {
    std::vector<double> mine(samples.begin() + long(s * repeats), samples.begin() + long((s + 1) * repeats));
    row.worst_state_us = std::max(row.worst_state_us, percentile(std::move(mine), 0.5));
  }
  return row;
}

/// Per-state results of one instantiation (untimed), per method.
struct PerMethod {
  std::vector<double> duration, dtau_ratio;
  std::vector<unsigned> flags;
  std::vector<int> used;  // LimitsMethod actually used (orthant may fall back)
  std::vector<int> code;  // Result code of plan()
};
struct Results {
  PerMethod method[3];
};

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

  mb::JointLimits<N> limits(n);
  limits.q_min = block.limits.q_min;
  limits.q_max = block.limits.q_max;
  limits.dq_max = block.limits.dq_max;
  limits.ddq_max = block.limits.ddq_max;
  limits.dddq_max = block.limits.dddq_max;
  limits.tau_min = block.limits.tau_min;
  limits.tau_max = block.limits.tau_max;
  limits.dtau_max = block.limits.dtau_max;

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

  std::vector<mb::BrakePlanner<N>> planners;
  planners.reserve(3);
  for (mb::LimitsMethod m : kMethods) planners.emplace_back(limits, m);
  Plan plan(n);  // the timed calls write here
  std::vector<Plan, Eigen::aligned_allocator<Plan>> sampled;  // conservative plans, for `sample`
  sampled.reserve(count);
  for (std::size_t s = 0; s < count; ++s) sampled.emplace_back(n);
  mb::BrakeSample<N> out(n);

  // Per-state results (untimed): durations, flags, and the torque-rate check.
  for (int k = 0; k < 3; ++k) {
    PerMethod& pm = results.method[k];
    pm.duration.assign(count, NAN);
    pm.dtau_ratio.assign(count, NAN);
    pm.flags.assign(count, 0u);
    pm.used.assign(count, -1);
    pm.code.assign(count, 0);
    for (std::size_t s = 0; s < count; ++s) {
      const mb::InputError e = planners[size_t(k)].plan(input[s], plan);
      pm.code[s] = int(e.code);
      if (!e) continue;
      pm.duration[s] = plan.duration;
      pm.flags[s] = plan.flags;
      pm.used[s] = int(plan.method);
      double worst = 0.0;
      for (double t = 0.0; t < plan.duration; t += kCheckStep) {
        plan.sample(t, out);
        const Eigen::VectorXd rate = plan.M * out.dddq;
        worst = std::max(worst, (rate.cwiseAbs().array() / limits.dtau_max.array()).maxCoeff());
      }
      pm.dtau_ratio[s] = worst;
      if (k == 0) sampled[s] = plan;
      sink += plan.duration;
    }
  }

  const auto plan_op = [&](int k) {
    return [&, k](std::size_t s, int) {
      const bool ok = planners[size_t(k)].plan(input[s], plan).ok();
      escape(&plan);
      return ok;
    };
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
      {"sample", sample_op},
  };

  // Warm-up: every operation on every state, then keep going until `warmup_ms` passed
  // (caches, branch predictors, CPU clock).
  const auto warm_start = Clock::now();
  do {
    for (const auto& o : operations)
      for (std::size_t s = 0; s < count; ++s) o.op(s, 0);
  } while (Clock::now() - warm_start < std::chrono::milliseconds(warmup_ms));

  std::vector<Row> rows;
  for (const auto& o : operations) {
    Row row = time_operation(count, repeats, o.op);
    row.dofs = block.dofs;
    row.size = size;
    row.operation = o.name;
    rows.push_back(row);
    sink += plan.duration + out.q.sum();
  }
  return rows;
}

// ---------------------------------------------------------------------------------------

double clock_overhead_ns() {
  constexpr int k = 200000;
  const auto t0 = Clock::now();
  for (int i = 0; i < k; ++i) {
    auto t = Clock::now();
    escape(&t);
  }
  return std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / k;
}

double max_relative_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    if (std::isfinite(a[i]) && std::isfinite(b[i])) d = std::max(d, std::abs(a[i] - b[i]) / std::max(1e-300, std::abs(a[i])));
  return d;
}

void usage() {
  std::fprintf(stderr, "usage: bench_planner STATES [--repeats R] [--warmup-ms T] [--csv PATH] [--per-state PATH]\n");
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  const char* states_path = nullptr;
  const char* csv_path = nullptr;
  const char* per_state_path = nullptr;
  int repeats = 20;
  int warmup_ms = 200;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(argv[i], "--repeats") && has_value) {
      repeats = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--warmup-ms") && has_value) {
      warmup_ms = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--csv") && has_value) {
      csv_path = argv[++i];
    } else if (!std::strcmp(argv[i], "--per-state") && has_value) {
      per_state_path = argv[++i];
    } else if (argv[i][0] == '-' || states_path) {
      usage();
    } else {
      states_path = argv[i];
    }
  }
  if (!states_path || repeats < 1) usage();

  const auto blocks = read_states(states_path);
  std::printf("modalbrake %s, Eigen %d.%d.%d, SIMD %s, compiler %s\n", MODALBRAKE_VERSION, EIGEN_WORLD_VERSION,
              EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION, Eigen::SimdInstructionSetsInUse(), __VERSION__);
  std::printf("steady_clock::now() overhead: %.1f ns per call; %d repeats per state; times in us\n",
              clock_overhead_ns(), repeats);

  std::vector<Row> rows;
  double sink = 0;
  FILE* per_state = per_state_path ? std::fopen(per_state_path, "w") : nullptr;
  if (per_state_path && !per_state) fail(std::string("cannot write ") + per_state_path);
  if (per_state) std::fprintf(per_state, "dofs,state,method,code,duration,flags,method_used,dtau_ratio\n");
  for (const auto& block : blocks) {
    Results fixed, dynamic;
    std::vector<Row> r;
    switch (block.dofs) {
      case 3: r = run<3>(block, repeats, warmup_ms, fixed, sink); break;
      case 7: r = run<7>(block, repeats, warmup_ms, fixed, sink); break;
      default: std::printf("dofs %d: no fixed-size instantiation, dynamic only\n", block.dofs);
    }
    rows.insert(rows.end(), r.begin(), r.end());
    r = run<mb::Dynamic>(block, repeats, warmup_ms, dynamic, sink);
    rows.insert(rows.end(), r.begin(), r.end());
    const bool have_fixed = !fixed.method[0].duration.empty();
    const Results& ref = have_fixed ? fixed : dynamic;
    if (have_fixed)
      std::printf("dofs %d: fixed vs dynamic, max relative duration difference %.2e / %.2e / %.2e "
                  "(conservative / optimized / orthant)\n",
                  block.dofs, max_relative_difference(fixed.method[0].duration, dynamic.method[0].duration),
                  max_relative_difference(fixed.method[1].duration, dynamic.method[1].duration),
                  max_relative_difference(fixed.method[2].duration, dynamic.method[2].duration));
    if (per_state)
      for (int k = 0; k < 3; ++k)
        for (std::size_t s = 0; s < block.states.size(); ++s) {
          const PerMethod& pm = ref.method[k];
          std::fprintf(per_state, "%d,%zu,%s,%d,%.17g,%u,%s,%.17g\n", block.dofs, s, mb::to_string(kMethods[k]),
                       pm.code[s], pm.duration[s], pm.flags[s],
                       pm.used[s] < 0 ? "-" : mb::to_string(mb::LimitsMethod(pm.used[s])), pm.dtau_ratio[s]);
        }
  }
  if (per_state) std::fclose(per_state);

  std::printf("\n%4s %-7s %-18s %8s %8s %8s %11s %9s %8s\n", "dofs", "size", "operation", "calls", "median", "p99",
              "worst-state", "max-call", "failures");
  for (const auto& r : rows)
    std::printf("%4d %-7s %-18s %8zu %8.2f %8.2f %11.2f %9.2f %8zu\n", r.dofs, r.size.c_str(), r.operation.c_str(),
                r.calls, r.median_us, r.p99_us, r.worst_state_us, r.max_call_us, r.failures);
  std::printf("(checksum %.6g)\n", sink);

  if (csv_path) {
    FILE* csv = std::fopen(csv_path, "w");
    if (!csv) fail(std::string("cannot write ") + csv_path);
    std::fprintf(csv, "dofs,size,operation,calls,median_us,p99_us,worst_state_us,max_call_us,failures\n");
    for (const auto& r : rows)
      std::fprintf(csv, "%d,%s,%s,%zu,%.6g,%.6g,%.6g,%.6g,%zu\n", r.dofs, r.size.c_str(), r.operation.c_str(),
                   r.calls, r.median_us, r.p99_us, r.worst_state_us, r.max_call_us, r.failures);
    std::fclose(csv);
  }
  return 0;
}
