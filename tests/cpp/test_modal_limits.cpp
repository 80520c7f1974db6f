// Random-invariant tests of the modal limits: every box maps inside every joint box,
// "conservative" equals brute-force vertex enumeration, "optimized" and "orthant" have
// at least the conservative volume.
#include <gtest/gtest.h>

#include "modalbrake/instantiations.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

using MatrixX = Eigen::MatrixXd;
using VectorX = Eigen::VectorXd;
constexpr double kRelTol = 1e-12;  // feasibility tolerance, relative to the bound

using Case = RandomState;
const auto random_case = random_state;

/// Largest violation ratio of the image of the modal box [lower, upper] under P
/// against the joint box [lo, hi]: max_j (P+ u - P- l)_j / hi_j and (P+ l - P- u)_j / lo_j.
double box_image_ratio(const MatrixX& P, const VectorX& lower, const VectorX& upper, const VectorX& lo,
                       const VectorX& hi) {
  const MatrixX Pp = P.cwiseMax(0.0), Pm = (-P).cwiseMax(0.0);
  const VectorX top = Pp * upper - Pm * lower, bottom = Pp * lower - Pm * upper;
  return std::max(top.cwiseQuotient(hi).maxCoeff(), bottom.cwiseQuotient(lo).maxCoeff());
}

struct Computed {
  ModalDecomposition<Dynamic> modal;
  ModalLimits<Dynamic> limits;
  InputError error;
};

Computed compute(const Case& c, LimitsMethod method, MaxVolumeSettings settings = {}) {
  const Index n = c.M.rows();
  Computed r{ModalDecomposition<Dynamic>(n), ModalLimits<Dynamic>(n), {}};
  EXPECT_TRUE(r.modal.compute(c.M).ok());
  LimitsState<Dynamic> state(n);
  state.Mdot = c.Mdot;
  state.dq = c.dq;
  state.ddq = c.ddq;
  state.n = c.n;
  ModalLimitsCalculator<Dynamic> calc(n, settings);
  r.error = calc.compute(r.modal, c.L, method, state, r.limits);
  return r;
}

void expect_feasible(const Case& c, const Computed& r, LimitsMethod method) {
  const MatrixX& Q = r.modal.Q();
  const VectorX& m = r.modal.m();
  const ModalLimits<Dynamic>& b = r.limits;
  VectorX hi = c.L.tau_max - c.n, lo = c.L.tau_min - c.n;
  if (method != LimitsMethod::Orthant) {  // symmetric methods use the symmetric part
    hi = hi.cwiseMin(-lo);
    lo = -hi;
  }
  const double limit = 1.0 + kRelTol;
  EXPECT_LE(box_image_ratio(Q, -b.dq_max, b.dq_max, -c.L.dq_max, c.L.dq_max), limit);
  EXPECT_LE(box_image_ratio(Q, b.ddq_min, b.ddq_max, -c.L.ddq_max, c.L.ddq_max), limit);
  EXPECT_LE(box_image_ratio(Q * m.asDiagonal(), b.ddq_min, b.ddq_max, lo, hi), limit);
  EXPECT_LE(box_image_ratio(Q, -b.dddq_max, b.dddq_max, -c.L.dddq_max, c.L.dddq_max), limit);
  const VectorX a = b.ddq_max.cwiseMax(-b.ddq_min);
  const VectorX rate = (Q * m.asDiagonal()).cwiseAbs() * b.dddq_max + (c.Mdot * Q).cwiseAbs() * a;
  EXPECT_LE(rate.cwiseQuotient(c.L.dtau_max).maxCoeff(), limit);
  EXPECT_TRUE((b.dq_max.array() > 0).all() && (b.dddq_max.array() > 0).all());
  EXPECT_TRUE((b.ddq_max.array() >= 0).all() && (b.ddq_min.array() <= 0).all());
  EXPECT_TRUE(((b.ddq_max - b.ddq_min).array() > 0).all());
}

