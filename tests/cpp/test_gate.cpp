// The gate every planner passes its inputs and plans through, on the inputs that once
// slipped past it: velocities near DBL_MIN, magnitudes near 1e300, mass matrices singular
// to working precision, limits validate() refuses, model counts beyond capacity, a direct
// stop whose last ramp is below one ulp of its duration. Every method refuses an input
// alike, and every plan it returns is finite and at rest at its end.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <functional>
#include <limits>
#include <thread>
#include <vector>

#include "modalbrake/instantiations.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

using VectorX = Eigen::VectorXd;
using MatrixX = Eigen::MatrixXd;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

enum class Method { Conservative, Optimized, Orthant, Direct, Critical };
constexpr Method kMethods[] = {Method::Conservative, Method::Optimized, Method::Orthant, Method::Direct,
                               Method::Critical};
const char* name(Method m) {
  switch (m) {
    case Method::Conservative: return "conservative";
    case Method::Optimized: return "optimized";
    case Method::Orthant: return "orthant";
    case Method::Direct: return "direct";
    case Method::Critical: return "critical";
  }
  return "?";
}

/// What a plan of any method shows from outside: its report, and on Ok its duration and
/// whether its samples are finite and come to rest (checked here by sampling, apart from
/// the planner's own check).
struct Outcome {
  InputError error;
  double duration = kNaN;
  VectorX q_stop;
  bool sampled_at_rest = false;
};

/// Finite at 101 instants and at the last double before the duration, where the speed is
/// rounding of the stop's velocity scale (start speed plus largest acceleration times T).
template <class Plan>
bool sampled_at_rest(const Plan& plan, const BrakeInput<Dynamic>& in) {
  if (!std::isfinite(plan.duration) || plan.duration < 0.0) return false;
  BrakeSample<Dynamic> x(plan.dofs());
  double largest = in.ddq.cwiseAbs().maxCoeff();
  auto finite = [&] {
    return x.q.allFinite() && x.dq.allFinite() && x.ddq.allFinite() && x.dddq.allFinite() && x.tau.allFinite();
  };
  for (int i = 0; i <= 100; ++i) {
    plan.sample(plan.duration * i / 100.0, x);
    if (!finite()) return false;
    largest = std::max(largest, x.ddq.cwiseAbs().maxCoeff());
  }
  plan.sample(std::nextafter(plan.duration, 0.0), x);
  if (!finite()) return false;
  const double scale = in.dq.cwiseAbs().maxCoeff() + largest * plan.duration;
  return x.dq.cwiseAbs().maxCoeff() <= 1e-6 * scale;
}

template <class Plan>
Outcome outcome(const InputError& e, const Plan& plan, const BrakeInput<Dynamic>& in) {
  Outcome o{e};
  if (e.ok()) {
    o.duration = plan.duration;
    o.q_stop = plan.q_stop;
    o.sampled_at_rest = sampled_at_rest(plan, in);
  }
  return o;
}

Outcome run(Method m, const JointLimits<Dynamic>& L, const BrakeInput<Dynamic>& in,
            const StopModel<Dynamic>* model = nullptr) {
  const Index n = L.dofs();
  if (m == Method::Direct) {
    DirectPlanner<Dynamic> planner(L);
    DirectPlan<Dynamic> plan(n);
    return outcome(model ? planner.plan(in, *model, plan) : planner.plan(in, plan), plan, in);
  }
  if (m == Method::Critical) {
    CriticalPlanner<Dynamic> planner(L);
    KnotPlan<Dynamic> plan(n);
    return outcome(model ? planner.plan(in, *model, plan) : planner.plan(in, plan), plan, in);
  }
  const LimitsMethod method = m == Method::Conservative ? LimitsMethod::Conservative
                              : m == Method::Optimized  ? LimitsMethod::Optimized
                                                        : LimitsMethod::Orthant;
  ModalPlanner<Dynamic> planner(L, method);
  BrakePlan<Dynamic> plan(n);
  return outcome(planner.plan(in, plan), plan, in);
}

void expect_refused(const Outcome& o, Result code, Field field, const char* method) {
  EXPECT_EQ(o.error.code, code) << method << ": " << message(o.error);
  EXPECT_EQ(o.error.field, field) << method << ": " << message(o.error);
  EXPECT_TRUE(std::isfinite(o.error.bound)) << method << ": " << message(o.error);
}

