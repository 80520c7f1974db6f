// The stop on a path (path/): the quintic path pieces reproduce the curve, the path's
// precomputed torque terms match the model, and the planned stop comes to rest on the
// path with every limit kept, measured with the model on a 5 kHz grid, for each torque
// interface; a path too short to stop on ends at its end, flagged; bad inputs are codes.
#include <gtest/gtest.h>

#include <limits>

#include <Eigen/Eigenvalues>

#include "modalbrake/path/path_stop.hpp"
#include "path_support.hpp"
#include "test_support.hpp"
#include "toy_model.hpp"

namespace modalbrake::test {
namespace {

struct PathCase {
  CurvedPath curve;
  JointLimits<Dynamic> L{0};
  ToyModel<Dynamic> model;
};

PathCase make_path_case(std::mt19937& rng, int dofs, TorqueInterface interface) {
  CurvedPath curve = random_curved_path(rng, dofs);
  JointLimits<Dynamic> L = random_limits(rng, dofs);
  L.q_min.setConstant(-10.0);
  L.q_max.setConstant(10.0);
  L.torque_interface = interface;
  const Eigen::MatrixXd M0 = random_spd(rng, dofs);
  const double lowest = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(M0).eigenvalues()[0];
  return PathCase{curve, L, ToyModel<Dynamic>(Matrix<Dynamic>(M0), lowest, rng)};
}

/// A trigger speed at s0 as a motion along the path within its limits has it: `share`
/// of the velocity limit over the rest of the path, lowered until the limits leave a
/// braking acceleration at every s ahead (the curvature's q'' v^2 and the torque's
/// C(q, q') q' v^2 fit).
double path_speed(const CurvedPath& curve, const PathDynamics<Dynamic>& dynamics, const JointLimits<Dynamic>& L,
                  double s0, double share) {
  Eigen::VectorXd q, dq, ddq;
  double v = std::numeric_limits<double>::infinity();
  for (double s = s0; s <= curve.length; s += 0.01) {
    curve.at(s, q, dq, ddq);
    v = std::min(v, share * (L.dq_max.array() / dq.array().abs()).minCoeff());
  }
  PathConstraints<Dynamic> at(L.dofs());
  for (double s = s0; s <= curve.length; s += 0.01) {
    at.load(dynamics, L.torque_interface, s);
    for (Interval A = at.acceleration(L, v, 0.9); !(A.lo <= 0.0 && 0.0 <= A.hi); A = at.acceleration(L, v, 0.9))
      v *= 0.9;
  }
  return v;
}

TEST(JointPath, QuinticPiecesReproduceTheCurveAndItsDerivatives) {
  std::mt19937 rng(options().seed);
  const CurvedPath curve = random_curved_path(rng, 5);
  const JointPath<Dynamic> path = curve.sampled<Dynamic>(64);
  ASSERT_TRUE(validate(path).ok());
  PathPoint<Dynamic> p(5);
  Eigen::VectorXd q, dq, ddq, q2, dq2, ddq2;
  const double h = 1e-4;
  for (double s = 0.01; s < curve.length; s += 0.0137) {
    path.evaluate(s, p);
    curve.at(s, q, dq, ddq);
    EXPECT_LT((Eigen::VectorXd(p.q) - q).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((Eigen::VectorXd(p.dq) - dq).cwiseAbs().maxCoeff(), 1e-7);
    EXPECT_LT((Eigen::VectorXd(p.ddq) - ddq).cwiseAbs().maxCoeff(), 1e-5);
    curve.at(s + h, q2, dq2, ddq2);
    curve.at(s - h, q, dq, ddq);
    EXPECT_LT((Eigen::VectorXd(p.dddq) - (ddq2 - ddq) / (2.0 * h)).cwiseAbs().maxCoeff(), 1e-3);
  }
}

TEST(PathDynamics, TermsGiveTheModelsTorqueAndItsRateAlongThePath) {
  std::mt19937 rng(options().seed + 1);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 6;
    PathCase c = make_path_case(rng, n, TorqueInterface::Actuator);
    PathDynamics<Dynamic> dynamics(n);
    ASSERT_TRUE(dynamics.assign(c.curve.sampled<Dynamic>(96), c.model).ok());
    PathConstraints<Dynamic> at(n);
    ModelState<Dynamic> m(n), m2(n);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int k = 0; k < 30; ++k) {
      const double s = 0.05 + 1.9 * u(rng), v = 2.0 * u(rng), a = 4.0 * u(rng) - 2.0, j = 50.0 * u(rng) - 25.0;
      at.load(dynamics, TorqueInterface::Actuator, s);
      const PathPoint<Dynamic>& p = at.point;
      const Vector<Dynamic> dq = p.dq * v, ddq = p.dq * a + p.ddq * (v * v);
      const Vector<Dynamic> dddq = p.dq * j + p.ddq * (3.0 * v * a) + p.dddq * (v * v * v);
      ASSERT_TRUE(c.model.dynamics(p.q, dq, m).ok());
      const Vector<Dynamic> tau = m.M * ddq + m.n;
      const Vector<Dynamic> rate = m.M * dddq + m.Mdot * ddq + m.dn_dq_dq + m.dn_dv * ddq;
      const TorqueCoefficients<Dynamic>& b = at.bound;
      const Vector<Dynamic> tau_path = b.A * a + b.B * (v * v) + b.C;
      const Vector<Dynamic> rate_path = b.A * j + (b.dA + 2.0 * b.B) * (v * a) + b.dB * (v * v * v) + b.dC * v;
      EXPECT_LT((tau_path - tau).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + tau.cwiseAbs().maxCoeff()));
      EXPECT_LT((rate_path - rate).cwiseAbs().maxCoeff(), 1e-5 * (1.0 + rate.cwiseAbs().maxCoeff()));
      ASSERT_TRUE(c.model.dynamics(p.q, Vector<Dynamic>::Zero(n), m2).ok());
      at.load(dynamics, TorqueInterface::WithoutGravity, s);  // the rate's torque leaves g out
      EXPECT_LT((Eigen::VectorXd(at.rate.C)).norm(), 1e-300);
      EXPECT_LT((at.bound.C - m2.n).cwiseAbs().maxCoeff(), 1e-7 * (1.0 + m2.n.cwiseAbs().maxCoeff()));
      at.load(dynamics, TorqueInterface::Compensated, s);  // M ddq alone
      const Vector<Dynamic> inertial = at.bound.A * a + at.bound.B * (v * v);
      EXPECT_LT((inertial - m.M * ddq).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + tau.cwiseAbs().maxCoeff()));
    }
  }
}

