// Random-invariant tests of the direct stop (direct_stop.hpp): status, exact start, rest,
// every limit held (torque rate including Mdot ddq), every phase as short as its tightest
// limit allows, monotone speeds after the first ramp, derivatives, re-plan consistency,
// refused inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "modalbrake/instantiations.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

using VectorX = Eigen::VectorXd;
constexpr double kLimitTol = 1e-9;  // relative, limits along the plan
constexpr double kTightTol = 1e-7;  // a phase's tightest limit is used to within this

BrakeInput<Dynamic> to_input(const RandomState& s) {
  BrakeInput<Dynamic> in(s.M.rows());
  in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
  return in;
}

DirectPlan<Dynamic> plan_ok(const RandomState& s) {
  DirectPlanner<Dynamic> planner(s.L);
  DirectPlan<Dynamic> plan(s.M.rows());
  const InputError e = planner.plan(to_input(s), plan);
  EXPECT_TRUE(e.ok()) << message(e);
  return plan;
}

/// Every phase end of every group, sorted, from 0 to the duration.
std::vector<double> knots(const DirectPlan<Dynamic>& plan) {
  std::vector<double> t{0.0, plan.duration};
  for (int g = 0; g < plan.groups; ++g) {
    const DirectRamps<Dynamic>& r = plan.group[g];
    for (double x : {r.r1, r.r1 + r.h, r.duration()}) t.push_back(x);
  }
  std::sort(t.begin(), t.end());
  return t;
}

/// The last first ramp of the plan's groups: after it every speed falls monotonically.
double first_ramps_end(const DirectPlan<Dynamic>& plan) {
  double t = 0.0;
  for (int g = 0; g < plan.groups; ++g) t = std::max(t, plan.group[g].r1);
  return t;
}

/// Largest ratio to its limit, over the samples at t, of the acceleration, torque,
/// jerk and torque rate (M dddq + Mdot ddq). Each entry of `ratios` is the running max.
struct Ratios {
  double ddq = 0, tau = 0, dddq = 0, dtau = 0;
};

void accumulate(const RandomState& s, const BrakeSample<Dynamic>& x, Ratios& r) {
  const VectorX hi = s.L.tau_max - s.n, lo = s.L.tau_min - s.n;
  const VectorX dtau = s.M * x.dddq + s.Mdot * x.ddq;
  for (Index j = 0; j < x.q.size(); ++j) {
    r.ddq = std::max(r.ddq, std::abs(x.ddq[j]) / s.L.ddq_max[j]);
    r.tau = std::max(r.tau, x.tau[j] > 0 ? x.tau[j] / hi[j] : x.tau[j] / lo[j]);
    r.dddq = std::max(r.dddq, std::abs(x.dddq[j]) / s.L.dddq_max[j]);
    r.dtau = std::max(r.dtau, std::abs(dtau[j]) / s.L.dtau_max[j]);
  }
}

/// Ratios over the open interval (a, b) sampled at its ends from inside: every quantity
/// is linear (ddq, tau, Mdot ddq) or constant (jerk) there, so the ends bound it.
Ratios phase_ratios(const RandomState& s, const DirectPlan<Dynamic>& plan, double a, double b) {
  BrakeSample<Dynamic> x(plan.dofs());
  Ratios r;
  const double eps = 1e-12 * (1.0 + plan.duration);
  for (double t : {a + eps, b - eps}) {
    plan.sample(t, x);
    accumulate(s, x, r);
  }
  return r;
}

/// Ratios over every phase of every group, each sampled at its ends (phase_ratios).
Ratios all_phase_ratios(const RandomState& s, const DirectPlan<Dynamic>& plan) {
  Ratios all;
  const std::vector<double> t = knots(plan);
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    if (t[i + 1] <= t[i]) continue;
    const Ratios r = phase_ratios(s, plan, t[i], t[i + 1]);
    all.ddq = std::max(all.ddq, r.ddq); all.tau = std::max(all.tau, r.tau);
    all.dddq = std::max(all.dddq, r.dddq); all.dtau = std::max(all.dtau, r.dtau);
  }
  return all;
}