RandomState state(unsigned salt, int dofs = 7) {
  std::mt19937 rng(options().seed + salt);
  return random_state(rng, dofs);
}

TEST(Gate, NearRestVelocityPlansAsRest) {
  const RandomState s = state(1);
  for (double tiny : {1e-300, -1e-300, DBL_MIN, std::numeric_limits<double>::denorm_min(), 0.5 * kRestVelocity}) {
    BrakeInput<Dynamic> rest = trigger_input(s);
    rest.dq.setZero();
    rest.ddq.setZero();
    rest.dq[3] = tiny;  // the tail of a decaying velocity filter
    BrakeInput<Dynamic> moving = trigger_input(s), exact = moving;
    moving.dq[3] = tiny;
    exact.dq[3] = 0.0;
    for (Method m : kMethods) {
      const Outcome at_rest = run(m, s.L, rest);
      ASSERT_TRUE(at_rest.error.ok()) << name(m) << " " << tiny << ": " << message(at_rest.error);
      EXPECT_EQ(at_rest.duration, 0.0) << name(m) << " " << tiny;
      EXPECT_TRUE(at_rest.sampled_at_rest) << name(m) << " " << tiny;
      const Outcome a = run(m, s.L, moving), b = run(m, s.L, exact);
      ASSERT_TRUE(a.error.ok()) << name(m) << " " << tiny << ": " << message(a.error);
      EXPECT_TRUE(a.sampled_at_rest) << name(m) << " " << tiny;
      EXPECT_EQ(a.duration, b.duration) << name(m) << " " << tiny;
      EXPECT_EQ(a.q_stop, b.q_stop) << name(m) << " " << tiny;
    }
  }
}

TEST(Gate, VelocityAboveTheRestThresholdIsPlanned) {
  const RandomState s = state(2);
  BrakeInput<Dynamic> in = trigger_input(s);
  in.dq.setZero();
  in.ddq.setZero();
  in.dq[2] = 2.0 * kRestVelocity;
  for (Method m : kMethods) {
    const Outcome o = run(m, s.L, in);
    ASSERT_TRUE(o.error.ok()) << name(m) << ": " << message(o.error);
    EXPECT_GT(o.duration, 0.0) << name(m);
    EXPECT_TRUE(o.sampled_at_rest) << name(m);
  }
}

TEST(Gate, HugeStateMagnitudesAreOutOfRange) {
  const RandomState s = state(3);
  struct Case {
    Field field;
    std::function<void(BrakeInput<Dynamic>&)> set;
  };
  const Case cases[] = {
      {Field::q, [](BrakeInput<Dynamic>& in) { in.q[0] = 1e300; }},
      {Field::dq, [](BrakeInput<Dynamic>& in) { in.dq[1] = -1e300; }},
      {Field::dq, [](BrakeInput<Dynamic>& in) { in.dq[1] = 1.01 * kMaxVelocity; }},
      {Field::ddq, [](BrakeInput<Dynamic>& in) { in.ddq[2] = 1e300; }},
      {Field::M, [](BrakeInput<Dynamic>& in) { in.M(0, 1) = in.M(1, 0) = 1e300; }},
      {Field::M, [](BrakeInput<Dynamic>& in) { in.M *= 1e300; }},
      {Field::Mdot, [](BrakeInput<Dynamic>& in) { in.Mdot(2, 3) = in.Mdot(3, 2) = 1e300; }},
      {Field::n, [](BrakeInput<Dynamic>& in) { in.n[4] = -1e300; }},
  };
  for (const Case& c : cases) {
    BrakeInput<Dynamic> in = trigger_input(s);
    c.set(in);
    for (Method m : kMethods) expect_refused(run(m, s.L, in), Result::ErrorOutOfRange, c.field, name(m));
  }
  BrakeInput<Dynamic> edge = trigger_input(s);
  edge.q[0] = kMaxPosition;  // the range is closed
  for (Method m : kMethods) EXPECT_TRUE(run(m, s.L, edge).error.ok()) << name(m);
}

