// What bench_modal_limits.cpp and bench_planner.cpp share (bench/README.md): the states
// file written by bench/common.py, the per-call timing statistics, the command line and the
// context lines printed first. Header-only; each benchmark is one translation unit.
//
// The states file: a header line `modalbrake-bench-states 1`, then blocks of robot states
// (q, dq, ddq, n, M, Mdot) with the joint limits of one robot, one block per DoF count;
// labelled rows, matrices row-major.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "modalbrake/modalbrake.hpp"

namespace bench {

namespace mb = modalbrake;
using Clock = std::chrono::steady_clock;

/// The executable's name, for error messages and usage (set first thing in main).
inline const char* program_name = "bench";

/// Keeps the compiler from discarding or reordering work whose result is only read
/// through `p` (Google Benchmark's DoNotOptimize idiom).
inline void escape(const void* p) { asm volatile("" : : "g"(p) : "memory"); }

[[noreturn]] inline void fail(const std::string& what) {
  std::fprintf(stderr, "%s: %s\n", program_name, what.c_str());
  std::exit(2);
}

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

inline void expect(std::istream& in, const char* label) {
  std::string word;
  if (!(in >> word) || word != label) fail(std::string("states file: expected '") + label + "', got '" + word + "'");
}

inline Eigen::VectorXd read_vector(std::istream& in, const char* label, int n) {
  expect(in, label);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i)
    if (!(in >> v[i])) fail(std::string("states file: bad number in '") + label + "'");
  return v;
}

inline Eigen::MatrixXd read_matrix(std::istream& in, const char* label, int n) {
  expect(in, label);
  Eigen::MatrixXd A(n, n);
  for (int r = 0; r < n; ++r)  // row-major in the file
    for (int c = 0; c < n; ++c)
      if (!(in >> A(r, c))) fail(std::string("states file: bad number in '") + label + "'");
  return A;
}

/// The limits' torque interface, by the name python/modalbrake/limits.py gives it.
inline mb::TorqueInterface read_torque_interface(std::istream& in) {
  expect(in, "torque_interface");
  std::string name;
  in >> name;
  if (name == "actuator") return mb::TorqueInterface::Actuator;
  if (name == "without_gravity") return mb::TorqueInterface::WithoutGravity;
  if (name == "compensated") return mb::TorqueInterface::Compensated;
  fail("states file: unknown torque_interface '" + name + "'");
}

inline std::vector<Block> read_states(const char* path) {
  std::ifstream in(path);
  if (!in) fail(std::string("cannot open ") + path);
  expect(in, "modalbrake-bench-states");
  int version = 0;
  if (!(in >> version) || version != 2) fail("states file: unsupported version");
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
    b.limits.torque_interface = read_torque_interface(in);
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

/// Statistics of one timed operation, in microseconds.
struct Timing {
  std::size_t calls = 0;
  double median_us = 0, p99_us = 0, worst_state_us = 0, max_call_us = 0;
  std::size_t failures = 0;
};

inline double percentile(std::vector<double> v, double p) {  // nearest rank
  std::sort(v.begin(), v.end());
  const std::size_t k = std::size_t(std::ceil(p * double(v.size())));
  return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
}

/// Statistics of `samples` (state s's repeat r at s * repeats + r) of `count` states.
/// worst_state_us is the largest per-state median over the repeats.
inline Timing summarize(const std::vector<double>& samples, std::size_t count, int repeats, std::size_t failures) {
  Timing t;
  t.calls = samples.size();
  t.failures = failures;
  t.median_us = percentile(samples, 0.5);
  t.p99_us = percentile(samples, 0.99);
  t.max_call_us = *std::max_element(samples.begin(), samples.end());
  for (std::size_t s = 0; s < count; ++s) {
    std::vector<double> mine(samples.begin() + long(s * repeats), samples.begin() + long((s + 1) * repeats));
    t.worst_state_us = std::max(t.worst_state_us, percentile(std::move(mine), 0.5));
  }
  return t;
}

/// Times each of `ops` (op(s, r)) for every state s, `repeats` cycles r over all states
/// (state order inside each cycle), each call on its own; the ops take turns on every
/// state, so that a machine that slows down slows them alike. An op returns false on a
/// failed call.
template <class... Ops>
std::array<Timing, sizeof...(Ops)> time_calls_side_by_side(std::size_t count, int repeats, Ops&&... ops) {
  constexpr std::size_t kOps = sizeof...(Ops);
  std::array<std::vector<double>, kOps> samples;
  std::array<std::size_t, kOps> failures{};
  for (auto& v : samples) v.resize(count * std::size_t(repeats));
  for (int r = 0; r < repeats; ++r) {
    for (std::size_t s = 0; s < count; ++s) {
      std::size_t k = 0;
      const auto time_one = [&](auto& op) {
        const auto t0 = Clock::now();
        const bool ok = op(s, r);
        const auto t1 = Clock::now();
        samples[k][s * std::size_t(repeats) + std::size_t(r)] =
            std::chrono::duration<double, std::micro>(t1 - t0).count();
        if (!ok) ++failures[k];
        ++k;
      };
      (time_one(ops), ...);
    }
  }
  std::array<Timing, kOps> out;
  for (std::size_t k = 0; k < kOps; ++k) out[k] = summarize(samples[k], count, repeats, failures[k]);
  return out;
}

/// time_calls_side_by_side of one op.
template <class Op>
Timing time_calls(std::size_t count, int repeats, Op&& op) {
  return time_calls_side_by_side(count, repeats, std::forward<Op>(op))[0];
}

/// Runs `pass()` (every operation on every state) at least once, then until `warmup_ms`
/// passed (caches, branch predictors, CPU clock).
template <class Pass>
void warm_up(int warmup_ms, Pass&& pass) {
  const auto warm_start = Clock::now();
  do {
    pass();
  } while (Clock::now() - warm_start < std::chrono::milliseconds(warmup_ms));
}

inline double clock_overhead_ns() {
  constexpr int k = 200000;
  const auto t0 = Clock::now();
  for (int i = 0; i < k; ++i) {
    auto t = Clock::now();
    escape(&t);
  }
  return std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / k;
}

// ---------------------------------------------------------------------------------------
// Command line, context, output files.

struct Args {
  const char* states_path = nullptr;
  const char* csv_path = nullptr;
  const char* per_state_path = nullptr;
  int repeats = 20;
  int warmup_ms = 200;
};

[[noreturn]] inline void usage() {
  std::fprintf(stderr, "usage: %s STATES [--repeats R] [--warmup-ms T] [--csv PATH] [--per-state PATH]\n",
               program_name);
  std::exit(2);
}

/// `PROGRAM STATES [--repeats R] [--warmup-ms T] [--csv PATH] [--per-state PATH]`
inline Args parse_args(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(argv[i], "--repeats") && has_value) {
      a.repeats = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--warmup-ms") && has_value) {
      a.warmup_ms = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--csv") && has_value) {
      a.csv_path = argv[++i];
    } else if (!std::strcmp(argv[i], "--per-state") && has_value) {
      a.per_state_path = argv[++i];
    } else if (argv[i][0] == '-' || a.states_path) {
      usage();
    } else {
      a.states_path = argv[i];
    }
  }
  if (!a.states_path || a.repeats < 1) usage();
  return a;
}

