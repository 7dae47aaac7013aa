#pragma once
// Attitude and gyro-bias estimation from gyroscope, accelerometer and (optionally) magnetometer:
// a multiplicative (error-state) Kalman filter.
//
// Frames and conventions (../shared/design/CONVENTIONS.md): W is east-north-up (z up), B the
// device's sensor frame; q_W_B is a Hamilton unit quaternion that rotates body coordinates into W
// (BROAD's and VQF's q_ES). Heading is to TRUE north when the magnetic reference carries the
// declination (set_magnetic_reference from the World Magnetic Model); with declination 0 it is
// to magnetic north (what BROAD's reference frame uses).
//
// State: q_W_B and the gyro bias b_g (body, rad/s). The 6x6 error covariance is on
// [δθ_W (world-frame rotation error, rad), δb_g (rad/s)]; q_true = Exp(δθ_W) ⊗ q_est. In this
// parametrisation δθ_W.z is the heading error and δθ_W.x/y the tilt, so the accelerometer and the
// magnetometer updates are scalar updates with unit H rows (see src/orientation_filter.cpp).
//
// Time: device nanoseconds. Samples may arrive out of order within `reorder_window_ns`; the
// filter processes them in device-time order once they are older than the newest sample by
// more than the window (or on flush()). A gyro sample at t covers the interval since the
// previous gyro sample (rates are averages over the sample period, as IMU drivers deliver them).
//
// Offline: with keep_smoother_history, smooth() runs a Rauch-Tung-Striebel smoother on the error
// state over everything processed (see smooth()).
//
// Thread safety: none inside; one instance per thread. No global state; for the same input
// sequence the output is bit-identical.
#include "ave/base/core/sensor_samples.hpp"
#include "ave/base/options/options.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ave::fusion::orientation {

enum class OrientationMode {
  imu_6d,   // gyro + accelerometer; heading is gyro-integrated only (drifts)
  marg_9d,  // + magnetometer heading
};

// All tuning in one place; ONE parameter set is used for every data set (BROAD included).
// Printable (to_string) and parsable (parse) as "key=value" lines, so a run can record it.
struct OrientationFilterOptions {
  OrientationMode mode = OrientationMode::marg_9d;

  // Noise is given as densities, so one parameter set works at any sample rate: a measurement
  // taken every dt seconds gets variance density^2 / dt. The ratio of a measurement density to
  // the gyro density is the time constant (s) over which that sensor corrects the gyro.
  // --- process noise -------------------------------------------------------------------------
  double gyro_noise_rad_s_sqrt_hz = 0.003;       // angle random walk (incl. unmodelled scale errors)
  // Rate-proportional part of the angle random walk (scale factor, misalignment): the density
  // grows by this times |ω| (rad/s per rad/s per sqrt(Hz)).
  double gyro_rate_noise_sqrt_s = 0.0;
  double gyro_bias_walk_rad_s_sqrt_s = 1.0e-5;   // bias random walk, (rad/s)/sqrt(s)
  double initial_bias_sigma_rad_s = 0.01;        // prior on each bias axis
  double max_bias_rad_s = 0.2;                   // |bias| per axis is clamped to this (sanity bound)

  // --- accelerometer (gravity direction) -----------------------------------------------------
  double gravity_m_s2 = 9.80665;
  // The specific force is averaged in W (first-order low-pass, this time constant) before the tilt
  // update, so linear accelerations that come and go (handheld motion) cancel; each correction
  // rotates the averaged vector with the state so the average stays consistent.
  double accel_lowpass_s = 2.0;
  double accel_tilt_noise_rad_sqrt_s = 0.005;    // tilt measurement density
  double accel_norm_gate_m_s2 = 2.0;             // | |f_lowpassed| - g | beyond this: rejected
  double accel_norm_inflation = 0.5;             // sigma *= 1 + this * | |f_lowpassed| - g | (per m/s^2)
  double accel_innovation_gate = 5.0;            // chi gate (sigmas) on each tilt innovation
  // Unmodelled accelerometer errors (consider covariance): the filter does not estimate the
  // accelerometer's zero-g offset and axis misalignment, and its tilt reference inherits them
  // (a bias b tilts it by b_⊥/g; the magnetometer heading then errs by tan(dip) times the tilt
  // about the field's horizontal direction). They are not reduced by any update here, so they are
  // reported in unmodelled_rotation_cov_rad2() for those who publish an attitude's covariance
  // (frame poses), and leave the filter's gains alone. Defaults: phone-grade, ~10 mg zero-g offset
  // after factory calibration, ±1 % cross-axis sensitivity (0.1°).
  double accel_bias_sigma_m_s2 = 0.1;
  double accel_misalignment_sigma_rad = 0.002;

