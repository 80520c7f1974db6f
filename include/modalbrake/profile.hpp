#pragma once
/// Braking profile of one modal coordinate (paper Sec. 3.4-3.5, eqs. 13-17; docs/blends.md):
/// the modal velocity v(t) from the trigger (t = 0, v0, a0) to rest is
///
///   first blend  [0, t1]     quintic Bezier, acceleration a0 -> a_b
///   braking line [t1, t2]    constant acceleration a_b
///   final blend  [t2, t_f]   quintic Bezier, acceleration a_b -> 0, ends at v = 0
///   rest         t >= t_f
///
/// Each blend places its six control points evenly in time around the corner
/// (docs/blends.md), so its acceleration is the smoothstep a_in + (a_out - a_in)(3s^2 - 2s^3),
/// s = (t - t_start)/T: jerk zero at both ends (the profile is C2 in v everywhere,
/// including the trigger), peak jerk 1.5 |a_out - a_in| / T in the middle. Every blend
/// here is as short as the jerk limit J allows, T = 1.5 |a_out - a_in| / J.
///
/// Which profile (signs normalised so that the motion is positive, sigma = sign(v0), or
/// sign(a0) if v0 = 0; b = |a_b|; c = 1.5 / J; K = v0 + c a0^2/2, W = v0 - c a0^2/2):
///
/// - Brake, b >= -a0 (the usual case): T1 = c (a0 + b), T2 = c b, line length
///   L = K/b - c b, t_f = c a0 + c b + K/b. L >= 0 iff b <= sqrt(K/c), and t_f falls
///   monotonically in b up to exactly that point, so the fastest is b = min(A, sqrt(K/c)):
///   the acceleration limit, or, at low speed, the largest b whose line shrinks to zero
///   length (the two blends meet). Accelerating away (a0 along the motion) is the same
///   formula: the first blend reverses the acceleration.
/// - Brake, b < -a0 (decelerating harder than b at the trigger, e.g. |a0| > A):
///   T1 = c (-a0 - b), L = W/b, t_f = -c a0 + W/b, valid iff W >= 0; fastest b = A.
/// - Reversal (a0 against the motion and W < 0, i.e. |v0| < 0.75 a0^2 / J): even the
///   jerk-limited ramp of a0 straight to 0 overshoots zero velocity, so no profile of
///   this family stops without crossing v = 0. The braking slope points along the
///   original motion, a_b = +sigma beta: v crosses zero once, then the line and the final
///   blend bring it back to rest from the other side. T1 = c (beta - a0), T2 = c beta,
///   L = |W|/beta - c beta, t_f = -c a0 + c beta + |W|/beta; fastest
///   beta = min(A, sqrt(|W|/c)).
///
/// In each case t_f is continuous and strictly decreasing in |a_b| over the valid range
/// (and -> infinity as |a_b| -> 0, except in the degenerate W = 0 with a0 against the
/// motion, see `plan_with_duration`), so a longer stop time T is reached by a unique
/// smaller |a_b| (synchronisation, paper eq. 13), in closed form. Limits held: |a| <= max(A, |a0|)
/// (the acceleration moves monotonically between a0, a_b and 0), |jerk| <= J.
///
/// Numerical contract: v(t_f) = 0 and a(t_f) = 0 exactly (the final blend is anchored at
/// rest); the velocity mismatch where the line meets the final blend is rounding only
/// (~1e-16 relative to |v0| + A t_f). No allocation, no exceptions, no loops.
#include <algorithm>
#include <cmath>

namespace modalbrake {

/// One quintic Bezier G2 blend of a velocity-time curve between two straight lines
/// (docs/blends.md). Control points at t_c + h (-1, -3/5, -1/5, 1/5, 3/5, 1), ordinates on
/// the incoming line (first three) and the outgoing line (last three), t_c = t_start + h.
struct BezierBlend {
  double t_start = 0.0;  ///< start time [s]
  double h = 0.0;        ///< half-width [s]; duration T = 2h, >= 0
  double v_start = 0.0;  ///< velocity at t_start [rad/s]
  double a_in = 0.0;     ///< slope of the incoming line [rad/s^2]
  double a_out = 0.0;    ///< slope of the outgoing line [rad/s^2]

