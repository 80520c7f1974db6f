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
using bench::fail;

// ---------------------------------------------------------------------------------------
// Timing.

using Row = bench::TimingRow;

/// Times `op(s)` for every state s, `repeats` cycles over all states. `op` returns the
/// number of interior-point iterations (>= 0) or -1 on a failed call.
template <class Op>
Row time_operation(std::size_t count, int repeats, Op&& op) {
  std::vector<int> iterations(count, 0);
  Row row;
  static_cast<bench::Timing&>(row) = bench::time_calls(count, repeats, [&](std::size_t s, int) {
    const int it = op(s);
    iterations[s] = it;
    return it >= 0;
  });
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

  const mb::JointLimits<N> limits(block.limits);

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

  // Warm-up: every operation on every state, then keep going until `warmup_ms` passed.
  bench::warm_up(warmup_ms, [&] {
    for (const auto& o : operations)
      for (std::size_t s = 0; s < count; ++s) o.op(s);
  });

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

double max_abs_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  bench::program_name = "bench_modal_limits";
  const bench::Args args = bench::parse_args(argc, argv);
  const int repeats = args.repeats, warmup_ms = args.warmup_ms;
  const auto blocks = bench::read_states(args.states_path);
  bench::print_context(repeats);

  std::vector<Row> rows;
  double sink = 0;
  FILE* per_state = bench::open_output(args.per_state_path);
  if (per_state) std::fprintf(per_state, "dofs,state,logvol_conservative,logvol_optimized,logvol_orthant,logvol_box,"
                                         "iterations_optimized,iterations_box\n");
  for (const auto& block : blocks) {
    Results fixed, dynamic;
    bench::run_block(block, rows, fixed, dynamic, [&](auto N, Results& results) {
      return run<decltype(N)::value>(block, repeats, warmup_ms, results, sink);
    });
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

  bench::report_rows(rows, args.csv_path);
  std::printf("(checksum %.6g)\n", sink);
  return 0;
}
