// Time per call of the modal decomposition and the modal limits (bench/README.md).
//
//   bench_modal_limits STATES [--repeats R] [--warmup-ms T] [--csv PATH] [--per-state PATH]
//
// STATES is the text file written by bench/modal_limits.py: blocks of robot states
// (q, dq, ddq, n, M, Mdot) with the joint limits of one robot, one block per DoF count.
// For every block, the fixed-size instantiation matching its DoF count (3 or 7) and the
// dynamic one are timed on every state. Each call is timed on its own with
// std::chrono::steady_clock; the states are cycled `R` times (state order inside each
// cycle), so consecutive calls never see the same state twice.
//
// Reported per operation, in microseconds:
//   median, p99   over all calls (states x repeats)
//   worst state   largest per-state median: the slowest state, free of OS jitter
//   max call      largest single call, OS jitter (interrupts, preemption) included
// Nothing here asserts on time: the numbers are for reading.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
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

// ---------------------------------------------------------------------------------------
// The states file.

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
  std::fprintf(stderr, "bench_modal_limits: %s\n", what.c_str());
  std::exit(2);
}

void expect(std::istream& in, const char* label) {
  std::string word;
  if (!(in >> word) || word != label) fail(std::string("states file: expected '") + label + "', got '" + word + "'");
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
  std::string operation;  // e.g. "decomposition", "decomp+optimized"
  std::size_t calls = 0;
  double median_us = 0, p99_us = 0, worst_state_us = 0, max_call_us = 0;
  double iterations_mean = -1;  // -1: not an iterative operation
  int iterations_max = -1;
  std::size_t failures = 0;
};

double percentile(std::vector<double> v, double p) {  // nearest rank
  std::sort(v.begin(), v.end());
  const std::size_t k = std::size_t(std::ceil(p * double(v.size())));
  return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
}

