#pragma once
// Second-order forward-mode automatic differentiation in one variable (time): a Jet carries a
// value and its first two time derivatives, so a motion profile written once as a formula gives
// position, velocity and acceleration (or an angle and its rate) that agree exactly.
#include <cmath>

namespace ave::fusion::sim::detail {

struct Jet {
  double v = 0.0;   // value
  double d1 = 0.0;  // first derivative
  double d2 = 0.0;  // second derivative
};

inline Jet constant(double c) { return {c, 0.0, 0.0}; }
inline Jet variable(double t) { return {t, 1.0, 0.0}; }

inline Jet operator+(Jet a, Jet b) { return {a.v + b.v, a.d1 + b.d1, a.d2 + b.d2}; }
inline Jet operator-(Jet a, Jet b) { return {a.v - b.v, a.d1 - b.d1, a.d2 - b.d2}; }
inline Jet operator-(Jet a) { return {-a.v, -a.d1, -a.d2}; }
inline Jet operator+(Jet a, double c) { return {a.v + c, a.d1, a.d2}; }
inline Jet operator+(double c, Jet a) { return a + c; }
inline Jet operator-(Jet a, double c) { return {a.v - c, a.d1, a.d2}; }
inline Jet operator-(double c, Jet a) { return {c - a.v, -a.d1, -a.d2}; }
inline Jet operator*(Jet a, double c) { return {a.v * c, a.d1 * c, a.d2 * c}; }
inline Jet operator*(double c, Jet a) { return a * c; }
inline Jet operator*(Jet a, Jet b) {
  return {a.v * b.v, a.d1 * b.v + a.v * b.d1, a.d2 * b.v + 2.0 * a.d1 * b.d1 + a.v * b.d2};
}

inline Jet sin(Jet a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return {s, c * a.d1, -s * a.d1 * a.d1 + c * a.d2};
}
inline Jet cos(Jet a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return {c, -s * a.d1, -c * a.d1 * a.d1 - s * a.d2};
}
// |a.v| < 1.
inline Jet asin(Jet a) {
  const double r = 1.0 - a.v * a.v;
  const double inv_sqrt = 1.0 / std::sqrt(r);
  return {std::asin(a.v), a.d1 * inv_sqrt, a.d2 * inv_sqrt + a.v * a.d1 * a.d1 * inv_sqrt / r};
}

// Quintic smootherstep of x clamped to [0, 1]: 0 below, 1 above, C2 in between, so a ramp built
// on it has continuous first and second derivatives.
inline Jet smootherstep(Jet x) {
  if (x.v <= 0.0) return constant(0.0);
  if (x.v >= 1.0) return constant(1.0);
  const double u = x.v;
  const double s = u * u * u * (u * (6.0 * u - 15.0) + 10.0);
  const double s1 = 30.0 * u * u * (u - 1.0) * (u - 1.0);
  const double s2 = 60.0 * u * (2.0 * u - 1.0) * (u - 1.0);
  return {s, s1 * x.d1, s2 * x.d1 * x.d1 + s1 * x.d2};
}

} // namespace ave::fusion::sim::detail
