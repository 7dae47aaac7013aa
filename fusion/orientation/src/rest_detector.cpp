// Rest detection and, at rest, the gyro-bias measurement; see rest_detector.hpp.
#include "rest_detector.hpp"

#include "orientation_filter_impl.hpp"
#include "orientation_math.hpp"

#include <cmath>

namespace ave::fusion::orientation {
namespace orientation_detail {

void RestDetector::add_accel(double dt_s, const Eigen::Vector3d& f_B, const OrientationFilterOptions& o) {
  if (dt_s != accel_dt_s_) {
    accel_dt_s_ = dt_s;
    accel_alpha_ = 1.0 - std::exp(-dt_s / o.rest_filter_s);
  }
  const double alpha = accel_alpha_;
  if (accel_mean_.isZero()) accel_mean_ = f_B;
  accel_mean_ += alpha * (f_B - accel_mean_);
  accel_still_ = (f_B - accel_mean_).squaredNorm() < o.rest_accel_m_s2 * o.rest_accel_m_s2;
}

bool RestDetector::add_gyro(double dt_s, const Eigen::Vector3d& omega_B, const Eigen::Vector3d& bias_rad_s,
                            const OrientationFilterOptions& o) {
  if (dt_s != gyro_dt_s_) {
    gyro_dt_s_ = dt_s;
    gyro_alpha_ = 1.0 - std::exp(-dt_s / o.rest_filter_s);
  }
  const double alpha = gyro_alpha_;
  if (!gyro_init_) {
    gyro_mean_ = omega_B;
    gyro_init_ = true;
  }
  gyro_mean_ += alpha * (omega_B - gyro_mean_);
  gyro_still_ = (omega_B - gyro_mean_).squaredNorm() < o.rest_gyro_rad_s * o.rest_gyro_rad_s &&
                (gyro_mean_ - bias_rad_s).squaredNorm() < 4.0 * o.rest_gyro_rad_s * o.rest_gyro_rad_s;
  if (gyro_still_ && accel_still_) time_s_ += dt_s;
  else time_s_ = 0.0;
  at_rest_ = time_s_ >= o.rest_min_s;
  return at_rest_;
}

} // namespace orientation_detail

void OrientationFilter::Impl::update_rest(double dt_s, const Eigen::Vector3d& omega_B) {
  if (!rest_.add_gyro(dt_s, omega_B, bias_, options_)) return;
  // At rest the mean rate is the bias: a direct measurement of each bias component.
  const Eigen::Vector3d& mean = rest_.gyro_mean_rad_s();
  const double n = options_.rest_bias_noise_rad_s_sqrt_s;
  const double r = n * n / dt_s;
  orientation_detail::Vec6 dx = orientation_detail::Vec6::Zero();
  for (int i = 0; i < 3; ++i) orientation_detail::kalman_scalar(P_, dx, 3 + i, mean(i) - bias_(i), r, 1e9);
  apply_correction(dx);
}

} // namespace ave::fusion::orientation
