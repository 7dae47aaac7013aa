#pragma once
// Private to ave_fusion_orientation: OrientationFilter's state and processing (the public class
// forwards to it, so orientation_filter.hpp stays the contract). It owns the core filter state
// (attitude, gyro bias, error covariance, the low-passed specific force, the history for
// estimate_at()) and, as value members, each concern with state of its own: input screening,
// reorder buffer, rest detector, magnetic reference, hard-iron calibration, linear-acceleration
// input and the smoother's history.
//
// Where each part is defined: orientation_filter.cpp (options, input paths, initialisation,
// gyro propagation, corrections, covariance guard, output and history), rest_detector.cpp,
// accelerometer_update.cpp, magnetometer_update.cpp, hard_iron_calibration.cpp,
// orientation_smoother.cpp, reorder_buffer.cpp, sample_screen.cpp, linear_acceleration.cpp.
//
// Units and frames: as orientation_filter.hpp (W ENU, q_W_B Hamilton, rad, rad/s, m/s², µT,
// device nanoseconds). Thread safety: none; one instance per filter.
#include "hard_iron_calibration.hpp"
#include "linear_acceleration.hpp"
#include "magnetic_reference.hpp"
#include "orientation_math.hpp"
#include "orientation_smoother.hpp"
#include "reorder_buffer.hpp"
#include "rest_detector.hpp"
#include "sample_screen.hpp"

#include "fusion/orientation/orientation_filter.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace ave::fusion::orientation {

struct OrientationFilter::Impl {
  using Kind = orientation_detail::SensorKind;
  using Mat6 = orientation_detail::Mat6;
  using Vec6 = orientation_detail::Vec6;

  explicit Impl(OrientationFilterOptions options);

  // The public API's counterparts.
  void set_magnetic_reference(const MagneticReference& reference);
  void enqueue(Kind kind, std::int64_t device_ns, const Eigen::Vector3d& v);
  void drain(std::int64_t up_to_ns);
  void update(std::int64_t device_ns, const Eigen::Vector3d& gyro_B_rad_s, const Eigen::Vector3d& accel_B_m_s2,
              const Eigen::Vector3d* mag_B_uT);
  std::optional<OrientationEstimate> estimate_at(std::int64_t device_ns) const;
  Eigen::Matrix3d unmodelled_rotation_cov_rad2() const;
  std::vector<OrientationEstimate> smooth() const;

  // Processing of one accepted sample, in device-time order (orientation_filter.cpp).
  bool accept_input(Kind kind, const Eigen::Vector3d& v);
  void process(Kind kind, std::int64_t device_ns, const Eigen::Vector3d& v);
  void initialise(std::int64_t device_ns, const Eigen::Vector3d& f_B);
  void on_gyro(std::int64_t device_ns, const Eigen::Vector3d& omega_B);
  void propagate(double dt_s, const Eigen::Vector3d& omega_B, std::int64_t to_ns);
  // Propagates with the held gyro sample up to an aiding sample's time (accel, mag).
  void catch_up(std::int64_t device_ns);
  void update_rest(double dt_s, const Eigen::Vector3d& omega_B);  // rest_detector.cpp
  void on_accel(std::int64_t device_ns, const Eigen::Vector3d& f_B);   // accelerometer_update.cpp
  void on_mag(std::int64_t device_ns, const Eigen::Vector3d& m_raw_B);  // magnetometer_update.cpp
  void hard_iron_applied(std::int64_t device_ns);                       // magnetometer_update.cpp
  void apply_correction(const Vec6& dx);
  void guard_covariance();
  void record_history();
  OrientationEstimate make_estimate() const;
  // Smoother bookkeeping (keep_smoother_history): smoother_close() before an event stores the
  // state after the previous event's updates; smoother_open() after it stores the new prior.
  void smoother_close() { smoother_.close(q_W_B_, bias_, P_); }
  void smoother_open(const Eigen::Matrix3d& G, bool chain_break, std::int64_t device_ns) {
    smoother_.open(G, chain_break, device_ns, q_W_B_, bias_, P_, omega_raw_);
  }

  OrientationFilterOptions options_;

  // core state
  bool initialized_ = false;
  std::int64_t t_ns_ = 0;  // device time of the state
  bool have_gyro_ = false;
  bool heading_initialised_ = false;
  std::int64_t last_gyro_ns_ = 0;
  Eigen::Quaterniond q_W_B_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d bias_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d omega_raw_ = Eigen::Vector3d::Zero();  // last gyro sample (held)
  Mat6 P_ = Mat6::Identity();

  // accelerometer (tilt): the specific force low-passed in W; corrections rotate it with the state
  Eigen::Vector3d accel_lp_W_ = Eigen::Vector3d::Zero();
  std::int64_t last_accel_ns_ = 0;
  double lp_dt_s_ = -1.0, lp_alpha_ = 0.0;  // cached low-pass coefficient for the last dt
  orientation_detail::LinearAcceleration linear_accel_;

  orientation_detail::RestDetector rest_;

  // magnetometer (heading)
  orientation_detail::MagneticReferenceTracker mag_reference_;
  orientation_detail::HardIronCalibration hard_iron_;
  bool have_mag_ = false;
  std::int64_t last_mag_ns_ = 0;
  double since_heading_update_s_ = 0.0;
  double mag_pass_s_ = 0.0;  // time the field has passed the strength/dip test in a row
  bool mag_used_ = false;

  // input
  orientation_detail::SampleScreen screen_;
  orientation_detail::ReorderBuffer reorder_;

  // output
  std::vector<OrientationEstimate> history_;  // ring buffer of processed states
  std::size_t history_head_ = 0;              // next write position
  std::size_t history_size_ = 0;
  orientation_detail::OrientationSmoother smoother_;

  OrientationWarnings warnings_;
};

} // namespace ave::fusion::orientation
