#pragma once
/// The real roots of a quadratic, without cancellation.
#include <cmath>

namespace modalbrake {

/// Roots of a t^2 + b t + c (a real pair, one root when a = 0, none when b^2 < 4 a c or
/// everything is zero) into `roots`; returns how many.
inline int quadratic_roots(double a, double b, double c, double roots[2]) noexcept {
  if (a == 0.0) {
    if (b == 0.0) return 0;
    roots[0] = -c / b;
    return 1;
  }
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0) return 0;
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  if (q == 0.0) {  // b = c = 0: the double root 0
    roots[0] = 0.0;
    return 1;
  }
  roots[0] = q / a;
  roots[1] = c / q;
  return 2;
}

}  // namespace modalbrake
