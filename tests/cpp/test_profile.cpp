// Random-invariant tests of the per-mode braking profile (profile.hpp): every profile
// starts at the trigger state, ends at rest, holds |a| <= max(A, |a0|) and |jerk| <= J,
// integrates to p_f, differentiates to a and jerk, is C2 at every join, and is the
// fastest of its family; plan_with_duration hits the requested time. Blend closed forms
// (docs/blends.md) are checked against the Bernstein form and numerical integration.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "modalbrake/profile.hpp"
#include "test_support.hpp"

namespace modalbrake::test {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kLimitTol = 1e-9;     // |a|, |jerk| over their limits, relative
constexpr double kRestTol = 1e-9;      // |v| after t_f [rad/s]
constexpr double kIntegralTol = 1e-7;  // p_f against Simpson, relative to the integral of |v|
constexpr double kTiny = 1e-290;       // absolute floor: denormal inputs lose their digits

struct State {
  double p, v, a, j;
};

State at(const ModalProfile& prof, double t) {
  State s{};
  prof.at(t, s.p, s.v, s.a, s.j);
  return s;
}

State eval(const BezierBlend& b, double t) {
  State s{};
  b.evaluate(t, s.p, s.v, s.a, s.j);
  return s;
}

std::string describe(double v0, double a0, double A, double J) {
  std::ostringstream os;
  os.precision(17);
  os << "v0=" << v0 << " a0=" << a0 << " A=" << A << " J=" << J;
  return os.str();
}

/// Composite Simpson of v over [t0, t1] with n (even) intervals.
double simpson_v(const ModalProfile& prof, double t0, double t1, int n, double* abs_integral) {
  const double dt = (t1 - t0) / n;
  double sum = 0.0, abs_sum = 0.0;
  for (int k = 0; k <= n; ++k) {
    const double w = (k == 0 || k == n) ? 1.0 : (k % 2 ? 4.0 : 2.0);
    const double v = at(prof, t0 + k * dt).v;
    sum += w * v;
    abs_sum += w * std::abs(v);
  }
  if (abs_integral) *abs_integral += abs_sum * dt / 3.0;
  return sum * dt / 3.0;
}

/// t_f of the family member with signed slope a_b, or +inf if its line would be negative
/// (beyond rounding).
double family_stop_time(double v0, double a0, double a_b, double J) {
  if (a_b == 0.0) return std::numeric_limits<double>::infinity();
  const double c = 1.5 / J, T1 = c * std::abs(a_b - a0), T2 = c * std::abs(a_b);
  const double v1 = v0 + 0.5 * (a0 + a_b) * T1;
  const double L = -(v1 + 0.5 * a_b * T2) / a_b;
  return L >= -1e-9 * (T1 + T2) ? T1 + std::max(0.0, L) + T2 : std::numeric_limits<double>::infinity();
}

/// Every invariant of one profile planned from (v0, a0) with limits (A, J).
void check_profile(const ModalProfile& prof, double v0, double a0, double A, double J, const std::string& what) {
  SCOPED_TRACE(what);
  const double amax = std::max(A, std::abs(a0));
  // Structure.
  ASSERT_TRUE(std::isfinite(prof.t_f) && std::isfinite(prof.p_f) && std::isfinite(prof.a_b));
  EXPECT_GE(prof.t1, 0.0);
  EXPECT_GE(prof.t2, prof.t1);
  EXPECT_GE(prof.t_f, prof.t2);
  EXPECT_LE(std::abs(prof.a_b), A * (1.0 + kLimitTol));
  EXPECT_EQ(prof.v0, v0);
  EXPECT_EQ(prof.a0, a0);

  // Trigger state, exactly.
  const State s0 = at(prof, 0.0);
  EXPECT_EQ(s0.p, 0.0);
  EXPECT_EQ(s0.v, v0);
  EXPECT_EQ(s0.a, a0);
  EXPECT_EQ(s0.j, 0.0);
  if (prof.t1 > 0.0) {  // the first blend itself starts there too (C2 at the trigger)
    const State b0 = eval(prof.first, 0.0);
    EXPECT_EQ(b0.v, v0);
    EXPECT_EQ(b0.a, a0);
    EXPECT_EQ(b0.j, 0.0);
  }
  if (v0 == 0.0 && a0 == 0.0) {
    EXPECT_EQ(prof.shape, ProfileShape::Rest);
    EXPECT_EQ(prof.t_f, 0.0);
    EXPECT_EQ(prof.p_f, 0.0);
  }
  // Rest after t_f.
  for (double t : {prof.t_f, prof.t_f * (1.0 + 1e-12) + 1e-300, prof.t_f + 1.0, 2.0 * prof.t_f + 10.0}) {
    const State s = at(prof, t);
    EXPECT_LE(std::abs(s.v), kRestTol);
    EXPECT_EQ(s.a, 0.0);
    EXPECT_EQ(s.j, 0.0);
    EXPECT_EQ(s.p, prof.p_f);
  }
  if (prof.t_f == 0.0) return;

  // Scale of the rounding in v: terms of size |v0| and amax * t_f are summed.
  const double vscale = std::abs(v0) + amax * prof.t_f;
  const double sigma = v0 > 0.0 || (v0 == 0.0 && a0 > 0.0) ? 1.0 : -1.0;

  // Limits on a dense grid; no undershoot when the shape is Brake.
  const int n_grid = 4000;
  for (int k = 0; k <= n_grid; ++k) {
    const State s = at(prof, prof.t_f * k / n_grid);
    ASSERT_TRUE(std::isfinite(s.p) && std::isfinite(s.v) && std::isfinite(s.a) && std::isfinite(s.j));
    EXPECT_LE(std::abs(s.a), amax * (1.0 + kLimitTol)) << "t=" << prof.t_f * k / n_grid;
    EXPECT_LE(std::abs(s.j), J * (1.0 + kLimitTol)) << "t=" << prof.t_f * k / n_grid;
    if (prof.shape == ProfileShape::Brake) EXPECT_GE(sigma * s.v, -1e-12 * vscale) << "t=" << prof.t_f * k / n_grid;
  }

  // Segments [0, t1], [t1, t2], [t2, t_f]: Simpson per segment (each is a polynomial).
  const double bounds[4] = {0.0, prof.t1, prof.t2, prof.t_f};
  const double p_at[4] = {0.0, prof.p1, prof.p2, prof.p_f};
  double integral = 0.0, abs_integral = 0.0;
  for (int seg = 0; seg < 3; ++seg) {
    const double ta = bounds[seg], tb = bounds[seg + 1];
    if (!(tb > ta)) continue;
    integral += simpson_v(prof, ta, tb, 400, &abs_integral);
    EXPECT_NEAR(at(prof, ta).p, p_at[seg], 1e-12 * (std::abs(p_at[seg]) + vscale * prof.t_f));
  }
  EXPECT_NEAR(prof.p_f, integral, kIntegralTol * abs_integral + 1e-300) << "integral of |v| " << abs_integral;

  // Central differences inside each segment long enough to resolve: d/dt p = v,
  // d/dt v = a, d/dt a = jerk. Tolerance = truncation bound + rounding bound.
  for (int seg = 0; seg < 3; ++seg) {
    const double ta = bounds[seg], tb = bounds[seg + 1], d = tb - ta;
    if (!(d > 1e-6 * prof.t_f)) continue;
    const double dt = 1e-4 * d;
    // Truncation dt^2/6 |f'''|: in a blend of duration T with |da| <= 2 amax, |p'''| <= J,
    // |v'''| = |dj/dt| <= 6 |da| / T^2, |a'''| = |d^2j/dt^2| <= 12 |da| / T^3 (zero on the
    // line). Rounding: a few eps of the summed magnitudes (including the absolute time,
    // eps t_f, times the derivative), divided by dt.
    const double tol_v = dt * dt * J / 6.0 + 8.0 * kEps * (std::abs(prof.p_f) + vscale * prof.t_f) / dt;
    const double tol_a = dt * dt * 2.0 * amax / (d * d) + 8.0 * kEps * vscale / dt;
    const double tol_j = dt * dt * 4.0 * amax / (d * d * d) + 8.0 * kEps * (amax + J * prof.t_f) / dt;
    for (int k = 1; k < 20; ++k) {
      const double t = ta + d * (0.01 + 0.98 * k / 20.0);
      const State m = at(prof, t - dt), c = at(prof, t), p = at(prof, t + dt);
      EXPECT_NEAR((p.p - m.p) / (2 * dt), c.v, tol_v + kTiny) << "seg " << seg << " t=" << t;
      EXPECT_NEAR((p.v - m.v) / (2 * dt), c.a, tol_a + kTiny) << "seg " << seg << " t=" << t;
      EXPECT_NEAR((p.a - m.a) / (2 * dt), c.j, tol_j + kTiny) << "seg " << seg << " t=" << t;
    }
  }

  // G2 (C2 in v) at the joins, from the segments themselves: the end of each segment
  // equals the start of the next (p, v, a, jerk). Built structurally, so a blend shorter
  // than the time resolution at t (e.g. 1e-16 s at t = 1e6 s) is still checked.
  const double tol_p = 1e-12 * (std::abs(prof.p_f) + vscale * prof.t_f);
  auto expect_join = [&](const State& left, const State& right, const char* where) {
    EXPECT_NEAR(left.p, right.p, tol_p) << where;
    EXPECT_NEAR(left.v, right.v, 1e-12 * vscale) << where;
    EXPECT_NEAR(left.a, right.a, 1e-12 * amax) << where;
    EXPECT_NEAR(left.j, right.j, 1e-12 * J) << where;
  };
  const double L = prof.t2 - prof.t1;
  const State rest{prof.p_f, 0.0, 0.0, 0.0};
  const State line_start{prof.p1, prof.v1, prof.a_b, 0.0};
  const State line_end{prof.p1 + L * (prof.v1 + 0.5 * prof.a_b * L), prof.v1 + prof.a_b * L, prof.a_b, 0.0};
  const State last_start{prof.p2, prof.last.v_start, prof.last.a_in, 0.0};
  State last_end = eval(prof.last, prof.last.t_end());
  last_end.p += prof.p2;
  if (prof.last.t_end() > prof.t2)  // the final blend is resolvable in time at t2
    expect_join(eval(prof.last, prof.t2), State{0.0, last_start.v, last_start.a, 0.0}, "last blend start");
  const State after_first = L > 0.0 ? line_start : last_start;
  expect_join(eval(prof.first, prof.first.t_end()), after_first, "t1");
  if (L > 0.0) expect_join(line_end, last_start, "t2");
  expect_join(last_end, rest, "t_f");
  // at() takes the segment on the right at a join.
  if (prof.t1 < prof.t_f) expect_join(at(prof, prof.t1), after_first, "at(t1)");
  if (prof.t2 < prof.t_f) expect_join(at(prof, prof.t2), last_start, "at(t2)");
  // Blend durations are the shortest the jerk limit allows.
  EXPECT_NEAR(prof.first.duration(), BezierBlend::min_duration(a0, prof.a_b, J), 1e-15 * prof.t_f);
  EXPECT_NEAR(prof.last.duration(), BezierBlend::min_duration(prof.a_b, 0.0, J), 1e-15 * prof.t_f);
}

/// Random (v0, a0, A, J): A, J/A log-uniform around Panda-like modal values; v0 sometimes
/// in the low-speed range 0.75 A^2 / J where the blends overlap; |a0| > A in 20 %.
struct Draw {
  double v0, a0, A, J;
};

Draw random_draw(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Draw d{};
  d.A = std::exp(std::log(0.5) + u(rng) * std::log(100.0));        // [0.5, 50] rad/s^2
  d.J = d.A * std::exp(std::log(5.0) + u(rng) * std::log(2000.0));  // J/A in [5, 1e4] 1/s
  const double sign = u(rng) < 0.5 ? -1.0 : 1.0;
  const double low_speed = 0.75 * d.A * d.A / d.J;
  const double r = u(rng);
  if (r < 0.05) d.v0 = 0.0;
  else if (r < 0.45) d.v0 = sign * 3.0 * low_speed * u(rng);
  else d.v0 = sign * 3.0 * u(rng);
  d.a0 = u(rng) < 0.8 ? d.A * (2.0 * u(rng) - 1.0) : (u(rng) < 0.5 ? -1.0 : 1.0) * d.A * (1.0 + 0.5 * u(rng));
  return d;
}

TEST(ProfileBlend, ClosedFormsMatchBernsteinFormAndNumerics) {
  std::mt19937 rng(options().seed + 20);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int count = std::max(1, options().count / 10);
  for (int trial = 0; trial < count; ++trial) {
    BezierBlend b{u(rng), std::exp(3.0 * u(rng)) * 0.01, 3.0 * u(rng), 20.0 * u(rng), 20.0 * u(rng)};
    const double T = b.duration(), da = b.a_out - b.a_in;
    const double vscale = std::abs(b.v_start) + (std::abs(b.a_in) + std::abs(b.a_out)) * T;
    double tk[6], vk[6];
    b.control_points(tk, vk);
    // Control points: evenly spaced in time, first three on the incoming line, last
    // three on the outgoing line through the corner.
    for (int k = 0; k < 6; ++k) {
      EXPECT_NEAR(tk[k], b.t_start + 0.2 * T * k, 1e-14);
      const double line = b.v_corner() + (k < 3 ? b.a_in : b.a_out) * (tk[k] - b.t_corner());
      EXPECT_NEAR(vk[k], line, 1e-13 * vscale);
    }
    EXPECT_NEAR(vk[0], b.v_start, 1e-14 * vscale);
    // Explicit quintic equals the Bernstein sum at every s (t(s) linear).
    double simpson = 0.0, max_jerk_fd = 0.0;
    const int n = 400;
    for (int i = 0; i <= n; ++i) {
      const double s = double(i) / n, r = 1.0 - s;
      const double B[6] = {r * r * r * r * r,     5 * s * r * r * r * r, 10 * s * s * r * r * r,
                           10 * s * s * s * r * r, 5 * s * s * s * s * r, s * s * s * s * s};
      double t_b = 0.0, v_b = 0.0;
      for (int k = 0; k < 6; ++k) t_b += B[k] * tk[k], v_b += B[k] * vk[k];
      EXPECT_NEAR(t_b, b.t_start + T * s, 1e-13 * (1.0 + T));
      const State e = eval(b, b.t_start + T * s);
      EXPECT_NEAR(e.v, v_b, 1e-12 * vscale) << "s=" << s;
      simpson += ((i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0)) * e.v;
      if (i > 0 && i < n) {
        const double dt = 1e-5 * T;
        const double fd = (eval(b, b.t_start + T * s + dt).a - eval(b, b.t_start + T * s - dt).a) / (2 * dt);
        max_jerk_fd = std::max(max_jerk_fd, std::abs(fd));
        EXPECT_NEAR(fd, e.j, 1e-6 * std::abs(da) / T + 1e-9);
      }
    }
    simpson *= T / n / 3.0;
    // Peak jerk 1.5 |da| / T, at the corner, zero at both ends.
    EXPECT_NEAR(b.peak_jerk(), 1.5 * std::abs(da) / T, 1e-13 * std::abs(da) / T);
    EXPECT_NEAR(max_jerk_fd, b.peak_jerk(), 1e-6 * b.peak_jerk() + 1e-9);
    EXPECT_NEAR(std::abs(eval(b, b.t_corner()).j), b.peak_jerk(), 1e-12 * b.peak_jerk());
    EXPECT_EQ(eval(b, b.t_start).j, 0.0);
    EXPECT_NEAR(eval(b, b.t_end()).j, 0.0, 1e-12 * b.peak_jerk());
    // End slopes and velocities (G2 with both lines).
    EXPECT_EQ(eval(b, b.t_start).a, b.a_in);
    EXPECT_NEAR(eval(b, b.t_end()).a, b.a_out, 1e-14 * (std::abs(b.a_in) + std::abs(b.a_out)));
    EXPECT_NEAR(eval(b, b.t_end()).v, b.v_end(), 1e-14 * vscale);
    EXPECT_NEAR(b.v_end(), b.v_corner() + b.a_out * b.h, 1e-14 * vscale);
    // Corner deviation (3/16) h da.
    EXPECT_NEAR(eval(b, b.t_corner()).v - b.v_corner(), 0.1875 * b.h * da, 1e-13 * vscale);
    EXPECT_NEAR(b.corner_deviation(), 0.1875 * b.h * da, 1e-15 * vscale);
    // Displacement 2 h v_c + (3/5) h^2 da = T mean(ordinates) = Simpson = evaluate(t_end).p.
    const double disp = 2.0 * b.h * b.v_corner() + 0.6 * b.h * b.h * da;
    const double mean = (vk[0] + vk[1] + vk[2] + vk[3] + vk[4] + vk[5]) / 6.0;
    EXPECT_NEAR(b.displacement(), disp, 1e-14 * vscale * T);
    EXPECT_NEAR(T * mean, disp, 1e-13 * vscale * T);
    EXPECT_NEAR(simpson, disp, 1e-10 * vscale * T);
    EXPECT_NEAR(eval(b, b.t_end()).p, disp, 1e-13 * vscale * T);
    // The minimum duration for a jerk limit gives peak jerk exactly J.
    const double J = 100.0 + 1e4 * (1.0 + u(rng));
    BezierBlend bj = b;
    bj.h = 0.5 * BezierBlend::min_duration(b.a_in, b.a_out, J);
    EXPECT_NEAR(bj.peak_jerk(), J, 1e-12 * J);
  }
}

TEST(ProfileFastest, RandomStatesHoldLimitsAndStop) {
  std::mt19937 rng(options().seed + 21);
  int shapes[3] = {0, 0, 0};
  for (int trial = 0; trial < options().count; ++trial) {
    const Draw d = random_draw(rng);
    ModalProfile prof;
    ASSERT_TRUE(plan_fastest(d.v0, d.a0, d.A, d.J, prof));
    check_profile(prof, d.v0, d.a0, d.A, d.J, "trial " + std::to_string(trial) + " " + describe(d.v0, d.a0, d.A, d.J));
    ++shapes[int(prof.shape)];
    if (HasFatalFailure() || HasFailure()) return;
  }
  // The draw reaches both non-trivial shapes.
  EXPECT_GT(shapes[int(ProfileShape::Brake)], 0);
  EXPECT_GT(shapes[int(ProfileShape::Reversal)], 0);
}

TEST(ProfileFastest, ShapeFollowsTheCaseAnalysisAndMainCaseDoesNotUndershoot) {
  std::mt19937 rng(options().seed + 22);
  for (int trial = 0; trial < options().count; ++trial) {
    const Draw d = random_draw(rng);
    ModalProfile prof;
    ASSERT_TRUE(plan_fastest(d.v0, d.a0, d.A, d.J, prof));
    const double sigma = d.v0 > 0.0 || (d.v0 == 0.0 && d.a0 > 0.0) ? 1.0 : -1.0;
    const double W = std::abs(d.v0) - 0.75 * d.a0 * d.a0 / d.J;
    // Reversal exactly when a0 opposes the motion and the ramp a0 -> 0 overshoots.
    const bool reversal = sigma * d.a0 < 0.0 && W < 0.0;
    EXPECT_EQ(prof.shape, reversal ? ProfileShape::Reversal : ProfileShape::Brake) << describe(d.v0, d.a0, d.A, d.J);
    // Brake: a_b against the motion; Reversal: along it.
    EXPECT_EQ(sigma * prof.a_b < 0.0, !reversal);
    // Stop along the motion: v never changes sign (also checked on a grid in check_profile).
    if (!reversal) {
      for (int k = 0; k <= 1000; ++k) {
        const State s = at(prof, prof.t_f * k / 1000.0);
        ASSERT_GE(sigma * s.v, -1e-12 * (std::abs(d.v0) + d.A * prof.t_f)) << describe(d.v0, d.a0, d.A, d.J);
      }
    }
  }
}

TEST(ProfileFastest, IsTheFastestOfItsFamily) {
  std::mt19937 rng(options().seed + 23);
  const int count = std::max(1, options().count / 10);
  for (int trial = 0; trial < count; ++trial) {
    const Draw d = random_draw(rng);
    ModalProfile prof;
    ASSERT_TRUE(plan_fastest(d.v0, d.a0, d.A, d.J, prof));
    if (prof.shape == ProfileShape::Rest) continue;
    // Its own t_f agrees with the family formula.
    EXPECT_NEAR(family_stop_time(d.v0, d.a0, prof.a_b, d.J), prof.t_f, 1e-9 * prof.t_f)
        << describe(d.v0, d.a0, d.A, d.J);
    double best = std::numeric_limits<double>::infinity();
    const int n = 4000;
    for (int k = -n; k <= n; ++k) best = std::min(best, family_stop_time(d.v0, d.a0, d.A * k / n, d.J));
    EXPECT_LE(prof.t_f, best * (1.0 + 1e-12)) << describe(d.v0, d.a0, d.A, d.J);
  }
}

TEST(ProfileFastest, EdgeCases) {
  const double A = 10.0, J = 5000.0, low = 0.75 * A * A / J;  // low = 0.015 rad/s
  struct Edge {
    const char* name;
    double v0, a0, A, J;
  };
  const Edge edges[] = {
      {"rest", 0.0, 0.0, A, J},
      {"v0=0, a0=+A/2", 0.0, 0.5 * A, A, J},
      {"v0=0, a0=-A", 0.0, -A, A, J},
      {"v0=0, a0=1.3A", 0.0, 1.3 * A, A, J},
      {"tiny v0", 1e-12, 0.0, A, J},
      {"tiny negative v0", -1e-12, 0.0, A, J},
      {"denormal v0", 1e-310, 0.0, A, J},
      {"tiny v0, a0=-A", 1e-6, -A, A, J},
      {"tiny negative v0, a0=+A", -1e-6, A, A, J},
      {"v0 = 0.75 A^2/J, a0=-A (single ramp to rest)", low, -A, A, J},
      {"v0 just below 0.75 A^2/J, a0=-A", low * (1 - 1e-9), -A, A, J},
      {"v0 just above 0.75 A^2/J, a0=-A", low * (1 + 1e-9), -A, A, J},
      {"a0=-A, large v0 (no first blend)", 2.0, -A, A, J},
      {"a0=-1.5A, large v0 (ease deceleration)", 2.0, -1.5 * A, A, J},
      {"a0=-1.5A, small v0 (reversal beyond A)", 0.5 * low, -1.5 * A, A, J},
      {"a0=+A accelerating away", 2.0, A, A, J},
      {"a0=+1.5A accelerating away", -2.0, -1.5 * A, A, J},
      {"accelerating away at tiny v0", 1e-9, 1.5 * A, A, J},
      {"huge J", 2.0, 0.3 * A, A, 1e12},
      {"huge J, a0=-A, tiny v0", 1e-9, -A, A, 1e12},
      {"tiny J", 2.0, 0.3 * A, A, 1e-2},
      {"tiny J, a0=-A", 2.0, -A, A, 1e-2},
      {"huge v0", -1e3, 0.0, A, J},
      {"tiny A", 1.0, 0.0, 1e-6, J},
  };
  for (const Edge& e : edges) {
    ModalProfile prof;
    ASSERT_TRUE(plan_fastest(e.v0, e.a0, e.A, e.J, prof)) << e.name;
    check_profile(prof, e.v0, e.a0, e.A, e.J, std::string(e.name) + " " + describe(e.v0, e.a0, e.A, e.J));
    // Stretching each to 3x its stop time stays valid too.
    ModalProfile slow;
    ASSERT_TRUE(plan_with_duration(e.v0, e.a0, e.A, e.J, 3.0 * prof.t_f + (prof.t_f == 0.0 ? 1.0 : 0.0), slow));
    check_profile(slow, e.v0, e.a0, e.A, e.J, std::string(e.name) + " stretched");
    if (prof.shape != ProfileShape::Rest) EXPECT_NEAR(slow.t_f, 3.0 * prof.t_f, 1e-9 * prof.t_f) << e.name;
  }
  // Rest stays rest, also when asked for a duration.
  ModalProfile r;
  ASSERT_TRUE(plan_with_duration(0.0, 0.0, A, J, 5.0, r));
  EXPECT_EQ(r.t_f, 0.0);
  EXPECT_EQ(at(r, 2.0).v, 0.0);
  // The single-ramp boundary: the first blend ends at rest (zero line, zero braking).
  ModalProfile ramp;
  ASSERT_TRUE(plan_fastest(low, -A, A, J, ramp));
  EXPECT_NEAR(ramp.t_f, 1.5 * A / J, 1e-12);
  // Low speed: the line shrinks to zero and |a_b| < A.
  ModalProfile peak;
  ASSERT_TRUE(plan_fastest(0.5 * low, 0.0, A, J, peak));
  EXPECT_EQ(peak.shape, ProfileShape::Brake);
  EXPECT_LT(std::abs(peak.a_b), A);
  EXPECT_NEAR(peak.t2, peak.t1, 1e-15);
  // Without a first blend (a0 = a_b) the line starts at the trigger.
  ModalProfile line;
  ASSERT_TRUE(plan_fastest(2.0, -A, A, J, line));
  EXPECT_EQ(line.t1, 0.0);
  EXPECT_NEAR(line.t_f, 2.0 / A + 0.75 * A / J, 1e-12);
}

TEST(ProfileFastest, RejectsInvalidInput) {
  ModalProfile prof;
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(plan_fastest(nan, 0.0, 1.0, 1.0, prof));
  EXPECT_FALSE(plan_fastest(1.0, inf, 1.0, 1.0, prof));
  EXPECT_FALSE(plan_fastest(1.0, 0.0, 0.0, 1.0, prof));
  EXPECT_FALSE(plan_fastest(1.0, 0.0, 1.0, -1.0, prof));
  EXPECT_FALSE(plan_fastest(1.0, 0.0, 1.0, inf, prof));
  EXPECT_EQ(prof.t_f, 0.0);
  EXPECT_FALSE(plan_with_duration(1.0, 0.0, 1.0, 1.0, nan, prof));
  EXPECT_FALSE(plan_with_duration(1.0, 0.0, 1.0, 1.0, inf, prof));
  EXPECT_FALSE(plan_with_duration(1.0, 0.0, -1.0, 1.0, 1.0, prof));
}

TEST(ProfileDuration, HitsTheRequestedTimeWithinLimits) {
  std::mt19937 rng(options().seed + 24);
  const int count = std::max(1, options().count / 4);
  for (int trial = 0; trial < count; ++trial) {
    const Draw d = random_draw(rng);
    ModalProfile fast;
    ASSERT_TRUE(plan_fastest(d.v0, d.a0, d.A, d.J, fast));
    if (fast.shape == ProfileShape::Rest) continue;
    const std::string what = "trial " + std::to_string(trial) + " " + describe(d.v0, d.a0, d.A, d.J);
    // Shorter than possible: the fastest profile.
    ModalProfile shorter;
    ASSERT_TRUE(plan_with_duration(d.v0, d.a0, d.A, d.J, 0.5 * fast.t_f, shorter));
    EXPECT_EQ(shorter.t_f, fast.t_f) << what;
    EXPECT_EQ(shorter.a_b, fast.a_b) << what;
    double previous = std::abs(fast.a_b);
    for (int k = 0; k <= 8; ++k) {
      const double T = fast.t_f * (1.0 + 0.5 * k);  // [t_fast, 5 t_fast]
      ModalProfile prof;
      ASSERT_TRUE(plan_with_duration(d.v0, d.a0, d.A, d.J, T, prof));
      EXPECT_NEAR(prof.t_f, T, 1e-9 * T) << what << " k=" << k;
      EXPECT_EQ(prof.shape, fast.shape) << what;
      if (k > 0) EXPECT_LT(std::abs(prof.a_b), previous) << what << " k=" << k;  // |a_b| falls as T grows
      previous = std::abs(prof.a_b);
      check_profile(prof, d.v0, d.a0, d.A, d.J, what + " T=" + std::to_string(T));
      if (HasFailure()) return;
    }
    // Far longer still works.
    ModalProfile slow;
    ASSERT_TRUE(plan_with_duration(d.v0, d.a0, d.A, d.J, 100.0 * fast.t_f, slow));
    EXPECT_NEAR(slow.t_f, 100.0 * fast.t_f, 1e-9 * slow.t_f) << what;
  }
}

TEST(ProfileDuration, StopTimeIsMonotoneInBrakingSlope) {
  // t_f(|a_b|) of the family, scanned over the valid |a_b| in the chosen direction,
  // falls monotonically: the property synchronisation relies on.
  std::mt19937 rng(options().seed + 25);
  const int count = std::max(1, options().count / 10);
  for (int trial = 0; trial < count; ++trial) {
    const Draw d = random_draw(rng);
    ModalProfile prof;
    ASSERT_TRUE(plan_fastest(d.v0, d.a0, d.A, d.J, prof));
    if (prof.shape == ProfileShape::Rest) continue;
    const double dir = prof.a_b > 0.0 ? 1.0 : -1.0;
    double previous = std::numeric_limits<double>::infinity();
    for (int k = 1; k <= 1000; ++k) {
      const double b = std::abs(prof.a_b) * k / 1000.0;
      const double t = family_stop_time(d.v0, d.a0, dir * b, d.J);
      ASSERT_TRUE(std::isfinite(t)) << describe(d.v0, d.a0, d.A, d.J) << " b=" << b;
      EXPECT_LE(t, previous * (1.0 + 1e-12)) << describe(d.v0, d.a0, d.A, d.J) << " b=" << b;
      previous = t;
    }
  }
}

}  // namespace
}  // namespace modalbrake::test
