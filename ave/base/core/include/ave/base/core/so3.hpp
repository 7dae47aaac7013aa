#pragma once
// Small SO(3) helpers shared by the fusion modules (navigation, placement, crowd_sim), kept in
// ave_core because it is the one module all of them already depend on. Rotation vectors are in
// radians (axis times angle); the quaternions are Hamilton, like everywhere in AVE.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ave::base::core {

// The cross-product matrix [v]×: skew(a) * b == a.cross(b).
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Exp: rotation vector theta (rad) -> rotation. Both go through Eigen::AngleAxisd; the matrix
// form is not the quaternion form converted, since the two round differently and callers'
// figures depend on the one they use.
inline Eigen::Matrix3d so3_exp_matrix(const Eigen::Vector3d& theta) {
  const double angle = theta.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, theta / angle).toRotationMatrix();
}

inline Eigen::Quaterniond so3_exp_quaternion(const Eigen::Vector3d& theta) {
  const double angle = theta.norm();
  if (angle == 0.0) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, theta / angle));
}

} // namespace ave::base::core