void expect_stops_on_path_within_limits(TorqueInterface interface, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int trials = std::max(20, options().count / 20);
  int planned = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const int n = 2 + trial % 6;
    PathCase c = make_path_case(rng, n, interface);
    PathDynamics<Dynamic> dynamics(n);
    ASSERT_TRUE(dynamics.assign(c.curve.sampled<Dynamic>(128), c.model).ok());
    PathStopPlanner<Dynamic> planner(c.L);
    PathState x0;
    x0.s = 0.4 * u(rng);
    x0.ds = path_speed(c.curve, dynamics, c.L, x0.s, 0.2 + 0.8 * u(rng));
    PathPlan<Dynamic> plan(n);
    const InputError e = planner.plan(dynamics, x0, plan);
    ASSERT_TRUE(e.ok()) << message(e);
    if (plan.has(kPathEndsBeforeRest)) continue;  // a long stop on a short random path
    ++planned;
    EXPECT_FALSE(plan.has(kPositionLimitCrossed));
    EXPECT_FALSE(plan.has(kPathLimitExceeded)) << "peak " << plan.peak_ratio << " n " << n << " s0 " << x0.s
                                                << " ds0 " << x0.ds << " knots " << plan.knots << " T " << plan.duration;
    ASSERT_GE(plan.knots, 2);
    EXPECT_GT(plan.duration, 0.0);
    // At rest at the end, monotone in s, and on the path: q(t) = curve(s(t)).
    EXPECT_EQ(plan.v[plan.knots - 1], 0.0);
    EXPECT_EQ(plan.a[plan.knots - 1], 0.0);
    double s_prev = x0.s;
    BrakeSample<Dynamic> x(n);
    Eigen::VectorXd q, dq, ddq;
    for (double t = 0.0; t <= plan.duration; t += 2e-4) {
      double s, v, a, j;
      plan.profile(t, s, v, a, j);
      EXPECT_GE(v, -1e-9 * x0.ds);
      EXPECT_GE(s, s_prev - 1e-12);
      s_prev = s;
      plan.sample(t, x);
      c.curve.at(s, q, dq, ddq);
      EXPECT_LT((Eigen::VectorXd(x.q) - q).cwiseAbs().maxCoeff(), 1e-8);
      EXPECT_LT((Eigen::VectorXd(x.dq) - dq * v).cwiseAbs().maxCoeff(), 1e-6);
    }
    plan.sample(plan.duration, x);
    EXPECT_EQ(x.dq.cwiseAbs().maxCoeff(), 0.0);
    EXPECT_LT((Eigen::VectorXd(plan.q_stop) - Eigen::VectorXd(x.q)).norm(), 1e-12);
    const LimitRatios r = measure(plan, c.model, c.L, 2e-4);
    SCOPED_TRACE(::testing::Message() << "trial " << trial << " peak " << plan.peak_ratio << " knots " << plan.knots
                                      << " T " << plan.duration << " flags " << plan.flags);
    EXPECT_LE(r.speed, 1.0 + 1e-9);
    EXPECT_LE(r.acceleration, 1.001);
    EXPECT_LE(r.jerk, 1.001);
    EXPECT_LE(r.torque, 1.001);
    EXPECT_LE(r.torque_rate, 1.001);
    // Near time-optimal: some limit is reached (a stop at a fraction of every limit is slower).
    EXPECT_GT(std::max({r.acceleration, r.jerk, r.torque, r.torque_rate}), 0.95);
  }
  EXPECT_GT(planned, trials / 2);
}

