// Random-invariant tests of the critical-joint stop (critical_stop.hpp, knot_plan.hpp):
// exact start and rest, every limit held (torque rate including Mdot ddq, under every
// mass matrix of the model), never longer than the direct stop and never more flagged,
// the critical joint held near its limit, the rate of n taken with its sign, exact
// position ranges, refused inputs.
#include <gtest/gtest.h>

#include <limits>

#include "modalbrake/instantiations.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

using VectorX = Eigen::VectorXd;
constexpr double kLimitTol = 1e-9;  // relative

BrakeInput<Dynamic> to_input(const RandomState& s) {
  BrakeInput<Dynamic> in(s.M.rows());
  in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
  return in;
}

/// Largest ratio to its limit of acceleration, torque (under M), jerk and torque rate
/// (M dddq + (Mdot + dn_dv) ddq + shift, the rate of n being shift + dn_dv ddq), sampled
/// just inside both ends of every segment (each is linear or constant there, so the ends
/// bound it) and on a grid of 200 instants.
double worst_ratio(const RandomState& s, const KnotPlan<Dynamic>& plan, const Eigen::MatrixXd& M,
                   const VectorX& shift = VectorX(), const Eigen::MatrixXd& dn_dv = Eigen::MatrixXd()) {
  const VectorX hi = s.L.tau_max - s.n, lo = s.L.tau_min - s.n;
  const VectorX rate_of_n = shift.size() ? shift : VectorX::Zero(plan.dofs());
  const Eigen::MatrixXd D = dn_dv.size() ? Eigen::MatrixXd(s.Mdot + dn_dv) : s.Mdot;
  BrakeSample<Dynamic> x(plan.dofs());
  double worst = 0.0;
  auto look = [&](double t) {
    plan.sample(t, x);
    const VectorX tau = M * x.ddq, dtau = M * x.dddq + D * x.ddq + rate_of_n;
    for (Index j = 0; j < plan.dofs(); ++j) {
      if (t > 0.0) {  // the trigger's acceleration and torque are the caller's
        worst = std::max(worst, std::abs(x.ddq[j]) / s.L.ddq_max[j]);
        worst = std::max(worst, tau[j] > 0 ? tau[j] / hi[j] : tau[j] / lo[j]);
      }
      worst = std::max(worst, std::abs(x.dddq[j]) / s.L.dddq_max[j]);
      worst = std::max(worst, std::abs(dtau[j]) / s.L.dtau_max[j]);
    }
  };
  const double eps = 1e-12 * (1.0 + plan.duration);
  for (int k = 0; k + 1 < plan.knots; ++k) {
    if (!(plan.t[k + 1] > plan.t[k] + 2 * eps)) continue;
    look(plan.t[k] + eps);
    look(plan.t[k + 1] - eps);
  }
  for (int i = 0; i < 200; ++i) look(plan.duration * i / 200.0);
  return worst;
}

int stop_flag_count(unsigned flags) {
  return int((flags & kPositionLimitCrossed) != 0u) + int((flags & kVelocityLimitExceeded) != 0u);
}