TEST(ModalLimits, EveryBoxMapsInsideEveryJointBox) {
  std::mt19937 rng(options().seed);
  for (int trial = 0; trial < options().count; ++trial) {
    const int dofs = 1 + trial % 10;
    const Case c = random_case(rng, dofs);
    for (LimitsMethod method : {LimitsMethod::Conservative, LimitsMethod::Optimized, LimitsMethod::Orthant}) {
      const Computed r = compute(c, method);
      ASSERT_TRUE(r.error.ok()) << to_string(method) << ": " << message(r.error) << " trial " << trial;
      expect_feasible(c, r, method);
    }
  }
}

/// Largest k with every vertex of the box k L inside the joint box: Alg. 1 with the
/// ratio fixed (docs/modal_limits.md), by enumerating all 2^n vertices.
double brute_force_scale(const MatrixX& P, const VectorX& L, const VectorX& c) {
  const int n = int(L.size());
  double k = 1.0;
  for (long s = 0; s < (1L << n); ++s) {
    VectorX v(n);
    for (int i = 0; i < n; ++i) v[i] = ((s >> i) & 1) ? L[i] : -L[i];
    const VectorX image = P * v;
    for (int j = 0; j < P.rows(); ++j) k = std::min(k, c[j] / std::abs(image[j]));
  }
  return k;
}

TEST(ModalLimits, ConservativeEqualsVertexEnumeration) {
  std::mt19937 rng(options().seed + 1);
  const int count = std::max(1, options().count / 10);
  for (int trial = 0; trial < count; ++trial) {
    const int dofs = 1 + trial % 10;
    const Case c = random_case(rng, dofs);
    const Computed r = compute(c, LimitsMethod::Conservative);
    ASSERT_TRUE(r.error.ok()) << message(r.error);
    const MatrixX& Q = r.modal.Q();
    const MatrixX QM = Q * r.modal.m().asDiagonal();
    const VectorX ctau = (c.L.tau_max - c.n).cwiseMin(c.n - c.L.tau_min);
    const double k_v = brute_force_scale(Q, c.L.dq_max, c.L.dq_max);
    const double k_a = std::min(brute_force_scale(Q, c.L.ddq_max, c.L.ddq_max),
                                brute_force_scale(QM, c.L.ddq_max, ctau));
    const VectorX rate_left = c.L.dtau_max - (c.Mdot * Q).cwiseAbs() * (k_a * c.L.ddq_max);
    const double k_j = std::min(brute_force_scale(Q, c.L.dddq_max, c.L.dddq_max),
                                brute_force_scale(QM, c.L.dddq_max, rate_left));
    EXPECT_NEAR(r.limits.dq_max.cwiseQuotient(c.L.dq_max).maxCoeff(), k_v, 1e-12 * k_v);
    EXPECT_NEAR(r.limits.ddq_max.cwiseQuotient(c.L.ddq_max).maxCoeff(), k_a, 1e-12 * k_a);
    EXPECT_NEAR(r.limits.dddq_max.cwiseQuotient(c.L.dddq_max).maxCoeff(), k_j, 1e-12 * k_j);
    EXPECT_EQ(r.limits.iterations, 0);
  }
}

double log_volume(const VectorX& lower, const VectorX& upper) { return (upper - lower).array().log().sum(); }

TEST(ModalLimits, OptimizedAndOrthantAreAtLeastConservative) {
  std::mt19937 rng(options().seed + 2);
  for (int trial = 0; trial < options().count; ++trial) {
    const int dofs = 1 + trial % 10;
    Case c = random_case(rng, dofs);
    c.ddq.setZero();  // the orthant box keeps no extra room: it contains the symmetric one
    const Computed cons = compute(c, LimitsMethod::Conservative);
    const Computed opt = compute(c, LimitsMethod::Optimized);
    const Computed orth = compute(c, LimitsMethod::Orthant);
    ASSERT_TRUE(cons.error.ok() && opt.error.ok() && orth.error.ok())
        << message(cons.error) << " / " << message(opt.error) << " / " << message(orth.error);
    EXPECT_GE(opt.limits.dq_max.array().log().sum(), cons.limits.dq_max.array().log().sum() - 1e-12);
    const double v_cons = log_volume(cons.limits.ddq_min, cons.limits.ddq_max);
    const double v_opt = log_volume(opt.limits.ddq_min, opt.limits.ddq_max);
    EXPECT_GE(v_opt, v_cons - 1e-12);
    // The braking half of the orthant box against the braking half of the symmetric box.
    const double half_orth = (orth.limits.ddq_max - orth.limits.ddq_min).array().log().sum();
    EXPECT_GE(half_orth, opt.limits.ddq_max.array().log().sum() - 1e-9);
    EXPECT_GT(opt.limits.iterations, 0);
    EXPECT_LE(opt.limits.iterations, 3 * MaxVolumeSettings{}.max_iterations);
    EXPECT_TRUE(cons.limits.converged && opt.limits.converged && orth.limits.converged) << "trial " << trial;
  }
}

