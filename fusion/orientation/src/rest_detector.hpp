#pragma once
// Private to ave_fusion_orientation: the rest detector. It owns running means of the gyro rate
// and of the specific force (first-order low-pass, rest_filter_s), whether each sensor is still
// about its mean, and for how long both have been: at rest once that lasts rest_min_s. The
// filter then takes the mean rate as a measurement of the gyro bias (rest_detector.cpp).
//
// Units: rad/s, m/s² (body), seconds. Thread safety: none; a value member of one filter.
#include "fusion/orientation/orientation_filter.hpp"

#include <Eigen/Core>

namespace ave::fusion::orientation::orientation_detail {

class RestDetector {
public:
  // The accelerometer half: one specific-force sample `dt_s` after the previous one.
  void add_accel(double dt_s, const Eigen::Vector3d& f_B, const OrientationFilterOptions& o);
  // The gyro half: one rate sample `dt_s` after the previous one, still against the mean and
  // the mean against the current bias estimate. Returns at_rest().
  bool add_gyro(double dt_s, const Eigen::Vector3d& omega_B, const Eigen::Vector3d& bias_rad_s,
                const OrientationFilterOptions& o);
  // A gap in the gyro data: the time at rest starts again.
  void interrupt() {
    time_s_ = 0.0;
    at_rest_ = false;
  }
  bool at_rest() const { return at_rest_; }
  const Eigen::Vector3d& gyro_mean_rad_s() const { return gyro_mean_; }

private:
  Eigen::Vector3d gyro_mean_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_mean_ = Eigen::Vector3d::Zero();
  bool gyro_init_ = false;
  double time_s_ = 0.0;  // both still for this long
  bool gyro_still_ = false, accel_still_ = false;
  // Cached low-pass coefficients: the rate is usually constant, so exp() once, not per sample.
  double gyro_dt_s_ = -1.0, gyro_alpha_ = 0.0;
  double accel_dt_s_ = -1.0, accel_alpha_ = 0.0;
  bool at_rest_ = false;
};

} // namespace ave::fusion::orientation::orientation_detail
