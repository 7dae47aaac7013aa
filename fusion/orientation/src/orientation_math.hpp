#pragma once
// Private to ave_fusion_orientation: the rotation maps and scalar Kalman updates that the
// propagation, the aiding updates and the smoother share. Kept inline in one header (not one
// copy per .cpp) so that unity batches of this library see each name once.
//
// Units: rotation vectors in rad; the 6-vector error state is [δθ_W (rad), δb_g (rad/s)] as in
// orientation_filter.hpp. Pure functions: no state, safe from any thread.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace ave::fusion::orientation::orientation_detail {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

// Exp map of a rotation vector to a unit quaternion. The series branch avoids sin/cos for the
// small per-sample increments (|v| < 0.05 rad: the truncation error is below 1e-13).
inline Eigen::Quaterniond quat_exp(const Eigen::Vector3d& v) {
  const double a2 = v.squaredNorm();
  double c, s;  // cos(|v|/2), sin(|v|/2)/|v|
  if (a2 < 0.0025) {
    c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0;
    s = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0;
  } else {
    const double a = std::sqrt(a2);
    c = std::cos(0.5 * a);
    s = std::sin(0.5 * a) / a;
  }
  return Eigen::Quaterniond(c, s * v.x(), s * v.y(), s * v.z());
}

// Log map of a unit quaternion to a rotation vector (the shorter rotation).
inline Eigen::Vector3d quat_log(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double vn = q.vec().norm();
  if (vn < 1e-9) return 2.0 * q.vec() / q.w();
  return (2.0 * std::atan2(vn, q.w()) / vn) * q.vec();
}

// One scalar Kalman update with H = e_index on an accumulated correction dx (so several
// scalars of one measurement form a joint update). Returns false if gated out.
inline bool kalman_scalar(Mat6& P, Vec6& dx, int index, double y, double r, double gate_sigma) {
  const double innovation = y - dx(index);
  const double s = P(index, index) + r;
  if (!(s > 0.0)) return false;
  if (innovation * innovation > gate_sigma * gate_sigma * s) return false;
  const Vec6 p = P.col(index);
  const Vec6 k = p / s;
  dx.noalias() += k * innovation;
  P.noalias() -= k * p.transpose();
  return true;
}

// The same with H = (h(0), h(1), 0, 0, 0, 0): a tilt component about a rotated horizontal axis.
inline bool kalman_tilt(Mat6& P, Vec6& dx, const Eigen::Vector2d& h, double y, double r, double gate_sigma) {
  const double innovation = y - (h(0) * dx(0) + h(1) * dx(1));
  const Vec6 p = P.col(0) * h(0) + P.col(1) * h(1);
  const double s = h(0) * p(0) + h(1) * p(1) + r;
  if (!(s > 0.0)) return false;
  if (innovation * innovation > gate_sigma * gate_sigma * s) return false;
  const Vec6 k = p / s;
  dx.noalias() += k * innovation;
  P.noalias() -= k * p.transpose();
  return true;
}

} // namespace ave::fusion::orientation::orientation_detail
