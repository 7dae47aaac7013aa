#pragma once
// The simulator: a scenario's trajectory sampled by every sensor model, with device and host
// clocks and ground truth.
//
//   SimLog log = simulate(SimOptions{.scenario = Scenario::walk, .duration_s = 60, .seed = 1});
//   for (const GyroSample& g : log.gyro) { const TruthSample truth = log.truth_at_device(g.t.device_ns); ... }
//
// Three clocks (CONVENTIONS.md): TRUE time t_ns counts from the start of the run (0) and is what
// the truth is indexed by; the HOST clock is true time plus host_epoch_ns (host_ns of a sample is
// its arrival time, after the delivery delay); the DEVICE clock is device_epoch_ns + t·(1 + drift).
// Every sample's device_ns is the device clock at its true sample time (frames: at the true
// exposure start plus the reported-timestamp error).
#include "ave/base/core/sensor_samples.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/trajectory.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ave/base/geo/world_frame.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace ave::fusion::sim {

struct SimOptions {
  Scenario scenario = Scenario::walk;
  double duration_s = 60.0;  // (0, 86400]
  std::uint64_t seed = 1;
  base::geo::Geodetic anchor{43.7384, 7.4246};  // Monaco; W is the UTM grid of its zone, shifted to it
  Eigen::Vector3d start_W_m = Eigen::Vector3d::Zero();  // ground point at t = 0; z orthometric (EGM96)
  // The Earth's magnetic field: WMM2025 (geo::MagneticModel) at the anchor, the start height and
  // `decimal_year` when earth_field_from_wmm, else earth_field_enu_uT (true east-north-up, µT;
  // the default is WMM2025's value for Monaco in 2026.0: declination +3.2°, dip 59.8°, 47.1 µT).
  bool earth_field_from_wmm = true;
  double decimal_year = 2026.0;  // within WMM2025's validity, [2025, 2030]
  Eigen::Vector3d earth_field_enu_uT{1.31, 23.64, -40.75};
  // Add the Earth's rotation (7.292e-5 rad/s) to the gyro's input. Off by default: AVE's filters
  // treat W as inertial, and the phone gyro's turn-on bias (~0.5 °/s) dwarfs it.
  bool earth_rotation = false;
  std::filesystem::path geoid_grid = base::geo::default_egm96_grid_path();

  GyroOptions gyro{};
  AccelOptions accel{};
  MagOptions mag{};
  GnssOptions gnss{};
  CameraOptions camera{};
  ClockOptions clock{};
  DeliveryOptions imu_delivery{};  // gyro and accel (separate Android sensor events)
  DeliveryOptions mag_delivery{.latency_s = 0.002, .jitter_mean_s = 0.0005, .burst_rate_hz = 0.05, .burst_mean_duration_s = 0.04};
  // A phone's location API delivers a fix ~0.1–0.3 s after its measurement epoch.
  DeliveryOptions gnss_delivery{.latency_s = 0.15, .jitter_mean_s = 0.05, .burst_rate_hz = 0.0, .burst_mean_duration_s = 0.0};
  // Frames arrive after readout and ISP processing (~30 ms after exposure end).
  DeliveryOptions camera_delivery{.latency_s = 0.03, .jitter_mean_s = 0.003, .burst_rate_hz = 0.02, .burst_mean_duration_s = 0.1};
};

// What the run drew and derived: the values an estimator is meant to recover.
struct SimTruthParameters {
  double gravity_m_s2 = 0.0;           // normal gravity at the anchor (Somigliana, free-air corrected)
  double grid_convergence_rad = 0.0;   // γ at the anchor: grid north clockwise of true north
  double geoid_undulation_m = 0.0;     // N at the anchor: h_ellipsoid = h_msl + N
  Eigen::Vector3d earth_field_enu_uT = Eigen::Vector3d::Zero();  // the field used (WMM or the option)
  Eigen::Vector3d earth_field_W_uT = Eigen::Vector3d::Zero();    // the same, rotated into W
  Eigen::Vector3d earth_rate_W_rad_s = Eigen::Vector3d::Zero();  // zero unless earth_rotation
  InertialErrors gyro;   // turn-on bias rad/s, M
  InertialErrors accel;  // turn-on bias m/s², M
  MagErrors mag;
  std::vector<MagDisturbance> mag_disturbances;  // all of them, random and requested, sorted
  double clock_drift_ppm = 0.0;
  std::int64_t device_epoch_ns = 0;
  std::int64_t host_epoch_ns = 0;
};

// The true state at one true time. Rows exist at every IMU, magnetometer and GNSS sample time and
// every frame's true mid-exposure time.
struct TruthSample {
  std::int64_t true_ns = 0;
  std::int64_t device_ns = 0;  // the device clock at true_ns (for frames: not the noisy stamp)
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_W_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_W_m_s2 = Eigen::Vector3d::Zero();  // kinematic acceleration (no gravity)
  Eigen::Quaterniond q_W_B = Eigen::Quaterniond::Identity();
  Eigen::Vector3d omega_B_rad_s = Eigen::Vector3d::Zero();  // relative to W
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();   // total bias b(t) at the latest IMU sample <= t
  Eigen::Vector3d accel_bias_m_s2 = Eigen::Vector3d::Zero();
};

struct SimLog {
  SimOptions options;
  SimTruthParameters params;
  std::vector<base::core::GyroSample> gyro;
  std::vector<base::core::AccelSample> accel;  // same sample times as gyro
  std::vector<base::core::MagSample> mag;
  std::vector<base::core::GnssFix> gnss;
  std::vector<base::core::FrameTiming> frames;
  std::vector<std::int64_t> frame_true_mid_ns;  // per frame: the true mid-exposure time
  std::vector<TruthSample> truth;               // sorted by true_ns (and so by device_ns)

  // The truth at a true time: the row itself when one exists, else interpolated between the two
  // rows around it (linear, slerp for q; biases from the earlier row). Throws std::out_of_range
  // outside [truth.front().true_ns, truth.back().true_ns].
  TruthSample truth_at_true(std::int64_t true_ns) const;
  // The same, indexed by the device clock: exact for every sample's device_ns (IMU, mag, GNSS);
  // a frame's stamp carries timestamp noise, so use frame_truth for frames.
  TruthSample truth_at_device(std::int64_t device_ns) const;
  // The truth at frames[i]'s true mid-exposure. Throws std::out_of_range for a bad index.
  TruthSample frame_truth(std::size_t i) const;
};

// Runs the scenario. Throws std::invalid_argument for invalid options (naming the option; a
// decimal_year outside WMM2025's validity is std::out_of_range) and ave::base::core::InputError when the
// geoid grid cannot be read.
SimLog simulate(const SimOptions& options);

// Normal gravity (Somigliana's formula, WGS84) at a latitude, minus the free-air gradient
// 3.086e-6 s⁻² per metre of height.
double normal_gravity_m_s2(double lat_deg, double h_m);

} // namespace ave::fusion::sim
