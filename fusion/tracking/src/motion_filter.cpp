#include "fusion/tracking/motion_filter.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <cmath>

namespace ave::fusion::tracking {

GroundMotionFilter::GroundMotionFilter(std::int64_t time_ns, const Eigen::Vector3d& p_W_m,
                                       const Eigen::Matrix3d& cov_W_m2, double initial_speed_sigma_mps)
    : time_ns_(time_ns), z_m_(p_W_m.z()), z_var_m2_(cov_W_m2(2, 2)) {
  x_ << p_W_m.x(), p_W_m.y(), 0.0, 0.0;
  P_.setZero();
  P_.topLeftCorner<2, 2>() = cov_W_m2.topLeftCorner<2, 2>();
  const double v2 = initial_speed_sigma_mps * initial_speed_sigma_mps;
  P_(2, 2) = v2;
  P_(3, 3) = v2;
}

void GroundMotionFilter::predict(std::int64_t time_ns, double accel_sigma_mps2) {
  if (time_ns <= time_ns_) return;
  const double dt = static_cast<double>(time_ns - time_ns_) * 1e-9;
  time_ns_ = time_ns;
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F(0, 2) = dt;
  F(1, 3) = dt;
  // Discrete white-noise acceleration (piecewise constant over dt) per axis.
  const double q = accel_sigma_mps2 * accel_sigma_mps2;
  const double dt2 = dt * dt, dt3 = dt2 * dt, dt4 = dt3 * dt;
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  for (int axis = 0; axis < 2; ++axis) {
    Q(axis, axis) = q * dt4 / 4.0;
    Q(axis, axis + 2) = q * dt3 / 2.0;
    Q(axis + 2, axis) = q * dt3 / 2.0;
    Q(axis + 2, axis + 2) = q * dt2;
  }
  x_ = F * x_;
  P_ = F * P_ * F.transpose() + Q;
  // Height drifts with the ground the object walks on: let its uncertainty grow slowly.
  z_var_m2_ += 0.01 * dt;
}

GroundMotionFilter::Innovation GroundMotionFilter::innovation(const Eigen::Vector3d& p_W_m,
                                                              const Eigen::Matrix3d& cov_W_m2) const {
  Innovation in;
  in.residual_m = p_W_m.head<2>() - x_.head<2>();
  in.covariance_m2 = P_.topLeftCorner<2, 2>() + cov_W_m2.topLeftCorner<2, 2>();
  const Eigen::LDLT<Eigen::Matrix2d> ldlt(in.covariance_m2);
  in.mahalanobis2 = in.residual_m.dot(ldlt.solve(in.residual_m));
  in.log_det = std::log(std::max(in.covariance_m2.determinant(), 1e-12));
  return in;
}

void GroundMotionFilter::update(const Eigen::Vector3d& p_W_m, const Eigen::Matrix3d& cov_W_m2, double height_gain) {
  Eigen::Matrix<double, 2, 4> H = Eigen::Matrix<double, 2, 4>::Zero();
  H(0, 0) = 1.0;
  H(1, 1) = 1.0;
  const Eigen::Matrix2d R = cov_W_m2.topLeftCorner<2, 2>();
  const Eigen::Matrix2d S = H * P_ * H.transpose() + R;
  const Eigen::Matrix<double, 4, 2> K = P_ * H.transpose() * S.inverse();
  x_ += K * (p_W_m.head<2>() - H * x_);
  const Eigen::Matrix4d I_KH = Eigen::Matrix4d::Identity() - K * H;
  P_ = I_KH * P_ * I_KH.transpose() + K * R * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
  z_m_ += height_gain * (p_W_m.z() - z_m_);
  z_var_m2_ = (1.0 - height_gain) * z_var_m2_ + height_gain * cov_W_m2(2, 2);
}

Eigen::Matrix3d GroundMotionFilter::position_covariance_m2() const {
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  c.topLeftCorner<2, 2>() = P_.topLeftCorner<2, 2>();
  c(2, 2) = z_var_m2_;
  return c;
}

} // namespace ave::fusion::tracking
