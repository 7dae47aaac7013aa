#pragma once
// A simulated phone as the daemon sees one: the fusion simulator's gyroscope, accelerometer,
// magnetometer and GNSS samples and camera frames as ave::base::core::DeviceMessage, in host arrival order
// (ties: gyro, accel, mag, gnss, frame), after a HELLO. Every n-th camera frame carries an image
// made by `render` from the frame's TRUE pose (the synthetic camera in the demo and replay logs,
// a cheap pattern in unit tests); the others are not sent, as a phone that sends photos, not video.
// This is what replay_logs/ are generated from and what the daemon's tests and benchmarks feed.
#include "ave/base/core/device_messages.hpp"
#include "fusion/sim/trajectory.hpp"
#include "ave/base/geo/world_frame.hpp"
#include "ave/world/camera/camera_model.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace ave::ingest::synthetic {

struct SyntheticPhoneOptions {
  fusion::sim::Scenario scenario = fusion::sim::Scenario::pan;
  double duration_s = 30.0;       // (0, 3600]
  std::uint64_t seed = 1;
  base::geo::Geodetic anchor{43.7384, 7.4246};
  base::geo::UtmZone zone{32, true};
  Eigen::Vector3d start_W_m = Eigen::Vector3d::Zero();  // ground point, z above sea level (m)
  double photo_interval_s = 3.0;  // > 0
  double convergence_s = 10.0;    // no photos before, >= 0
  int photo_width_px = 360;       // 1..8192
  int photo_height_px = 480;
  double photo_hfov_deg = 55.0;   // (0, 179]
  std::string device = "";        // empty: "sim-<seed>"
  std::int64_t start_utc_ns = 1'780'000'000'000'000'000;  // 2026-05-28, within WMM2025
};

struct SyntheticTruth {
  std::uint64_t device_frame_number = 0;
  world::camera::CameraPose true_pose;  // T_W_C at mid-exposure
};

struct SyntheticPhoneLog {
  std::string device;
  std::vector<base::core::DeviceMessage> messages;   // host arrival order
  std::int64_t utc_ns_at_host_epoch = 0; // UTC of the simulator's host epoch
  std::int64_t host_epoch_ns = 0;
  world::camera::CameraIntrinsics intrinsics;
  std::vector<SyntheticTruth> truth;     // one per sent frame
};

// Returns an encoded JPEG (or PNG) of the scene seen from `pose`.
using SyntheticFrameRenderer = std::function<std::vector<std::uint8_t>(const world::camera::CameraPose& pose,
                                                                        const world::camera::CameraIntrinsics& intrinsics)>;

// Throws std::invalid_argument for options out of range.
SyntheticPhoneLog simulate_phone(const SyntheticPhoneOptions& options, const SyntheticFrameRenderer& render);

// A small JPEG that differs per pose (a gradient and the pose's digits as colour bands): for
// tests and benchmarks that need real, distinct images but no renderer.
std::vector<std::uint8_t> pattern_jpeg(const world::camera::CameraPose& pose, const world::camera::CameraIntrinsics& intrinsics);

} // namespace ave::ingest::synthetic