TEST(Gate, LimitsValidateRefusesAreRefusedByEveryPlanner) {
  const RandomState s = state(4);
  const std::function<void(JointLimits<Dynamic>&)> corruptions[] = {
      [](JointLimits<Dynamic>& L) { L.ddq_max[1] = -1.0; },
      [](JointLimits<Dynamic>& L) { L.dtau_max[0] = kNaN; },
      [](JointLimits<Dynamic>& L) { L.q_min[2] = L.q_max[2] + 1.0; },
      [](JointLimits<Dynamic>& L) { L.tau_min[0] = 1.0; },
      [](JointLimits<Dynamic>& L) { L.dddq_max = VectorX::Ones(3); },
      [](JointLimits<Dynamic>& L) { L.ddq_max[3] = 1e300; },
      [](JointLimits<Dynamic>& L) { L.ddq_max[3] = 1e-300; },
      [](JointLimits<Dynamic>& L) { L.tau_min[5] = -1e300; },
      [](JointLimits<Dynamic>& L) { L.q_max[6] = 1e300; },
  };
  for (const auto& corrupt : corruptions) {
    JointLimits<Dynamic> L = s.L;
    corrupt(L);
    const InputError expected = validate(L);
    ASSERT_FALSE(expected.ok());
    for (Method m : kMethods) {
      const Outcome o = run(m, L, trigger_input(s));
      EXPECT_EQ(o.error.code, expected.code) << name(m) << ": " << message(o.error);
      EXPECT_EQ(o.error.field, expected.field) << name(m) << ": " << message(o.error);
      EXPECT_EQ(o.error.index, expected.index) << name(m) << ": " << message(o.error);
    }
  }
  JointLimits<Dynamic> L = s.L;
  L.ddq_max[3] = 1e300;
  EXPECT_EQ(validate(L).code, Result::ErrorOutOfRange);
  L.ddq_max[3] = 0.5 * kMinLimit;
  const InputError small = validate(L);
  EXPECT_EQ(small.code, Result::ErrorOutOfRange);
  EXPECT_EQ(small.bound, kMinLimit);
  EXPECT_EQ(message(small), "ddq_max[3] = 5e-07 is out of range: its magnitude must be >= 1e-06 [rad/s^2]");
}

/// M with eigenvalues `m`, turned by a random rotation.
MatrixX with_eigenvalues(const VectorX& m, unsigned salt) {
  std::mt19937 rng(options().seed + salt);
  const MatrixX R = random_orthogonal(rng, int(m.size()));
  const MatrixX M = R * m.asDiagonal() * R.transpose();
  return 0.5 * (M + M.transpose());
}

TEST(Gate, SingularMassMatricesAreRefusedAlikeByEveryMethod) {
  const RandomState s = state(5);
  VectorX eigenvalues(7);
  eigenvalues << 2.0, 1.5, 1.0, 0.7, 0.4, 0.2, 0.0;
  for (double smallest : {1e-13, 1e-15, 0.0, -7e-17, -1e-3}) {
    eigenvalues[6] = smallest * 2.0;  // relative to the largest eigenvalue, 2
    BrakeInput<Dynamic> in = trigger_input(s);
    in.M = with_eigenvalues(eigenvalues, 6);
    for (Method m : kMethods) expect_refused(run(m, s.L, in), Result::ErrorNotPositiveDefinite, Field::M, name(m));
    // The same matrix along the stop, for the joint-space stops.
    StopModel<Dynamic> model(7);
    model.add(0.0, in.M, trigger_input(s));
    for (Method m : {Method::Direct, Method::Critical})
      expect_refused(run(m, s.L, trigger_input(s), &model), Result::ErrorNotPositiveDefinite, Field::M, name(m));
  }
  eigenvalues[6] = 1e-9 * 2.0;  // above the tolerance and kMinInertia: every method plans
  BrakeInput<Dynamic> in = trigger_input(s);
  in.M = with_eigenvalues(eigenvalues, 6);
  for (Method method : kMethods) {
    const Outcome o = run(method, s.L, in);
    EXPECT_TRUE(o.error.ok()) << name(method) << ": " << message(o.error);
  }
}