TEST(Direct, RandomStatesStopWithinLimits) {
  std::mt19937 rng(options().seed);
  BrakeSample<Dynamic> x(7);
  for (int k = 0; k < options().count; ++k) {
    const int dofs = k % 2 ? 7 : 3;
    const RandomState s = random_state(rng, dofs);
    const DirectPlan<Dynamic> plan = plan_ok(s);
    BrakeSample<Dynamic> y(dofs);
    ASSERT_TRUE(std::isfinite(plan.duration) && plan.duration > 0.0);
    const DirectRamps<Dynamic>& g0 = plan.group[0];
    if (plan.groups == 1) EXPECT_NEAR(g0.r1 + g0.h + g0.r2, plan.duration, 1e-15 * (1.0 + plan.duration));
    plan.sample(0.0, y);
    EXPECT_LT((y.q - s.q).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((y.dq - s.dq).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((y.ddq - s.ddq).cwiseAbs().maxCoeff(), 1e-12);
    for (double t : {plan.duration * (1 - 1e-15), plan.duration, plan.duration + 1.0}) {
      plan.sample(t, y);
      EXPECT_LE(y.dq.cwiseAbs().maxCoeff(), 1e-9);
      EXPECT_LE(y.ddq.cwiseAbs().maxCoeff(), 1e-9 * s.L.ddq_max.maxCoeff());
      EXPECT_LT((y.q - plan.q_stop).cwiseAbs().maxCoeff(), 1e-9);
    }
    // Limits: exact at the phase ends, and on a grid.
    Ratios all = all_phase_ratios(s, plan);
    const double T = plan.duration, t1 = first_ramps_end(plan);
    for (int i = 0; i <= 200; ++i) {
      plan.sample(T * i / 200.0, y);
      ASSERT_TRUE(y.q.allFinite() && y.dq.allFinite() && y.ddq.allFinite() && y.dddq.allFinite() && y.tau.allFinite());
      accumulate(s, y, all);
    }
    EXPECT_LE(all.ddq, 1 + kLimitTol);
    EXPECT_LE(all.tau, 1 + kLimitTol);
    EXPECT_LE(all.dddq, 1 + kLimitTol);
    EXPECT_LE(all.dtau, 1 + kLimitTol);
    // After the first ramp every speed falls monotonically to zero, without a sign change.
    VectorX previous = VectorX::Zero(dofs);
    for (int i = 0; i <= 100; ++i) {
      plan.sample(t1 + (T - t1) * i / 100.0, y);
      if (i > 0) {
        for (Index j = 0; j < dofs; ++j) {
          EXPECT_LE(std::abs(y.dq[j]), std::abs(previous[j]) + 1e-12) << "joint " << j;
          if (std::abs(y.dq[j]) > 1e-12 && std::abs(previous[j]) > 1e-12)  // rounding near rest aside
            EXPECT_GT(y.dq[j] * previous[j], 0.0) << "joint " << j << " changes direction";
        }
      }
      previous = y.dq;
    }
  }
}

TEST(Direct, EveryPhaseIsAsShortAsItsTightestLimit) {
  // Time-optimality of the construction: the plateau uses its acceleration, torque or
  // torque-rate limit fully (unless there is no plateau), and each ramp its jerk or
  // torque-rate limit (unless it has length zero).
  std::mt19937 rng(options().seed + 7);
  for (int k = 0; k < options().count; ++k) {
    const RandomState s = random_state(rng, k % 2 ? 7 : 3);
    const DirectPlan<Dynamic> plan = plan_ok(s);
    if (plan.groups > 1) continue;  // a split shares the limits (Direct.PositionLimitSplit)
    const DirectRamps<Dynamic>& g = plan.group[0];
    const double T = plan.duration, t1 = g.r1, t2 = g.r1 + g.h;
    const bool plateau = g.h > 1e-6 * T;  // else a triangle: no plateau limit is reached
    if (plateau) {
      const Ratios p = phase_ratios(s, plan, t1, t2);
      EXPECT_NEAR(std::max({p.ddq, p.tau, p.dtau}), 1.0, kTightTol) << "plateau of state " << k;
    }
    const Ratios last = phase_ratios(s, plan, t2, T);
    if (plateau) EXPECT_NEAR(std::max(last.dddq, last.dtau), 1.0, kTightTol) << "last ramp of state " << k;
    if (g.r1 > 0.0) {
      const Ratios first = phase_ratios(s, plan, 0.0, t1);
      EXPECT_LE(std::max(first.dddq, first.dtau), 1.0 + kLimitTol);
      EXPECT_GE(std::max(first.dddq, first.dtau), 1.0 - kTightTol) << "first ramp of state " << k;
    }
  }
}

TEST(Direct, SampleDerivativesAgree) {
  std::mt19937 rng(options().seed + 1);
  const double h = 1e-6;
  for (int k = 0; k < std::max(10, options().count / 10); ++k) {
    const RandomState s = random_state(rng, k % 2 ? 7 : 3);
    const DirectPlan<Dynamic> plan = plan_ok(s);
    const Index n = plan.dofs();
    BrakeSample<Dynamic> mid(n), up(n), down(n);
    const std::vector<double> ends = knots(plan);
    for (int i = 1; i < 40; ++i) {
      const double t = plan.duration * i / 40.0;
      bool near_knot = false;
      for (double c : ends) near_knot |= std::abs(t - c) < 2 * h;
      if (near_knot) continue;
      plan.sample(t, mid); plan.sample(t + h, up); plan.sample(t - h, down);
      for (Index j = 0; j < n; ++j) {
        EXPECT_NEAR((up.q[j] - down.q[j]) / (2 * h), mid.dq[j], 1e-8 * s.L.dq_max[j]);
        EXPECT_NEAR((up.dq[j] - down.dq[j]) / (2 * h), mid.ddq[j], 1e-6 * s.L.ddq_max[j]);
        EXPECT_NEAR((up.ddq[j] - down.ddq[j]) / (2 * h), mid.dddq[j], 1e-6 * s.L.dddq_max[j]);
      }
    }
  }
}

TEST(Direct, ReplanOnThePlateauPredictsTheSameStop) {
  // On the plateau the acceleration already points against the velocity with the largest
  // admissible magnitude: a re-plan there (same frozen M, Mdot, n) keeps it.
  std::mt19937 rng(options().seed + 2);
  int replanned = 0;
  for (int k = 0; k < std::max(20, options().count / 10); ++k) {
    RandomState s = random_state(rng, k % 2 ? 7 : 3);
    s.ddq.setZero();  // the stop is then along dq0: the plateau keeps its direction
    const DirectPlan<Dynamic> plan = plan_ok(s);
    const DirectRamps<Dynamic>& g = plan.group[0];
    // (A re-plan from a slower state may find a position-limit split the first could not.)
    if (plan.groups > 1 || plan.has(kPositionLimitCrossed) || g.h < 4 * g.r2) continue;
    BrakeSample<Dynamic> x(plan.dofs());
    plan.sample(g.r1 + 0.25 * g.h, x);
    RandomState later = s;
    later.q = x.q; later.dq = x.dq; later.ddq = x.ddq;
    const DirectPlan<Dynamic> again = plan_ok(later);
    EXPECT_LT((again.q_stop - plan.q_stop).cwiseAbs().maxCoeff(), 1e-9) << "state " << k;
    EXPECT_NEAR(again.duration, plan.duration - (g.r1 + 0.25 * g.h), 1e-9) << "state " << k;
    ++replanned;
  }
  EXPECT_GT(replanned, 0);
}

TEST(Direct, ModelMassMatricesAndReserveAreHeld) {
  // With extra mass matrices (M perturbed by up to 30 %) and a torque-rate reserve, the
  // torque and torque-rate limits hold under every matrix, the rate with the reserve.
  std::mt19937 rng(options().seed + 8);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < std::max(50, options().count / 4); ++k) {
    const int dofs = k % 2 ? 7 : 3;
    const RandomState s = random_state(rng, dofs);
    StopModel<Dynamic> model(dofs);
    const int instants = 1 + k % StopModel<Dynamic>::kMaxInstants;
    for (int i = 0; i < instants; ++i)
      model.add(0.0, s.M + 0.3 * u(rng) * random_spd(rng, dofs) * s.M.norm() / 10.0, to_input(s));
    for (Index j = 0; j < dofs; ++j) model.dtau_reserve[j] = 0.2 * u(rng) * s.L.dtau_max[j];
    DirectPlanner<Dynamic> planner(s.L);
    DirectPlan<Dynamic> plan(dofs), frozen(dofs);
    ASSERT_TRUE(planner.plan(to_input(s), model, plan).ok());
    ASSERT_TRUE(planner.plan(to_input(s), frozen).ok());
    if (plan.groups == 1 && frozen.groups == 1)  // (a position-limit split may stop sooner)
      EXPECT_GE(plan.duration, frozen.duration * (1 - 1e-12)) << "more constraints cannot stop sooner";
    RandomState reserved = s;
    reserved.L.dtau_max = s.L.dtau_max - model.dtau_reserve;
    for (int i = -1; i < model.instants; ++i) {
      RandomState under = reserved;
      if (i >= 0) under.M = model.instant[i].M;
      Ratios all;
      BrakeSample<Dynamic> y(dofs);
      for (int step = 0; step <= 400; ++step) {
        plan.sample(plan.duration * step / 400.0, y);
        y.tau = under.M * y.ddq;  // the stop's torque under this mass matrix
        accumulate(under, y, all);
      }
      const std::vector<double> ends = knots(plan);
      for (std::size_t e = 0; e + 1 < ends.size(); ++e) {
        const double a = ends[e], b = ends[e + 1];
        if (b <= a) continue;
        for (double t : {a + 1e-12, b - 1e-12}) {
          plan.sample(t, y);
          y.tau = under.M * y.ddq;
          accumulate(under, y, all);
        }
      }
      EXPECT_LE(all.tau, 1 + kLimitTol) << "matrix " << i << " of state " << k;
      EXPECT_LE(all.dtau, 1 + kLimitTol) << "matrix " << i << " of state " << k;
    }
  }
}

TEST(Direct, RateOfNGrowingWithTheAccelerationActsAsPartOfMdot) {
  // The direct stop holds M dddq + (Mdot + dn_dv) ddq: with dn_dv it plans what it plans
  // for a trigger state whose Mdot is Mdot + dn_dv.
  std::mt19937 rng(options().seed + 9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int changed = 0;
  for (int k = 0; k < 50; ++k) {
    const int dofs = k % 2 ? 7 : 3;
    RandomState s = random_state(rng, dofs);
    StopModel<Dynamic> model(dofs);
    for (Index j = 0; j < dofs; ++j)
      for (Index i = 0; i < dofs; ++i) model.dn_dv(j, i) = 0.3 * u(rng) * s.L.dtau_max[j] / s.L.ddq_max[i] / dofs;
    DirectPlanner<Dynamic> planner(s.L);
    DirectPlan<Dynamic> with(dofs), folded(dofs), without(dofs);
    ASSERT_TRUE(planner.plan(to_input(s), model, with).ok());
    ASSERT_TRUE(planner.plan(to_input(s), without).ok());
    s.Mdot += model.dn_dv;
    ASSERT_TRUE(planner.plan(to_input(s), folded).ok());
    EXPECT_EQ(with.duration, folded.duration) << "state " << k;
    changed += with.duration != without.duration;
  }
  EXPECT_GT(changed, 25);
}

/// A random state at q = 0 with its position limits out of reach (1e3 rad), for the
/// tests that then place one limit themselves.
RandomState unbounded_state(std::mt19937& rng, int dofs) {
  RandomState s = random_state(rng, dofs);
  s.L.q_min.setConstant(-1e3);
  s.L.q_max.setConstant(1e3);
  s.q.setZero();
  return s;
}

TEST(Direct, PositionLimitSplitKeepsEveryJointInside) {
  // Move the position limit of the least critical moving joint (the one with the most
  // time to spare) to 90 % of its travel in the unsplit stop: the split must stop it
  // inside, keep every other limit, and cost the others only their share.
  std::mt19937 rng(options().seed + 10);
  int split = 0, tried = 0;
  for (int k = 0; k < std::max(100, options().count / 10); ++k) {
    const int dofs = k % 2 ? 7 : 3;
    RandomState s = unbounded_state(rng, dofs);
    const DirectPlan<Dynamic> unsplit = plan_ok(s);
    Index j = 0;
    for (Index i = 1; i < dofs; ++i)
      if (std::abs(s.dq[i]) / s.L.ddq_max[i] < std::abs(s.dq[j]) / s.L.ddq_max[j]) j = i;
    const double travel = unsplit.q_stop[j];
    if (std::abs(travel) < 1e-3 || travel * s.dq[j] <= 0.0) continue;  // a joint that reverses is not this case
    ++tried;
    (travel > 0 ? s.L.q_max[j] : s.L.q_min[j]) = 0.9 * travel;
    const DirectPlan<Dynamic> plan = plan_ok(s);
    if (plan.groups == 1) {
      EXPECT_TRUE(plan.has(kPositionLimitCrossed)) << "state " << k;
      continue;
    }
    ++split;
    EXPECT_FALSE(plan.has(kPositionLimitCrossed)) << "state " << k;
    EXPECT_GT(plan.share, 0.0);
    EXPECT_LT(plan.share, 1.0);
    // (The split may even stop sooner than the one trapezoid: the groups no longer share one direction.)
    EXPECT_GE(plan.duration, (s.dq.cwiseAbs().cwiseQuotient(s.L.ddq_max)).maxCoeff()) << "kinematic bound";
    const Ratios all = all_phase_ratios(s, plan);
    BrakeSample<Dynamic> y(dofs);
    double excursion = 0.0;
    for (int i = 0; i <= 400; ++i) {
      plan.sample(plan.duration * i / 400.0, y);
      for (Index i2 = 0; i2 < dofs; ++i2)
        excursion = std::max({excursion, y.q[i2] - s.L.q_max[i2], s.L.q_min[i2] - y.q[i2]});
    }
    plan.sample(plan.duration, y);
    EXPECT_LE(y.dq.cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LE(excursion, 1e-12) << "state " << k;
    EXPECT_LE(all.ddq, 1 + kLimitTol);
    EXPECT_LE(all.tau, 1 + kLimitTol);
    EXPECT_LE(all.dddq, 1 + kLimitTol);
    EXPECT_LE(all.dtau, 1 + kLimitTol);
  }
  EXPECT_GT(tried, 20);
  EXPECT_GT(split, tried / 2) << "the least critical joint can nearly always stop sooner on its own";
}

TEST(Direct, PositionFlagIsExactAlongTheStop) {
  // A joint nearly at rest and accelerating the other way reverses inside the first
  // ramp: its position peaks there and comes back. With the limit just below that peak
  // the plan must be flagged (or split so that the joint stays inside); just above it,
  // not flagged. The 16 instants the modal plans are checked at miss most such peaks.
  std::mt19937 rng(options().seed + 12);
  int tried = 0;
  for (int k = 0; k < std::max(100, options().count / 10); ++k) {
    const int dofs = k % 2 ? 7 : 3;
    RandomState s = unbounded_state(rng, dofs);
    const Index j = k % dofs;
    s.dq[j] = 1e-3 * s.L.dq_max[j];
    s.ddq[j] = -0.05 * s.L.ddq_max[j];
    const DirectPlan<Dynamic> unsplit = plan_ok(s);
    // The peak of joint j on a fine grid of the first ramp (the position is monotone after it).
    const double r1 = unsplit.group[0].r1, dt = r1 / 4000.0;
    BrakeSample<Dynamic> y(dofs);
    double peak = 0.0;
    for (int i = 0; i <= 4000; ++i) {
      unsplit.sample(i * dt, y);
      peak = std::max(peak, y.q[j]);
    }
    if (peak <= std::max(0.0, unsplit.q_stop[j]) + 1e-12) continue;  // no reversal inside the ramp
    ++tried;
    const double grid_error = s.L.ddq_max[j] * dt * dt / 8.0 + 1e-15;  // the true peak is at most this higher
    s.L.q_max[j] = peak + grid_error;
    const DirectPlan<Dynamic> clear = plan_ok(s);
    EXPECT_FALSE(clear.has(kPositionLimitCrossed)) << "state " << k;
    EXPECT_EQ(clear.groups, 1) << "state " << k;
    s.L.q_max[j] = peak * (1.0 - 1e-6);
    const DirectPlan<Dynamic> below = plan_ok(s);
    if (!below.has(kPositionLimitCrossed)) {  // then a split keeps it inside
      EXPECT_EQ(below.groups, 2) << "state " << k;
      double excursion = 0.0;
      for (int i = 0; i <= 4000; ++i) {
        below.sample(below.duration * i / 4000.0, y);
        excursion = std::max(excursion, y.q[j] - s.L.q_max[j]);
      }
      EXPECT_LE(excursion, 1e-12) << "state " << k;
    }
  }
  EXPECT_GT(tried, 30);
}

TEST(Direct, PositionLimitNoStopCanKeepStaysFlagged) {
  // A limit closer than dq^2 / (2 ddq_max), where no stop of that joint can end: the plan
  // stays the (fastest) direct stop, flagged.
  std::mt19937 rng(options().seed + 11);
  for (int k = 0; k < 50; ++k) {
    RandomState s = unbounded_state(rng, k % 2 ? 7 : 3);
    const DirectPlan<Dynamic> unsplit = plan_ok(s);
    const Index j = k % s.q.size();
    if (s.dq[j] == 0.0) continue;
    const double reach = 0.5 * s.dq[j] * std::abs(s.dq[j]) / (2.0 * s.L.ddq_max[j]);  // half the shortest
    (s.dq[j] > 0 ? s.L.q_max[j] : s.L.q_min[j]) = reach;
    const DirectPlan<Dynamic> plan = plan_ok(s);
    EXPECT_EQ(plan.groups, 1) << "state " << k;
    EXPECT_TRUE(plan.has(kPositionLimitCrossed)) << "state " << k;
    EXPECT_DOUBLE_EQ(plan.duration, unsplit.duration);
  }
}

TEST(Direct, SlowlyOscillatingFixedPointSettles) {
  // A 3-DoF Panda state (bench/attainment.py, seed 0, state 211) on which the plain
  // fixed point r1 <- needed(r1) oscillates with factor -0.6 and had not settled after
  // 30 steps (ErrorNumerical); the secant step settles it.
  const JointLimits<Dynamic> L = panda3_limits();
  BrakeInput<Dynamic> in(3);
  in.q << -1.2024878130314425, 0.6417993328705688, -1.1335201757746514;
  in.dq << -0.12730550150352873, 0.23392817613130854, -0.2470224161673654;
  in.ddq << 1.8144059909828398, -3.334032537632085, 3.520656582062171;
  in.n << -0.041404030204377495, -47.93980870675696, 22.31844420558084;
  in.M << 2.7708780026705977, -0.027609453275679652, -0.0028911142899430697, -0.027609453275679652,
      3.2071258763640773, -1.523197965811601, -0.0028911142899430697, -1.523197965811601, 0.9561124200124651;
  in.Mdot << 0.37185718927233297, 0.014358492702598702, -0.010430550367421715, 0.014358492702598702,
      -0.23816982344604964, 0.11908491172302489, -0.010430550367421715, 0.11908491172302489, 0.0;
  DirectPlanner<Dynamic> planner(L);
  DirectPlan<Dynamic> plan(3);
  const InputError e = planner.plan(in, plan);
  ASSERT_TRUE(e.ok()) << message(e);
  BrakeSample<Dynamic> x(3);
  plan.sample(plan.duration, x);
  EXPECT_LE(x.dq.cwiseAbs().maxCoeff(), 1e-9);
  // The first ramp is the one its plateau needs: jerk or torque rate tight on it.
  RandomState s;
  s.M = in.M; s.Mdot = in.Mdot; s.n = in.n; s.L = L;
  const Ratios first = phase_ratios(s, plan, 0.0, plan.group[0].r1);
  EXPECT_NEAR(std::max(first.dddq, first.dtau), 1.0, kTightTol);
}

TEST(Direct, BadModelInputsAreRefused) {
  std::mt19937 rng(options().seed + 9);
  const RandomState s = random_state(rng, 3);
  DirectPlanner<Dynamic> planner(s.L);
  DirectPlan<Dynamic> plan(3);
  StopModel<Dynamic> model(3);
  model.dtau_reserve[1] = -1.0;
  InputError e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorNonPositiveLimit);
  EXPECT_EQ(e.field, Field::dtau_reserve);
  EXPECT_EQ(e.index, 1);
  model.dtau_reserve[1] = s.L.dtau_max[1];
  e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorInfeasibleLimits);
  EXPECT_EQ(e.field, Field::dtau_reserve);
  EXPECT_EQ(e.index, 1);
  EXPECT_EQ(message(e).rfind("no torque rate left: dtau_reserve[1]", 0), 0u) << message(e);
  model.dtau_reserve.setZero();
  model.add(0.0, -Eigen::MatrixXd::Identity(3, 3), to_input(s));
  e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorNotPositiveDefinite);
  EXPECT_EQ(e.field, Field::M);
  EXPECT_EQ(e.instant, 0);
  // An instant's reserve is kept free everywhere too, with the largest |shift| of all.
  model.instant[0].M = s.M;
  model.instant[0].dtau_reserve[2] = 0.6 * s.L.dtau_max[2];
  model.dtau_shift[2] = -0.5 * s.L.dtau_max[2];
  e = planner.plan(to_input(s), model, plan);
  EXPECT_EQ(e.code, Result::ErrorInfeasibleLimits);
  EXPECT_EQ(e.index, 2);
  model.dtau_shift[2] = 0.0;
  model.instants = StopModel<Dynamic>::kMaxInstants + 1;
  EXPECT_EQ(planner.plan(to_input(s), model, plan).code, Result::ErrorWrongSize);
}