TEST(PathStop, StopsOnThePathWithinEveryLimitActuator) {
  expect_stops_on_path_within_limits(TorqueInterface::Actuator, options().seed + 2);
}
TEST(PathStop, StopsOnThePathWithinEveryLimitWithoutGravity) {
  expect_stops_on_path_within_limits(TorqueInterface::WithoutGravity, options().seed + 3);
}
TEST(PathStop, StopsOnThePathWithinEveryLimitCompensated) {
  expect_stops_on_path_within_limits(TorqueInterface::Compensated, options().seed + 4);
}

TEST(PathStop, APathTooShortEndsAtItsEndFlagged) {
  std::mt19937 rng(options().seed + 5);
  PathCase c = make_path_case(rng, 4, TorqueInterface::Actuator);
  PathDynamics<Dynamic> dynamics(4);
  ASSERT_TRUE(dynamics.assign(c.curve.sampled<Dynamic>(64), c.model).ok());
  PathStopPlanner<Dynamic> planner(c.L);
  PathState x0;
  x0.s = c.curve.length - 0.002;
  x0.ds = path_speed(c.curve, dynamics, c.L, x0.s, 0.9);
  PathPlan<Dynamic> plan(4);
  ASSERT_TRUE(planner.plan(dynamics, x0, plan).ok());
  EXPECT_TRUE(plan.has(kPathEndsBeforeRest));
  EXPECT_LE(plan.s_stop(), c.curve.length + 1e-12);
  EXPECT_GT(plan.peak_ratio, 1.0);  // the least scaling of the limits that stops on it
  EXPECT_EQ(plan.v[plan.knots - 1], 0.0);
  // A slower state at the start of the path has room to stop.
  x0.s = 0.0;
  x0.ds = path_speed(c.curve, dynamics, c.L, x0.s, 0.3);
  ASSERT_TRUE(planner.plan(dynamics, x0, plan).ok());
  EXPECT_FALSE(plan.has(kPathEndsBeforeRest));
}

