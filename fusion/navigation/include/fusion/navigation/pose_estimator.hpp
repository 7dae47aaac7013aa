#pragma once
// The fusion façade a daemon or a replay feeds with every sample type, in any interleaving:
// a clock model per device (device -> host), the orientation filter on the IMU's samples, the
// navigation filter on accelerometer + attitude and GNSS fixes, and camera frame poses at each
// frame's mid-exposure time.
//
// Time base: the IMU device's clock. GNSS fixes and frames from other devices are mapped
// device -> host (their clock model) -> IMU device (the IMU's clock model). A sample with
// device_ns == 0 has no device time and is placed at its host arrival time.
// Heading: the orientation filter's W is ENU to true north; AVE's W has y = grid north, so its
// attitude is turned by the meridian convergence γ at the world's anchor (γ changes by about
// 0.01° per km, negligible over a world).
//
// Frames wait in a bounded queue until both filters have passed their mid-exposure time.
// Offline (`offline`), finish() runs both RTS smoothers (navigation: position/velocity/accel
// bias; orientation: attitude/gyro bias, with orientation.keep_smoother_history forced on) and
// returns every frame's pose again with smoothed attitude and position.
//
// Thread safety: none inside. No global state; the same input sequence gives bit-identical output.
#include "ave/base/core/sensor_samples.hpp"
#include "fusion/clock/clock_model.hpp"
#include "fusion/navigation/frame_pose.hpp"
#include "fusion/navigation/gnss_world.hpp"
#include "fusion/navigation/navigation_filter.hpp"
#include "fusion/orientation/orientation_filter.hpp"

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ave::fusion::navigation {

struct PoseEstimatorOptions {
  std::string imu_device = "imu";        // the device whose gyro/accel/mag drive the filters
  std::size_t max_pending_frames = 64;   // frames waiting for the filters; the oldest is dropped
  bool offline = false;                  // keep the whole navigation history; finish() smooths
  // The device rides in a vehicle mount (fixed in the vehicle, travelling forward). The mount's
  // forward axis in B is learned from the GNSS velocities (above 3 m/s) and then defines the
  // along-track direction of the linear-acceleration compensation at every speed: starts and
  // stops below walking speed are compensated too, and in a GNSS outage the tilt component that
  // the unknown along-track acceleration corrupts runs on the gyro alone.
  bool vehicle = false;
  CameraExtrinsics extrinsics = CameraExtrinsics::android(CameraFacing::back, ScreenRotation::rotation_0);
  clock::ClockModelOptions clock;
  orientation::OrientationFilterOptions orientation;
  NavigationOptions navigation;

  // The one list of the members (ave/base/options): the façade's own keys (imu_device,
  // max_pending_frames, offline, vehicle, extrinsics.R_B_C as 9 row-major numbers,
  // extrinsics.t_B_C_m as 3), then every sub-option with a prefix: "clock.", "orientation.",
  // "navigation.". It drives to_string ("key=value" lines), parse, JSON and docs/CONFIG.md.
  // parse throws ave::base::core::InputError naming `source` for unknown keys or bad values.
  void visit(base::options::Fields& f);
  // Throws ave::base::core::InputError naming `source` for a value out of range, an R_B_C that is
  // not a rotation (re-orthonormalised otherwise, as CameraExtrinsics::from_matrix does).
  void validate(const std::string& source);
  std::string to_string() const;
  static PoseEstimatorOptions parse(const std::string& text, const std::string& source = "pose estimator options");
};

struct PoseEstimatorWarnings {
  std::uint64_t samples_from_other_devices = 0;  // gyro/accel/mag not from imu_device: dropped
  std::uint64_t times_unmapped = 0;               // fix/frame time not mappable (no clock model yet)
  std::uint64_t fixes_unusable = 0;               // GnssToWorld refused the fix
  std::uint64_t accel_without_attitude = 0;       // attitude no longer in the orientation history
  std::uint64_t frames_too_old = 0;               // mid-exposure before the kept history
  std::uint64_t frames_queue_full = 0;            // dropped from a full queue
  std::uint64_t frames_unfinished = 0;            // still waiting at finish()
  std::uint64_t total() const;
};

class PoseEstimator {
public:
  // Throws std::invalid_argument for invalid options or a null geoid.
  PoseEstimator(PoseEstimatorOptions options, base::geo::WorldFrame world, std::shared_ptr<const base::geo::Egm96Geoid> geoid);

  void set_magnetic_reference(const orientation::MagneticReference& reference);

  void add_gyro(std::string_view device, const base::core::GyroSample& s);
  void add_accel(std::string_view device, const base::core::AccelSample& s);
  void add_mag(std::string_view device, const base::core::MagSample& s);
  void add_gnss(std::string_view device, const base::core::GnssFix& fix);
  // Queues the frame; its pose comes out of take_poses() once the filters cover it.
  void add_frame(std::string_view device, const base::core::FrameTiming& frame);

  // Poses of the frames that became ready, in the order they were added.
  std::vector<FramePose> take_poses();
  // A frame's pose now, or nullopt when the filters do not (yet, or any more) cover its time.
  std::optional<FramePose> pose_for(std::string_view device, const base::core::FrameTiming& frame) const;
  // Processes everything still buffered; offline, returns every frame's pose with RTS-smoothed
  // attitude and position (source "fusion:smoothed"), otherwise the poses take_poses() would return.
  std::vector<FramePose> finish();

  // The clock model of a device; null before its first sample.
  const clock::ClockModel* clock(std::string_view device) const;
  const orientation::OrientationFilter& orientation() const { return orientation_; }
  const NavigationFilter& navigation() const { return navigation_; }
  const PoseEstimatorWarnings& warnings() const { return warnings_; }
  const PoseEstimatorOptions& options() const { return options_; }

private:
  struct PendingFrame {
    std::uint64_t frame_id;
    std::int64_t t_ns;  // mid-exposure, IMU clock
  };
  struct OrientationAt {
    std::uint64_t frame_id;
    std::int64_t t_ns;
    Eigen::Quaterniond q_W_B;
    Eigen::Matrix3d rotation_cov_W;
  };

  clock::ClockModel& clock_for(std::string_view device);
  void observe(std::string_view device, const base::core::SampleTime& t);
  base::core::SampleTime mid_exposure(std::string_view device, const base::core::FrameTiming& frame) const;
  std::optional<std::int64_t> to_imu_ns(std::string_view device, const base::core::SampleTime& t) const;
  std::optional<orientation::OrientationEstimate> attitude_at(std::int64_t t_ns) const;
  std::optional<FramePose> pose_at(std::uint64_t frame_id, std::int64_t t_ns, OrientationAt* keep) const;
  void pump();
  // Linear-acceleration compensation of the orientation filter's gravity reference (vehicle
  // motion): a_W = ω_z e_z × v_h + (d|v_h|/dt) v̂_h from the GNSS-aided velocity and the gyro (see the .cpp).
  void on_fix_velocity(const PositionFix& fix);
  void feed_linear_acceleration(std::int64_t device_ns);

  PoseEstimatorOptions options_;
  GnssToWorld gnss_;
  Eigen::Quaterniond q_grid_true_;  // Rz(γ): true-north ENU -> W
  std::map<std::string, clock::ClockModel, std::less<>> clocks_;
  orientation::OrientationFilter orientation_;
  NavigationFilter navigation_;
  std::deque<base::core::AccelSample> accel_pending_;  // waiting for the attitude at their time
  std::deque<PendingFrame> frames_pending_;
  std::vector<FramePose> ready_;
  std::vector<OrientationAt> offline_frames_;  // offline: attitude of every posed frame
  PoseEstimatorWarnings warnings_;

  // linear-acceleration compensation: along-track acceleration from GNSS speed differences
  bool have_fix_speed_ = false;
  std::int64_t fix_speed_ns_ = 0;
  double fix_speed_m_s_ = 0.0;
  bool have_along_accel_ = false;
  std::int64_t along_accel_ns_ = 0;       // time of the newer fix of the pair
  double along_accel_m_s2_ = 0.0;
  double along_accel_sigma_m_s2_ = 0.0;
  // vehicle: sum of the unit GNSS velocities in B (the mount's forward axis), and their count
  Eigen::Vector3d forward_sum_B_ = Eigen::Vector3d::Zero();
  std::uint64_t forward_count_ = 0;
};

} // namespace ave::fusion::navigation
