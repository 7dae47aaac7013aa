#pragma once
// A Kalman filter for one object moving on the ground: constant velocity in the horizontal plane
// of the world frame W (x east, y grid north, metres), driven by white-noise acceleration. Height
// is carried beside it as a smoothed value: people and vehicles follow the terrain, so z comes
// from where their sightings were placed, not from a vertical motion model.
#include <Eigen/Core>

#include <cstdint>

namespace ave::fusion::tracking {

class GroundMotionFilter {
public:
  // Starts at a placed sighting: position p_W_m with covariance cov_W_m2 (3x3, m^2), velocity
  // unknown with standard deviation initial_speed_sigma_mps (m/s, > 0) per axis.
  GroundMotionFilter(std::int64_t time_ns, const Eigen::Vector3d& p_W_m, const Eigen::Matrix3d& cov_W_m2,
                     double initial_speed_sigma_mps);

  // Moves the state to time_ns (never backwards: an earlier time is treated as now) with
  // acceleration noise accel_sigma_mps2 (m/s^2, >= 0) on each horizontal axis.
  void predict(std::int64_t time_ns, double accel_sigma_mps2);

  // The innovation of a sighting at the current time: its horizontal residual (m) and covariance
  // S = H P H^T + R (m^2).
  struct Innovation {
    Eigen::Vector2d residual_m;
    Eigen::Matrix2d covariance_m2;
    double mahalanobis2 = 0;   // residual^T S^-1 residual (chi-square, 2 degrees of freedom)
    double log_det = 0;        // ln |S|, for a negative log-likelihood cost
  };
  Innovation innovation(const Eigen::Vector3d& p_W_m, const Eigen::Matrix3d& cov_W_m2) const;

  // Fuses a sighting (Joseph form, so P stays symmetric positive definite). height_gain in [0, 1]
  // is how far z moves towards the sighting's height.
  void update(const Eigen::Vector3d& p_W_m, const Eigen::Matrix3d& cov_W_m2, double height_gain = 0.5);

  std::int64_t time_ns() const { return time_ns_; }
  Eigen::Vector3d position_W_m() const { return {x_(0), x_(1), z_m_}; }
  Eigen::Vector3d velocity_W_mps() const { return {x_(2), x_(3), 0.0}; }
  // Horizontal position covariance (m^2) embedded in 3x3 with the height's variance.
  Eigen::Matrix3d position_covariance_m2() const;
  const Eigen::Matrix4d& covariance() const { return P_; }

private:
  std::int64_t time_ns_;
  Eigen::Vector4d x_;  // px, py (m), vx, vy (m/s)
  Eigen::Matrix4d P_;
  double z_m_;
  double z_var_m2_;
};

} // namespace ave::fusion::tracking