TEST(Gate, MassMatricesBelowTheSmallestInertiaAreRefusedByEveryMethod) {
  // Well conditioned, but with less inertia than any joint has: refused, not planned
  // with accelerations that M ddq turns into nothing.
  const RandomState s = state(5);
  for (double scale : {1e-38, 1e-12, 0.5 * kMinInertia}) {
    BrakeInput<Dynamic> in = trigger_input(s);
    in.M = MatrixX::Identity(7, 7) * scale;
    for (Method m : kMethods) expect_refused(run(m, s.L, in), Result::ErrorNotPositiveDefinite, Field::M, name(m));
  }
  BrakeInput<Dynamic> in = trigger_input(s);
  in.M = MatrixX::Identity(7, 7) * (2.0 * kMinInertia);
  EXPECT_TRUE(run(Method::Direct, s.L, in).error.ok());
}

TEST(Gate, ModelCountBeyondCapacityIsRefusedBeforeAnyPathIsRead) {
  const RandomState s = state(7);
  StopModel<Dynamic> model(7);
  model.timed = true;
  model.dtau_reserve.setConstant(1.0);
  for (int k = 0; k < StopModel<Dynamic>::kMaxInstants; ++k) model.add(0.01 * (k + 1), s.M, trigger_input(s));
  EXPECT_EQ(model.add(0.05, s.M, trigger_input(s)), nullptr);  // full: nothing written
  EXPECT_EQ(model.instants, StopModel<Dynamic>::kMaxInstants);
  for (int count : {StopModel<Dynamic>::kMaxInstants + 1, 1000, -1}) {
    model.instants = count;
    for (Method m : {Method::Direct, Method::Critical})
      expect_refused(run(m, s.L, trigger_input(s), &model), Result::ErrorWrongSize, Field::instants, name(m));
  }
  model.instants = StopModel<Dynamic>::kMaxInstants;
  for (Method m : {Method::Direct, Method::Critical}) {
    const Outcome o = run(m, s.L, trigger_input(s), &model);
    EXPECT_TRUE(o.error.ok()) << name(m) << ": " << message(o.error);
  }
  model.instant[1].t = std::numeric_limits<double>::infinity();
  expect_refused(run(Method::Critical, s.L, trigger_input(s), &model), Result::ErrorNotFinite, Field::t, "critical");
  model.instant[1].t = -1.0;
  expect_refused(run(Method::Critical, s.L, trigger_input(s), &model), Result::ErrorOutOfRange, Field::t, "critical");
}

/// A direct stop whose last ramp is below one ulp of its duration: the fastest joint at
/// the velocity range, a tiny acceleration limit and the largest jerk and torque rate.
struct SubUlpStop {
  JointLimits<Dynamic> L{2};
  BrakeInput<Dynamic> in{2};
  SubUlpStop() {
    L.q_min.setConstant(-kMaxPosition);
    L.q_max.setConstant(kMaxPosition);
    L.dq_max.setConstant(kMaxVelocity);
    L.ddq_max.setConstant(1e-3);
    L.dddq_max.setConstant(kMaxJerk);
    L.tau_max.setConstant(kMaxTorque);
    L.tau_min = -L.tau_max;
    L.dtau_max.setConstant(kMaxTorqueRate);
    in.dq << kMaxVelocity, 0.3 * kMaxVelocity;
  }
};

TEST(Gate, LastRampBelowOneUlpKeepsThePlateauInTheKnotPlan) {
  const SubUlpStop stop;
  DirectPlanner<Dynamic> planner(stop.L);
  DirectPlan<Dynamic> direct(2);
  ASSERT_TRUE(planner.plan(stop.in, direct).ok());
  const DirectRamps<Dynamic>& r = direct.group[0];
  ASSERT_GT(r.r2, 0.0);
  ASSERT_EQ(r.r1 + r.h, r.duration()) << "the last ramp is meant to be below one ulp";
  KnotPlan<Dynamic> knots(2);
  BrakeSample<Dynamic> work(2), a(2), b(2);
  knots.assign(direct, stop.in.dq, work);
  EXPECT_TRUE(knots.finite_and_at_rest());
  EXPECT_TRUE(sampled_at_rest(knots, stop.in));
  EXPECT_EQ(knots.duration, direct.duration);
  for (int i = 0; i < 50; ++i) {  // the same stop, knot by knot
    const double t = direct.duration * i / 50.0;
    direct.sample(t, a);
    knots.sample(t, b);
    EXPECT_LE((a.dq - b.dq).cwiseAbs().maxCoeff(), 1e-9 * kMaxVelocity) << t;
  }
  // The critical planner (its direct fallback assigned the same way) stops at rest too.
  CriticalPlanner<Dynamic> critical(stop.L);
  KnotPlan<Dynamic> plan(2);
  const InputError e = critical.plan(stop.in, plan);
  ASSERT_TRUE(e.ok()) << message(e);
  EXPECT_TRUE(sampled_at_rest(plan, stop.in));
}