  /// Blend duration T = 2h [s].
  [[nodiscard]] double duration() const noexcept { return 2.0 * h; }
  /// End time [s].
  [[nodiscard]] double t_end() const noexcept { return t_start + 2.0 * h; }
  /// Corner time t_c [s] and corner velocity v_c [rad/s]: where the two lines meet.
  [[nodiscard]] double t_corner() const noexcept { return t_start + h; }
  [[nodiscard]] double v_corner() const noexcept { return v_start + a_in * h; }
  /// Velocity at the end [rad/s]: v_c + a_out h.
  [[nodiscard]] double v_end() const noexcept { return v_start + (a_in + a_out) * h; }
  /// Displacement over the whole blend [rad]: 2 h v_c + (3/5) h^2 (a_out - a_in),
  /// the duration times the mean of the six ordinates.
  [[nodiscard]] double displacement() const noexcept {
    return 2.0 * h * v_corner() + 0.6 * h * h * (a_out - a_in);
  }
  /// Peak |jerk| [rad/s^3], at the corner time: 1.5 |a_out - a_in| / T.
  [[nodiscard]] double peak_jerk() const noexcept {
    return h > 0.0 ? 0.75 * std::abs(a_out - a_in) / h : 0.0;
  }
  /// Velocity at the corner time minus the corner point [rad/s]: (3/16) h (a_out - a_in).
  [[nodiscard]] double corner_deviation() const noexcept { return 0.1875 * h * (a_out - a_in); }
  /// Shortest duration [s] that keeps the peak jerk <= J [rad/s^3]: 1.5 |a_out - a_in| / J.
  [[nodiscard]] static double min_duration(double a_in, double a_out, double J) noexcept {
    return 1.5 * std::abs(a_out - a_in) / J;
  }
  /// The six control points: times t[k] [s] and ordinates v[k] [rad/s].
  void control_points(double t[6], double v[6]) const noexcept {
    static constexpr double u[6] = {-1.0, -0.6, -0.2, 0.2, 0.6, 1.0};
    const double tc = t_corner(), vc = v_corner();
    for (int k = 0; k < 6; ++k) {
      t[k] = tc + h * u[k];
      v[k] = vc + (k < 3 ? a_in : a_out) * h * u[k];
    }
  }
  /// State at time t [s], clamped to [t_start, t_end]: displacement since t_start p [rad],
  /// velocity v [rad/s], acceleration a [rad/s^2], jerk j [rad/s^3].
  void evaluate(double t, double& p, double& v, double& a, double& j) const noexcept {
    const double T = duration();
    // The end test first: evaluate(t_end()) is the end state even when T is below the
    // time resolution at t_start (t_start + T == t_start).
    const double tau = t >= t_start + T ? T : (t <= t_start ? 0.0 : t - t_start);
    const double s = T > 0.0 ? tau / T : 1.0;
    const double da = a_out - a_in;
    const double s2 = s * s, s3 = s2 * s;
    // a(s) = a_in + da (3s^2 - 2s^3), integrated twice in t = T s.
    p = tau * (v_start + 0.5 * a_in * tau) + da * T * T * s2 * s2 * (0.25 - 0.1 * s);
    v = v_start + a_in * tau + da * T * s3 * (1.0 - 0.5 * s);
    a = a_in + da * s2 * (3.0 - 2.0 * s);
    j = T > 0.0 ? 6.0 * da / T * s * (1.0 - s) : 0.0;
  }
};

/// Which member of the blend-line-blend family was chosen (see the header comment).
enum class ProfileShape : int {
  Rest = 0,      ///< v0 = a0 = 0: stays at rest, t_f = 0
  Brake = 1,     ///< a_b against the motion; v keeps its sign (no undershoot)
  Reversal = 2,  ///< |v0| < 0.75 a0^2 / J with a0 against the motion: v crosses zero once
};

/// Braking profile of one modal coordinate, t = 0 at the trigger. Plain data; fill it
/// with `plan_fastest` or `plan_with_duration`.
struct ModalProfile {
  double v0 = 0.0;   ///< velocity at the trigger [rad/s]
  double a0 = 0.0;   ///< acceleration at the trigger [rad/s^2]
  double a_b = 0.0;  ///< slope of the braking line, signed [rad/s^2]
  double t1 = 0.0;   ///< end of the first blend [s]
  double t2 = 0.0;   ///< start of the final blend [s], >= t1
  double t_f = 0.0;  ///< stop time [s], >= t2
  double p_f = 0.0;  ///< displacement from t = 0 to rest [rad]
  double v1 = 0.0;   ///< velocity at t1 [rad/s]
  double p1 = 0.0;   ///< displacement at t1 [rad]
  double p2 = 0.0;   ///< displacement at t2 [rad]
  ProfileShape shape = ProfileShape::Rest;
  BezierBlend first;  ///< [0, t1], a0 -> a_b
  BezierBlend last;   ///< [t2, t_f], a_b -> 0, ends at rest

