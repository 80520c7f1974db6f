// The hot path allocates nothing. Three nets: Eigen's malloc guard (EIGEN_RUNTIME_NO_MALLOC,
// with the templates instantiated in this file so the guard is compiled in), a global
// operator new counter, and a counter on malloc itself (the binary is linked with
// --wrap=malloc/calloc/realloc, so calls from the library's own code are seen too).
#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#define MODALBRAKE_NO_EXTERN_TEMPLATES  // instantiate here, with the malloc guard
#include "modalbrake/instantiations.hpp"
#include "modalbrake/model_pass.hpp"
#include "modalbrake/path/path_stop.hpp"
#include "modalbrake/prediction.hpp"
#include "test_support.hpp"
#include "path_support.hpp"
#include "toy_model.hpp"

#include <Eigen/Eigenvalues>

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

extern "C" {
void* __real_malloc(std::size_t);
void* __real_calloc(std::size_t, std::size_t);
void* __real_realloc(void*, std::size_t);
void* __wrap_malloc(std::size_t size) {
  if (g_counting.load()) ++g_allocations;
  return __real_malloc(size);
}
void* __wrap_calloc(std::size_t count, std::size_t size) {
  if (g_counting.load()) ++g_allocations;
  return __real_calloc(count, size);
}
void* __wrap_realloc(void* p, std::size_t size) {
  if (g_counting.load()) ++g_allocations;
  return __real_realloc(p, size);
}
}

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
  const JointLimits<N> L(random_limits(rng, dofs));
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

/// Plans `in`, samples the plan and predicts its stopping distance inside the guard:
/// no allocation anywhere (`what` names the planner in the message).
template <int N, class Planner, class Plan>
InputError expect_no_allocation(Planner& planner, const BrakeInput<N>& in, Plan& plan, BrakeSample<N>& x,
                                const char* what) {
  InputError e;
  NoAllocation guard;
  e = planner.plan(in, plan);
  for (int k = 0; k <= 10; ++k) plan.sample(0.1 * k * plan.duration, x);
  const auto fk = [](const Vector<N>& q, Eigen::Vector3d& p) { p << q.sum(), q.squaredNorm(), 0.0; };
  const StoppingDistance d = predict_stopping_distance(plan, fk, 50, x);
  EXPECT_GE(d.path_length, d.displacement - 1e-12);
  EXPECT_EQ(g_allocations.load(), 0) << "allocation in " << what << " plan(), sample() or the prediction";
  return e;
}

template <int N>
void plan_without_allocation(int dofs) {
  std::mt19937 rng(options().seed + 1);
  const RandomState s = random_state(rng, dofs);
  const JointLimits<N> L(s.L);
  BrakeInput<N> in(dofs);
  in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
  BrakePlan<N> plan(dofs);
  BrakeSample<N> x(dofs);
  for (LimitsMethod method : {LimitsMethod::Conservative, LimitsMethod::Optimized, LimitsMethod::Orthant}) {
    ModalPlanner<N> planner(L, method);
    const InputError e = expect_no_allocation(planner, in, plan, x, to_string(method));
    ASSERT_TRUE(e.ok()) << message(e);
  }
  DirectPlanner<N> direct(L);
  DirectPlan<N> stop(dofs);
  InputError e = expect_no_allocation(direct, in, stop, x, "DirectPlanner");
  ASSERT_TRUE(e.ok()) << message(e);
  CriticalPlanner<N> critical(L);  // its LPs, the middle's fixed point and the direct fallback
  KnotPlan<N> knots(dofs);
  e = expect_no_allocation(critical, in, knots, x, "CriticalPlanner");
  ASSERT_TRUE(e.ok()) << message(e);
  // A position limit just short of one joint's rest position: the planner splits the
  // stop (direct_stop.hpp), still without allocating. The first random state with a split.
  for (int attempt = 0; attempt < 50; ++attempt) {
    const RandomState r = random_state(rng, dofs);
    BrakeInput<N> at(dofs);
    at.q = r.q; at.dq = r.dq; at.ddq = r.ddq; at.M = r.M; at.Mdot = r.Mdot; at.n = r.n;
    DirectPlanner<N> free_planner{JointLimits<N>(r.L)};
    ASSERT_TRUE(free_planner.plan(at, stop).ok());
    Index j = 0;
    for (Index i = 1; i < dofs; ++i)
      if (std::abs(r.dq[i]) / r.L.ddq_max[i] < std::abs(r.dq[j]) / r.L.ddq_max[j]) j = i;
    JointLimits<N> tight(r.L);
    const double travel = stop.q_stop[j] - r.q[j];
    (travel > 0 ? tight.q_max[j] : tight.q_min[j]) = r.q[j] + 0.9 * travel;
    DirectPlanner<N> limited(tight);
    e = expect_no_allocation(limited, at, stop, x, "a split DirectPlanner");
    ASSERT_TRUE(e.ok()) << message(e);
    if (stop.groups == 2) return;
  }
  ADD_FAILURE() << "no random state gave a position-limit split";
}