TEST(ModalLimits, CutShortSolvesReportNotConvergedAndStayFeasible) {
  // Two interior-point iterations cannot certify the gap: the limits say so, and every
  // box is still inside the joint limits (each iterate is strictly feasible).
  std::mt19937 rng(options().seed + 9);
  MaxVolumeSettings cut;
  cut.max_iterations = 2;
  for (int trial = 0; trial < 200; ++trial) {
    const Case c = random_case(rng, 2 + trial % 8);
    for (LimitsMethod method : {LimitsMethod::Optimized, LimitsMethod::Orthant}) {
      const Computed full = compute(c, method);
      const Computed r = compute(c, method, cut);
      ASSERT_TRUE(r.error.ok()) << message(r.error);
      EXPECT_FALSE(r.limits.converged) << "trial " << trial;
      EXPECT_TRUE(full.limits.converged) << "trial " << trial;
      expect_feasible(c, r, method);
      if (method == LimitsMethod::Optimized)  // (the orthant's objective is its braking half only)
        EXPECT_LE(log_volume(r.limits.ddq_min, r.limits.ddq_max),
                  log_volume(full.limits.ddq_min, full.limits.ddq_max) + 1e-9);
    }
  }
}

TEST(ModalLimits, OrthantBrakesAgainstTheModalVelocity) {
  std::mt19937 rng(options().seed + 3);
  for (int trial = 0; trial < 200; ++trial) {
    const Case c = random_case(rng, 7);
    const Computed r = compute(c, LimitsMethod::Orthant);
    ASSERT_TRUE(r.error.ok());
    const VectorX dq_Q = r.modal.Q().transpose() * c.dq;
    const VectorX ddq_Q = r.modal.Q().transpose() * c.ddq;
    for (int i = 0; i < 7; ++i) {
      // Full authority against the velocity; towards it only the current acceleration.
      const double against = dq_Q[i] > 0 ? -r.limits.ddq_min[i] : r.limits.ddq_max[i];
      const double towards = dq_Q[i] > 0 ? r.limits.ddq_max[i] : -r.limits.ddq_min[i];
      EXPECT_GT(against, 0.0);
      EXPECT_NEAR(towards, std::max(0.0, dq_Q[i] > 0 ? ddq_Q[i] : -ddq_Q[i]), 1e-14);
    }
  }
}

TEST(ModalLimits, FixedSizeEqualsDynamic) {
  std::mt19937 rng(options().seed + 4);
  for (int trial = 0; trial < 100; ++trial) {
    const Case c = random_case(rng, 7);
    for (LimitsMethod method : {LimitsMethod::Conservative, LimitsMethod::Optimized, LimitsMethod::Orthant}) {
      const Computed dyn = compute(c, method);
      ModalDecomposition<7> modal;
      ASSERT_TRUE(modal.compute(Matrix<7>(c.M)).ok());
      const JointLimits<7> L(c.L);
      LimitsState<7> state;
      state.Mdot = c.Mdot; state.dq = c.dq; state.ddq = c.ddq; state.n = c.n;
      ModalLimitsCalculator<7> calc;
      ModalLimits<7> out;
      ASSERT_TRUE(calc.compute(modal, L, method, state, out).ok());
      // Rounding differs between the two instantiations; both stop on a duality gap of
      // 1e-12 where the iteration reaches it (a numerical stall near the boundary exits
      // earlier with a feasible box), and the jerk box inherits the acceleration box's
      // difference through the Mdot rows.
      EXPECT_NEAR(log_volume(out.ddq_min, out.ddq_max), log_volume(dyn.limits.ddq_min, dyn.limits.ddq_max), 1e-9);
      EXPECT_NEAR(out.dddq_max.array().log().sum(), dyn.limits.dddq_max.array().log().sum(), 1e-9);
      EXPECT_LT((out.ddq_max - dyn.limits.ddq_max).norm(), 1e-6 * dyn.limits.ddq_max.norm());
      EXPECT_LT((out.dddq_max - dyn.limits.dddq_max).norm(), 1e-6 * dyn.limits.dddq_max.norm());
    }
  }
}