  // --- magnetometer (heading) ----------------------------------------------------------------
  double mag_heading_noise_rad_sqrt_s = 0.05;    // heading measurement density
  // Disturbance test against the reference field: relative strength and dip gates.
  double mag_norm_gate_rel = 0.05;
  double mag_dip_gate_rad = 0.1745;              // 10 degrees
  // After this long without an accepted heading update the heading innovation is accepted
  // whatever its size (the covariance is widened to it), so a long disturbance cannot lock out
  // the magnetometer for good.
  double mag_innovation_gate = 5.0;
  double mag_relock_s = 2.0;
  // After such a long rejection, heading updates (the relock included) resume only once the
  // field has passed the strength/dip test continuously for this long: a disturbance's
  // ramp-down that passes the test for a moment must not be taken for the clean field.
  double mag_relock_hold_s = 1.0;
  // Learn the reference strength/dip from the data (indoor fields differ from WMM): the first
  // `mag_learn_init_s` seconds of data set it, then undisturbed samples adapt it slowly.
  bool mag_learn_reference = true;
  double mag_learn_init_s = 1.0;
  double mag_learn_tau_s = 30.0;
  // A persistent, consistent disturbance becomes the new reference after this much time spent
  // moving (rate above the threshold): a magnet next to a parked device must not take over.
  double mag_new_reference_s = 20.0;
  double mag_new_reference_min_rate_rad_s = 0.35;

  // --- rest detection ------------------------------------------------------------------------
  double rest_gyro_rad_s = 0.035;           // max |ω - mean ω| while at rest
  double rest_accel_m_s2 = 0.5;             // max |f - mean f| while at rest
  double rest_min_s = 1.5;                  // how long the thresholds must hold
  double rest_filter_s = 0.5;               // time constant of the running means
  double rest_bias_noise_rad_s_sqrt_s = 0.002; // density of the "mean ω = b_g" measurement at rest

  // --- input sanity --------------------------------------------------------------------------
  std::uint32_t stuck_max_repeats = 32;     // more bit-identical samples in a row: sensor stuck

  // --- time handling -------------------------------------------------------------------------
  std::int64_t reorder_window_ns = 20'000'000;   // out-of-order tolerance
  std::int64_t max_gap_ns = 500'000'000;         // longer gaps are not integrated (counted)
  std::size_t history_capacity = 2048;           // states kept for estimate_at()
  // Offline: keep what a Rauch-Tung-Striebel smoother needs (smooth()): at every propagation
  // or covariance change the nominal state and error covariance before and after it and the
  // error-state transition, about 800 bytes per event (one event per synchronous step; per
  // gyro, accelerometer and magnetometer sample on the asynchronous path). Off in the causal
  // path: it costs one predictable branch per propagation there.
  bool keep_smoother_history = false;

  // --- magnetometer hard-iron calibration (online) -------------------------------------------
  // Estimates a body-frame offset b (µT) from decimated samples by Gauss-Newton on two residuals
  // per sample: |m - b| = |B| (sphere, radius = the SET reference strength, e.g. WMM) and
  // up_B·(m - b) = -|B| sin(dip) (the vertical component; up_B from the filter's tilt, which does
  // not depend on the magnetometer). The vertical residual makes rotation about one axis (a
  // walker's yaw) enough. Used only with a set reference, when the samples' geometry is worth
  // at least `min_spread_rad` of rotation and the fit's residual RMS and σ(b) are small. First
  // applied only when |b| is above the deadband and the offset makes the field strength markedly
  // steadier (and agrees with the reference-free sphere fit when the samples spread in 3D), so
  // calibrated fields, as phones deliver, are left untouched; the heading and the gyro bias
  // about up are then re-opened and the strength/dip re-learned. Later estimates are blended in
  // slowly. Samples the disturbance test rejects are excluded once applied. Soft iron is not
  // estimated (not observable from rotation about one axis; it is the residual error).
  bool mag_hard_iron_calibration = true;
  double mag_hard_iron_min_spread_rad = 1.0472;   // 60 degrees
  double mag_hard_iron_max_residual_rel = 0.06;   // residual RMS / |B|
  double mag_hard_iron_max_sigma_uT = 1.0;        // largest σ of b (residual-scaled)
  double mag_hard_iron_min_offset_uT = 5.0;       // |b| deadband before the first application
  double mag_hard_iron_radius_gate_rel = 0.25;    // mean |m - b| within this of |B|
  double mag_hard_iron_tau_s = 30.0;              // later estimates are blended in this slowly