TEST(Direct, FixedSizeEqualsDynamic) {
  std::mt19937 rng(options().seed + 3);
  const RandomState s = random_state(rng, 7);
  const DirectPlan<Dynamic> dynamic = plan_ok(s);
  DirectPlanner<7> planner{JointLimits<7>(s.L)};
  BrakeInput<7> in;
  in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
  DirectPlan<7> fixed;
  ASSERT_TRUE(planner.plan(in, fixed).ok());
  EXPECT_DOUBLE_EQ(fixed.duration, dynamic.duration);
  EXPECT_LT((fixed.q_stop - dynamic.q_stop).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(Direct, AtRestStaysAtRest) {
  std::mt19937 rng(options().seed + 4);
  RandomState s = random_state(rng, 3);
  s.dq.setZero();
  s.ddq.setZero();
  const DirectPlan<Dynamic> plan = plan_ok(s);
  EXPECT_EQ(plan.duration, 0.0);
  BrakeSample<Dynamic> x(3);
  plan.sample(0.5, x);
  EXPECT_EQ(x.q, s.q);
  EXPECT_EQ(x.dq.cwiseAbs().maxCoeff(), 0.0);
}

TEST(Direct, AboveTheVelocityLimitStillBrakesFlagged) {
  std::mt19937 rng(options().seed + 5);
  RandomState s = random_state(rng, 3);
  s.dq = 1.2 * s.L.dq_max;
  s.ddq = 0.2 * s.L.ddq_max;  // accelerating away: the speed still rises in the first ramp
  const DirectPlan<Dynamic> plan = plan_ok(s);
  EXPECT_TRUE(plan.has(kStartAboveVelocityLimit));
  EXPECT_TRUE(plan.has(kVelocityLimitExceeded));
  BrakeSample<Dynamic> x(3);
  plan.sample(plan.duration, x);
  EXPECT_LE(x.dq.cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Direct, RefusedInputsNameTheFieldAndLeaveThePlanAlone) {
  std::mt19937 rng(options().seed + 6);
  const RandomState s = random_state(rng, 3);
  DirectPlanner<Dynamic> planner(s.L);
  DirectPlan<Dynamic> plan = plan_ok(s);
  const double before = plan.duration;
  BrakeInput<Dynamic> in = to_input(s);
  in.dq[1] = std::nan("");
  InputError e = planner.plan(in, plan);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  EXPECT_EQ(e.field, Field::dq);
  EXPECT_EQ(e.index, 1);
  in = to_input(s);
  in.M(0, 0) = -1.0;
  EXPECT_EQ(planner.plan(in, plan).code, Result::ErrorNotPositiveDefinite);
  in = to_input(s);
  in.M(0, 1) += 1e-3;
  EXPECT_EQ(planner.plan(in, plan).code, Result::ErrorNotSymmetric);
  in = to_input(s);
  in.n[2] = s.L.tau_max[2];
  e = planner.plan(in, plan);
  EXPECT_EQ(e.code, Result::ErrorTorqueBoundsExcludeZero);
  EXPECT_EQ(e.field, Field::tau_max);
  EXPECT_EQ(e.index, 2);
  EXPECT_EQ(plan.duration, before);
}

}  // namespace
}  // namespace modalbrake::test
