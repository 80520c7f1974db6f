// The real-time end-effector stopping distance against an analytic planar arm.
#include <cmath>

#include <gtest/gtest.h>

#include "modalbrake/instantiations.hpp"
#include "modalbrake/prediction.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

constexpr double l1 = 0.4, l2 = 0.3;  // link lengths [m]

/// Planar two-link arm in the x-y plane.
struct PlanarArm {
  template <class Q>
  void operator()(const Q& q, Eigen::Vector3d& p) const noexcept {
    p << l1 * std::cos(q[0]) + l2 * std::cos(q[0] + q[1]), l1 * std::sin(q[0]) + l2 * std::sin(q[0] + q[1]), 0.0;
  }
  template <class Q>
  static Eigen::Vector3d velocity(const Q& q, const Q& dq) {
    const double s1 = std::sin(q[0]), c1 = std::cos(q[0]), s12 = std::sin(q[0] + q[1]), c12 = std::cos(q[0] + q[1]);
    return Eigen::Vector3d(-l1 * s1 * dq[0] - l2 * s12 * (dq[0] + dq[1]), l1 * c1 * dq[0] + l2 * c12 * (dq[0] + dq[1]),
                           0.0);
  }
};

TEST(Prediction, StoppingDistanceMatchesTheIntegralOfEndEffectorSpeed) {
  std::mt19937 rng(options().seed + 20);
  for (int trial = 0; trial < 100; ++trial) {
    const RandomState s = random_state(rng, 2);
    ModalPlanner<Dynamic> planner(s.L, LimitsMethod::Optimized);
    BrakeInput<Dynamic> in(2);
    in.q = s.q; in.dq = s.dq; in.ddq = s.ddq; in.M = s.M; in.Mdot = s.Mdot; in.n = s.n;
    BrakePlan<Dynamic> plan(2);
    ASSERT_TRUE(planner.plan(in, plan).ok());
    BrakeSample<Dynamic> work(2);
    const StoppingDistance d = predict_stopping_distance(plan, PlanarArm{}, 200, work);
    // Reference: trapezoid integral of |J dq| on a fine grid.
    const int steps = 20000;
    double arc = 0.0, previous = 0.0;
    for (int k = 0; k <= steps; ++k) {
      plan.sample(plan.duration * k / steps, work);
      const double speed = PlanarArm::velocity(work.q, work.dq).norm();
      if (k > 0) arc += 0.5 * (speed + previous) * plan.duration / steps;
      previous = speed;
    }
    Eigen::Vector3d p0, p1;
    PlanarArm{}(plan.q0, p0);
    PlanarArm{}(plan.q_stop, p1);
    EXPECT_EQ(d.time, plan.duration);
    EXPECT_NEAR(d.displacement, (p1 - p0).norm(), 1e-12);
    EXPECT_LE(d.displacement, d.path_length + 1e-12);
    EXPECT_NEAR(d.path_length, arc, 1e-4 * arc + 1e-12);
  }
}

}  // namespace
}  // namespace modalbrake::test
