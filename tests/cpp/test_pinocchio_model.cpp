// The Pinocchio model (pinocchio_model.hpp) on the Panda: its derivatives are those of its
// own M and n (finite differences along the motion), M is symmetric and changes with the
// locked pose and the payload, ABA inverts M ddq + n, and bad input is a result or an
// error string, never an exception; a planner of a fixed joint count evaluates it without
// converting the state and plans the stop the dynamic one plans. (tests/python/test_core_model.py
// compares it with pin.)
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "modalbrake/model_pass.hpp"
#include "modalbrake/pinocchio/pinocchio_model.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

using pinocchio::ModelSpec;
using pinocchio::PinocchioModel;
using Vec = Vector<Dynamic>;

ModelSpec panda(std::vector<int> moving) {
  ModelSpec spec;
  spec.moving_joints = std::move(moving);
  spec.locked_configuration = {0.0, -M_PI / 4, 0.0, -3 * M_PI / 4, 0.0, M_PI / 2, M_PI / 4, 0.0, 0.0};
  spec.ee_frame = "panda_hand_tcp";
  return spec;
}

std::unique_ptr<PinocchioModel> load(const ModelSpec& spec) {
  pinocchio::LoadResult r = PinocchioModel::from_urdf_file(MODALBRAKE_PANDA_URDF, spec);
  EXPECT_TRUE(r) << r.error;
  return std::move(r.model);
}

TEST(PinocchioModel, DerivativesAreThoseOfItsOwnMassMatrixAndN) {
  std::mt19937 rng(options().seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const auto& moving : {std::vector<int>{1, 2, 4}, std::vector<int>{1, 2, 3, 4, 5, 6, 7}}) {
    auto model = load(panda(moving));
    ASSERT_TRUE(model);
    const Index n = model->dofs();
    ASSERT_EQ(n, Index(moving.size()));
    ModelState<Dynamic> at(n), ahead(n), behind(n);
    for (int trial = 0; trial < 20; ++trial) {
      Vec q(n), dq(n), ddq(n);
      for (Index j = 0; j < n; ++j) {
        q[j] = u(rng);
        dq[j] = 2.0 * u(rng);
        ddq[j] = 5.0 * u(rng);
      }
      ASSERT_TRUE(model->dynamics(q, dq, at).ok());
      EXPECT_EQ((at.M - at.M.transpose()).cwiseAbs().maxCoeff(), 0.0);
      // Along q(t) = q + dq t + ddq t^2 / 2: dM/dt = Mdot, dn/dt = dn/dq dq + dn/d(dq) ddq.
      const double h = 1e-6;
      ASSERT_TRUE(model->dynamics(Vec(q + h * dq + 0.5 * h * h * ddq), Vec(dq + h * ddq), ahead).ok());
      ASSERT_TRUE(model->dynamics(Vec(q - h * dq + 0.5 * h * h * ddq), Vec(dq - h * ddq), behind).ok());
      const Eigen::MatrixXd dM = (ahead.M - behind.M) / (2 * h);
      const Eigen::VectorXd dn = (ahead.n - behind.n) / (2 * h);
      Vec rate(n);
      at.nonlinear_effects_rate(ddq, rate);
      EXPECT_LT((dM - at.Mdot).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + at.Mdot.cwiseAbs().maxCoeff()));
      EXPECT_LT((dn - rate).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + rate.cwiseAbs().maxCoeff()));
      // Evaluated for the rate without gravity: the same M, Mdot, n and dn/d(dq), and
      // dn_dq_dq less dg/dq dq, gravity being n at rest (dg/dt along q + dq t).
      const Vec zero = Vec::Zero(n);
      ASSERT_TRUE(model->dynamics(Vec(q + h * dq), zero, ahead).ok());
      ASSERT_TRUE(model->dynamics(Vec(q - h * dq), zero, behind).ok());
      const Eigen::VectorXd dg = (ahead.n - behind.n) / (2 * h);
      ModelState<Dynamic> without_gravity(n), compensated(n);
      without_gravity.rated_torque = TorqueInterface::WithoutGravity;
      compensated.rated_torque = TorqueInterface::Compensated;
      ASSERT_TRUE(model->dynamics(q, dq, without_gravity).ok());
      ASSERT_TRUE(model->dynamics(q, dq, compensated).ok());
      for (const ModelState<Dynamic>* other : {&without_gravity, &compensated}) {
        EXPECT_LT((other->M - at.M).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + at.M.cwiseAbs().maxCoeff()));
        EXPECT_LT((other->Mdot - at.Mdot).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + at.Mdot.cwiseAbs().maxCoeff()));
        EXPECT_LT((other->n - at.n).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + at.n.cwiseAbs().maxCoeff()));
        EXPECT_LT((other->dn_dv - at.dn_dv).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + at.dn_dv.cwiseAbs().maxCoeff()));
      }
      const Vec coriolis_rate = at.dn_dq_dq - dg;
      EXPECT_LT((without_gravity.dn_dq_dq - coriolis_rate).cwiseAbs().maxCoeff(),
                1e-6 * (1.0 + at.dn_dq_dq.cwiseAbs().maxCoeff()));
      EXPECT_GT(dg.cwiseAbs().maxCoeff(), 1e-3);  // the two differ: gravity's rate is there
      EXPECT_EQ(compensated.dn_dq_dq.cwiseAbs().maxCoeff(), 0.0);
      Vec g(n);
      ASSERT_TRUE(model->gravity(Vec(q + h * dq), g).ok());
      EXPECT_LT((g - ahead.n).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + g.cwiseAbs().maxCoeff()));
      // ABA inverts the dynamics M ddq + n.
      const Vec tau = at.M * ddq + at.n;
      Vec back(n);
      ASSERT_TRUE(model->forward_dynamics(q, dq, tau, back).ok());
      EXPECT_LT((back - ddq).cwiseAbs().maxCoeff(), 1e-9);
      // The end-effector Jacobian is the derivative of its position.
      ASSERT_TRUE(model->end_effector(Vec(q + h * dq), ahead).ok());
      ASSERT_TRUE(model->end_effector(Vec(q - h * dq), behind).ok());
      ASSERT_TRUE(model->end_effector(q, at).ok());
      const Eigen::Vector3d v = (ahead.ee_position - behind.ee_position) / (2 * h);
      EXPECT_LT((v - at.ee_jacobian * dq).norm(), 1e-6 * (1.0 + v.norm()));
    }
  }
}