  // --- linear-acceleration compensation (set_linear_acceleration_W) -------------------------
  // An a_W estimate older (or newer) than this relative to an accelerometer sample is ignored.
  double linear_accel_timeout_s = 1.0;
  // Correlation time of the a_W estimate's error: its σ enters the tilt density as
  // (σ/g)·sqrt(2τ) (a first-order Gauss-Markov error seen as white noise).
  double linear_accel_correlation_s = 1.0;

  // The one list of the members (ave/base/options): keys, units, ranges; it drives to_string,
  // parse, JSON and docs/CONFIG.md's table.
  void visit(base::options::Fields& f);
  std::string to_string() const;
  // Parses "key=value" lines (as to_string writes; '#' starts a comment). Unknown keys, bad
  // values and values out of range throw ave::base::core::InputError naming `source`.
  static OrientationFilterOptions parse(const std::string& text, const std::string& source = "options");
  // Throws std::invalid_argument naming the first value out of its range.
  void validate() const;
};

// The reference magnetic field: strength, dip (inclination, positive down) and declination
// (east of true north). For outdoor use, fill it from the World Magnetic Model: the total_uT,
// inclination_rad and declination_rad of ave::base::geo::MagneticModel::wmm2025().field(...).
struct MagneticReference {
  double total_uT = 50.0;
  double inclination_rad = 1.17;
  double declination_rad = 0.0;
};

// One state, as colleagues building frame poses need it.
struct OrientationEstimate {
  std::int64_t device_ns = 0;
  Eigen::Quaterniond q_W_B = Eigen::Quaterniond::Identity();
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();
  // Covariance of δθ_W (world-frame rotation error, rad^2); heading variance is (2,2).
  Eigen::Matrix3d rotation_cov_rad2 = Eigen::Matrix3d::Identity();
  Eigen::Vector3d omega_B_rad_s = Eigen::Vector3d::Zero();   // bias-corrected rate
  bool at_rest = false;
  bool mag_used = false;   // the last magnetometer sample updated heading
};

// Counters of everything the filter refused or repaired, by reason.
struct OrientationWarnings {
  std::uint64_t non_finite_samples = 0;     // NaN/inf components: dropped
  std::uint64_t late_samples = 0;           // older than the reorder window: dropped
  std::uint64_t duplicate_samples = 0;      // same sensor, same device time: dropped
  std::uint64_t gaps = 0;                   // gyro gaps longer than max_gap_ns: not integrated
  std::uint64_t stuck_sensor_runs = 0;      // runs of bit-identical samples (a frozen sensor)
  std::uint64_t stuck_samples_dropped = 0;  // samples dropped inside such runs
  std::uint64_t accel_rejected = 0;         // |f| far from g or innovation outside the gate
  std::uint64_t mag_rejected = 0;           // disturbance test or innovation gate
  std::uint64_t mag_reference_changes = 0;  // persistent disturbance accepted as new reference
  std::uint64_t covariance_repairs = 0;     // non-finite/indefinite covariance reset
  std::uint64_t total() const;
};

// The state at `device_ns` from states sorted by time (e.g. OrientationFilter::smooth()): slerp
// of the attitude, linear interpolation of bias, rate and covariance; nullopt outside them.
std::optional<OrientationEstimate> interpolate_estimate(const std::vector<OrientationEstimate>& states,
                                                        std::int64_t device_ns);

class OrientationFilter {
public:
  explicit OrientationFilter(OrientationFilterOptions options = {});
  // A value: copies are independent filters with the same state. A moved-from filter may only be
  // assigned to or destroyed.
  OrientationFilter(const OrientationFilter& other);
  OrientationFilter& operator=(const OrientationFilter& other);
  OrientationFilter(OrientationFilter&& other) noexcept;
  OrientationFilter& operator=(OrientationFilter&& other) noexcept;
  ~OrientationFilter();

  // Sets the expected field (e.g. from ave::base::geo::MagneticModel::wmm2025().field(...)). With
  // mag_learn_reference the strength/dip are then only the starting point; declination is kept.
  // Throws std::invalid_argument for non-finite values or total_uT <= 0.
  void set_magnetic_reference(const MagneticReference& reference);

