#pragma once
// Loosely coupled GNSS/INS position and velocity in the world frame W (ENU at the world's anchor,
// y = grid north, z = orthometric height; docs/ARCHITECTURE.md), as a linear Kalman filter.
//
// State x = [p_W (m), v_W (m/s), b_a (accelerometer bias, body frame B, m/s²)], 9 elements.
// Inputs: specific force f_B at accelerometer times with the attitude R_W_B of that time (from the
// orientation filter), so a_W = R_W_B (f_B - b_a) - g e_z. Given R_W_B the model is linear, and
// between two inputs the acceleration is taken linear in time (trapezoidal integration).
// Process noise: the accelerometer's white-noise density, a bias random walk, and the attitude
// error's effect on a_W (|f| δθ, the main dead-reckoning error), modelled as white noise of
// density 2 σ² τ (a first-order Gauss-Markov error of variance σ² and correlation time τ; the
// default τ = 10 s because over an outage the attitude error is bias-like: with τ = 1 s the
// covariance grew ~3x too slowly and the first fix after a 20 s outage was rejected).
// Vehicles: an optional non-holonomic constraint (zero lateral and vertical body velocity,
// see NavigationOptions) for inputs that carry the vehicle's forward axis.
// Reported covariance: the position block of NavState::P adds the correlated part of the GNSS
// error (gnss_correlated_fraction), which the white-fix updates cannot average away.
// Measurements: GNSS positions in W with the receiver's reported accuracies (and velocities when
// reported), gated by the Mahalanobis distance against a chi-square quantile.
//
// Time: device nanoseconds of the IMU's clock (the caller maps other clocks, see clock_model.hpp).
// Latency: a fix is stamped with its measurement time and may arrive after inputs beyond that
// time; the filter keeps its inputs and states for `history_ns`, rewinds to the state before the
// fix and re-runs the inputs (exact, not an approximation). Fixes newer than the newest input wait
// until the inputs pass them.
//
// Outages: without fixes the filter dead-reckons and its covariance grows. Optional velocity
// damping (`dead_reckoning_velocity_tau_s` > 0) turns velocity into a first-order Gauss-Markov
// process after `outage_s` without accepted fixes: it bounds the drift of a pedestrian or a parked
// device at the cost of under-estimating a sustained velocity; it is off by default.
//
// Offline: with `keep_full_history` every state is kept and smooth() runs a Rauch-Tung-Striebel
// smoother over them (about 1.5 KB per accelerometer sample).
//
// Thread safety: none inside. No global state; the same input sequence gives bit-identical output.
#include "ave/base/options/options.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

namespace ave::fusion::navigation {

struct NavigationOptions {
  double gravity_m_s2 = 9.80665;
  double accel_noise_density_m_s2_rt_hz = 0.02;   // white noise on f_B, m/s²/√Hz
  double accel_bias_walk_m_s3_rt_hz = 2e-4;       // bias random walk, m/s² per √s
  double initial_accel_bias_sigma_m_s2 = 0.1;     // prior on each bias axis
  double attitude_error_correlation_s = 10.0;     // τ of the attitude error's effect on a_W (>= 0)
  double initial_velocity_sigma_m_s = 5.0;        // prior when the first fix has no velocity
  double min_position_sigma_m = 0.3;              // floor on reported position accuracies
  double min_velocity_sigma_m_s = 0.05;           // floor on reported speed accuracies
  // Fraction of a fix's reported position variance that is slowly varying (multipath, atmosphere,
  // ephemeris: correlated over a minute or more), which no averaging of fixes removes: the
  // estimate inherits it. The updates treat the fixes as white (unchanged); the reported
  // position covariance (NavState::P's position block, hence frame poses) adds this fraction of
  // the last accepted fix's covariance (a consider covariance). 0: fixes are white. Default:
  // phone GNSS, where the correlated part dominates (the simulator's model: 0.88 horizontal,
  // 0.84 vertical).
  double gnss_correlated_fraction = 0.85;
  // Gate: a fix whose Mahalanobis distance² exceeds the chi-square quantile of this probability
  // (3 degrees of freedom for a position, 6 with velocity) is rejected.
  double gate_probability = 0.9999;
  // After this many consecutive rejected fixes the filter re-anchors on the next one (position and
  // velocity reset to the fix, counted): a filter that has drifted must not reject the truth forever.
  std::int64_t max_consecutive_rejections = 5;
  double outage_s = 5.0;                          // no accepted fix this long: dead reckoning
  // Non-holonomic constraint (vehicles): for inputs that carry the vehicle's forward axis in B
  // (add_accel with forward_B), the body-frame velocity across it (lateral and vertical) is
  // measured as 0 every `nonholonomic_interval_s`, with σ = nonholonomic_sigma_m_s +
  // nonholonomic_relative_sigma·|v| (sideslip, the grade that the mount does not follow, the
  // forward axis' estimation error, counted as white at that interval). It keeps a dead-reckoned
  // velocity along the vehicle's heading in outages. Inputs without a forward axis: no effect.
  double nonholonomic_sigma_m_s = 0.1;
  double nonholonomic_relative_sigma = 0.03;
  double nonholonomic_interval_s = 0.5;
  double dead_reckoning_velocity_tau_s = 0.0;     // velocity damping in outages; 0 = off
  // Inputs further apart than this are a gap: no acceleration is integrated across it and the
  // velocity uncertainty grows with `gap_accel_sigma_m_s2` instead (counted).
  std::int64_t max_input_gap_ns = 200'000'000;
  double gap_accel_sigma_m_s2 = 2.0;
  std::int64_t history_ns = 10'000'000'000;       // states and inputs kept for late fixes and poses
  bool keep_full_history = false;                 // offline: keep every state (for smooth())

