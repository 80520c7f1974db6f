// Every bad-input category gets its own code and a report naming field, index, value
// and bound; no output is produced from a refused input.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "modalbrake/instantiations.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Fixture {
  int n = 3;
  Eigen::MatrixXd M = Eigen::Vector3d(1.0, 2.0, 3.0).asDiagonal();
  JointLimits<Dynamic> L = random_limits(*std::make_unique<std::mt19937>(7), 3);
  LimitsState<Dynamic> state{3};

  InputError run(LimitsMethod method = LimitsMethod::Optimized) {
    ModalDecomposition<Dynamic> modal(n);
    if (auto e = modal.compute(M); !e) return e;
    ModalLimitsCalculator<Dynamic> calc(n);
    ModalLimits<Dynamic> out(n);
    return calc.compute(modal, L, method, state, out);
  }
};

void expect_error(const InputError& e, Result code, Field field, int index) {
  EXPECT_EQ(e.code, code) << message(e);
  EXPECT_EQ(e.field, field) << message(e);
  EXPECT_EQ(e.index, index) << message(e);
  EXPECT_FALSE(message(e).empty());
}

TEST(Validation, GoodInputIsAccepted) {
  Fixture f;
  for (LimitsMethod m : {LimitsMethod::Conservative, LimitsMethod::Optimized, LimitsMethod::Orthant})
    EXPECT_TRUE(f.run(m).ok()) << message(f.run(m));
}

TEST(Validation, NotFinite) {
  for (double bad : {kNaN, kInf, -kInf}) {
    Fixture f;
    f.M(1, 2) = f.M(2, 1) = bad;
    expect_error(f.run(), Result::ErrorNotFinite, Field::M, 1);
    Fixture g;
    g.state.dq[2] = bad;
    expect_error(g.run(), Result::ErrorNotFinite, Field::dq, 2);
    Fixture h;
    h.state.Mdot(0, 1) = bad;
    expect_error(h.run(), Result::ErrorNotFinite, Field::Mdot, 0);
    Fixture k;
    k.L.ddq_max[1] = bad;
    expect_error(k.run(), Result::ErrorNotFinite, Field::ddq_max, 1);
  }
  Fixture f;
  f.state.n[0] = kNaN;
  expect_error(f.run(), Result::ErrorNotFinite, Field::n, 0);
}

TEST(Validation, WrongSize) {
  Fixture f;
  f.L.dddq_max = Eigen::VectorXd::Ones(2);
  expect_error(f.run(), Result::ErrorWrongSize, Field::dddq_max, -1);
  Fixture g;
  g.state.ddq = Eigen::VectorXd::Zero(4);
  const InputError e = g.run();
  expect_error(e, Result::ErrorWrongSize, Field::ddq, -1);
  EXPECT_EQ(e.value, 4.0);
  EXPECT_EQ(e.bound, 3.0);
  Fixture h;
  h.M = Eigen::MatrixXd::Identity(4, 4);
  expect_error(h.run(), Result::ErrorWrongSize, Field::M, -1);
}

TEST(Validation, MassMatrixNotSymmetricOrNotPositiveDefinite) {
  Fixture f;
  f.M(0, 2) = 0.1;
  const InputError e = f.run();
  expect_error(e, Result::ErrorNotSymmetric, Field::M, 0);
  EXPECT_EQ(e.column, 2);
  Fixture g;
  g.M(1, 1) = -2.0;
  const InputError p = g.run();
  expect_error(p, Result::ErrorNotPositiveDefinite, Field::M, 0);
  EXPECT_EQ(p.value, -2.0);
  Fixture h;
  h.M(0, 0) = 0.0;  // singular
  expect_error(h.run(), Result::ErrorNotPositiveDefinite, Field::M, 0);
}

TEST(Validation, NonPositiveAndInvertedLimits) {
  for (double bad : {0.0, -2.0}) {
    Fixture f;
    f.L.ddq_max[1] = bad;
    const InputError e = f.run();
    expect_error(e, Result::ErrorNonPositiveLimit, Field::ddq_max, 1);
    EXPECT_EQ(e.value, bad);
    EXPECT_EQ(message(e), std::string("ddq_max[1] = ") + (bad == 0.0 ? "0" : "-2") + " must be > 0 [rad/s^2]");
    Fixture g;
    g.L.dtau_max[2] = bad;
    expect_error(g.run(), Result::ErrorNonPositiveLimit, Field::dtau_max, 2);
  }
  Fixture f;
  f.L.q_min[0] = f.L.q_max[0];
  expect_error(f.run(), Result::ErrorInvertedBounds, Field::q_min, 0);
}

TEST(Validation, TorqueBoundsThatExcludeZero) {
  Fixture f;
  f.L.tau_min[1] = 1.0;  // tau_min > 0
  expect_error(f.run(), Result::ErrorTorqueBoundsExcludeZero, Field::tau_min, 1);
  Fixture g;
  g.state.n[2] = g.L.tau_max[2] + 1.0;  // gravity eats the whole upper torque
  const InputError e = g.run();
  expect_error(e, Result::ErrorTorqueBoundsExcludeZero, Field::tau_max, 2);
  EXPECT_DOUBLE_EQ(e.value, -1.0);
  Fixture h;
  h.state.n[0] = h.L.tau_min[0] - 1.0;
  expect_error(h.run(), Result::ErrorTorqueBoundsExcludeZero, Field::tau_min, 0);
}

TEST(Validation, TorqueRateUsedUpByMdot) {
  Fixture f;
  f.state.Mdot = 1e6 * Eigen::MatrixXd::Identity(3, 3);
  expect_error(f.run(), Result::ErrorInfeasibleLimits, Field::dtau_max, 0);
}

TEST(Validation, OrthantCurrentAccelerationBeyondLimit) {
  Fixture f;
  f.state.dq << 1.0, 0.0, 0.0;
  f.state.ddq << 2.0 * f.L.ddq_max[0], 0.0, 0.0;  // accelerating away, beyond the limit
  const InputError e = f.run(LimitsMethod::Orthant);
  EXPECT_EQ(e.code, Result::ErrorInfeasibleLimits) << message(e);
}

TEST(Validation, MessagesAreReadable) {
  EXPECT_EQ(message(make_error(Result::ErrorNotFinite, Field::dq, 3, -1, kNaN, 0.0)),
            "dq[3] = nan must be finite [rad/s]");
  EXPECT_EQ(message(make_error(Result::ErrorWrongSize, Field::q, -1, -1, 6, 7)), "q has size 6, expected 7");
  char small[8];
  format_message(make_error(Result::ErrorNotFinite, Field::dq, 3, -1, kNaN, 0.0), small, sizeof(small));
  EXPECT_EQ(std::string(small), "dq[3] =");  // truncated, still terminated
}

}  // namespace
}  // namespace modalbrake::test