/// Library, Eigen and compiler versions, the clock's overhead and the repeat count.
inline void print_context(int repeats) {
  std::printf("modalbrake %s, Eigen %d.%d.%d, SIMD %s, compiler %s\n", MODALBRAKE_VERSION, EIGEN_WORLD_VERSION,
              EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION, Eigen::SimdInstructionSetsInUse(), __VERSION__);
  std::printf("steady_clock::now() overhead: %.1f ns per call; %d repeats per state; times in us\n",
              clock_overhead_ns(), repeats);
}

/// `path` opened for writing, nullptr if `path` is; fails if it cannot be written.
inline FILE* open_output(const char* path) {
  if (!path) return nullptr;
  FILE* f = std::fopen(path, "w");
  if (!f) fail(std::string("cannot write ") + path);
  return f;
}

/// One line of a benchmark's table: an operation's timing for one DoF count and size.
struct TimingRow : Timing {
  int dofs = 0;
  std::string size;       // "fixed" | "dynamic"
  std::string operation;  // e.g. "plan/optimized", "decomp+optimized"
  double iterations_mean = -1;  // -1: not an iterative operation
  int iterations_max = -1;
};

/// Prints the table of `rows` (an iterations column if any row has one) and, if
/// `csv_path` is given, writes them as CSV with every column.
inline void report_rows(const std::vector<TimingRow>& rows, const char* csv_path) {
  const bool iterative = std::any_of(rows.begin(), rows.end(), [](const TimingRow& r) { return r.iterations_mean >= 0; });
  std::printf("\n%4s %-7s %-20s %8s %8s %8s %11s %9s", "dofs", "size", "operation", "calls", "median", "p99",
              "worst-state", "max-call");
  if (iterative) std::printf(" %11s", "iters mean");
  std::printf(" %8s\n", "failures");
  for (const auto& r : rows) {
    std::printf("%4d %-7s %-20s %8zu %8.2f %8.2f %11.2f %9.2f", r.dofs, r.size.c_str(), r.operation.c_str(), r.calls,
                r.median_us, r.p99_us, r.worst_state_us, r.max_call_us);
    if (iterative) {
      char iters[32] = "-";
      if (r.iterations_mean >= 0) std::snprintf(iters, sizeof iters, "%.1f (<=%d)", r.iterations_mean, r.iterations_max);
      std::printf(" %11s", iters);
    }
    std::printf(" %8zu\n", r.failures);
  }
  if (FILE* csv = open_output(csv_path)) {
    std::fprintf(csv, "dofs,size,operation,calls,median_us,p99_us,worst_state_us,max_call_us,iterations_mean,"
                      "iterations_max,failures\n");
    for (const auto& r : rows)
      std::fprintf(csv, "%d,%s,%s,%zu,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%zu\n", r.dofs, r.size.c_str(), r.operation.c_str(),
                   r.calls, r.median_us, r.p99_us, r.worst_state_us, r.max_call_us, r.iterations_mean,
                   r.iterations_max, r.failures);
    std::fclose(csv);
  }
}

/// Runs one block through the fixed-size instantiation matching its DoF count (3 or 7;
/// others: dynamic only, said on stdout) and the dynamic one, appending their rows.
/// `run(std::integral_constant<int, N>{}, results)` returns the rows of instantiation N.
template <class Results, class Run>
void run_block(const Block& block, std::vector<TimingRow>& rows, Results& fixed, Results& dynamic, Run&& run) {
  std::vector<TimingRow> r;
  switch (block.dofs) {
    case 3: r = run(std::integral_constant<int, 3>{}, fixed); break;
    case 7: r = run(std::integral_constant<int, 7>{}, fixed); break;
    default: std::printf("dofs %d: no fixed-size instantiation, dynamic only\n", block.dofs);
  }
  rows.insert(rows.end(), r.begin(), r.end());
  r = run(std::integral_constant<int, mb::Dynamic>{}, dynamic);
  rows.insert(rows.end(), r.begin(), r.end());
}

}  // namespace bench