  // Asynchronous input, any order within the reorder window. Bad samples are counted, never thrown.
  void add_gyro(const base::core::GyroSample& s);
  void add_accel(const base::core::AccelSample& s);
  void add_mag(const base::core::MagSample& s);
  // Processes everything still in the reorder buffer.
  void flush();

  // Synchronous input (all sensors sampled together, e.g. BROAD or a fused IMU driver): the
  // gyro first, then accel and mag at the same device time. Bypasses the reorder buffer;
  // must not be mixed with add_*() on one instance. `mag_B_uT` may be null (or ignored in 6D).
  void update(std::int64_t device_ns, const Eigen::Vector3d& gyro_B_rad_s,
              const Eigen::Vector3d& accel_B_m_s2, const Eigen::Vector3d* mag_B_uT);

  bool initialized() const;
  // The newest processed state; nullopt before initialisation (first accelerometer sample).
  std::optional<OrientationEstimate> current() const;
  // The state at `device_ns`, slerped between the stored states around it; nullopt when the time
  // lies outside the history (older than history_capacity states, or newer than current()).
  std::optional<OrientationEstimate> estimate_at(std::int64_t device_ns) const;

  // Linear acceleration of the device in W (this filter's W: ENU to true north, m/s², without
  // gravity) at `device_ns`, with a 1-σ per axis. The accelerometer update then takes gravity
  // from f_W - a_W instead of f_W, with σ added to its noise; an estimate further than
  // linear_accel_timeout_s from an accelerometer sample is not used. Non-finite values or
  // σ < 0 clear the estimate. Without calls the filter is unchanged.
  void set_linear_acceleration_W(std::int64_t device_ns, const Eigen::Vector3d& a_W_m_s2, double sigma_m_s2);
  // The same with one horizontal direction of different uncertainty: `sigma_m_s2` across it,
  // `along_sigma_m_s2` along the horizontal unit vector `along_W` (a vehicle's track, whose
  // along-track acceleration comes from GNSS speed differences, or is unknown in an outage). The
  // tilt update is then split into its components about the along- and cross-track axes; an
  // infinite along_sigma drops the one the along-track acceleration corrupts (the tilt about the
  // cross-track axis, i.e. the pitch of a vehicle, then runs on the gyro and its variance grows
  // honestly). A non-finite or zero along_W gives the isotropic form with sigma_m_s2.
  void set_linear_acceleration_W(std::int64_t device_ns, const Eigen::Vector3d& a_W_m_s2, double sigma_m_s2,
                                 const Eigen::Vector3d& along_W, double along_sigma_m_s2);

  // Offline (keep_smoother_history): the Rauch-Tung-Striebel smoothed states, one per distinct
  // device time of the kept events, in increasing time. The backward pass runs on the error
  // state [δθ_W, δb_g] with the multiplicative correction q_s = Exp(δθ_s) ⊗ q_filtered; it does
  // not reach back across a chain break (initialisation, the first heading, a covariance repair),
  // where the smoothed state restarts from the filtered one. Covariance inflations (gyro gaps,
  // the magnetometer relock, the hard-iron application) are transitions with F = I and Q the
  // added covariance. Empty without keep_smoother_history or before initialisation.
  std::vector<OrientationEstimate> smooth() const;
  // Number of smoother events kept (0 without keep_smoother_history).
  std::size_t smoother_events() const;

  const OrientationWarnings& warnings() const;
  const OrientationFilterOptions& options() const;
  // Covariance (rad², this filter's W) of the attitude error from the unmodelled accelerometer
  // errors (accel_bias_sigma_m_s2, accel_misalignment_sigma_rad): per tilt axis s² = (σ_b/g)² +
  // σ_m², and tan²(dip)·s² on the heading while the magnetometer sets it (marg_9d, heading
  // initialised). Add it to rotation_cov_rad2 for an honest attitude covariance; it is not part
  // of the filter's own covariance, so the navigation filter, where the accelerometer bias and the
  // tilt it causes cancel in the horizontal acceleration, is not fed it.
  Eigen::Matrix3d unmodelled_rotation_cov_rad2() const;
  // Reference field the disturbance test uses now (learned or set).
  MagneticReference magnetic_reference() const;
  // Hard-iron offset applied to the magnetometer (µT, body); zero until calibration engages.
  Eigen::Vector3d mag_hard_iron_uT() const;

private:
  // State and processing (src/orientation_filter_impl.hpp), one file per concern in src/.
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace ave::fusion::orientation