  // The one list of the members (ave/base/options): keys, units, ranges. It drives to_string
  // ("key=value" lines), parse (what to_string writes; unknown keys and bad or out-of-range
  // values throw ave::base::core::InputError naming `source`), JSON and docs/CONFIG.md's table.
  void visit(base::options::Fields& f);
  std::string to_string() const;
  static NavigationOptions parse(const std::string& text, const std::string& source = "navigation options");
  // Throws std::invalid_argument when a value is out of range.
  void validate() const;
};

// A position (and optionally velocity) fix in W at the IMU clock's device time.
struct PositionFix {
  std::int64_t t_ns = 0;
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov_p_m2 = Eigen::Matrix3d::Identity();
  std::optional<Eigen::Vector3d> v_W_m_s;
  Eigen::Matrix3d cov_v_m2_s2 = Eigen::Matrix3d::Identity();
};

struct NavState {
  std::int64_t t_ns = 0;
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_W_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias_B_m_s2 = Eigen::Vector3d::Zero();
  // [p, v, b_a]; the position block includes the consider covariance of the correlated GNSS
  // error (NavigationOptions::gnss_correlated_fraction).
  Eigen::Matrix<double, 9, 9> P = Eigen::Matrix<double, 9, 9>::Identity();
};

// Position and velocity between two states by cubic Hermite interpolation (exact for constant
// acceleration), covariance interpolated linearly (a convex combination stays positive
// semi-definite). `t_ns` must lie in [a.t_ns, b.t_ns]; equal times return b.
NavState interpolate(const NavState& a, const NavState& b, std::int64_t t_ns);

// States sorted by time with interpolation: the smoothed trajectory, or any stored one.
class NavTrajectory {
public:
  NavTrajectory() = default;
  // Throws std::invalid_argument when the states are not sorted by time.
  explicit NavTrajectory(std::vector<NavState> states);
  // The state at t_ns; nullopt outside [front, back].
  std::optional<NavState> at(std::int64_t t_ns) const;
  const std::vector<NavState>& states() const { return states_; }

private:
  std::vector<NavState> states_;
};

struct NavWarnings {
  std::uint64_t inputs_invalid = 0;        // non-finite force or attitude: dropped
  std::uint64_t inputs_out_of_order = 0;   // not newer than the previous input: dropped
  std::uint64_t input_gaps = 0;            // gaps longer than max_input_gap_ns
  std::uint64_t fixes_invalid = 0;         // non-finite values, covariance not positive definite
  std::uint64_t fixes_too_old = 0;         // older than the kept history
  std::uint64_t fixes_rejected = 0;        // outside the Mahalanobis gate
  std::uint64_t fixes_reanchored = 0;      // accepted by re-anchoring after repeated rejections
  std::uint64_t covariance_repairs = 0;    // non-finite covariance reset to the prior
  std::uint64_t total() const;
};

struct NavCounters {
  std::uint64_t fixes_accepted = 0;        // including the initialising fix
  std::uint64_t fixes_late = 0;            // arrived after inputs beyond their time: re-run
  std::uint64_t reprocessed_steps = 0;     // steps re-run for late fixes
};

// The chi-square quantile: the x with P(X <= x) = p for `dof` degrees of freedom (1..100),
// p in (0, 1). Throws std::invalid_argument otherwise.
double chi_square_quantile(int dof, double p);

class NavigationFilter {
public:
  enum class FixStatus { processed, pending, rejected_invalid, rejected_too_old };

  // Throws std::invalid_argument when the options are out of range.
  explicit NavigationFilter(NavigationOptions options = {});