TEST(Critical, RandomStatesStopWithinLimitsAndNoLaterThanDirect) {
  std::mt19937 rng(options().seed);
  int critical = 0, shorter = 0;
  const int count = std::max(200, options().count / 4);
  for (int k = 0; k < count; ++k) {
    const int dofs = k % 2 ? 7 : 3;
    const RandomState s = random_state(rng, dofs);
    const BrakeInput<Dynamic> in = to_input(s);
    CriticalPlanner<Dynamic> planner(s.L);
    DirectPlanner<Dynamic> direct_planner(s.L);
    KnotPlan<Dynamic> plan(dofs);
    DirectPlan<Dynamic> direct(dofs);
    ASSERT_TRUE(planner.plan(in, plan).ok());
    ASSERT_TRUE(direct_planner.plan(in, direct).ok());
    ASSERT_TRUE(std::isfinite(plan.duration) && plan.duration > 0.0);
    const int more_flags = stop_flag_count(plan.flags) - stop_flag_count(direct.flags);
    EXPECT_LE(more_flags, 0) << "state " << k;
    if (more_flags == 0) EXPECT_LE(plan.duration, direct.duration * (1.0 + 1e-12)) << "state " << k;
    EXPECT_GE(plan.duration, (s.dq.cwiseAbs().cwiseQuotient(s.L.ddq_max)).maxCoeff()) << "kinematic bound";
    BrakeSample<Dynamic> y(dofs);
    plan.sample(0.0, y);
    EXPECT_LT((y.q - s.q).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((y.dq - s.dq).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((y.ddq - s.ddq).cwiseAbs().maxCoeff(), 1e-12);
    plan.sample(plan.duration * (1 - 1e-12), y);
    EXPECT_LE(y.dq.cwiseAbs().maxCoeff(), 1e-8);
    EXPECT_LT((y.q - plan.q_stop).cwiseAbs().maxCoeff(), 1e-9);
    if (!plan.critical) continue;
    ++critical;
    shorter += plan.duration < direct.duration;
    EXPECT_LE(worst_ratio(s, plan, s.M), 1.0 + kLimitTol) << "state " << k;
    // The critical joint holds at least the lowest level through the middle.
    const Index c = plan.critical_joint;
    EXPECT_GE(std::abs(plan.ddq[2][c]), CriticalPlanner<Dynamic>::kLevels[4] * s.L.ddq_max[c] * (1 - 1e-12));
    EXPECT_LT(plan.ddq[2][c] * s.dq[c], 0.0) << "c decelerates";
  }
  // Many of these synthetic states get the structure (43 % with the default seed; on the
  // Panda most do), and it beats the direct stop there: a planner that always fell back
  // would pass the checks above.
  EXPECT_GT(critical, count / 3);
  EXPECT_GT(shorter, critical * 9 / 10);
}

TEST(Critical, TheWorkBudgetBoundsThePlanAndFlagsWhatItCuts) {
  std::mt19937 rng(options().seed + 11);
  const int count = std::max(100, options().count / 10);
  int flagged = 0, critical = 0;
  for (int k = 0; k < count; ++k) {
    const int dofs = k % 2 ? 7 : 3;
    const RandomState s = random_state(rng, dofs);
    const BrakeInput<Dynamic> in = to_input(s);
    const CriticalBudget budget;
    CriticalPlanner<Dynamic> bounded(s.L, budget), unlimited(s.L, CriticalBudget{1 << 30, 1 << 30});
    KnotPlan<Dynamic> a(dofs), b(dofs);
    ASSERT_TRUE(bounded.plan(in, a).ok());
    ASSERT_TRUE(unlimited.plan(in, b).ok());
    EXPECT_LE(bounded.last_lp_solves(), budget.lp_solves);
    EXPECT_LE(bounded.last_pivots(), budget.pivots);
    EXPECT_FALSE(b.flags & kWorkBudgetExhausted);
    critical += b.critical;
    if (a.flags & kWorkBudgetExhausted) {
      ++flagged;
      EXPECT_GE(a.duration, b.duration * (1.0 - 1e-12)) << "state " << k;  // the best found by then
      EXPECT_GE(b.duration / a.duration, 0.99) << "state " << k;            // the cut LPs are the futile ones
    } else {
      EXPECT_EQ(a.duration, b.duration) << "state " << k;  // within the budget: the same search
      EXPECT_EQ(bounded.last_pivots(), unlimited.last_pivots()) << "state " << k;
    }
  }
  EXPECT_GT(critical, count / 3);
  EXPECT_LE(flagged, count / 25) << "the default budget is for the worst states, not common ones";
}

TEST(Critical, ASpentBudgetFallsBackToTheDirectStopFlagged) {
  std::mt19937 rng(options().seed + 12);
  int fell_back = 0;
  for (int k = 0; k < 50; ++k) {
    const RandomState s = random_state(rng, 7);
    const BrakeInput<Dynamic> in = to_input(s);
    CriticalPlanner<Dynamic> planner(s.L, CriticalBudget{1, 1000});  // one LP: no candidate can be built
    DirectPlanner<Dynamic> direct_planner(s.L);
    KnotPlan<Dynamic> plan(7);
    DirectPlan<Dynamic> direct(7);
    ASSERT_TRUE(planner.plan(in, plan).ok());
    ASSERT_TRUE(direct_planner.plan(in, direct).ok());
    EXPECT_LE(planner.last_lp_solves(), 1);
    if (!(plan.flags & kWorkBudgetExhausted)) continue;
    ++fell_back;
    EXPECT_FALSE(plan.critical);
    EXPECT_NEAR(plan.duration, direct.duration, 1e-12 * direct.duration);
    EXPECT_TRUE(plan.finite_and_at_rest());
  }
  EXPECT_GT(fell_back, 25);
}

TEST(Critical, ModelMassMatricesAreHeldToo) {
  std::mt19937 rng(options().seed + 1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int critical = 0;
  for (int k = 0; k < 100; ++k) {
    const int dofs = k % 2 ? 7 : 3;
    const RandomState s = random_state(rng, dofs);
    // M along the stop: S M S' with S within 10 % of the identity (positive definite).
    StopModel<Dynamic> model(dofs);
    model.dtau_reserve = 0.05 * s.L.dtau_max;
    for (int m = 0; m < 2; ++m) {
      Eigen::MatrixXd E(dofs, dofs);
      for (int i = 0; i < E.size(); ++i) E(i) = u(rng);
      const Eigen::MatrixXd S = Eigen::MatrixXd::Identity(dofs, dofs) + 0.1 * E / E.norm();
      const Eigen::MatrixXd Mk = S * s.M * S.transpose();
      model.add(0.0, 0.5 * (Mk + Mk.transpose()), to_input(s));
    }
    CriticalPlanner<Dynamic> planner(s.L);
    KnotPlan<Dynamic> plan(dofs);
    ASSERT_TRUE(planner.plan(to_input(s), model, plan).ok());
    if (!plan.critical) continue;
    ++critical;
    RandomState reserved = s;
    reserved.L.dtau_max -= model.dtau_reserve;
    for (const Eigen::MatrixXd& M : {Eigen::MatrixXd(s.M), Eigen::MatrixXd(model.instant[0].M), Eigen::MatrixXd(model.instant[1].M)})
      EXPECT_LE(worst_ratio(reserved, plan, M), 1.0 + kLimitTol) << "state " << k;
  }
  EXPECT_GT(critical, 15);  // 23 with the default seed
}

// The rate of n, signed (dtau_shift), takes from one side of the torque-rate limit only:
// the stop keeps M dddq + Mdot ddq + shift within the limit, and is shorter than with
// |shift| kept free on both sides, which is what the direct stop does with it.
TEST(Critical, RateOfNTakesFromOneSideOnly) {
  std::mt19937 rng(options().seed + 3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int critical = 0, shorter = 0, longer = 0;
  double signed_total = 0.0, symmetric_total = 0.0;
  for (int k = 0; k < 100; ++k) {
    const int dofs = k % 2 ? 7 : 3;
    const RandomState s = random_state(rng, dofs);
    StopModel<Dynamic> shifted(dofs), symmetric(dofs);
    for (Index j = 0; j < dofs; ++j) shifted.dtau_shift[j] = 0.3 * u(rng) * s.L.dtau_max[j];
    symmetric.dtau_reserve = shifted.dtau_shift.cwiseAbs();
    CriticalPlanner<Dynamic> planner(s.L);
    KnotPlan<Dynamic> plan(dofs), plan_symmetric(dofs);
    ASSERT_TRUE(planner.plan(to_input(s), shifted, plan).ok());
    ASSERT_TRUE(planner.plan(to_input(s), symmetric, plan_symmetric).ok());
    DirectPlanner<Dynamic> direct(s.L);
    DirectPlan<Dynamic> direct_shifted(dofs), direct_symmetric(dofs);
    ASSERT_TRUE(direct.plan(to_input(s), shifted, direct_shifted).ok());
    ASSERT_TRUE(direct.plan(to_input(s), symmetric, direct_symmetric).ok());
    EXPECT_EQ(direct_shifted.duration, direct_symmetric.duration) << "state " << k;
    if (!plan.critical) continue;
    ++critical;
    EXPECT_LE(worst_ratio(s, plan, s.M, shifted.dtau_shift), 1.0 + kLimitTol) << "state " << k;
    shorter += plan.duration < plan_symmetric.duration * (1.0 - 1e-9);
    longer += plan.duration > plan_symmetric.duration * (1.0 + 1e-9);
    signed_total += plan.duration;
    symmetric_total += plan_symmetric.duration;
  }
  EXPECT_GT(critical, 15);
  EXPECT_GT(shorter, critical / 3) << longer << " longer";
  EXPECT_LT(longer, critical / 10);
  EXPECT_LT(signed_total, symmetric_total);
}

// The rate of n grows with the acceleration (dn_dv, dn/d(dq)): the stop keeps
// M dddq + (Mdot + dn_dv) ddq + shift within the limit, with dn_dv given at the trigger
// alone or also at timed instants (here all alike, so the robot is the same everywhere
// and the limit holds on every segment); the stop planned without dn_dv breaks it.
TEST(Critical, RateOfNGrowingWithTheAccelerationIsHeld) {
  std::mt19937 rng(options().seed + 4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int critical = 0, broken_without = 0;
  for (int k = 0; k < 100; ++k) {
    const int dofs = k % 2 ? 7 : 3;
    const RandomState s = random_state(rng, dofs);
    StopModel<Dynamic> model(dofs);
    for (Index j = 0; j < dofs; ++j) {
      model.dtau_shift[j] = 0.2 * u(rng) * s.L.dtau_max[j];
      // dn_dv ddq up to about a fifth of the torque-rate limit at ddq_max
      for (Index i = 0; i < dofs; ++i) model.dn_dv(j, i) = 0.2 * u(rng) * s.L.dtau_max[j] / s.L.ddq_max[i] / dofs;
    }
    if (k % 4 >= 2) {  // with timed instants, each with the trigger's values
      model.timed = true;
      for (int m = 0; m < 2; ++m) model.add(0.05 * (m + 1), s.M, to_input(s));
    }
    CriticalPlanner<Dynamic> planner(s.L);
    KnotPlan<Dynamic> plan(dofs), without(dofs);
    ASSERT_TRUE(planner.plan(to_input(s), model, plan).ok());
    StopModel<Dynamic> shift_only = model;
    shift_only.dn_dv.setZero();
    for (auto& at : shift_only.instant) at.dn_dv.setZero();
    ASSERT_TRUE(planner.plan(to_input(s), shift_only, without).ok());
    if (!plan.critical) continue;
    ++critical;
    EXPECT_LE(worst_ratio(s, plan, s.M, model.dtau_shift, model.dn_dv), 1.0 + kLimitTol) << "state " << k;
    broken_without += worst_ratio(s, without, s.M, model.dtau_shift, model.dn_dv) > 1.0 + 1e-6;
  }
  EXPECT_GT(critical, 15);
  EXPECT_GT(broken_without, critical / 3);
}

TEST(Critical, AJointTheTriggerSpeedsAlongItsMotionStaysWithinItsSpeedLimit) {
  // A 3-DoF Panda state (bench/attainment.py, seed 0, state 75): joint 4 at 0.999 of
  // dq_max, accelerating along its motion at 0.28 of ddq_max, is c. The first search's
  // entry is long enough for its speed to peak past the limit before its acceleration
  // turns; held back, c's fixed acceleration bounds the entry's length (speed_room).
  const JointLimits<Dynamic> L = panda3_limits(TorqueInterface::WithoutGravity);
  BrakeInput<Dynamic> in(3);
  in.q << 0.7596638660277173, 0.20123644215396286, -1.834756289913129;
  in.dq << 0.9449980859353956, -0.06736134597205112, 2.1728308823180664;
  in.ddq << 1.5006309587910553, -0.10696796395247479, 3.450395655559757;
  in.n << 1.5463742497807746, -39.411144999206606, 21.077057239433074;
  in.M << 1.7059690872582576, -0.026365770124880568, -0.008382950727603049, -0.026365770124880568,
      2.317471047735406, -1.0783705514972652, -0.008382950727603049, -1.0783705514972652, 0.9561124200124651;
  in.Mdot << 1.5290437824165377, -0.04542021606308011, 0.04527330497642429, -0.04542021606308011,
      3.190560599500218, -1.59528029975011, 0.04527330497642429, -1.59528029975011, 0.0;
  CriticalPlanner<Dynamic> planner(L);
  KnotPlan<Dynamic> plan(3);
  const InputError e = planner.plan(in, plan);
  ASSERT_TRUE(e.ok()) << message(e);
  EXPECT_TRUE(plan.critical);
  EXPECT_EQ(plan.critical_joint, 2);
  EXPECT_EQ(plan.flags & kVelocityLimitExceeded, 0u);
  BrakeSample<Dynamic> x(3);
  double fastest = 0.0;
  for (int i = 0; i <= 4000; ++i) {
    plan.sample(plan.duration * i / 4000.0, x);
    fastest = std::max(fastest, (x.dq.cwiseAbs().array() / L.dq_max.array()).maxCoeff());
  }
  EXPECT_LE(fastest, 1.0 + 1e-9);
}

TEST(Critical, PositionRangeIsExact) {
  // The exact range contains every sampled position and is reached by one of them
  // (to the sampling's resolution).
  std::mt19937 rng(options().seed + 2);
  for (int k = 0; k < 100; ++k) {
    const int dofs = k % 2 ? 7 : 3;
    const RandomState s = random_state(rng, dofs);
    CriticalPlanner<Dynamic> planner(s.L);
    KnotPlan<Dynamic> plan(dofs);
    ASSERT_TRUE(planner.plan(to_input(s), plan).ok());
    VectorX seen_lo = s.q, seen_hi = s.q;
    Vector<Dynamic> range_lo(dofs), range_hi(dofs);
    plan.position_range(range_lo, range_hi);
    BrakeSample<Dynamic> y(dofs);
    for (int i = 0; i <= 4000; ++i) {
      plan.sample(plan.duration * i / 4000.0, y);
      seen_lo = seen_lo.cwiseMin(VectorX(y.q));
      seen_hi = seen_hi.cwiseMax(VectorX(y.q));
    }
    const double step = s.dq.cwiseAbs().maxCoeff() * plan.duration / 4000.0;
    for (Index j = 0; j < dofs; ++j) {
      EXPECT_LE(range_lo[j], seen_lo[j] + 1e-12);
      EXPECT_GE(range_hi[j], seen_hi[j] - 1e-12);
      EXPECT_NEAR(range_lo[j], seen_lo[j], step);
      EXPECT_NEAR(range_hi[j], seen_hi[j], step);
    }
  }
}

TEST(Critical, RefusedInputLeavesThePlanUntouched) {
  std::mt19937 rng(options().seed + 3);
  const RandomState s = random_state(rng, 7);
  CriticalPlanner<Dynamic> planner(s.L);
  KnotPlan<Dynamic> plan(7);
  ASSERT_TRUE(planner.plan(to_input(s), plan).ok());
  const double duration = plan.duration;
  BrakeInput<Dynamic> bad = to_input(s);
  bad.dq[3] = std::numeric_limits<double>::quiet_NaN();
  InputError e = planner.plan(bad, plan);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  EXPECT_EQ(e.field, Field::dq);
  EXPECT_EQ(e.index, 3);
  bad = to_input(s);
  bad.M(0, 1) += 1.0;  // not symmetric
  EXPECT_EQ(planner.plan(bad, plan).code, Result::ErrorNotSymmetric);
  KnotPlan<Dynamic> wrong(3);
  EXPECT_EQ(planner.plan(to_input(s), wrong).code, Result::ErrorWrongSize);
  // Each field of an instant is checked, and the report names the instant.
  StopModel<Dynamic> model(7);
  model.timed = true;
  model.add(0.1, s.M, to_input(s));
  ModelInstant<Dynamic>& at = model.instant[0];
  at.dtau_reserve[2] = -1.0;
  e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorNonPositiveLimit);
  EXPECT_EQ(e.field, Field::dtau_reserve);
  EXPECT_EQ(e.index, 2);
  EXPECT_EQ(e.instant, 0);
  EXPECT_EQ(message(e).rfind("instants[0].dtau_reserve[2] = -1", 0), 0u) << message(e);
  at.dtau_reserve[2] = s.L.dtau_max[2];
  EXPECT_EQ(planner.plan(to_input(s), model, plan).code, Result::ErrorInfeasibleLimits);
  at.dtau_reserve[2] = 0.0;
  at.dtau_shift[1] = std::numeric_limits<double>::infinity();
  e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  EXPECT_EQ(e.field, Field::dtau_shift);
  EXPECT_EQ(e.index, 1);
  EXPECT_EQ(e.instant, 0);
  at.dtau_shift[1] = -s.L.dtau_max[1];  // n's rate takes the whole limit
  e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorInfeasibleLimits);
  EXPECT_EQ(e.index, 1);
  at.dtau_shift[1] = 0.0;
  model.dtau_shift[0] = std::numeric_limits<double>::quiet_NaN();
  e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  EXPECT_EQ(e.field, Field::dtau_shift);
  EXPECT_EQ(e.instant, -1);  // the trigger's
  model.dtau_shift[0] = 0.0;
  model.dn_dv(1, 2) = std::numeric_limits<double>::infinity();
  e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  EXPECT_EQ(e.field, Field::dn_dv);
  EXPECT_EQ(e.index, 1);
  EXPECT_EQ(e.column, 2);
  model.dn_dv(1, 2) = 0.0;
  at.Mdot(3, 4) = std::numeric_limits<double>::quiet_NaN();
  e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  EXPECT_EQ(e.field, Field::Mdot);
  EXPECT_EQ(e.instant, 0);
  at.Mdot.setZero();
  at.t = -1.0;
  e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorOutOfRange);
  EXPECT_EQ(e.field, Field::t);
  at.t = 0.1;
  at.dn_dv.resize(3, 3);
  at.dn_dv.setZero();
  EXPECT_EQ(planner.plan(to_input(s), model, plan).code, Result::ErrorWrongSize);
  EXPECT_EQ(plan.duration, duration);
  EXPECT_TRUE(std::isfinite(plan.duration));
}

}  // namespace
}  // namespace modalbrake::test