TEST(PinocchioModel, LockedPoseAndPayloadReachTheMassMatrix) {
  ModelSpec spec = panda({1, 2, 4});
  auto ready = load(spec);
  spec.locked_configuration[2] = 0.5;  // joint 3 locked elsewhere
  auto turned = load(spec);
  spec = panda({1, 2, 4});
  spec.has_payload = true;
  spec.payload.mass = 3.0;
  spec.payload.com = Eigen::Vector3d(0.0, 0.0, 0.05);
  auto loaded = load(spec);
  ASSERT_TRUE(ready && turned && loaded);
  ModelState<Dynamic> a(3), b(3), c(3);
  const Vec q = Vec::Zero(3), dq = Vec::Zero(3);
  ASSERT_TRUE(ready->dynamics(q, dq, a).ok());
  ASSERT_TRUE(turned->dynamics(q, dq, b).ok());
  ASSERT_TRUE(loaded->dynamics(q, dq, c).ok());
  EXPECT_GT((a.M - b.M).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_GT(c.M(0, 0), a.M(0, 0) + 0.1);  // 3 kg at the hand, far from joint 1's axis
  EXPECT_GT(c.n.cwiseAbs().maxCoeff(), a.n.cwiseAbs().maxCoeff());  // gravity holds it too
  EXPECT_EQ(ready->joint_names()[2], "panda_joint4");
  EXPECT_EQ(ready->ee_frame(), "panda_hand_tcp");
}

TEST(PinocchioModel, BadInputIsAnErrorNotACrash) {
  pinocchio::LoadResult r = PinocchioModel::from_urdf_xml("<robot name='x'><link name='a'></robot", ModelSpec{});
  EXPECT_FALSE(r);
  EXPECT_FALSE(r.error.empty());
  r = PinocchioModel::from_urdf_file("/nonexistent/robot.urdf", ModelSpec{});
  EXPECT_FALSE(r);
  r = PinocchioModel::from_urdf_file(MODALBRAKE_PANDA_URDF, panda({1, 2, 12}));
  EXPECT_FALSE(r);
  EXPECT_NE(r.error.find("moving joint 12 does not exist"), std::string::npos) << r.error;
  ModelSpec frame = panda({1, 2});
  frame.ee_frame = "no_such_frame";
  r = PinocchioModel::from_urdf_file(MODALBRAKE_PANDA_URDF, frame);
  EXPECT_FALSE(r);
  ModelSpec short_pose = panda({1, 2});
  short_pose.locked_configuration.resize(3);
  EXPECT_FALSE(PinocchioModel::from_urdf_file(MODALBRAKE_PANDA_URDF, short_pose));

  auto model = load(panda({1, 2, 4}));
  ASSERT_TRUE(model);
  ModelState<Dynamic> at(3);
  Vec q = Vec::Zero(3), dq = Vec::Zero(3);
  q[1] = std::numeric_limits<double>::quiet_NaN();
  InputError e = model->dynamics(q, dq, at);
  EXPECT_EQ(e.code, Result::ErrorNotFinite);
  EXPECT_EQ(e.field, Field::q);
  EXPECT_EQ(e.index, 1);
  EXPECT_EQ(model->end_effector(Vec::Zero(2), at).code, Result::ErrorWrongSize);
  ModelState<Dynamic> wrong(2);
  EXPECT_EQ(model->dynamics(Vec::Zero(3), dq, wrong).code, Result::ErrorWrongSize);
}

TEST(PinocchioModel, XmlAndFileGiveTheSameModel) {
  std::ifstream file(MODALBRAKE_PANDA_URDF);
  std::stringstream text;
  text << file.rdbuf();
  pinocchio::LoadResult from_xml = PinocchioModel::from_urdf_xml(text.str(), panda({1, 2, 4}));
  ASSERT_TRUE(from_xml) << from_xml.error;
  auto from_file = load(panda({1, 2, 4}));
  ModelState<Dynamic> a(3), b(3);
  const Vec q = Vec::Constant(3, 0.3), dq = Vec::Constant(3, 1.0);
  ASSERT_TRUE(from_xml.model->dynamics(q, dq, a).ok());
  ASSERT_TRUE(from_file->dynamics(q, dq, b).ok());
  EXPECT_EQ(a.M, b.M);
  EXPECT_EQ(a.n, b.n);
}

/// The Panda's joint limits (Franka's datasheet) for the joints `moving` (1-based),
/// under its torque interface: the torque command without gravity.
JointLimits<Dynamic> panda_limits(const std::vector<int>& moving) {
  const double q_min[] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
  const double q_max[] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
  const double dq_max[] = {2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61};
  const double ddq_max[] = {15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0};
  const double dddq_max[] = {7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0};
  const double tau_max[] = {87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0};
  const Index n = Index(moving.size());
  JointLimits<Dynamic> L(n);
  for (Index k = 0; k < n; ++k) {
    const int j = moving[size_t(k)] - 1;
    L.q_min[k] = q_min[j];
    L.q_max[k] = q_max[j];
    L.dq_max[k] = dq_max[j];
    L.ddq_max[k] = ddq_max[j];
    L.dddq_max[k] = dddq_max[j];
    L.tau_max[k] = tau_max[j];
    L.tau_min[k] = -tau_max[j];
    L.dtau_max[k] = 1000.0;
  }
  L.torque_interface = TorqueInterface::WithoutGravity;
  return L;
}

template <int N>
void fixed_size_plans_the_dynamic_stop(const std::vector<int>& moving) {
  auto model = load(panda(moving));
  ASSERT_TRUE(model);
  ASSERT_EQ(model->dofs(), N);
  const JointLimits<Dynamic> L = panda_limits(moving);
  CriticalPlanner<N> fixed_planner{JointLimits<N>(L)};
  CriticalPlanner<Dynamic> planner(L);
  ModelPass<N> fixed_pass(N);
  ModelPass<Dynamic> pass(N);
  KnotPlan<N> fixed_stop(N);
  KnotPlan<Dynamic> stop(N);
  ModelState<N> fixed_at(N);
  ModelState<Dynamic> at(N);
  std::mt19937 rng(options().seed + 5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    BrakeInput<N> fixed_in(N);
    for (Index j = 0; j < N; ++j) {
      fixed_in.q[j] = 0.5 * (L.q_min[j] + L.q_max[j]) + 0.4 * u(rng) * (L.q_max[j] - L.q_min[j]);
      fixed_in.dq[j] = 0.8 * u(rng) * L.dq_max[j];
    }
    fixed_in.ddq.setZero();
    BrakeInput<Dynamic> in(N);
    in.q = fixed_in.q;
    in.dq = fixed_in.dq;
    ASSERT_TRUE(model->dynamics(fixed_in.q, fixed_in.dq, fixed_at).ok());
    ASSERT_TRUE(model->dynamics(in.q, in.dq, at).ok());
    // The same Pinocchio pass: the same values, bit for bit.
    EXPECT_TRUE(fixed_at.M == at.M && fixed_at.Mdot == at.Mdot && fixed_at.n == at.n);
    EXPECT_TRUE(fixed_at.dn_dq_dq == at.dn_dq_dq && fixed_at.dn_dv == at.dn_dv);
    fixed_in.M = in.M = at.M;
    fixed_in.Mdot = in.Mdot = at.Mdot;
    fixed_in.n = in.n = at.n;
    ASSERT_TRUE(fixed_pass.plan(fixed_planner, fixed_in, *model, fixed_stop).ok());
    ASSERT_TRUE(pass.plan(planner, in, *model, stop).ok());
    ASSERT_EQ(fixed_stop.knots, stop.knots) << "trial " << trial;
    EXPECT_EQ(fixed_stop.critical, stop.critical);
    EXPECT_EQ(fixed_stop.flags, stop.flags);
    EXPECT_NEAR(fixed_stop.duration, stop.duration, 1e-9);
    for (int k = 0; k < stop.knots; ++k) {
      EXPECT_NEAR(fixed_stop.t[k], stop.t[k], 1e-9);
      EXPECT_LT((fixed_stop.ddq[k] - stop.ddq[k]).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + L.ddq_max.maxCoeff()));
    }
  }
}

TEST(PinocchioModel, FixedSizeModelPassPlansTheDynamicStop) {
  fixed_size_plans_the_dynamic_stop<7>({1, 2, 3, 4, 5, 6, 7});
  fixed_size_plans_the_dynamic_stop<3>({1, 2, 4});
}

}  // namespace
}  // namespace modalbrake::test