  /// State at time t [s]: displacement since the trigger p [rad], velocity v [rad/s],
  /// acceleration a [rad/s^2], jerk j [rad/s^3]. t <= 0 gives the trigger state
  /// (0, v0, a0, 0) exactly, t >= t_f gives rest (p_f, 0, 0, 0). Real-time safe.
  void at(double t, double& p, double& v, double& a, double& j) const noexcept {
    if (!(t > 0.0)) {  // also NaN: the trigger state
      p = 0.0, v = v0, a = a0, j = 0.0;
    } else if (t >= t_f) {
      p = p_f, v = 0.0, a = 0.0, j = 0.0;
    } else if (t < t1) {
      first.evaluate(t, p, v, a, j);
    } else if (t < t2) {
      const double tau = t - t1;
      p = p1 + tau * (v1 + 0.5 * a_b * tau);
      v = v1 + a_b * tau;
      a = a_b;
      j = 0.0;
    } else {
      last.evaluate(t, p, v, a, j);
      p += p2;
    }
  }
};

namespace detail {

/// Fills `out` from the signed braking slope a_b and line length L >= 0 [s]; c = 1.5/J.
inline void assemble_profile(double v0, double a0, double a_b, double L, double c, ProfileShape shape,
                             ModalProfile& out) noexcept {
  out.v0 = v0;
  out.a0 = a0;
  out.a_b = a_b;
  out.shape = shape;
  const double T1 = c * std::abs(a_b - a0), T2 = c * std::abs(a_b);
  out.first = BezierBlend{0.0, 0.5 * T1, v0, a0, a_b};
  out.t1 = T1;
  out.v1 = out.first.v_end();
  out.p1 = out.first.displacement();
  out.t2 = T1 + L;
  out.p2 = out.p1 + L * (out.v1 + 0.5 * a_b * L);
  // Anchored at rest: v(t_f) = 0 exactly; the join at t2 carries the rounding.
  out.last = BezierBlend{out.t2, 0.5 * T2, -0.5 * a_b * T2, a_b, 0.0};
  out.t_f = out.t2 + T2;
  out.p_f = out.p2 + out.last.displacement();
}

inline void rest_profile(ModalProfile& out) noexcept {
  out = ModalProfile{};
}

[[nodiscard]] inline bool valid_profile_input(double v0, double a0, double A, double J) noexcept {
  return std::isfinite(v0) && std::isfinite(a0) && std::isfinite(A) && std::isfinite(J) && A > 0.0 && J > 0.0;
}

}  // namespace detail

/// Fastest stop of the blend-line-blend family with |a_b| <= A along the braking line and
/// peak jerk <= J in the blends (case analysis in the header comment).
///
/// @param v0  modal velocity at the trigger [rad/s]
/// @param a0  modal acceleration at the trigger [rad/s^2]; |a0| > A is allowed (the
///            profile then holds |a| <= |a0| and ramps it down at jerk <= J)
/// @param A   acceleration limit of the braking line [rad/s^2], > 0
/// @param J   jerk limit [rad/s^3], > 0
/// @param out the profile; rest (t_f = 0) if v0 = a0 = 0
/// @return false only for invalid input (non-finite, A <= 0, J <= 0); `out` is then rest.
/// Real-time safe.
[[nodiscard]] inline bool plan_fastest(double v0, double a0, double A, double J, ModalProfile& out) noexcept {
  detail::rest_profile(out);
  if (!detail::valid_profile_input(v0, a0, A, J)) return false;
  if (v0 == 0.0 && a0 == 0.0) return true;
  // Normalise to a positive motion; at v0 = 0 the motion is the one a0 is about to create.
  const double sigma = v0 > 0.0 || (v0 == 0.0 && a0 > 0.0) ? 1.0 : -1.0;
  const double v = sigma * v0, a = sigma * a0, c = 1.5 / J;
  const double K = v + 0.5 * c * a * a, W = v - 0.5 * c * a * a;
  if (a >= 0.0 || W >= 0.0) {
    if (A >= -a) {  // b >= -a: both blends change the acceleration towards -b, then 0
      const double b = std::min(A, std::sqrt(K / c));
      detail::assemble_profile(v0, a0, -sigma * b, std::max(0.0, K / b - c * b), c, ProfileShape::Brake, out);
    } else {  // |a0| > A against the motion: ease the deceleration down to A, brake, stop
      detail::assemble_profile(v0, a0, -sigma * A, W / A, c, ProfileShape::Brake, out);
    }
  } else {
    const double beta = std::min(A, std::sqrt(-W / c));
    detail::assemble_profile(v0, a0, sigma * beta, std::max(0.0, -W / beta - c * beta), c, ProfileShape::Reversal,
                             out);
  }
  return true;
}

/// The same family, stretched to stop exactly at T [s] (synchronisation, paper eq. 13):
/// the unique smaller |a_b| with t_f(|a_b|) = T, in closed form (a quadratic in |a_b|, or
/// linear where the initial deceleration exceeds |a_b|). The shape (Brake / Reversal) is
/// that of the fastest profile.
///
/// If T <= the fastest t_f (or the coordinate is at rest) `out` is the fastest profile
/// and t_f may differ from T: callers synchronise to the largest fastest t_f, so this is
/// not an error; compare `out.t_f` with T if it matters. In the degenerate case
/// W = v0 - 0.75 a0^2/J = 0 exactly with a0 against the motion, the first blend alone
/// reaches rest; the stretched profile then has a_b = 0 and sits at v = 0 until T.
///
/// @param v0, a0, A, J as for `plan_fastest`
/// @param T   requested stop time [s], finite
/// @return false only for invalid input (as `plan_fastest`, or T not finite).
/// Real-time safe.
[[nodiscard]] inline bool plan_with_duration(double v0, double a0, double A, double J, double T,
                                             ModalProfile& out) noexcept {
  if (!std::isfinite(T) || !plan_fastest(v0, a0, A, J, out)) {
    detail::rest_profile(out);
    return false;
  }
  if (out.shape == ProfileShape::Rest || !(T > out.t_f)) return true;
  const double sigma = v0 > 0.0 || (v0 == 0.0 && a0 > 0.0) ? 1.0 : -1.0;
  const double v = sigma * v0, a = sigma * a0, c = 1.5 / J;
  const double K = v + 0.5 * c * a * a, W = v - 0.5 * c * a * a;
  if (out.shape == ProfileShape::Reversal) {
    // c beta^2 - (T + c a) beta + |W| = 0, smaller root (the one with L >= 0).
    const double S = T + c * a, D = std::max(0.0, S * S - 4.0 * c * -W);
    const double beta = -2.0 * W / (S + std::sqrt(D));
    detail::assemble_profile(v0, a0, sigma * beta, std::max(0.0, -W / beta - c * beta), c, ProfileShape::Reversal,
                             out);
  } else if (a >= 0.0 || T <= K / -a) {  // b >= -a; t_f(b = -a) = K / |a|
    // c b^2 - (T - c a) b + K = 0, smaller root (the one with L >= 0).
    const double S = T - c * a, D = std::max(0.0, S * S - 4.0 * c * K);
    const double b = 2.0 * K / (S + std::sqrt(D));
    detail::assemble_profile(v0, a0, -sigma * b, std::max(0.0, K / b - c * b), c, ProfileShape::Brake, out);
  } else {  // b < -a: t_f = -c a + W / b, so the line takes all the extra time
    const double L = T + c * a;
    const double b = W / L;
    detail::assemble_profile(v0, a0, -sigma * b, L, c, ProfileShape::Brake, out);
  }
  return true;
}

}  // namespace modalbrake
