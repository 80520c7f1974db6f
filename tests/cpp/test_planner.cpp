// Random-invariant tests of the braking planner (Ruckig style): status, duration,
// no NaN, exact start, rest, limits held with frozen M, derivatives, synchronised stop,
// and a re-plan from a state along the plan predicts the same rest position.
#include <gtest/gtest.h>

#include "modalbrake/instantiations.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

using MatrixX = Eigen::MatrixXd;
using VectorX = Eigen::VectorXd;
constexpr LimitsMethod kMethods[] = {LimitsMethod::Conservative, LimitsMethod::Optimized, LimitsMethod::Orthant};
constexpr double kLimitTol = 1e-9;  // relative tolerance of the limits along the plan

BrakeInput<Dynamic> to_input(const RandomState& s) {
  BrakeInput<Dynamic> in(s.M.rows());
  in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
  return in;
}

struct Planned {
  BrakePlan<Dynamic> plan;
  InputError error;
};

Planned plan(const RandomState& s, LimitsMethod method) {
  ModalPlanner<Dynamic> planner(s.L, method);
  Planned r{BrakePlan<Dynamic>(s.M.rows()), {}};
  r.error = planner.plan(to_input(s), r.plan);
  return r;
}

void expect_valid(const RandomState& s, const BrakePlan<Dynamic>& plan) {
  const Index n = plan.dofs();
  ASSERT_TRUE(std::isfinite(plan.duration));
  ASSERT_GE(plan.duration, 0.0);
  BrakeSample<Dynamic> x(n);
  plan.sample(0.0, x);
  EXPECT_LT((x.q - s.q).norm(), 1e-12 * (1.0 + s.q.norm()));
  EXPECT_LT((x.dq - s.dq).norm(), 1e-12 * (1.0 + s.dq.norm()));
  EXPECT_LT((x.ddq - s.ddq).norm(), 1e-12 * (1.0 + s.ddq.norm()));
  for (double t : {plan.duration, plan.duration + 1e-3, plan.duration + 10.0}) {
    plan.sample(t, x);
    EXPECT_LE(x.dq.cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LE(x.ddq.cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((x.q - plan.q_stop).norm(), 1e-9);
  }
  for (const ModalProfile& p : plan.profiles)  // synchronised: every moving mode stops at the end
    if (p.shape != ProfileShape::Rest) EXPECT_NEAR(p.t_f, plan.duration, 1e-9 * (1.0 + plan.duration));
  if (plan.has(kModalBoxExceeded)) return;  // limits are only promised inside the modal boxes
  const VectorX hi = s.L.tau_max - s.n, lo = s.L.tau_min - s.n;
  const int steps = 400;
  for (int k = 0; k <= steps; ++k) {
    plan.sample(plan.duration * k / steps, x);
    ASSERT_TRUE(x.q.allFinite() && x.dq.allFinite() && x.ddq.allFinite() && x.dddq.allFinite() && x.tau.allFinite());
    for (Index j = 0; j < n; ++j) {
      EXPECT_LE(std::abs(x.ddq[j]), s.L.ddq_max[j] * (1 + kLimitTol)) << "joint " << j;
      EXPECT_LE(std::abs(x.dddq[j]), s.L.dddq_max[j] * (1 + kLimitTol)) << "joint " << j;
      EXPECT_LE(x.tau[j], hi[j] + kLimitTol * std::abs(hi[j]));
      EXPECT_GE(x.tau[j], lo[j] - kLimitTol * std::abs(lo[j]));
    }
  }
}

TEST(Planner, RandomStatesStopWithinLimits) {
  std::mt19937 rng(options().seed + 10);
  for (int trial = 0; trial < 5 * options().count; ++trial) {  // 10^4 states x 3 methods by default
    const RandomState s = random_state(rng, 1 + trial % 10);
    for (LimitsMethod method : kMethods) {
      const Planned r = plan(s, method);
      ASSERT_TRUE(r.error.ok()) << to_string(method) << ": " << message(r.error);
      expect_valid(s, r.plan);
    }
  }
}

TEST(Planner, SampleDerivativesAgree) {
  std::mt19937 rng(options().seed + 11);
  for (int trial = 0; trial < 200; ++trial) {
    const RandomState s = random_state(rng, 7);
    const Planned r = plan(s, LimitsMethod::Optimized);
    ASSERT_TRUE(r.error.ok());
    BrakeSample<Dynamic> x(7), lo(7), hi(7);
    const double h = 1e-6;
    for (int k = 1; k < 20; ++k) {
      const double t = r.plan.duration * k / 20.0;
      r.plan.sample(t, x);
      r.plan.sample(t - h, lo);
      r.plan.sample(t + h, hi);
      const double scale_v = 1.0 + x.dq.norm(), scale_a = 1.0 + s.L.ddq_max.norm();
      EXPECT_LT(((hi.q - lo.q) / (2 * h) - x.dq).norm(), 1e-6 * scale_v);
      EXPECT_LT(((hi.dq - lo.dq) / (2 * h) - x.ddq).norm(), 1e-5 * scale_a);
      EXPECT_LT(((hi.ddq - lo.ddq) / (2 * h) - x.dddq).norm(), 1e-3 * (1.0 + s.L.dddq_max.norm()));
    }
  }
}

TEST(Planner, ReplanAlongThePlanPredictsTheSameStop) {
  std::mt19937 rng(options().seed + 12);
  int checked = 0;
  for (int trial = 0; trial < options().count; ++trial) {
    RandomState s = random_state(rng, 1 + trial % 7);
    s.ddq.setZero();
    for (LimitsMethod method : {LimitsMethod::Conservative, LimitsMethod::Optimized}) {
      const Planned r = plan(s, method);
      ASSERT_TRUE(r.error.ok());
      // A re-plan starts with zero jerk, so it reproduces the plan from any instant where
      // every coordinate is on its braking line (between its two blends).
      double t_from = 0.0, t_to = r.plan.duration;
      for (const ModalProfile& p : r.plan.profiles) {
        if (p.shape == ProfileShape::Rest) continue;
        t_from = std::max(t_from, p.t1);
        t_to = std::min(t_to, p.t2);
      }
      if (!(t_to - t_from > 1e-6)) continue;
      BrakeSample<Dynamic> x(s.M.rows());
      r.plan.sample(0.5 * (t_from + t_to), x);
      RandomState later = s;
      later.q = x.q; later.dq = x.dq; later.ddq = x.ddq;  // M, Mdot, n frozen as in the plan
      const Planned again = plan(later, method);
      ASSERT_TRUE(again.error.ok());
      EXPECT_LT((again.plan.q_stop - r.plan.q_stop).cwiseAbs().maxCoeff(), 1e-6);
      EXPECT_NEAR(again.plan.duration + 0.5 * (t_from + t_to), r.plan.duration, 1e-6);
      ++checked;
    }
  }
  EXPECT_GT(checked, options().count / 4);
}

TEST(Planner, StateAboveVelocityLimitStillBrakesFlagged) {
  std::mt19937 rng(options().seed + 13);
  RandomState s = random_state(rng, 3);
  s.dq = 1.5 * s.L.dq_max;
  const Planned r = plan(s, LimitsMethod::Conservative);
  ASSERT_TRUE(r.error.ok()) << message(r.error);
  EXPECT_TRUE(r.plan.has(kStartAboveVelocityLimit));
  BrakeSample<Dynamic> x(3);
  r.plan.sample(r.plan.duration, x);
  EXPECT_LE(x.dq.cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Planner, AtRestStaysAtRest) {
  std::mt19937 rng(options().seed + 14);
  RandomState s = random_state(rng, 7);
  s.dq.setZero();
  s.ddq.setZero();
  for (LimitsMethod method : kMethods) {
    const Planned r = plan(s, method);
    ASSERT_TRUE(r.error.ok());
    EXPECT_EQ(r.plan.duration, 0.0);
    EXPECT_EQ(r.plan.q_stop, s.q);
  }
}

TEST(Planner, RefusedInputLeavesThePlanAlone) {
  std::mt19937 rng(options().seed + 15);
  RandomState s = random_state(rng, 3);
  Planned r = plan(s, LimitsMethod::Optimized);
  const double duration = r.plan.duration;
  s.dq[1] = std::numeric_limits<double>::quiet_NaN();
  ModalPlanner<Dynamic> planner(s.L, LimitsMethod::Optimized);
  const InputError e = planner.plan(to_input(s), r.plan);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  EXPECT_EQ(e.field, Field::dq);
  EXPECT_EQ(e.index, 1);
  EXPECT_EQ(r.plan.duration, duration);
}

}  // namespace
}  // namespace modalbrake::test

namespace modalbrake::test {
namespace {

TEST(Planner, StopBeyondAPositionLimitIsFlagged) {
  std::mt19937 rng(options().seed + 16);
  RandomState s = random_state(rng, 3);
  s.ddq.setZero();
  s.dq = s.L.dq_max;
  const Planned inside = plan(s, LimitsMethod::Conservative);
  ASSERT_TRUE(inside.error.ok());
  const bool crosses = ((inside.plan.q_stop.array() > s.L.q_max.array()) ||
                        (inside.plan.q_stop.array() < s.L.q_min.array())).any();
  if (crosses) EXPECT_TRUE(inside.plan.has(kPositionLimitCrossed));  // (the flag also covers the path)
  s.q = s.L.q_max - 1e-3 * VectorX::Ones(3);  // 1 mrad below the upper limits, moving up at full speed
  const Planned beyond = plan(s, LimitsMethod::Conservative);
  ASSERT_TRUE(beyond.error.ok());
  EXPECT_TRUE(beyond.plan.has(kPositionLimitCrossed));
}

}  // namespace
}  // namespace modalbrake::test