  // One accelerometer sample with the attitude at its time: f_B (m/s², reads +g up at rest,
  // |f_B| <= 1000),
  // q_W_B (unit Hamilton quaternion, normalised here), rotation_cov_W (rad², world-frame
  // rotation error as the orientation filter reports it). Inputs must come in increasing time;
  // others are dropped and counted, as are non-finite ones.
  void add_accel(std::int64_t t_ns, const Eigen::Vector3d& f_B_m_s2, const Eigen::Quaterniond& q_W_B,
                 const Eigen::Matrix3d& rotation_cov_W_rad2);
  // The same for a vehicle: `forward_B` is the vehicle's forward axis in B (unit; the
  // non-holonomic constraint uses it, see NavigationOptions). A zero or non-finite axis: none.
  void add_accel(std::int64_t t_ns, const Eigen::Vector3d& f_B_m_s2, const Eigen::Quaterniond& q_W_B,
                 const Eigen::Matrix3d& rotation_cov_W_rad2, const Eigen::Vector3d& forward_B);

  // A fix at its measurement time. The first fix initialises the filter. Returns what became of
  // it now: processed (gated, applied or rejected: see warnings/counters), pending (newer than
  // the newest input), or rejected.
  FixStatus add_fix(const PositionFix& fix);

  bool initialized() const { return !records_.empty(); }
  // The newest state; nullopt before the first fix has been reached by the inputs.
  std::optional<NavState> current() const;
  // The state at t_ns, interpolated between kept states; nullopt outside them.
  std::optional<NavState> state_at(std::int64_t t_ns) const;
  // Time span of the kept states; nullopt before initialisation.
  std::optional<std::int64_t> oldest_state_ns() const;
  std::optional<std::int64_t> newest_state_ns() const;

  // Forward-filtered states (one per step) and the RTS-smoothed ones over the kept history.
  std::vector<NavState> filtered_states() const;
  std::vector<NavState> smooth() const;

  const NavWarnings& warnings() const { return warnings_; }
  const NavCounters& counters() const { return counters_; }
  const NavigationOptions& options() const { return options_; }

private:
  using Vec9 = Eigen::Matrix<double, 9, 1>;
  using Mat9 = Eigen::Matrix<double, 9, 9>;

  struct Input {
    std::int64_t t_ns;
    Eigen::Vector3d a_W;         // R f - g: acceleration with zero bias
    Eigen::Matrix3d R_W_B;
    Eigen::Matrix3d psd_W;       // acceleration noise density matrix, (m/s²)²/Hz
    Eigen::Vector3d forward_B;   // vehicle forward axis (unit) or zero: no constraint
  };
  struct Fix {
    PositionFix fix;
    std::uint64_t seq;           // arrival order: ties broken deterministically
  };
  enum class Verdict : std::uint8_t { none, initialised, accepted, rejected, reanchored };
  struct Record {
    std::int64_t t_ns;
    std::uint8_t kind;           // 0 input, 1 fix (ordering of events at equal times)
    std::uint64_t seq;           // input or fix sequence number
    Vec9 x_prior, x;
    Mat9 P_prior, P;
    Eigen::Matrix3d B_dt;        // bias block of F for the step into this record (-R̄ dt)
    double dt_s;
    double v_decay;              // velocity damping factor of the step (1 = none)
    Verdict verdict;
    bool chain_break;            // no linear relation to the previous record (start, re-anchor)
    bool gap;                    // the step into this record crossed an input gap
    bool repaired;               // non-finite result replaced by the last good state
    std::int64_t consecutive_rejections;
    std::int64_t last_accepted_ns;
    Eigen::Matrix3d gnss_consider;  // correlated GNSS error the estimate carries (reported only)
    std::int64_t last_nhc_ns;       // time of the last non-holonomic update
  };

  void advance();
  void rewind_before(std::int64_t t_ns, std::uint8_t kind, std::uint64_t seq);
  void initialise_from(const Fix& f);
  // The record of an event at t_ns propagated from `from`; `upper` indexes the first input at or
  // after t_ns.
  Record propagate(const Record& from, std::int64_t t_ns, std::size_t upper) const;
  void apply_fix(Record& r, const Fix& f);
  void apply_nonholonomic(Record& r, const Input& in) const;
  void count(const Record& r, int sign);
  void repair(Record& r, const Record& previous) const;
  void trim();
  Eigen::Vector3d accel_at(std::int64_t t_ns, std::size_t upper) const;
  Mat9 transition(const Record& r) const;
  static NavState to_state(const Record& r);

  NavigationOptions options_;
  double gate_pos_ = 0.0;        // chi-square quantiles for 3 and 6 degrees of freedom
  double gate_pos_vel_ = 0.0;
  double gate_1_ = 0.0;          // 1 degree of freedom (non-holonomic updates)
  std::deque<Input> inputs_;
  std::deque<Fix> fixes_;        // sorted by (t, seq)
  std::deque<Record> records_;
  std::uint64_t input_seq_ = 0;
  std::uint64_t fix_seq_ = 0;
  bool trimmed_ = false;          // states were dropped from the front: no re-initialisation
  NavWarnings warnings_;
  NavCounters counters_;
};

} // namespace ave::fusion::navigation
