// The hot path allocates nothing: Eigen's malloc guard (EIGEN_RUNTIME_NO_MALLOC, set
// for this binary) aborts on any Eigen heap allocation, and a global operator new
// counter catches every other one.
#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "modalbrake/instantiations.hpp"
#include "test_support.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t size) {
  if (g_counting.load()) ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace modalbrake::test {
namespace {

struct NoAllocation {
  NoAllocation() {
    g_allocations = 0;
    g_counting = true;
    Eigen::internal::set_is_malloc_allowed(false);
  }
  ~NoAllocation() {
    Eigen::internal::set_is_malloc_allowed(true);
    g_counting = false;
  }
};

template <int N>
void run_without_allocation(int dofs) {
  std::mt19937 rng(options().seed);
  ModalDecomposition<N> modal(dofs);
  ModalLimitsCalculator<N> calc(dofs);
  ModalLimits<N> out(dofs);
  LimitsState<N> state(dofs);
  JointLimits<N> L(dofs);
  const JointLimits<Dynamic> random = random_limits(rng, dofs);
  L.q_min = random.q_min; L.q_max = random.q_max; L.dq_max = random.dq_max; L.ddq_max = random.ddq_max;
  L.dddq_max = random.dddq_max; L.tau_min = random.tau_min; L.tau_max = random.tau_max;
  L.dtau_max = random.dtau_max;
  for (int trial = 0; trial < 50; ++trial) {
    const Matrix<N> M = random_spd(rng, dofs);
    state.dq.setConstant(0.3);
    state.Mdot = 0.1 * M;
    for (LimitsMethod method : {LimitsMethod::Conservative, LimitsMethod::Optimized, LimitsMethod::Orthant}) {
      InputError e;
      {
        NoAllocation guard;
        e = modal.compute(M);
        if (e) e = calc.compute(modal, L, method, state, out);
        EXPECT_EQ(g_allocations.load(), 0) << "operator new called in the hot path";
      }
      ASSERT_TRUE(e.ok()) << message(e);
    }
    {  // error paths allocate nothing either
      NoAllocation guard;
      state.dq[0] = std::numeric_limits<double>::quiet_NaN();
      const InputError e = calc.compute(modal, L, LimitsMethod::Optimized, state, out);
      char buffer[128];
      format_message(e, buffer, sizeof(buffer));
      EXPECT_EQ(e.code, Result::ErrorNotFinite);
      EXPECT_EQ(g_allocations.load(), 0);
    }
  }
}

TEST(NoAllocation, Fixed7) { run_without_allocation<7>(7); }
TEST(NoAllocation, Fixed3) { run_without_allocation<3>(3); }
TEST(NoAllocation, Dynamic7) { run_without_allocation<Dynamic>(7); }
TEST(NoAllocation, Dynamic3) { run_without_allocation<Dynamic>(3); }

}  // namespace
}  // namespace modalbrake::test
