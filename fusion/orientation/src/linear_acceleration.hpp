#pragma once
// Private to ave_fusion_orientation: the linear-acceleration estimate that callers hand to
// OrientationFilter::set_linear_acceleration_W, for the accelerometer (tilt) update to take
// gravity as f_W - a_W. It owns the latest estimate: its device time, a_W, the 1-σ across track
// and, when given, the horizontal along-track direction and its own σ.
//
// Units: device nanoseconds; a_W in m/s² (the filter's W, gravity excluded); the σ returned by
// at() are tilt densities, rad/sqrt(s). Thread safety: none; a value member of one filter.
#include "fusion/orientation/orientation_filter.hpp"

#include <Eigen/Core>

#include <cstdint>

namespace ave::fusion::orientation::orientation_detail {

class LinearAcceleration {
public:
  // What the accelerometer update at one device time takes from the estimate.
  struct Compensation {
    bool active = false;                                    // an estimate within the timeout
    Eigen::Vector3d a_W_m_s2 = Eigen::Vector3d::Zero();     // subtract from f_W when active
    double sigma_rad_sqrt_s = 0.0;                          // added to the tilt density
    bool split = false;                                     // along/cross-track components
    Eigen::Vector2d along_W = Eigen::Vector2d::UnitX();     // unit, horizontal (when split)
    double along_sigma_rad_sqrt_s = 0.0;                    // may be +inf (when split)
  };

  // As OrientationFilter::set_linear_acceleration_W (both forms); invalid values clear it.
  void set(std::int64_t device_ns, const Eigen::Vector3d& a_W_m_s2, double sigma_m_s2);
  void set(std::int64_t device_ns, const Eigen::Vector3d& a_W_m_s2, double sigma_m_s2, const Eigen::Vector3d& along_W,
           double along_sigma_m_s2);
  Compensation at(std::int64_t device_ns, const OrientationFilterOptions& o) const;

private:
  bool have_ = false;
  std::int64_t device_ns_ = 0;
  Eigen::Vector3d a_W_ = Eigen::Vector3d::Zero();
  double sigma_ = 0.0;
  bool have_along_ = false;
  Eigen::Vector2d along_W_ = Eigen::Vector2d::UnitX();  // unit, horizontal
  double along_sigma_ = 0.0;                             // may be +inf
};

} // namespace ave::fusion::orientation::orientation_detail