TEST(PathStop, APositionLimitOnTheWayIsFlagged) {
  std::mt19937 rng(options().seed + 8);
  PathCase c = make_path_case(rng, 3, TorqueInterface::Actuator);
  PathDynamics<Dynamic> dynamics(3);
  ASSERT_TRUE(dynamics.assign(c.curve.sampled<Dynamic>(64), c.model).ok());
  PathState x0{0.2, 0.0, 0.0};
  x0.ds = path_speed(c.curve, dynamics, c.L, x0.s, 0.8);
  PathPlan<Dynamic> plan(3);
  ASSERT_TRUE(PathStopPlanner<Dynamic>(c.L).plan(dynamics, x0, plan).ok());
  EXPECT_FALSE(plan.has(kPositionLimitCrossed));
  // A limit between the trigger and rest, on the joint that moves most.
  const Eigen::VectorXd travel = Eigen::VectorXd(plan.q_stop) - Eigen::VectorXd(plan.q0);
  Index j;
  travel.cwiseAbs().maxCoeff(&j);
  JointLimits<Dynamic> L = c.L;
  if (travel[j] > 0) L.q_max[j] = plan.q0[j] + 0.5 * travel[j];
  else L.q_min[j] = plan.q0[j] + 0.5 * travel[j];
  ASSERT_TRUE(PathStopPlanner<Dynamic>(L).plan(dynamics, x0, plan).ok());
  EXPECT_TRUE(plan.has(kPositionLimitCrossed));
}

TEST(PathStop, RestNeedsNoPlan) {
  std::mt19937 rng(options().seed + 6);
  PathCase c = make_path_case(rng, 3, TorqueInterface::Actuator);
  PathDynamics<Dynamic> dynamics(3);
  ASSERT_TRUE(dynamics.assign(c.curve.sampled<Dynamic>(16), c.model).ok());
  PathStopPlanner<Dynamic> planner(c.L);
  PathPlan<Dynamic> plan(3);
  PathState x0;
  x0.s = 0.5;
  ASSERT_TRUE(planner.plan(dynamics, x0, plan).ok());
  EXPECT_EQ(plan.duration, 0.0);
  EXPECT_EQ(plan.s_stop(), 0.5);
  Eigen::VectorXd q, dq, ddq;
  c.curve.at(0.5, q, dq, ddq);
  EXPECT_LT((Eigen::VectorXd(plan.q_stop) - q).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(PathStop, BadInputsAreResultCodes) {
  std::mt19937 rng(options().seed + 7);
  PathCase c = make_path_case(rng, 3, TorqueInterface::Actuator);
  PathDynamics<Dynamic> dynamics(3);
  JointPath<Dynamic> path = c.curve.sampled<Dynamic>(16);
  ASSERT_TRUE(dynamics.assign(path, c.model).ok());
  PathStopPlanner<Dynamic> planner(c.L);
  PathPlan<Dynamic> plan(3);
  auto refused = [&](PathState x, Result code, Field field) {
    const InputError e = planner.plan(dynamics, x, plan);
    EXPECT_EQ(e.code, code) << message(e);
    EXPECT_EQ(e.field, field) << message(e);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  refused({-0.1, 1.0, 0.0}, Result::ErrorOutOfRange, Field::s);
  refused({c.curve.length + 0.1, 1.0, 0.0}, Result::ErrorOutOfRange, Field::s);
  refused({0.5, -1.0, 0.0}, Result::ErrorOutOfRange, Field::ds);
  refused({0.5, 1.0, nan}, Result::ErrorNotFinite, Field::dds);
  refused({nan, 1.0, 0.0}, Result::ErrorNotFinite, Field::s);
  EXPECT_EQ(plan.knots, 0);  // refused inputs leave the plan untouched

  PathDynamics<Dynamic> other(3);
  JointPath<Dynamic> bad = path;
  bad.s[5] = bad.s[4];
  EXPECT_EQ(other.assign(bad, c.model).code, Result::ErrorInvertedBounds);
  bad = path;
  bad.samples = 1;
  EXPECT_EQ(other.assign(bad, c.model).code, Result::ErrorWrongSize);
  bad = path;
  bad.dq[3][1] = nan;
  const InputError e = other.assign(bad, c.model);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  EXPECT_EQ(e.field, Field::path_dq_ds);
  EXPECT_EQ(e.index, 1);
  JointLimits<Dynamic> L = c.L;
  L.dtau_max[2] = -1.0;
  PathStopPlanner<Dynamic> refusing(L);
  EXPECT_EQ(refusing.plan(dynamics, {0.5, 1.0, 0.0}, plan).code, Result::ErrorNonPositiveLimit);
  PathPlan<Dynamic> wrong(4);
  EXPECT_EQ(planner.plan(dynamics, {0.5, 1.0, 0.0}, wrong).code, Result::ErrorWrongSize);
}

}  // namespace
}  // namespace modalbrake::test
