#pragma once
// One simulator per sensor (in the manner of PX4's SITL sensor models), each with its own options
// struct and its own random stream. Defaults are phone-grade values from datasheets of the parts
// phones carry (Bosch BMI160, TDK InvenSense ICM-20600, AKM AK09918, Bosch BMM150) and from
// published phone GNSS accuracy; every figure says where it comes from. Units are SI (rad/s,
// m/s², µT, m, s) unless a name says otherwise.
#include "fusion/sim/random.hpp"
#include "fusion/sim/trajectory.hpp"
#include "ave/base/core/sensor_samples.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <optional>
#include <vector>

namespace ave::base::geo {
class WorldFrame;
class Egm96Geoid;
} // namespace ave::base::geo

namespace ave::fusion::sim {

// A window of true time [start_s, start_s + duration_s), seconds from the start of the run.
struct TimeWindow {
  double start_s = 0.0;
  double duration_s = 0.0;
  bool contains(double t_s) const { return t_s >= start_s && t_s < start_s + duration_s; }
};

// ---------------------------------------------------------------------------------------------
// Inertial sensors. The measurement is y = sat(quant(M · x + b(t) + n)), with x the true rate
// (gyro) or specific force (accel) in B, M = (I + diag(s)) · (I + A) the scale-factor error s
// and the non-orthogonal axis misalignment A (zero diagonal, six independent entries: a full 3×3
// matrix), b(t) = turn-on bias + bias random walk + Gauss-Markov bias instability, and n white.
// Every σ below is a 1-sigma of a zero-mean normal, drawn per axis at turn-on (or per sample).

struct GyroOptions {
  double rate_hz = 200.0;  // Android SENSOR_DELAY_FASTEST on most phones: 200–500 Hz
  // White rate noise: BMI160 0.007 °/s/√Hz, ICM-20600 0.004 °/s/√Hz -> 0.007 °/s/√Hz.
  double noise_density_rad_s_sqrt_hz = 1.2217e-4;
  // Rate random walk of the bias (the Allan +1/2 slope): ~0.1 °/h/√s is typical of MEMS gyros of
  // this class (not in phone datasheets; from Allan analyses of phone IMUs, e.g. Kalibr/VINS
  // configurations for phones use 1e-5..4e-5 rad/s²/√Hz).
  double bias_random_walk_rad_s2_sqrt_hz = 2.0e-5;
  // Bias instability (Allan floor) as a first-order Gauss-Markov process: σ ~10 °/h, τ 100 s.
  double bias_instability_rad_s = 4.85e-5;
  double bias_correlation_time_s = 100.0;
  // Turn-on bias (zero-rate offset): BMI160 ±3 °/s, ICM-20600 ±1 °/s (max, uncalibrated);
  // a phone's factory calibration leaves ~0.5 °/s.
  double turn_on_bias_sigma_rad_s = 8.73e-3;
  double scale_factor_sigma = 0.003;   // BMI160 sensitivity tolerance ±1 % (max)
  double misalignment_sigma_rad = 0.002;  // cross-axis sensitivity ±1 % (max), ~0.1° after assembly
  // 16-bit at ±2000 °/s: 16.4 LSB/(°/s) -> 1.064e-3 rad/s per LSB; 0 disables.
  double quantization_rad_s = 1.0642e-3;
  double saturation_rad_s = 34.907;  // ±2000 °/s range; 0 disables
};

struct AccelOptions {
  double rate_hz = 200.0;  // the IMU's accelerometer shares the gyro's sample times
  // BMI160 180 µg/√Hz, ICM-20600 100 µg/√Hz -> 150 µg/√Hz.
  double noise_density_m_s2_sqrt_hz = 1.471e-3;
  double bias_random_walk_m_s3_sqrt_hz = 2.0e-4;  // phone Allan analyses: 1e-4..1e-3 m/s³/√Hz
  double bias_instability_m_s2 = 4.0e-4;          // ~40 µg floor
  double bias_correlation_time_s = 100.0;
  // Zero-g offset: BMI160 ±40 mg, ICM-20600 ±25 mg (max); ~10 mg after factory calibration.
  double turn_on_bias_sigma_m_s2 = 0.1;
  double scale_factor_sigma = 0.005;      // sensitivity tolerance ±1 % (max)
  double misalignment_sigma_rad = 0.002;  // cross-axis ±1 % (max)
  // 16-bit at ±8 g: 4096 LSB/g -> 2.394e-3 m/s² per LSB; 0 disables.
  double quantization_m_s2 = 2.394e-3;
  double saturation_m_s2 = 78.453;  // ±8 g; 0 disables
};

// The drawn (true) constant errors of one inertial sensor.
struct InertialErrors {
  Eigen::Vector3d turn_on_bias = Eigen::Vector3d::Zero();
  Eigen::Matrix3d transform = Eigen::Matrix3d::Identity();  // M = (I + diag(s)) (I + A)
};

// The shared inertial error model; GyroSim and AccelSim give it their options.
class InertialErrorModel {
public:
  struct Parameters {
    double rate_hz, noise_density, bias_random_walk, bias_instability, bias_correlation_time_s,
        turn_on_bias_sigma, scale_factor_sigma, misalignment_sigma, quantization, saturation;
  };
  // Draws the turn-on errors from `rng`. Throws std::invalid_argument for a non-positive rate,
  // negative σ, or a non-positive correlation time with a non-zero instability.
  InertialErrorModel(const Parameters& p, Rng rng);
  // Advances the bias by dt_s (>= 0; 0 for the first sample), then returns the measurement of x.
  Eigen::Vector3d measure(const Eigen::Vector3d& x, double dt_s);
  // The current total bias b(t) (what the measurement of x = 0 averages to, before M's effect).
  Eigen::Vector3d bias() const { return errors_.turn_on_bias + random_walk_ + gauss_markov_; }
  const InertialErrors& errors() const { return errors_; }

private:
  Parameters p_;
  Rng rng_;
  InertialErrors errors_;
  Eigen::Vector3d random_walk_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d gauss_markov_ = Eigen::Vector3d::Zero();
};

class GyroSim {
public:
  GyroSim(const GyroOptions& options, Rng rng);
  // omega_B: true angular rate of B (inertial, rad/s) in B.
  Eigen::Vector3d measure(const Eigen::Vector3d& omega_B_rad_s, double dt_s) { return model_.measure(omega_B_rad_s, dt_s); }
  Eigen::Vector3d bias_rad_s() const { return model_.bias(); }
  const InertialErrors& errors() const { return model_.errors(); }

private:
  InertialErrorModel model_;
};

class AccelSim {
public:
  AccelSim(const AccelOptions& options, Rng rng);
  // f_B: true specific force in B (a - g: +g up at rest), m/s².
  Eigen::Vector3d measure(const Eigen::Vector3d& f_B_m_s2, double dt_s) { return model_.measure(f_B_m_s2, dt_s); }
  Eigen::Vector3d bias_m_s2() const { return model_.bias(); }
  const InertialErrors& errors() const { return model_.errors(); }

private:
  InertialErrorModel model_;
};

// ---------------------------------------------------------------------------------------------
// Magnetometer: m_B = sat(quant(S · (R_W_Bᵀ (B_W + d_W(t))) + h + n)), soft iron S (3×3), hard
// iron h (µT), disturbances d_W (fields of nearby magnets or steel, fixed in W, switched on and off
// with raised-cosine ramps).

struct MagDisturbance {
  double start_s = 0.0;     // true time the ramp-up begins
  double duration_s = 5.0;  // ramp-up start to ramp-down end
  double ramp_s = 0.5;      // raised-cosine ramp at each end (<= duration/2)
  Eigen::Vector3d field_W_uT = Eigen::Vector3d::Zero();  // added field at full strength, in W
  // Envelope in [0, 1] at true time t_s.
  double envelope(double t_s) const;
};

struct MagOptions {
  double rate_hz = 50.0;          // Android magnetometers: 50–100 Hz
  double noise_sigma_uT = 0.3;    // per sample: BMM150 0.3 µT (xy, high-accuracy preset), AK09918 ~0.2–0.4
  double hard_iron_sigma_uT = 15.0;  // phones' speakers, vibration motors, camera magnets: tens of µT
  double soft_iron_diagonal_sigma = 0.03;  // soft-iron gain error (1-sigma, per axis)
  double soft_iron_off_diagonal_sigma = 0.02;  // symmetric cross-coupling
  double quantization_uT = 0.15;  // AK09918: 0.15 µT/LSB; 0 disables
  double saturation_uT = 4912.0;  // AK09918: ±4912 µT; 0 disables
  // When true, simulate() adds one disturbance per started minute of the run: start uniform in
  // [10, 45] s into the minute, 3–8 s long, 10–50 µT in a random direction.
  bool random_disturbances = true;
  std::vector<MagDisturbance> disturbances;  // added to the random ones
};

struct MagErrors {
  Eigen::Vector3d hard_iron_uT = Eigen::Vector3d::Zero();
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
};

class MagSim {
public:
  // B_W_uT: the Earth's field in W (grid ENU); disturbances as resolved by the caller.
  // Throws std::invalid_argument for a non-positive rate or negative σ.
  MagSim(const MagOptions& options, Rng rng, const Eigen::Vector3d& B_W_uT, std::vector<MagDisturbance> disturbances);
  Eigen::Vector3d measure(double t_s, const Eigen::Quaterniond& q_W_B);
  // The field in W at t_s without sensor errors: B_W + disturbances.
  Eigen::Vector3d field_W_uT(double t_s) const;
  const MagErrors& errors() const { return errors_; }
  const std::vector<MagDisturbance>& disturbances() const { return disturbances_; }

private:
  MagOptions options_;
  Rng rng_;
  Eigen::Vector3d B_W_uT_;
  std::vector<MagDisturbance> disturbances_;
  MagErrors errors_;
};

// ---------------------------------------------------------------------------------------------
// GNSS: position error = white + first-order Gauss-Markov (multipath, atmosphere: correlated over
// tens of seconds), per axis east/north/up; velocity error white. The fix reports per-axis 1-σ
// accuracies (the model's total σ times `reported_accuracy_scale`). Outages drop fixes (the
// correlated error keeps evolving). Smartphones: ~4.9 m 95 % radius in open sky (gps.gov,
// "GPS Accuracy"), i.e. ~2.0 m per-axis σ; vertical ~1.5× horizontal.

struct GnssOptions {
  double rate_hz = 1.0;                  // 1–10 Hz
  double horizontal_white_sigma_m = 0.7;
  double vertical_white_sigma_m = 1.2;
  double horizontal_correlated_sigma_m = 1.9;  // steady-state σ of the Gauss-Markov part
  double vertical_correlated_sigma_m = 2.8;
  double correlation_time_s = 60.0;
  double velocity_sigma_m_s = 0.15;  // Doppler velocity, per axis
  bool report_velocity = true;
  double reported_accuracy_scale = 1.0;  // reported σ / true σ (receivers are often optimistic: < 1)
  std::vector<TimeWindow> outages;       // no fixes with epochs inside these windows
};

class GnssSim {
public:
  // Throws std::invalid_argument for a rate outside [0.1, 20] Hz, negative σ, or a non-positive
  // correlation time.
  GnssSim(const GnssOptions& options, Rng rng, const base::geo::WorldFrame& frame, const base::geo::Egm96Geoid& geoid);
  // The fix for the epoch at true time t_s (call in increasing t_s) from the true state; nullopt
  // inside an outage. The fix's times are left 0 for the caller's clocks.
  std::optional<base::core::GnssFix> measure(double t_s, const TrajectoryState& truth);

private:
  GnssOptions options_;
  Rng rng_;
  const base::geo::WorldFrame* frame_;
  const base::geo::Egm96Geoid* geoid_;
  Eigen::Vector3d correlated_m_ = Eigen::Vector3d::Zero();
  std::optional<double> last_t_s_;
};

// ---------------------------------------------------------------------------------------------
// Camera frame timing: exposure starts every 1/fps with jitter on the true start, a fixed
// exposure, and noise on the reported timestamp.

struct CameraOptions {
  double fps = 30.0;
  double exposure_s = 0.008;                 // a bright outdoor scene; phones: 1–33 ms
  double start_jitter_sigma_s = 2.0e-4;      // frame-to-frame variation of the true start
  double timestamp_noise_sigma_s = 1.0e-4;   // error of the reported start timestamp
  double first_frame_s = 0.0107;             // true start of frame 0
};

struct FrameEvent {
  std::uint64_t frame_id = 0;
  double true_start_s = 0.0;    // true time exposure starts
  double exposure_s = 0.0;
  double stamp_error_s = 0.0;   // reported start - true start, in true seconds
  double true_mid_s() const { return true_start_s + 0.5 * exposure_s; }
};

class CameraTimingSim {
public:
  // Throws std::invalid_argument for fps outside (0, 1000], an exposure not shorter than the frame
  // period, or negative σ.
  CameraTimingSim(const CameraOptions& options, Rng rng);
  // The next frame (ids count from 0; true starts strictly increase).
  FrameEvent next();

private:
  CameraOptions options_;
  Rng rng_;
  std::uint64_t next_id_ = 0;
  double last_start_s_ = -1.0;
};

// ---------------------------------------------------------------------------------------------
// Clocks. True time t (ns from the start of the run) is the host's CLOCK_MONOTONIC minus
// host_epoch_ns: the host clock is the reference. The device clock runs at (1 + drift) and reads
// device_epoch_ns at t = 0: device_ns = device_epoch_ns + round(t_ns · (1 + drift_ppm · 1e-6)).

struct ClockOptions {
  std::int64_t host_epoch_ns = 1'000'000'000'000;    // host uptime at t = 0 (1000 s)
  std::int64_t device_epoch_ns = 5'000'000'000'000;  // device clock at t = 0 (5000 s)
  double drift_ppm_sigma = 20.0;  // crystal tolerance: ±20–50 ppm
};

class DeviceClock {
public:
  DeviceClock(std::int64_t device_epoch_ns, double drift_ppm) : epoch_ns_(device_epoch_ns), drift_ppm_(drift_ppm) {}
  std::int64_t device_ns(std::int64_t true_ns) const;
  // Inverse of device_ns (to the nearest ns).
  std::int64_t true_ns(std::int64_t device_ns) const;
  double drift_ppm() const { return drift_ppm_; }
  std::int64_t epoch_ns() const { return epoch_ns_; }

private:
  std::int64_t epoch_ns_;
  double drift_ppm_;
};

// When a sample reaches the host: host_ns = host_epoch + t + latency + exponential jitter; during a
// burst (the OS holding events back, e.g. a busy sensor hub or a GC pause) every sample is held
// and delivered together at the burst's end. Delivery keeps the order of samples (FIFO).
struct DeliveryOptions {
  double latency_s = 0.001;       // fixed part
  double jitter_mean_s = 0.0003;  // mean of the exponential part
  double burst_rate_hz = 0.05;    // bursts per second (Poisson); 0 disables
  double burst_mean_duration_s = 0.04;
};

class DeliverySim {
public:
  DeliverySim(const DeliveryOptions& options, std::int64_t host_epoch_ns, Rng rng);
  // The host arrival time of a sample taken at `true_ns`; call in non-decreasing true_ns.
  std::int64_t host_ns(std::int64_t true_ns);

private:
  DeliveryOptions options_;
  std::int64_t host_epoch_ns_;
  Rng rng_;
  double burst_start_s_ = 0.0, burst_end_s_ = 0.0;
  std::int64_t last_host_ns_ = 0;
  void draw_next_burst(double after_s);
};

} // namespace ave::fusion::sim
