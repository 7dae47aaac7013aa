#pragma once
// The BROAD benchmark (Laidig et al., "BROAD — A Benchmark for Robust Inertial Orientation
// Estimation", Data 6(7):72, 2021) in the CSV layout of ../shared/data/imu/broad: reading a
// trial, running an OrientationFilter causally over it and the benchmark's error metric.
#include "fusion/orientation/orientation_filter.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ave::fusion::orientation {

struct BroadSample {
  std::int64_t device_ns = 0;         // sample index x Ts
  Eigen::Vector3d gyr_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d acc_m_s2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d mag_uT = Eigen::Vector3d::Zero();
  Eigen::Vector4d q_ref_wxyz = Eigen::Vector4d::Zero();  // q_ES (= q_W_B); NaN where occluded
  bool movement = false;
};

struct BroadTrial {
  std::string name;                   // file stem, e.g. "30_disturbed_stationary_magnet_C"
  std::vector<BroadSample> samples;
};

// Reads a trial CSV (header t_s,gyr_x..z,acc_x..z,mag_x..z,qw,qx,qy,qz,movement). Throws
// ave::base::core::InputError naming the file when it is missing, the header differs, a row has the wrong
// number of fields or an unparsable value, or time does not increase.
BroadTrial read_broad_csv(const std::filesystem::path& path);

struct BroadErrors {
  double total_rmse_deg = 0.0;
  double heading_rmse_deg = 0.0;
  double inclination_rmse_deg = 0.0;
  std::size_t evaluated_samples = 0;  // movement samples with a reference
};

// The benchmark's per-sample errors of q_est against q_ref (both normalised first):
// q_err = q_est ⊗ conj(q_ref); total = 2 acos(min(1, |w|)), heading = 2 atan(|z / w|),
// inclination = 2 acos(min(1, sqrt(w^2 + z^2))), radians.
struct BroadSampleError {
  double total_rad, heading_rad, inclination_rad;
};
BroadSampleError broad_error(const Eigen::Quaterniond& q_est, const Eigen::Quaterniond& q_ref);

struct BroadRun {
  std::string trial;
  std::size_t samples = 0;
  BroadErrors errors;
  OrientationWarnings warnings;
  std::uint64_t output_hash = 0;      // FNV-1a over the bits of every output quaternion
  // Offline (run_broad with smooth): the same metric over the RTS-smoothed states.
  std::optional<BroadErrors> smoothed_errors;
  std::uint64_t smoothed_hash = 0;    // FNV-1a over the smoothed quaternions (0 without smooth)
};

// Runs a fresh filter with `options` over the whole trial from sample 0 (synchronous update()
// per row, the magnetometer only in marg_9d mode) and evaluates the RMSE over movement samples
// with a reference, as the benchmark does. With `smooth` the filter also keeps its smoother
// history (keep_smoother_history; the forward output is unchanged, bit for bit) and the RMSE of
// the Rauch-Tung-Striebel smoothed states is reported as well (offline mode for recorded logs).
BroadRun run_broad(const BroadTrial& trial, const OrientationFilterOptions& options, bool smooth = false);

} // namespace ave::fusion::orientation
