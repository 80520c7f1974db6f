// The model pass (model_pass.hpp) on an analytic robot: the direct stop is one pass of
// the planner with the model along the frozen plan, and holds the torque peaks its check
// finds beyond a bound between the instants; the critical stop settles within
// its bounded passes or takes the lower torque rate, refused inputs and model errors
// come back as result codes, and the stop keeps the robot's real torque rate.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "modalbrake/instantiations.hpp"
#include "modalbrake/model_pass.hpp"
#include "test_support.hpp"
#include "toy_model.hpp"

namespace modalbrake::test {
namespace {

struct Case {
  RandomState s;
  BrakeInput<Dynamic> in{0};
  ToyModel<Dynamic> model;
};

/// A random state whose M, Mdot and n at the trigger come from the toy model.
Case make_case(std::mt19937& rng, int dofs) {
  RandomState s = random_state(rng, dofs);
  const double lowest = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(s.M).eigenvalues()[0];
  Case c{s, BrakeInput<Dynamic>(dofs), ToyModel<Dynamic>(Matrix<Dynamic>(s.M), lowest, rng)};
  ModelState<Dynamic> at(dofs);
  EXPECT_TRUE(c.model.dynamics(Vector<Dynamic>(s.q), Vector<Dynamic>(s.dq), at).ok());
  c.in.q = s.q; c.in.dq = s.dq; c.in.ddq = s.ddq; c.in.M = at.M; c.in.Mdot = at.Mdot; c.in.n = at.n;
  return c;
}

/// The direct stop with `robot` as one model pass plans it, by hand, into `out`: M and n
/// at the frozen plan's instants, the rate of n at the trigger (ddq0 and the plateau)
/// kept free.
template <class Robot>
void one_pass_direct(DirectPlanner<Dynamic>& planner, const BrakeInput<Dynamic>& in, Robot& robot,
                     DirectPlan<Dynamic>& out) {
  const Index n = in.q.size();
  DirectPlan<Dynamic> frozen(n);
  ASSERT_TRUE(planner.plan(in, frozen).ok());
  StopModel<Dynamic> model(n);
  ModelState<Dynamic> at(n), trigger(n);
  ASSERT_TRUE(robot.dynamics(in.q, in.dq, trigger).ok());
  Eigen::VectorXd plateau = frozen.group[0].ddq_p;
  if (frozen.groups > 1) plateau += frozen.group[1].ddq_p;
  const Eigen::VectorXd at_ddq0 = trigger.dn_dq_dq + trigger.dn_dv * in.ddq,
                        at_plateau = trigger.dn_dq_dq + trigger.dn_dv * plateau;
  model.dtau_reserve = at_ddq0.cwiseAbs().cwiseMax(at_plateau.cwiseAbs()) + kRateMargin * planner.limits().dtau_max;
  double t[kMaxModelInstants];
  const int count = model_instants(frozen, t);
  BrakeSample<Dynamic> x(n);
  for (int k = 0; k < count; ++k) {
    frozen.sample(t[k], x);
    ASSERT_TRUE(robot.dynamics(x.q, x.dq, at).ok());
    ModelInstant<Dynamic>* instant = model.add(t[k], at.M, in);
    instant->Mdot = at.Mdot;
    instant->n = at.n;
  }
  ASSERT_TRUE(planner.plan(in, model, out).ok());
}

TEST(ModelPass, DirectIsOnePassWithTheModelAlongTheFrozenPlan) {
  std::mt19937 rng(options().seed);
  int one_pass = 0, peaks = 0;
  for (int trial = 0; trial < 100; ++trial) {
    Case c = make_case(rng, 3 + trial % 5);
    const Index n = c.in.q.size();
    DirectPlanner<Dynamic> planner(JointLimits<Dynamic>(c.s.L));
    ModelPass<Dynamic> pass(n);
    DirectPlan<Dynamic> out(n), frozen(n), expected(n);
    const InputError e = pass.plan(planner, c.in, c.model, out);
    ASSERT_TRUE(e.ok()) << message(e);
    EXPECT_GE(pass.planner_calls(), 2);
    EXPECT_LE(pass.planner_calls(), 2 + ModelPass<Dynamic>::kMaxTorquePeaks);
    ASSERT_NO_FATAL_FAILURE(one_pass_direct(planner, c.in, c.model, expected));
    ASSERT_TRUE(planner.plan(c.in, frozen).ok());
    EXPECT_GE(out.duration, frozen.duration);  // the reserve never shortens it
    // One pass where its check finds the torque within its bounds; else the torque peaks
    // it found, held, and kept only where they take it less far beyond.
    KnotPlan<Dynamic> knots(n), kept(n);
    BrakeSample<Dynamic> scratch(n);
    knots.assign(expected, c.in.dq, scratch);
    kept.assign(out, c.in.dq, scratch);
    ModelCheck<Dynamic> check(n);
    double ratio = 0.0, kept_ratio = 0.0;
    ASSERT_TRUE(check.checked_ratio(knots, planner.limits(), c.model, ratio).ok());
    if (pass.planner_calls() == 2) {
      ++one_pass;
      EXPECT_EQ(out.duration, expected.duration);
      EXPECT_EQ(out.q_stop, expected.q_stop);
      EXPECT_TRUE(ratio <= 1.0 + kModelLimitTolerance || check.torque_ratio() <= 1.0 + kModelLimitTolerance);
      continue;
    }
    ++peaks;
    EXPECT_GT(check.torque_ratio(), 1.0 + kModelLimitTolerance) << "trial " << trial;
    ASSERT_TRUE(check.checked_ratio(kept, planner.limits(), c.model, kept_ratio).ok());
    EXPECT_LE(kept_ratio, ratio) << "trial " << trial;
    EXPECT_EQ((out.flags & kModelLimitExceeded) != 0u, kept_ratio > 1.0 + kModelLimitTolerance) << "trial " << trial;
  }
  EXPECT_GT(one_pass, 50);
  EXPECT_GT(peaks, 0);  // the toy model's n moves enough along some stops to pass a bound
}

TEST(ModelPass, CriticalSettlesWithinItsPassesAndKeepsTheRobotsTorqueAndRate) {
  std::mt19937 rng(options().seed + 1);
  int settled = 0, fewer = 0;
  const int trials = 200;
  for (int trial = 0; trial < trials; ++trial) {
    Case c = make_case(rng, trial % 2 ? 7 : 3);
    const Index n = c.in.q.size();
    CriticalPlanner<Dynamic> planner(JointLimits<Dynamic>(c.s.L));
    ModelPass<Dynamic> pass(n);
    ModelCheck<Dynamic> check(n);
    KnotPlan<Dynamic> out(n), frozen(n);
    const InputError e = pass.plan(planner, c.in, c.model, out);
    ASSERT_TRUE(e.ok()) << message(e);
    EXPECT_GE(pass.planner_calls(), 2);  // the frozen plan and a first model pass that settles at once
    EXPECT_LE(pass.planner_calls(), ModelPass<Dynamic>::kMaxPlannerCalls);
    settled += pass.planner_calls() < 2 + ModelPass<Dynamic>::kMaxSettlingPasses;
    ASSERT_TRUE(planner.plan(c.in, frozen).ok());
    double with_model = 0.0, without = 0.0;
    ASSERT_TRUE(check.ratio_with_model(out, planner.limits(), c.model, with_model).ok());
    ASSERT_TRUE(check.ratio_with_model(frozen, planner.limits(), c.model, without).ok());
    // The rate keeps kRateMargin free; the torque holds at the model instants, which lie
    // within kInstantTolerance of the stop from the knots once settled.
    EXPECT_LE(with_model, 1.0 + 1e-4) << "trial " << trial;
    fewer += with_model < without;
  }
  EXPECT_GT(settled, trials / 2);  // most settle before the last pass
  EXPECT_GT(fewer, trials / 2);    // the frozen plan mostly breaks the robot's torque rate where this one holds it
}

/// A model that counts its evaluations.
struct CountingModel {
  ToyModel<Dynamic>& model;
  int evaluations = 0;
  [[nodiscard]] Index dofs() const noexcept { return model.dofs(); }
  [[nodiscard]] InputError dynamics(const Vector<Dynamic>& q, const Vector<Dynamic>& dq,
                                    ModelState<Dynamic>& out) noexcept {
    ++evaluations;
    return model.dynamics(q, dq, out);
  }
};

TEST(ModelPass, ModelEvaluationsAreCountedAndBounded) {
  std::mt19937 rng(options().seed + 3);
  int most = 0;
  for (int trial = 0; trial < 100; ++trial) {
    Case c = make_case(rng, trial % 2 ? 7 : 3);
    const Index n = c.in.q.size();
    CriticalPlanner<Dynamic> planner(JointLimits<Dynamic>(c.s.L));
    ModelPass<Dynamic> pass(n);
    KnotPlan<Dynamic> out(n);
    CountingModel counted{c.model};
    ASSERT_TRUE(pass.plan(planner, c.in, counted, out).ok());
    EXPECT_EQ(pass.model_evaluations(), counted.evaluations) << "trial " << trial;
    // The trigger, two passes' instants at least, and the check at every knot.
    EXPECT_GE(counted.evaluations, 1 + 2 + out.knots) << "trial " << trial;
    EXPECT_LE(counted.evaluations, ModelPass<Dynamic>::kMaxModelEvaluations) << "trial " << trial;
    most = std::max(most, counted.evaluations);
    DirectPlan<Dynamic> direct(n);
    counted.evaluations = 0;
    ASSERT_TRUE(pass.plan(planner.direct_planner(), c.in, counted, direct).ok());
    EXPECT_EQ(pass.model_evaluations(), counted.evaluations) << "trial " << trial;
    EXPECT_LE(counted.evaluations, ModelPass<Dynamic>::kMaxDirectModelEvaluations);
  }
  EXPECT_GT(most, 20);  // the check inside long segments takes its points
  EXPECT_EQ(ModelPass<Dynamic>::kMaxModelEvaluations, 259);  // the bounds docs/api.md and the README state
  EXPECT_EQ(ModelPass<Dynamic>::kMaxDirectModelEvaluations, 136);
}

/// A pendulum: M = 0.1 kg m^2, n = 9 Nm sin(q), so its torque peaks near q = pi / 2.
struct Pendulum {
  static constexpr double kInertia = 0.1;  // [kg m^2]
  static constexpr double kGravity = 9.0;  // [Nm]
  [[nodiscard]] Index dofs() const noexcept { return 1; }
  [[nodiscard]] InputError dynamics(const Vector<Dynamic>& q, const Vector<Dynamic>& dq,
                                    ModelState<Dynamic>& out) noexcept {
    out.M(0, 0) = kInertia;
    out.Mdot.setZero();
    out.n[0] = kGravity * std::sin(q[0]);
    out.dn_dq_dq[0] = kGravity * std::cos(q[0]) * dq[0];
    out.dn_dv.setZero();
    return {};
  }
  /// The torque's ratio to its bound (of its sign) at `x`.
  [[nodiscard]] static double torque_ratio(const BrakeSample<Dynamic>& x, const JointLimits<Dynamic>& L) {
    const double torque = kInertia * x.ddq[0] + kGravity * std::sin(x.q[0]);
    return torque >= 0.0 ? torque / L.tau_max[0] : torque / L.tau_min[0];
  }
};

/// The pendulum's limits, where the torque binds, not its rate.
JointLimits<Dynamic> pendulum_limits(double ddq_max, double tau_min) {
  JointLimits<Dynamic> L(1);
  L.q_min << -10.0;
  L.q_max << 10.0;
  L.dq_max << 5.0;
  L.ddq_max << ddq_max;
  L.dddq_max << 1000.0;
  L.tau_min << tau_min;
  L.tau_max << 10.0;
  L.dtau_max << 1e4;
  return L;
}

TEST(ModelCheck, ASegmentThatTravelsFarIsCheckedAlongItsWholeMotion) {
  // One long braking ramp from 3 rad/s to rest over 2 s (2 rad of travel) through the
  // pendulum's torque peak: five points inside it leave up to 0.6 rad between them.
  KnotPlan<Dynamic> p(1);
  p.knots = 3;
  const double t[] = {0.0, 0.02, 2.0}, a = -3.0;
  for (int k = 0; k < 3; ++k) p.t[k] = t[k];
  p.ddq[1][0] = a;
  p.dq[0][0] = -a * 0.5 * t[2];
  p.q0[0] = 0.1;
  p.integrate();
  const JointLimits<Dynamic> L = pendulum_limits(10.0, -10.0);
  Pendulum model;
  ModelCheck<Dynamic> check(1);
  double checked = 0.0, five = 0.0;
  ASSERT_TRUE(check.ratio_with_model(p, L, model, checked, ModelCheck<Dynamic>::kCheckPoints, 0.1 * p.duration).ok());
  EXPECT_LE(check.evaluations(), ModelCheck<Dynamic>::kMaxEvaluations);
  // The truth, densely sampled, and what five Chebyshev points inside the ramp find.
  BrakeSample<Dynamic> x(1);
  const auto torque_ratio = [&](double time) {
    p.sample(time, x);
    return Pendulum::torque_ratio(x, L);
  };
  double truth = 0.0;
  for (int i = 0; i <= 20000; ++i) truth = std::max(truth, torque_ratio(p.duration * i / 20000.0));
  for (int i = 1; i <= 5; ++i)
    five = std::max(five, torque_ratio(p.t[1] + (p.t[2] - p.t[1]) * 0.5 * (1.0 - std::cos(M_PI * i / 6.0))));
  EXPECT_LT(five, truth - 0.02) << "the test's ramp must put the peak between the five points";
  EXPECT_LE(checked, truth * (1.0 + 1e-9));
  EXPECT_GE(checked, truth * (1.0 - 2e-3)) << "the check misses the torque peak along the ramp";
}

TEST(ModelPass, DirectHoldsTheTorquePeakItsCheckFinds) {
  // The pendulum braked on a plateau through its peak of gravity (q = -pi/2, where n is
  // -9 Nm against tau_min = -9.2 Nm): the four instants hold the torque bound where they
  // are, and between them the torque passes it.
  const JointLimits<Dynamic> L = pendulum_limits(4.0, -9.2);
  Pendulum model;
  BrakeInput<Dynamic> in(1);
  in.q << -2.2;
  in.dq << 2.0;
  in.ddq << 0.0;
  ModelState<Dynamic> at(1);
  ASSERT_TRUE(model.dynamics(in.q, in.dq, at).ok());
  in.M = at.M;
  in.Mdot = at.Mdot;
  in.n = at.n;
  const auto torque_ratio = [&](const DirectPlan<Dynamic>& p) {
    BrakeSample<Dynamic> x(1);
    double most = 0.0;
    for (int i = 0; i <= 20000; ++i) {
      p.sample(p.duration * i / 20000.0, x);
      most = std::max(most, Pendulum::torque_ratio(x, L));
    }
    return most;
  };
  DirectPlanner<Dynamic> planner(L);
  DirectPlan<Dynamic> one_pass(1), out(1);
  ASSERT_NO_FATAL_FAILURE(one_pass_direct(planner, in, model, one_pass));
  ASSERT_GT(torque_ratio(one_pass), 1.0 + kModelLimitTolerance) << "the test's stop must pass the bound between the instants";
  ModelPass<Dynamic> pass(1);
  ASSERT_TRUE(pass.plan(planner, in, model, out).ok());
  EXPECT_GT(pass.planner_calls(), 2);
  EXPECT_EQ(out.flags & kModelLimitExceeded, 0u);
  EXPECT_LE(torque_ratio(out), 1.0 + kModelLimitTolerance);
  EXPECT_GT(out.duration, one_pass.duration);  // less braking torque where gravity peaks
}

TEST(ModelPass, SameModelPointsComparesKindInstantsAndRest) {
  std::mt19937 rng(options().seed + 2);
  Case c = make_case(rng, 7);
  CriticalPlanner<Dynamic> planner(JointLimits<Dynamic>(c.s.L));
  KnotPlan<Dynamic> a(7);
  ASSERT_TRUE(planner.plan(c.in, a).ok());
  KnotPlan<Dynamic> b = a;
  EXPECT_TRUE(same_model_points(a, b));
  b.q_stop[3] += 0.9 * kRestPositionTolerance;
  EXPECT_TRUE(same_model_points(a, b));
  b.q_stop[3] += 0.2 * kRestPositionTolerance;
  EXPECT_FALSE(same_model_points(a, b));
  b = a;
  b.t[1] += 1.1 * kInstantTolerance * a.duration;
  EXPECT_FALSE(same_model_points(a, b));
  b = a;
  b.critical = !a.critical;
  EXPECT_FALSE(same_model_points(a, b));
}

TEST(ModelPass, InstantsAreTheFirstThreeInnerKnotsAndRest) {
  KnotPlan<Dynamic> p(2);
  p.knots = 6;
  for (int k = 0; k < 6; ++k) p.t[k] = 0.1 * k;
  p.duration = 0.5;
  double t[4];
  ASSERT_EQ(model_instants(p, t), 4);
  EXPECT_EQ(t[0], p.t[1]);
  EXPECT_EQ(t[2], p.t[3]);
  EXPECT_EQ(t[3], p.duration);
  p.knots = 3;
  p.duration = p.t[2];
  ASSERT_EQ(model_instants(p, t), 2);
  EXPECT_EQ(t[0], p.t[1]);
  EXPECT_EQ(t[1], p.duration);
}

TEST(ModelPass, RestNeedsNoModel) {
  std::mt19937 rng(options().seed + 3);
  Case c = make_case(rng, 3);
  c.in.dq.setZero();
  c.in.ddq.setZero();
  CriticalPlanner<Dynamic> planner(JointLimits<Dynamic>(c.s.L));
  ModelPass<Dynamic> pass(3);
  KnotPlan<Dynamic> out(3);
  ASSERT_TRUE(pass.plan(planner, c.in, c.model, out).ok());
  EXPECT_EQ(out.duration, 0.0);
  EXPECT_EQ(pass.planner_calls(), 1);
}

TEST(ModelPass, RefusedInputAndModelErrorsAreResultCodes) {
  std::mt19937 rng(options().seed + 4);
  Case c = make_case(rng, 3);
  CriticalPlanner<Dynamic> critical(JointLimits<Dynamic>(c.s.L));
  DirectPlanner<Dynamic> direct(JointLimits<Dynamic>(c.s.L));
  ModelPass<Dynamic> pass(3);
  KnotPlan<Dynamic> knots(3);
  DirectPlan<Dynamic> stop(3);
  BrakeInput<Dynamic> bad = c.in;
  bad.dq[1] = std::numeric_limits<double>::quiet_NaN();
  InputError e = pass.plan(critical, bad, c.model, knots);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  EXPECT_EQ(e.field, Field::dq);
  EXPECT_EQ(knots.duration, 0.0);  // untouched
  e = pass.plan(direct, bad, c.model, stop);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  // A model of another size.
  std::mt19937 other(1);
  ToyModel<Dynamic> four(Matrix<Dynamic>::Identity(4, 4), 1.0, other);
  e = pass.plan(critical, c.in, four, knots);
  EXPECT_EQ(e.code, Result::ErrorWrongSize);
  // A pass sized for other plans.
  ModelPass<Dynamic> wrong(4);
  EXPECT_EQ(wrong.plan(direct, c.in, c.model, stop).code, Result::ErrorWrongSize);
}

}  // namespace
}  // namespace modalbrake::test