TEST(Gate, EveryPlanCheckCatchesWhatItGuards) {
  const RandomState s = state(8);
  const BrakeInput<Dynamic> in = trigger_input(s);
  ModalPlanner<Dynamic> modal(s.L, LimitsMethod::Optimized);
  BrakePlan<Dynamic> brake(7);
  ASSERT_TRUE(modal.plan(in, brake).ok());
  EXPECT_TRUE(brake.finite_and_at_rest());
  BrakePlan<Dynamic> bad = brake;
  bad.profiles[2].v1 += 0.1 * (1.0 + std::abs(bad.profiles[2].v0));  // the line no longer meets the final blend
  EXPECT_FALSE(bad.finite_and_at_rest());
  bad = brake;
  bad.profiles[4].p_f = kNaN;
  EXPECT_FALSE(bad.finite_and_at_rest());
  bad = brake;
  bad.duration = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(bad.finite_and_at_rest());

  DirectPlanner<Dynamic> direct_planner(s.L);
  DirectPlan<Dynamic> direct(7);
  ASSERT_TRUE(direct_planner.plan(in, direct).ok());
  EXPECT_TRUE(direct.finite_and_at_rest());
  DirectPlan<Dynamic> bad_direct = direct;
  bad_direct.group[0].dq2[1] += 0.5 * (1.0 + std::abs(s.dq[1]));  // a velocity jump at rest
  EXPECT_FALSE(bad_direct.finite_and_at_rest());
  bad_direct = direct;
  bad_direct.q_stop[0] = kNaN;
  EXPECT_FALSE(bad_direct.finite_and_at_rest());

  CriticalPlanner<Dynamic> critical_planner(s.L);
  KnotPlan<Dynamic> knots(7);
  ASSERT_TRUE(critical_planner.plan(in, knots).ok());
  EXPECT_TRUE(knots.finite_and_at_rest());
  KnotPlan<Dynamic> bad_knots = knots;
  bad_knots.ddq[1][3] += 1.0;  // area changed: not at rest at the last knot
  bad_knots.integrate();
  EXPECT_FALSE(bad_knots.finite_and_at_rest());
  bad_knots = knots;
  bad_knots.t[bad_knots.knots - 1] = kNaN;
  bad_knots.integrate();
  EXPECT_FALSE(bad_knots.finite_and_at_rest());
}

TEST(Gate, RandomPlansOfEveryMethodAreFiniteAndAtRest) {
  std::mt19937 rng(options().seed + 9);
  const int count = std::max(1, options().count / 20);
  for (int i = 0; i < count; ++i) {
    const RandomState s = random_state(rng, 1 + int(rng() % 7));
    for (Method m : kMethods) {
      const Outcome o = run(m, s.L, trigger_input(s));
      ASSERT_TRUE(o.error.ok()) << name(m) << " case " << i << ": " << message(o.error);
      EXPECT_TRUE(o.sampled_at_rest) << name(m) << " case " << i;
    }
  }
}

TEST(Gate, PlannersOnePerThreadPlanAsSerial) {
  // A planner is a workspace: one per thread, and the threads plan what one thread plans.
  std::mt19937 rng(options().seed + 10);
  std::vector<RandomState> states;
  for (int i = 0; i < 40; ++i) states.push_back(random_state(rng, 7));
  const JointLimits<7> L(states[0].L);
  auto plan_all = [&](std::vector<double>& durations) {
    CriticalPlanner<7> planner(L);
    KnotPlan<7> plan;
    for (const RandomState& s : states) {
      BrakeInput<7> in;
      in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
      durations.push_back(planner.plan(in, plan).ok() ? plan.duration : -1.0);
    }
  };
  std::vector<double> serial;
  plan_all(serial);
  std::vector<std::vector<double>> each(8);
  std::vector<std::thread> threads;
  for (auto& d : each) threads.emplace_back(plan_all, std::ref(d));
  for (auto& t : threads) t.join();
  for (const auto& d : each) EXPECT_EQ(d, serial);
}

}  // namespace
}  // namespace modalbrake::test