TEST(ModalLimits, FitScalesGivenBoxesIntoTheRowsAndKeepsThoseThatFit) {
  std::mt19937 rng(options().seed + 7);
  const int count = std::max(1, options().count / 10);
  for (int trial = 0; trial < count; ++trial) {
    const int dofs = 1 + trial % 7;
    const Case c = random_case(rng, dofs);
    const Computed optimized = compute(c, LimitsMethod::Optimized);
    ASSERT_TRUE(optimized.error.ok()) << message(optimized.error);
    LimitsState<Dynamic> state(dofs);
    state.Mdot = c.Mdot;
    state.n = c.n;
    ModalLimitsCalculator<Dynamic> calc(dofs);
    // A box that holds here is kept as it is.
    ModalLimits<Dynamic> out(dofs);
    double k[3];
    ASSERT_TRUE(calc.fit(optimized.modal, c.L, state, optimized.limits, out, k).ok());
    for (double ki : k) EXPECT_NEAR(ki, 1.0, 1e-9);
    EXPECT_LT((out.dq_max - optimized.limits.dq_max).norm(), 1e-9 * optimized.limits.dq_max.norm());
    // Three times too large: scaled down to the rows' boundary, along its own direction.
    ModalLimits<Dynamic> large = optimized.limits;
    large.dq_max *= 3.0;
    large.ddq_max *= 3.0;
    large.dddq_max *= 3.0;
    ASSERT_TRUE(calc.fit(optimized.modal, c.L, state, large, out, k).ok());
    EXPECT_LE(k[0], 1.0 / 3.0 + 1e-9);
    EXPECT_LE(k[1], 1.0 / 3.0 + 1e-9);
    EXPECT_LT((out.dq_max - k[0] * large.dq_max).norm(), 1e-12 * large.dq_max.norm());
    EXPECT_LT((out.ddq_max - k[1] * large.ddq_max).norm(), 1e-12 * large.ddq_max.norm());
    Computed fitted{optimized.modal, out, {}};
    fitted.limits.ddq_min = -out.ddq_max;
    expect_feasible(c, fitted, LimitsMethod::Conservative);
    // At least one row binds: 1 % more would not fit.
    const MatrixX absQ = optimized.modal.Q().cwiseAbs();
    EXPECT_GT((absQ * (1.01 * out.dq_max)).cwiseQuotient(c.L.dq_max).maxCoeff(), 1.0);
  }
}

TEST(ModalLimits, FitRefusesABoxThatIsNotPositive) {
  std::mt19937 rng(options().seed);
  const Case c = random_case(rng, 3);
  const Computed r = compute(c, LimitsMethod::Conservative);
  LimitsState<Dynamic> state(3);
  ModalLimits<Dynamic> given = r.limits, out(3);
  given.ddq_max[1] = 0.0;
  ModalLimitsCalculator<Dynamic> calc(3);
  double k[3];
  const InputError e = calc.fit(r.modal, c.L, state, given, out, k);
  EXPECT_EQ(e.code, Result::ErrorNumerical);
  EXPECT_EQ(e.field, Field::ddq_max);
  EXPECT_EQ(e.index, 1);
}

}  // namespace
}  // namespace modalbrake::test