/// The model passes of both joint-space stops, with a model whose M and n change along
/// the stop: every planner call, sample and model evaluation inside the guard.
template <int N>
void model_pass_without_allocation(int dofs) {
  std::mt19937 rng(options().seed + 2);
  for (int trial = 0; trial < 20; ++trial) {
    const RandomState s = random_state(rng, dofs);
    const double lowest = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(s.M).eigenvalues()[0];
    ToyModel<N> model(Matrix<N>(s.M), lowest, rng);
    BrakeInput<N> in(dofs);
    in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
    const JointLimits<N> L(s.L);
    DirectPlanner<N> direct(L);
    CriticalPlanner<N> critical(L);
    ModelPass<N> pass(dofs);
    DirectPlan<N> stop(dofs);
    KnotPlan<N> knots(dofs);
    InputError a, b;
    int calls = 0;
    {
      NoAllocation guard;
      a = pass.plan(direct, in, model, stop);
      b = pass.plan(critical, in, model, knots);
      calls = pass.planner_calls();
      EXPECT_EQ(g_allocations.load(), 0) << "allocation in a model pass";
    }
    ASSERT_TRUE(a.ok()) << message(a);
    ASSERT_TRUE(b.ok()) << message(b);
    EXPECT_GE(calls, 2);  // the frozen plan and at least one model pass ran
  }
}

/// The stop on a path and its samples, planned from the path's precomputed dynamics.
template <int N>
void path_stop_without_allocation(int dofs) {
  std::mt19937 rng(options().seed + 3);
  for (int trial = 0; trial < 10; ++trial) {
    const RandomState s = random_state(rng, dofs);
    const double lowest = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(s.M).eigenvalues()[0];
    ToyModel<N> model(Matrix<N>(s.M), lowest, rng);
    const JointPath<N> path = random_curved_path(rng, dofs).sampled<N>(kMaxPathSamples);
    PathDynamics<N> dynamics(dofs);
    ASSERT_TRUE(dynamics.assign(path, model).ok());
    PathStopPlanner<N> planner{JointLimits<N>(s.L)};
    PathPlan<N> plan(dofs);
    BrakeSample<N> x(dofs);
    InputError e;
    {
      NoAllocation guard;
      e = planner.plan(dynamics, PathState{0.2, 0.5, 0.0}, plan);
      for (int k = 0; k <= 10; ++k) plan.sample(plan.duration * 0.1 * k, x);
      EXPECT_EQ(g_allocations.load(), 0) << "allocation in the path stop";
    }
    ASSERT_TRUE(e.ok()) << message(e);
    EXPECT_GT(plan.duration, 0.0);
  }
}

TEST(NoAllocation, TheNetCatchesMalloc) {  // the counter would see an allocation
  g_allocations = 0;
  g_counting = true;
  void* volatile p = std::malloc(64);
  Eigen::VectorXd heap = Eigen::VectorXd::Ones(100);  // Eigen's own allocation path
  g_counting = false;
  std::free(p);
  EXPECT_EQ(heap.sum(), 100.0);
  EXPECT_EQ(g_allocations.load(), 2);
}

TEST(NoAllocation, Fixed7) { run_without_allocation<7>(7); }
TEST(NoAllocation, PlanFixed7) { plan_without_allocation<7>(7); }
TEST(NoAllocation, PlanDynamic7) { plan_without_allocation<Dynamic>(7); }
TEST(NoAllocation, PlanDynamic3) { plan_without_allocation<Dynamic>(3); }
TEST(NoAllocation, ModelPassFixed7) { model_pass_without_allocation<7>(7); }
TEST(NoAllocation, ModelPassDynamic3) { model_pass_without_allocation<Dynamic>(3); }
TEST(NoAllocation, PathStopFixed7) { path_stop_without_allocation<7>(7); }
TEST(NoAllocation, PathStopDynamic3) { path_stop_without_allocation<Dynamic>(3); }
TEST(NoAllocation, Fixed3) { run_without_allocation<3>(3); }
TEST(NoAllocation, Dynamic7) { run_without_allocation<Dynamic>(7); }
TEST(NoAllocation, Dynamic3) { run_without_allocation<Dynamic>(3); }

}  // namespace
}  // namespace modalbrake::test
