#pragma once
// The samples every sensor source produces and every estimator consumes (CONVENTIONS.md):
// time in int64 nanoseconds on two clocks — the device's own clock, and the host's
// CLOCK_MONOTONIC at arrival; vectors in the device's body frame B as the device reports it.
#include <Eigen/Core>

#include <cstdint>
#include <optional>

namespace ave::base::core {

struct SampleTime {
  std::int64_t device_ns = 0;  // device clock: when the sensor sampled
  std::int64_t host_ns = 0;    // host CLOCK_MONOTONIC: when the sample arrived (0 if unknown)
};

struct GyroSample {
  SampleTime t;
  Eigen::Vector3d omega_B_rad_s = Eigen::Vector3d::Zero();  // angular rate, body frame
};

struct AccelSample {
  SampleTime t;
  Eigen::Vector3d f_B_m_s2 = Eigen::Vector3d::Zero();  // specific force (reads +g up at rest), body frame
};

struct MagSample {
  SampleTime t;
  Eigen::Vector3d m_B_uT = Eigen::Vector3d::Zero();  // magnetic flux density, body frame, µT
};

struct GnssFix {
  SampleTime t;
  double lat_deg = 0.0;               // WGS84
  double lon_deg = 0.0;               // WGS84
  double h_ellipsoid_m = 0.0;         // height above the WGS84 ellipsoid (what receivers report)
  double horizontal_accuracy_m = 0.0; // 1-sigma, as reported by the receiver (> 0)
  double vertical_accuracy_m = 0.0;   // 1-sigma (> 0)
  // Velocity in east-north-up, m/s, with its 1-sigma accuracy, when the receiver reports it.
  std::optional<Eigen::Vector3d> velocity_enu_m_s;
  double speed_accuracy_m_s = 0.0;
};

// A camera frame's timing: the pose AVE gives a frame is the state at exposure mid-time.
struct FrameTiming {
  std::uint64_t frame_id = 0;
  SampleTime exposure_start;      // both clocks, as known
  std::int64_t exposure_ns = 0;   // exposure duration
  std::int64_t mid_exposure_device_ns() const { return exposure_start.device_ns + exposure_ns / 2; }
};

} // namespace ave::base::core