/// Times `op(s)` for every state s, `repeats` cycles over all states. `op` returns the
/// number of interior-point iterations (>= 0) or -1 on a failed call.
template <class Op>
Row time_operation(std::size_t count, int repeats, Op&& op) {
  std::vector<double> samples(count * std::size_t(repeats));
  std::vector<int> iterations(count, 0);
  std::size_t failures = 0;
  for (int r = 0; r < repeats; ++r) {
    for (std::size_t s = 0; s < count; ++s) {
      const auto t0 = Clock::now();
      const int it = op(s);
      const auto t1 = Clock::now();
      samples[s * std::size_t(repeats) + std::size_t(r)] = std::chrono::duration<double, std::micro>(t1 - t0).count();
      if (it < 0) ++failures;
      iterations[s] = it;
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
  double sum = 0;
  int most = 0;
  for (int it : iterations) {
    sum += std::max(it, 0);
    most = std::max(most, it);
  }
  row.iterations_mean = sum / double(count);
  row.iterations_max = most;
  return row;
}

/// Per-state results of one instantiation, for the cross-checks.
struct Results {
  // Log-volume of the acceleration box per state and method (see collect below).
  std::vector<double> conservative, optimized, orthant, box_only;
  std::vector<int> optimized_iterations, box_iterations;
};

template <int N>
std::vector<Row> run(const Block& block, int repeats, int warmup_ms, Results& results, double& sink) {
  using MatrixN = mb::Matrix<N>;
  using VectorN = mb::Vector<N>;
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
  std::vector<MatrixN, Eigen::aligned_allocator<MatrixN>> M(count, MatrixN::Zero(n, n));
  std::vector<mb::LimitsState<N>, Eigen::aligned_allocator<mb::LimitsState<N>>> state(count, mb::LimitsState<N>(n));
  for (std::size_t s = 0; s < count; ++s) {
    M[s] = block.states[s].M;
    state[s].Mdot = block.states[s].Mdot;
    state[s].dq = block.states[s].dq;
    state[s].ddq = block.states[s].ddq;
    state[s].n = block.states[s].n;
  }

  mb::ModalDecomposition<N> modal(n);
  mb::ModalLimitsCalculator<N> calculator(n);
  mb::ModalLimits<N> out(n);

  // The acceleration-box program alone (the one SLSQP solves):
  // max sum log b  s.t.  [|Q| diag(m); |Q|] b <= [min(tau_max - n, n - tau_min); ddq_max].
  constexpr int R2 = mb::times<N, 2>;
  constexpr int R4 = mb::times<N, 4>;
  using MatrixRN = Eigen::Matrix<double, R2, N>;
  using VectorR = Eigen::Matrix<double, R2, 1>;
  std::vector<MatrixRN, Eigen::aligned_allocator<MatrixRN>> box_A(count, MatrixRN::Zero(2 * n, n));
  std::vector<VectorR, Eigen::aligned_allocator<VectorR>> box_c(count, VectorR::Zero(2 * n));
  for (std::size_t s = 0; s < count; ++s) {
    if (!modal.compute(M[s])) fail("decomposition failed on a state; regenerate the states file");
    box_A[s].topRows(n) = modal.Q().cwiseAbs() * modal.m().asDiagonal();
    box_A[s].bottomRows(n) = modal.Q().cwiseAbs();
    box_c[s].head(n) = (limits.tau_max - state[s].n).cwiseMin(state[s].n - limits.tau_min);
    box_c[s].tail(n) = limits.ddq_max;
  }
  mb::MaxVolumeBox<N, R4> box(4 * n, n);  // the calculator's own solver type; 2n rows used
  VectorN b = VectorN::Zero(n);

  const auto decomposition = [&](std::size_t s) {
    const bool ok = modal.compute(M[s]).ok();
    escape(&modal);
    return ok ? 0 : -1;
  };
  const auto limits_op = [&](mb::LimitsMethod method) {
    return [&, method](std::size_t s) {
      if (!modal.compute(M[s])) return -1;
      const bool ok = calculator.compute(modal, limits, method, state[s], out).ok();
      escape(&out);
      return ok ? out.iterations : -1;
    };
  };
  const auto box_only = [&](std::size_t s) {
    box.A().topRows(2 * n) = box_A[s];  // solve() scales A and c in place: refill each call
    box.c().head(2 * n) = box_c[s];
    const int it = box.solve(2 * n, b);
    escape(&b);
    return it;
  };
  struct Named {
    const char* name;
    std::function<int(std::size_t)> op;
    bool iterative;
  };
  const std::vector<Named> operations = {
      {"decomposition", decomposition, false},
      {"decomp+conservative", limits_op(mb::LimitsMethod::Conservative), false},
      {"decomp+optimized", limits_op(mb::LimitsMethod::Optimized), true},
      {"decomp+orthant", limits_op(mb::LimitsMethod::Orthant), true},
      {"accel-box-only", box_only, true},
  };

  // Warm-up: every operation on every state, then keep going until `warmup_ms` passed
  // (caches, branch predictors, CPU clock).
  const auto warm_start = Clock::now();
  do {
    for (const auto& o : operations)
      for (std::size_t s = 0; s < count; ++s) o.op(s);
  } while (Clock::now() - warm_start < std::chrono::milliseconds(warmup_ms));

  // Per-state results (untimed), for the cross-checks.
  const auto collect = [&](mb::LimitsMethod method, std::vector<double>& logvol, std::vector<int>* its) {
    logvol.resize(count);
    if (its) its->resize(count);
    for (std::size_t s = 0; s < count; ++s) {
      const int it = limits_op(method)(s);
      // Symmetric boxes: sum log of the half-widths; Orthant: of the widths (with ddq = 0
      // the braking-side bounds).
      if (it < 0)
        logvol[s] = NAN;
      else if (method == mb::LimitsMethod::Orthant)
        logvol[s] = (out.ddq_max - out.ddq_min).array().log().sum();
      else
        logvol[s] = out.ddq_max.array().log().sum();
      if (its) (*its)[s] = it;
      sink += out.ddq_max.sum() + out.dddq_max.sum() + out.dq_max.sum();
    }
  };
  collect(mb::LimitsMethod::Conservative, results.conservative, nullptr);
  collect(mb::LimitsMethod::Optimized, results.optimized, &results.optimized_iterations);
  collect(mb::LimitsMethod::Orthant, results.orthant, nullptr);
  results.box_only.resize(count);
  results.box_iterations.resize(count);
  for (std::size_t s = 0; s < count; ++s) {
    results.box_iterations[s] = box_only(s);
    results.box_only[s] = b.array().log().sum();
    sink += b.sum();
  }

  std::vector<Row> rows;
  for (const auto& o : operations) {
    Row row = time_operation(count, repeats, o.op);
    row.dofs = block.dofs;
    row.size = size;
    row.operation = o.name;
    if (!o.iterative) {
      row.iterations_mean = -1;
      row.iterations_max = -1;
    }
    rows.push_back(row);
    sink += out.ddq_max.sum() + b.sum() + modal.m().sum();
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

double max_abs_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

void usage() {
  std::fprintf(stderr,
               "usage: bench_modal_limits STATES [--repeats R] [--warmup-ms T] [--csv PATH] [--per-state PATH]\n");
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
  if (per_state) std::fprintf(per_state, "dofs,state,logvol_conservative,logvol_optimized,logvol_orthant,logvol_box,"
                                         "iterations_optimized,iterations_box\n");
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
    const Results& ref = fixed.optimized.empty() ? dynamic : fixed;
    if (!fixed.optimized.empty())
      std::printf("dofs %d: fixed vs dynamic, max |log-volume difference| %.2e (optimized), %.2e (orthant)\n",
                  block.dofs, max_abs_difference(fixed.optimized, dynamic.optimized),
                  max_abs_difference(fixed.orthant, dynamic.orthant));
    std::printf("dofs %d: optimized acceleration box vs accel-box-only, max |log-volume difference| %.2e\n",
                block.dofs, max_abs_difference(ref.optimized, ref.box_only));
    if (per_state)
      for (std::size_t s = 0; s < block.states.size(); ++s)
        std::fprintf(per_state, "%d,%zu,%.17g,%.17g,%.17g,%.17g,%d,%d\n", block.dofs, s, ref.conservative[s],
                     ref.optimized[s], ref.orthant[s], ref.box_only[s], ref.optimized_iterations[s],
                     ref.box_iterations[s]);
  }
  if (per_state) std::fclose(per_state);

  std::printf("\n%4s %-7s %-20s %8s %8s %8s %11s %9s %11s %8s\n", "dofs", "size", "operation", "calls", "median",
              "p99", "worst-state", "max-call", "iters mean", "failures");
  for (const auto& r : rows) {
    char iters[32] = "-";
    if (r.iterations_mean >= 0) std::snprintf(iters, sizeof iters, "%.1f (<=%d)", r.iterations_mean, r.iterations_max);
    std::printf("%4d %-7s %-20s %8zu %8.2f %8.2f %11.2f %9.2f %11s %8zu\n", r.dofs, r.size.c_str(),
                r.operation.c_str(), r.calls, r.median_us, r.p99_us, r.worst_state_us, r.max_call_us, iters,
                r.failures);
  }
  std::printf("(checksum %.6g)\n", sink);

  if (csv_path) {
    FILE* csv = std::fopen(csv_path, "w");
    if (!csv) fail(std::string("cannot write ") + csv_path);
    std::fprintf(csv, "dofs,size,operation,calls,median_us,p99_us,worst_state_us,max_call_us,iterations_mean,"
                      "iterations_max,failures\n");
    for (const auto& r : rows)
      std::fprintf(csv, "%d,%s,%s,%zu,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%zu\n", r.dofs, r.size.c_str(), r.operation.c_str(),
                   r.calls, r.median_us, r.p99_us, r.worst_state_us, r.max_call_us, r.iterations_mean,
                   r.iterations_max, r.failures);
    std::fclose(csv);
  }
  return 0;
}
