// Multiplicative (error-state) Kalman filter for attitude and gyro bias; see the header for the
// model. Design notes (why):
//  - The rotation error lives in the WORLD frame (q_true = Exp(δθ_W) ⊗ q_est). Then the tilt
//    measurement from the accelerometer observes δθ_W.x and δθ_W.y with H rows that are unit
//    vectors, and the heading from the magnetometer observes δθ_W.z alone. Every update is a
//    cheap scalar update, and a magnetic disturbance can never tilt the estimate directly
//    (the heading update has no gain on the tilt except through learned correlations).
//  - Noise is given as densities (variance = density^2 / dt), so the same parameters work at
//    100 Hz and at BROAD's 285.7 Hz.
//  - The accelerometer is low-passed in W before use: handheld linear accelerations come and go
//    and average out in W while gravity does not. Each correction rotates the averaged vector
//    with the state, so the average stays expressed in the corrected frame.
//  - The magnetometer's expected strength and dip are learned from the first second of data
//    (indoors they differ from the WMM) and then adapted slowly while undisturbed; a sample is
//    disturbed when its strength or dip leaves the gates around that reference.
#include "ave/fusion/orientation_filter.hpp"

#include "orientation_math.hpp"

#include "ave/core/error.hpp"
#include "ave/core/text.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace ave::fusion {
namespace {

using orientation_detail::kalman_scalar;
using orientation_detail::kalman_tilt;
using orientation_detail::quat_exp;
using orientation_detail::quat_log;

// Visits every option with its name, so printing and parsing cannot drift apart.
template <class Options, class F>
void visit_options(Options& o, F&& f) {
  f("gyro_noise_rad_s_sqrt_hz", o.gyro_noise_rad_s_sqrt_hz);
  f("gyro_rate_noise_sqrt_s", o.gyro_rate_noise_sqrt_s);
  f("gyro_bias_walk_rad_s_sqrt_s", o.gyro_bias_walk_rad_s_sqrt_s);
  f("initial_bias_sigma_rad_s", o.initial_bias_sigma_rad_s);
  f("max_bias_rad_s", o.max_bias_rad_s);
  f("gravity_m_s2", o.gravity_m_s2);
  f("accel_lowpass_s", o.accel_lowpass_s);
  f("accel_tilt_noise_rad_sqrt_s", o.accel_tilt_noise_rad_sqrt_s);
  f("accel_norm_gate_m_s2", o.accel_norm_gate_m_s2);
  f("accel_norm_inflation", o.accel_norm_inflation);
  f("accel_innovation_gate", o.accel_innovation_gate);
  f("accel_bias_sigma_m_s2", o.accel_bias_sigma_m_s2);
  f("accel_misalignment_sigma_rad", o.accel_misalignment_sigma_rad);
  f("linear_accel_timeout_s", o.linear_accel_timeout_s);
  f("linear_accel_correlation_s", o.linear_accel_correlation_s);
  f("mag_heading_noise_rad_sqrt_s", o.mag_heading_noise_rad_sqrt_s);
  f("mag_norm_gate_rel", o.mag_norm_gate_rel);
  f("mag_dip_gate_rad", o.mag_dip_gate_rad);
  f("mag_innovation_gate", o.mag_innovation_gate);
  f("mag_relock_s", o.mag_relock_s);
  f("mag_relock_hold_s", o.mag_relock_hold_s);
  f("mag_learn_reference", o.mag_learn_reference);
  f("mag_learn_init_s", o.mag_learn_init_s);
  f("mag_learn_tau_s", o.mag_learn_tau_s);
  f("mag_new_reference_s", o.mag_new_reference_s);
  f("mag_new_reference_min_rate_rad_s", o.mag_new_reference_min_rate_rad_s);
  f("rest_gyro_rad_s", o.rest_gyro_rad_s);
  f("rest_accel_m_s2", o.rest_accel_m_s2);
  f("rest_min_s", o.rest_min_s);
  f("rest_filter_s", o.rest_filter_s);
  f("rest_bias_noise_rad_s_sqrt_s", o.rest_bias_noise_rad_s_sqrt_s);
  f("stuck_max_repeats", o.stuck_max_repeats);
  f("reorder_window_ns", o.reorder_window_ns);
  f("max_gap_ns", o.max_gap_ns);
  f("history_capacity", o.history_capacity);
  f("keep_smoother_history", o.keep_smoother_history);
  f("mag_hard_iron_calibration", o.mag_hard_iron_calibration);
  f("mag_hard_iron_min_spread_rad", o.mag_hard_iron_min_spread_rad);
  f("mag_hard_iron_max_residual_rel", o.mag_hard_iron_max_residual_rel);
  f("mag_hard_iron_max_sigma_uT", o.mag_hard_iron_max_sigma_uT);
  f("mag_hard_iron_min_offset_uT", o.mag_hard_iron_min_offset_uT);
  f("mag_hard_iron_radius_gate_rel", o.mag_hard_iron_radius_gate_rel);
  f("mag_hard_iron_tau_s", o.mag_hard_iron_tau_s);
}

void validate(const OrientationFilterOptions& o) {
  bool ok = true;
  auto positive = [&](double v) { ok = ok && std::isfinite(v) && v > 0.0; };
  auto non_negative = [&](double v) { ok = ok && std::isfinite(v) && v >= 0.0; };
  positive(o.gyro_noise_rad_s_sqrt_hz);
  non_negative(o.gyro_bias_walk_rad_s_sqrt_s);
  non_negative(o.gyro_rate_noise_sqrt_s);
  positive(o.initial_bias_sigma_rad_s);
  positive(o.max_bias_rad_s);
  positive(o.gravity_m_s2);
  non_negative(o.accel_lowpass_s);
  positive(o.accel_tilt_noise_rad_sqrt_s);
  positive(o.accel_norm_gate_m_s2);
  non_negative(o.accel_norm_inflation);
  positive(o.accel_innovation_gate);
  non_negative(o.accel_bias_sigma_m_s2);
  non_negative(o.accel_misalignment_sigma_rad);
  non_negative(o.linear_accel_timeout_s);
  non_negative(o.linear_accel_correlation_s);
  positive(o.mag_heading_noise_rad_sqrt_s);
  positive(o.mag_norm_gate_rel);
  positive(o.mag_dip_gate_rad);
  positive(o.mag_innovation_gate);
  non_negative(o.mag_relock_s);
  non_negative(o.mag_relock_hold_s);
  positive(o.mag_learn_init_s);
  positive(o.mag_learn_tau_s);
  positive(o.mag_new_reference_s);
  non_negative(o.mag_new_reference_min_rate_rad_s);
  positive(o.rest_gyro_rad_s);
  positive(o.rest_accel_m_s2);
  non_negative(o.rest_min_s);
  positive(o.rest_filter_s);
  positive(o.rest_bias_noise_rad_s_sqrt_s);
  positive(o.mag_hard_iron_min_spread_rad);
  positive(o.mag_hard_iron_max_residual_rel);
  positive(o.mag_hard_iron_max_sigma_uT);
  non_negative(o.mag_hard_iron_min_offset_uT);
  positive(o.mag_hard_iron_radius_gate_rel);
  positive(o.mag_hard_iron_tau_s);
  ok = ok && o.mag_hard_iron_min_spread_rad <= std::numbers::pi;
  ok = ok && o.stuck_max_repeats >= 2 && o.reorder_window_ns >= 0 && o.max_gap_ns > 0;
  if (!ok) throw std::invalid_argument("OrientationFilterOptions: a value is out of range (see to_string())");
}

// The state at device_ns between two recorded states a (before) and b (after): slerp for the
// attitude, linear for the rest, the discrete flags of the nearer one.
OrientationEstimate between(const OrientationEstimate& a, const OrientationEstimate& b, std::int64_t device_ns) {
  const double u = static_cast<double>(device_ns - a.device_ns) / static_cast<double>(b.device_ns - a.device_ns);
  OrientationEstimate e = u < 0.5 ? a : b;
  e.device_ns = device_ns;
  e.q_W_B = a.q_W_B.slerp(u, b.q_W_B).normalized();
  e.gyro_bias_rad_s = a.gyro_bias_rad_s + u * (b.gyro_bias_rad_s - a.gyro_bias_rad_s);
  e.omega_B_rad_s = a.omega_B_rad_s + u * (b.omega_B_rad_s - a.omega_B_rad_s);
  e.rotation_cov_rad2 = a.rotation_cov_rad2 + u * (b.rotation_cov_rad2 - a.rotation_cov_rad2);
  return e;
}

} // namespace

std::uint64_t OrientationWarnings::total() const {
  return non_finite_samples + late_samples + duplicate_samples + gaps + stuck_sensor_runs +
         stuck_samples_dropped + accel_rejected + mag_rejected + mag_reference_changes + covariance_repairs;
}

std::string OrientationFilterOptions::to_string() const {
  std::ostringstream out;
  out.precision(17);
  out << "mode=" << (mode == OrientationMode::imu_6d ? "imu_6d" : "marg_9d") << "\n";
  OrientationFilterOptions copy = *this;
  visit_options(copy, [&](const char* name, auto& v) {
    if constexpr (std::is_same_v<std::decay_t<decltype(v)>, bool>)
      out << name << "=" << (v ? "true" : "false") << "\n";
    else
      out << name << "=" << v << "\n";
  });
  return out.str();
}

OrientationFilterOptions OrientationFilterOptions::parse(const std::string& text, const std::string& source) {
  OrientationFilterOptions o;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    constexpr std::string_view blanks = " \t\r";
    line = std::string(trim(line, blanks));
    if (line.empty()) continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) throw InputError(source, "line " + std::to_string(line_no) + ": expected key=value");
    const std::string key(trim(std::string_view(line).substr(0, eq), blanks));
    const std::string value(trim(std::string_view(line).substr(eq + 1), blanks));
    bool found = false;
    if (key == "mode") {
      found = true;
      if (value == "imu_6d") o.mode = OrientationMode::imu_6d;
      else if (value == "marg_9d") o.mode = OrientationMode::marg_9d;
      else throw InputError(source, "line " + std::to_string(line_no) + ": mode must be imu_6d or marg_9d");
    }
    visit_options(o, [&](const char* name, auto& v) {
      if (found || key != name) return;
      found = true;
      using T = std::decay_t<decltype(v)>;
      std::istringstream vs(value);
      if constexpr (std::is_same_v<T, bool>) {
        if (value == "true" || value == "1") v = true;
        else if (value == "false" || value == "0") v = false;
        else throw InputError(source, "line " + std::to_string(line_no) + ": " + key + " must be true or false");
      } else {
        T parsed{};
        vs >> parsed;
        if (!vs || !vs.eof()) throw InputError(source, "line " + std::to_string(line_no) + ": bad value for " + key);
        v = parsed;
      }
    });
    if (!found) throw InputError(source, "line " + std::to_string(line_no) + ": unknown option " + key);
  }
  try {
    validate(o);
  } catch (const std::invalid_argument& e) {
    throw InputError(source, e.what());
  }
  return o;
}

OrientationFilter::OrientationFilter(OrientationFilterOptions options) : options_(std::move(options)) {
  validate(options_);
  history_.resize(options_.history_capacity);
  pending_.reserve(64);
}

void OrientationFilter::set_magnetic_reference(const MagneticReference& reference) {
  if (!std::isfinite(reference.total_uT) || reference.total_uT <= 0.0 || !std::isfinite(reference.inclination_rad) ||
      !std::isfinite(reference.declination_rad) || std::abs(reference.inclination_rad) > std::numbers::pi / 2)
    throw std::invalid_argument("magnetic reference: total_uT > 0, |inclination| <= pi/2, finite declination");
  reference_ = reference;
  // Without online learning the given strength and dip are final; with it they are replaced by
  // the learned values but the declination (not observable from the data) is kept.
  reference_final_ = !options_.mag_learn_reference;
  hi_set_reference_ = reference;
  hi_have_set_reference_ = true;
}

// ---------------------------------------------------------------------------------------------
// Input handling

bool OrientationFilter::accept_input(Kind kind, std::int64_t /*device_ns*/, const Eigen::Vector3d& v) {
  if (!v.allFinite()) {
    ++warnings_.non_finite_samples;
    return false;
  }
  StuckTracker& st = stuck_[static_cast<int>(kind)];
  if ((v.array() == st.last.array()).all()) {
    ++st.repeats;
    if (st.repeats == options_.stuck_max_repeats) ++warnings_.stuck_sensor_runs;
    if (st.repeats >= options_.stuck_max_repeats) {
      ++warnings_.stuck_samples_dropped;
      return false;
    }
    // A magnetometer sampled slower than the IMU is delivered as repeated values; a repeat
    // carries no new information and would make the filter overconfident.
    if (kind == Kind::mag) return false;
  } else {
    st.repeats = 0;
    st.last = v;
  }
  return true;
}

void OrientationFilter::enqueue(Kind kind, std::int64_t device_ns, const Eigen::Vector3d& v) {
  if (device_ns < drained_ns_ || (device_ns == drained_ns_ && kind <= Kind::gyro)) {
    ++warnings_.late_samples;
    return;
  }
  const int k = static_cast<int>(kind);
  if (device_ns == last_ns_[k]) {
    ++warnings_.duplicate_samples;
    return;
  }
  for (const Pending& p : pending_) {
    if (p.kind == kind && p.device_ns == device_ns) {
      ++warnings_.duplicate_samples;
      return;
    }
  }
  Pending item{device_ns, kind, seq_++, v};
  auto less = [](const Pending& a, const Pending& b) {
    if (a.device_ns != b.device_ns) return a.device_ns < b.device_ns;
    if (a.kind != b.kind) return a.kind < b.kind;
    return a.seq < b.seq;
  };
  pending_.insert(std::upper_bound(pending_.begin(), pending_.end(), item, less), item);
  newest_ns_ = std::max(newest_ns_, device_ns);
  // Saturating: a device time near the int64 minimum must not overflow the subtraction.
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
  const std::int64_t horizon =
      newest_ns_ < kMin + options_.reorder_window_ns ? kMin : newest_ns_ - options_.reorder_window_ns;
  drain(horizon);
}

void OrientationFilter::drain(std::int64_t up_to_ns) {
  std::size_t n = 0;
  while (n < pending_.size() && pending_[n].device_ns <= up_to_ns) {
    const Pending& p = pending_[n];
    drained_ns_ = p.device_ns;
    last_ns_[static_cast<int>(p.kind)] = p.device_ns;
    if (accept_input(p.kind, p.device_ns, p.v)) {
      process(p.kind, p.device_ns, p.v);
      record_history();  // the synchronous path records once per step instead (update())
    }
    ++n;
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
}

void OrientationFilter::add_gyro(const GyroSample& s) { enqueue(Kind::gyro, s.t.device_ns, s.omega_B_rad_s); }
void OrientationFilter::add_accel(const AccelSample& s) { enqueue(Kind::accel, s.t.device_ns, s.f_B_m_s2); }
void OrientationFilter::add_mag(const MagSample& s) { enqueue(Kind::mag, s.t.device_ns, s.m_B_uT); }
void OrientationFilter::flush() { drain(std::numeric_limits<std::int64_t>::max()); }

void OrientationFilter::update(std::int64_t device_ns, const Eigen::Vector3d& gyro_B_rad_s,
                               const Eigen::Vector3d& accel_B_m_s2, const Eigen::Vector3d* mag_B_uT) {
  if (device_ns <= drained_ns_) {
    ++warnings_.late_samples;
    return;
  }
  drained_ns_ = device_ns;
  if (accept_input(Kind::gyro, device_ns, gyro_B_rad_s)) process(Kind::gyro, device_ns, gyro_B_rad_s);
  if (accept_input(Kind::accel, device_ns, accel_B_m_s2)) process(Kind::accel, device_ns, accel_B_m_s2);
  if (mag_B_uT != nullptr && options_.mode == OrientationMode::marg_9d && accept_input(Kind::mag, device_ns, *mag_B_uT))
    process(Kind::mag, device_ns, *mag_B_uT);
  record_history();
}

void OrientationFilter::process(Kind kind, std::int64_t device_ns, const Eigen::Vector3d& v) {
  switch (kind) {
    case Kind::gyro: on_gyro(device_ns, v); break;
    case Kind::accel: on_accel(device_ns, v); break;
    case Kind::mag:
      if (options_.mode == OrientationMode::marg_9d) on_mag(device_ns, v);
      break;
  }
  guard_covariance();
}

// ---------------------------------------------------------------------------------------------
// Filter

void OrientationFilter::initialise(std::int64_t device_ns, const Eigen::Vector3d& f_B) {
  const double n = f_B.norm();
  if (!(n > 0.5 * options_.gravity_m_s2 && n < 2.0 * options_.gravity_m_s2)) {
    ++warnings_.accel_rejected;  // cannot level on a sample that is far from 1 g
    return;
  }
  // Level with zero yaw: the shortest rotation taking the measured up (body) to W's z.
  q_W_B_ = Eigen::Quaterniond::FromTwoVectors(f_B / n, Eigen::Vector3d::UnitZ());
  q_W_B_.normalize();
  bias_.setZero();
  P_.setZero();
  P_(0, 0) = P_(1, 1) = 0.05 * 0.05;
  P_(2, 2) = std::numbers::pi * std::numbers::pi;  // heading unknown until the magnetometer is used
  const double b2 = options_.initial_bias_sigma_rad_s * options_.initial_bias_sigma_rad_s;
  P_(3, 3) = P_(4, 4) = P_(5, 5) = b2;
  accel_lp_W_ = q_W_B_ * f_B;
  last_accel_ns_ = device_ns;
  t_ns_ = device_ns;
  init_ns_ = device_ns;
  initialized_ = true;
  if (options_.keep_smoother_history) smoother_open(Eigen::Matrix3d::Zero(), true, device_ns);
}

void OrientationFilter::propagate(double dt_s, const Eigen::Vector3d& omega_B, std::int64_t to_ns) {
  if (options_.keep_smoother_history) [[unlikely]] smoother_close();
  const Eigen::Matrix3d R = q_W_B_.toRotationMatrix();
  q_W_B_ = q_W_B_ * quat_exp((omega_B - bias_) * dt_s);
  q_W_B_.normalize();

  // P = F P F^T + Q with F = [[I, G], [0, I]], G = -R dt: done by blocks (F is sparse).
  const Eigen::Matrix3d G = -R * dt_s;
  const Eigen::Matrix3d B = P_.topRightCorner<3, 3>();
  const Eigen::Matrix3d C = P_.bottomRightCorner<3, 3>();
  const Eigen::Matrix3d GB = G * B.transpose();
  const Eigen::Matrix3d GC = G * C;
  Eigen::Matrix3d A = P_.topLeftCorner<3, 3>();
  A += GB + GB.transpose();
  A.noalias() += GC * G.transpose();
  // Scale-factor and misalignment errors grow with the rate: part of the noise is proportional.
  const double qa = (options_.gyro_noise_rad_s_sqrt_hz * options_.gyro_noise_rad_s_sqrt_hz +
                     options_.gyro_rate_noise_sqrt_s * options_.gyro_rate_noise_sqrt_s * omega_B.squaredNorm()) * dt_s;
  const double qb = options_.gyro_bias_walk_rad_s_sqrt_s * options_.gyro_bias_walk_rad_s_sqrt_s * dt_s;
  A.diagonal().array() += qa;
  const Eigen::Matrix3d Bn = B + GC;
  P_.topLeftCorner<3, 3>() = 0.5 * (A + A.transpose());
  P_.topRightCorner<3, 3>() = Bn;
  P_.bottomLeftCorner<3, 3>() = Bn.transpose();
  P_.diagonal().tail<3>().array() += qb;
  if (options_.keep_smoother_history) [[unlikely]] smoother_open(G, false, to_ns);
}

void OrientationFilter::on_gyro(std::int64_t device_ns, const Eigen::Vector3d& omega_B) {
  const double dt_gyro_s = have_gyro_ ? 1e-9 * static_cast<double>(device_ns - last_gyro_ns_) : 0.0;
  have_gyro_ = true;
  last_gyro_ns_ = device_ns;
  if (!initialized_) {
    omega_raw_ = omega_B;
    return;
  }
  const std::int64_t dt_ns = device_ns - t_ns_;
  if (dt_ns > options_.max_gap_ns) {
    // Not integrated: the rate over the gap is unknown. Widen the rotation uncertainty by what
    // an unknown handheld motion could do (tilt returns through the accelerometer, heading
    // through the magnetometer).
    ++warnings_.gaps;
    if (options_.keep_smoother_history) smoother_close();
    for (int i = 0; i < 3; ++i) P_(i, i) = std::min(P_(i, i) + 0.25, std::numbers::pi * std::numbers::pi);
    if (options_.keep_smoother_history) smoother_open(Eigen::Matrix3d::Zero(), false, device_ns);
    rest_time_s_ = 0.0;
    at_rest_ = false;
  } else if (dt_ns > 0) {
    propagate(1e-9 * static_cast<double>(dt_ns), omega_B, device_ns);
  }
  if (dt_ns > 0) t_ns_ = device_ns;
  omega_raw_ = omega_B;
  if (dt_gyro_s > 0.0 && dt_ns <= options_.max_gap_ns) update_rest(dt_gyro_s, omega_B, Eigen::Vector3d::Zero());
}

void OrientationFilter::update_rest(double dt_s, const Eigen::Vector3d& omega_B, const Eigen::Vector3d& /*f_B*/) {
  if (dt_s != rest_gyro_dt_s_) {  // the rate is usually constant: exp() once, not per sample
    rest_gyro_dt_s_ = dt_s;
    rest_gyro_alpha_ = 1.0 - std::exp(-dt_s / options_.rest_filter_s);
  }
  const double alpha = rest_gyro_alpha_;
  if (!rest_init_) {
    rest_gyro_mean_ = omega_B;
    rest_init_ = true;
  }
  rest_gyro_mean_ += alpha * (omega_B - rest_gyro_mean_);
  gyro_still_ = (omega_B - rest_gyro_mean_).squaredNorm() < options_.rest_gyro_rad_s * options_.rest_gyro_rad_s &&
                (rest_gyro_mean_ - bias_).squaredNorm() < 4.0 * options_.rest_gyro_rad_s * options_.rest_gyro_rad_s;
  if (gyro_still_ && accel_still_) rest_time_s_ += dt_s;
  else rest_time_s_ = 0.0;
  at_rest_ = rest_time_s_ >= options_.rest_min_s;
  if (!at_rest_) return;
  // At rest the mean rate is the bias: a direct measurement of each bias component.
  const double n = options_.rest_bias_noise_rad_s_sqrt_s;
  const double r = n * n / dt_s;
  Eigen::Matrix<double, 6, 1> dx = Eigen::Matrix<double, 6, 1>::Zero();
  for (int i = 0; i < 3; ++i) kalman_scalar(P_, dx, 3 + i, rest_gyro_mean_(i) - bias_(i), r, 1e9);
  apply_correction(dx);
}

void OrientationFilter::set_linear_acceleration_W(std::int64_t device_ns, const Eigen::Vector3d& a_W_m_s2,
                                                  double sigma_m_s2) {
  if (!a_W_m_s2.allFinite() || !std::isfinite(sigma_m_s2) || sigma_m_s2 < 0.0) {
    have_linear_accel_ = false;
    return;
  }
  have_linear_accel_ = true;
  have_linear_along_ = false;
  linear_accel_ns_ = device_ns;
  linear_accel_W_ = a_W_m_s2;
  linear_accel_sigma_ = sigma_m_s2;
}

void OrientationFilter::set_linear_acceleration_W(std::int64_t device_ns, const Eigen::Vector3d& a_W_m_s2,
                                                  double sigma_m_s2, const Eigen::Vector3d& along_W,
                                                  double along_sigma_m_s2) {
  set_linear_acceleration_W(device_ns, a_W_m_s2, sigma_m_s2);
  if (!have_linear_accel_) return;
  const Eigen::Vector2d u = along_W.head<2>();
  const double n = u.norm();
  if (!u.allFinite() || !(n > 1e-6) || std::isnan(along_sigma_m_s2) || along_sigma_m_s2 < 0.0) return;
  have_linear_along_ = true;
  linear_along_W_ = u / n;
  linear_along_sigma_ = along_sigma_m_s2;
}

void OrientationFilter::on_accel(std::int64_t device_ns, const Eigen::Vector3d& f_B) {
  if (!initialized_) {
    initialise(device_ns, f_B);
    return;
  }
  if (device_ns > t_ns_) {
    const std::int64_t dt_ns = device_ns - t_ns_;
    if (dt_ns <= options_.max_gap_ns) propagate(1e-9 * static_cast<double>(dt_ns), omega_raw_, device_ns);
    t_ns_ = device_ns;
  }
  double dt_s = 1e-9 * static_cast<double>(device_ns - last_accel_ns_);
  last_accel_ns_ = device_ns;
  if (!(dt_s > 0.0)) return;
  dt_s = std::min(dt_s, 1e-9 * static_cast<double>(options_.max_gap_ns));

  // Rest detection (accelerometer half).
  {
    if (dt_s != rest_accel_dt_s_) {
      rest_accel_dt_s_ = dt_s;
      rest_accel_alpha_ = 1.0 - std::exp(-dt_s / options_.rest_filter_s);
    }
    const double alpha = rest_accel_alpha_;
    if (rest_accel_mean_.isZero()) rest_accel_mean_ = f_B;
    rest_accel_mean_ += alpha * (f_B - rest_accel_mean_);
    accel_still_ = (f_B - rest_accel_mean_).squaredNorm() < options_.rest_accel_m_s2 * options_.rest_accel_m_s2;
  }

  // Linear-acceleration compensation: gravity is f_W - a_W when a current a_W estimate exists.
  Eigen::Vector3d f_W = q_W_B_ * f_B;
  double linear_sigma_rad_sqrt_s = 0.0;
  bool split = false;                     // along/cross-track tilt components (vehicle)
  double along_sigma_rad_sqrt_s = 0.0;    // may be +inf
  if (have_linear_accel_) {
    const double age_s = 1e-9 * static_cast<double>(device_ns - linear_accel_ns_);
    if (std::abs(age_s) <= options_.linear_accel_timeout_s) {
      f_W -= linear_accel_W_;
      const double k = std::sqrt(2.0 * options_.linear_accel_correlation_s) / options_.gravity_m_s2;
      linear_sigma_rad_sqrt_s = linear_accel_sigma_ * k;
      if (have_linear_along_) {
        split = true;
        along_sigma_rad_sqrt_s = linear_along_sigma_ * k;
      }
    }
  }
  if (options_.accel_lowpass_s > 0.0) {
    if (dt_s != lp_dt_s_) {
      lp_dt_s_ = dt_s;
      lp_alpha_ = 1.0 - std::exp(-dt_s / options_.accel_lowpass_s);
    }
    accel_lp_W_ += lp_alpha_ * (f_W - accel_lp_W_);
  } else {
    accel_lp_W_ = f_W;
  }
  const double norm = accel_lp_W_.norm();
  const double deviation = std::abs(norm - options_.gravity_m_s2);
  if (!(norm > 0.0) || deviation > options_.accel_norm_gate_m_s2 || accel_lp_W_.z() <= 0.0) {
    ++warnings_.accel_rejected;
    return;
  }
  const Eigen::Vector3d a = accel_lp_W_ / norm;
  // Rotation taking the measured up `a` onto W's z: axis (a.y, -a.x, 0), angle acos(a.z).
  const double s = std::sqrt(a.x() * a.x() + a.y() * a.y());  // |a| = 1: no overflow
  const double scale = s < 0.1 ? 1.0 + s * s / 6.0 + 0.075 * s * s * s * s : std::atan2(s, a.z()) / s;
  const double sigma = options_.accel_tilt_noise_rad_sqrt_s * (1.0 + options_.accel_norm_inflation * deviation);
  const double r = (sigma * sigma + linear_sigma_rad_sqrt_s * linear_sigma_rad_sqrt_s) / dt_s;
  Eigen::Matrix<double, 6, 1> dx = Eigen::Matrix<double, 6, 1>::Zero();
  if (split) [[unlikely]] {
    // An along-track acceleration error e (direction u) moves the measured tilt (y_x, y_y) =
    // (a.y, -a.x)·scale by (e/g)·(u_y, -u_x) = (e/g)·w: the component along w takes that
    // variance, the one along u (the tilt about the along-track axis) only the cross-track one.
    const Eigen::Vector2d u = linear_along_W_;
    const Eigen::Vector2d w(u.y(), -u.x());
    const Eigen::Vector2d y(a.y() * scale, -a.x() * scale);
    const bool ok_u = kalman_tilt(P_, dx, u, u.dot(y), r, options_.accel_innovation_gate);
    bool ok_w = true;
    if (std::isfinite(along_sigma_rad_sqrt_s)) {
      const double r_w = r + along_sigma_rad_sqrt_s * along_sigma_rad_sqrt_s / dt_s;
      ok_w = kalman_tilt(P_, dx, w, w.dot(y), r_w, options_.accel_innovation_gate);
    }
    if (!ok_u || !ok_w) ++warnings_.accel_rejected;
  } else {
    const bool ok_x = kalman_scalar(P_, dx, 0, a.y() * scale, r, options_.accel_innovation_gate);
    const bool ok_y = kalman_scalar(P_, dx, 1, -a.x() * scale, r, options_.accel_innovation_gate);
    if (!ok_x || !ok_y) ++warnings_.accel_rejected;
  }
  apply_correction(dx);
}

void OrientationFilter::on_mag(std::int64_t device_ns, const Eigen::Vector3d& m_raw_B) {
  if (!initialized_) return;  // heading needs a level reference first
  const Eigen::Vector3d m_B = m_raw_B - hi_offset_uT_;  // hard-iron offset (zero until calibrated)
  if (device_ns > t_ns_) {
    const std::int64_t dt_ns = device_ns - t_ns_;
    if (dt_ns <= options_.max_gap_ns) propagate(1e-9 * static_cast<double>(dt_ns), omega_raw_, device_ns);
    t_ns_ = device_ns;
  }
  double dt_s = have_mag_ ? 1e-9 * static_cast<double>(device_ns - last_mag_ns_) : 0.01;
  have_mag_ = true;
  last_mag_ns_ = device_ns;
  dt_s = std::clamp(dt_s, 1e-4, 0.1);
  mag_used_ = false;

  const Eigen::Vector3d m_W = q_W_B_ * m_B;
  const double norm = m_W.norm();
  const double horizontal = std::sqrt(m_W.x() * m_W.x() + m_W.y() * m_W.y());
  if (!(norm > 1.0) || !(horizontal > 0.05 * norm)) {
    ++warnings_.mag_rejected;
    mag_pass_s_ = 0.0;
    return;
  }
  const double dip = std::atan2(-m_W.z(), horizontal);
  if (reference_.declination_rad != cached_declination_rad_) {
    cached_declination_rad_ = reference_.declination_rad;
    sin_declination_ = std::sin(cached_declination_rad_);
    cos_declination_ = std::cos(cached_declination_rad_);
  }
  const double sd = sin_declination_, cd = cos_declination_;
  const double y = std::atan2(cd * m_W.x() - sd * m_W.y(), sd * m_W.x() + cd * m_W.y());

  if (!heading_initialised_) {
    // First usable sample: set the heading directly (the prior is uniform).
    Eigen::Matrix<double, 6, 1> dx = Eigen::Matrix<double, 6, 1>::Zero();
    dx(2) = y;
    if (options_.keep_smoother_history) smoother_close();
    apply_correction(dx);
    P_.row(2).setZero();
    P_.col(2).setZero();
    P_(2, 2) = 0.1 * 0.1;
    if (options_.keep_smoother_history) smoother_open(Eigen::Matrix3d::Zero(), true, device_ns);
    heading_initialised_ = true;
    since_heading_update_s_ = 0.0;
  }

  // Reference learning from the first seconds of data.
  if (!reference_final_) {
    learn_norm_sum_ += norm;
    learn_dip_sum_ += dip;
    ++learn_n_;
    if (1e-9 * static_cast<double>(device_ns - init_ns_) >= options_.mag_learn_init_s) {
      reference_.total_uT = learn_norm_sum_ / static_cast<double>(learn_n_);
      reference_.inclination_rad = learn_dip_sum_ / static_cast<double>(learn_n_);
      reference_final_ = true;
    }
  }

  const double norm_err = std::abs(norm - reference_.total_uT) / reference_.total_uT;
  const double dip_err = std::abs(dip - reference_.inclination_rad);
  const bool undisturbed = !reference_final_ || (norm_err < options_.mag_norm_gate_rel && dip_err < options_.mag_dip_gate_rad);
  // Hard-iron fit: every sample until the calibration is applied (the disturbance test is
  // meaningless on an offset field; the fit rejects outliers itself), then undisturbed ones only.
  if (options_.mag_hard_iron_calibration && hi_have_set_reference_ && (undisturbed || !hi_applied_)) {
    hard_iron_add(device_ns, m_raw_B);
    hard_iron_fit(device_ns);
  }

  since_heading_update_s_ += dt_s;
  if (!undisturbed) {
    ++warnings_.mag_rejected;
    mag_pass_s_ = 0.0;
    // A new, consistent field that persists while the device moves becomes the reference.
    const bool near_candidate = candidate_valid_ &&
                                std::abs(norm - candidate_norm_uT_) < options_.mag_norm_gate_rel * candidate_norm_uT_ &&
                                std::abs(dip - candidate_dip_rad_) < options_.mag_dip_gate_rad;
    if (!near_candidate) {
      candidate_valid_ = true;
      candidate_norm_uT_ = norm;
      candidate_dip_rad_ = dip;
      candidate_time_s_ = 0.0;
    } else {
      const double alpha = std::min(1.0, dt_s / 1.0);
      candidate_norm_uT_ += alpha * (norm - candidate_norm_uT_);
      candidate_dip_rad_ += alpha * (dip - candidate_dip_rad_);
      if ((omega_raw_ - bias_).norm() > options_.mag_new_reference_min_rate_rad_s) candidate_time_s_ += dt_s;
      if (candidate_time_s_ >= options_.mag_new_reference_s) {
        reference_.total_uT = candidate_norm_uT_;
        reference_.inclination_rad = candidate_dip_rad_;
        candidate_valid_ = false;
        ++warnings_.mag_reference_changes;
      }
    }
    return;
  }
  candidate_valid_ = false;
  if (options_.mag_learn_reference && reference_final_) {
    const double alpha = dt_s / options_.mag_learn_tau_s;
    reference_.total_uT += alpha * (norm - reference_.total_uT);
    reference_.inclination_rad += alpha * (dip - reference_.inclination_rad);
  }

  mag_pass_s_ += dt_s;
  const double r = options_.mag_heading_noise_rad_sqrt_s * options_.mag_heading_noise_rad_sqrt_s / dt_s;
  const bool relock = since_heading_update_s_ > options_.mag_relock_s;
  if (relock && mag_pass_s_ < options_.mag_relock_hold_s) {
    // Long rejection: wait until the field has passed the test for the hold time.
    ++warnings_.mag_rejected;
    return;
  }
  if (relock) {
    if (options_.keep_smoother_history) smoother_close();
    P_(2, 2) = std::max(P_(2, 2), y * y);
    if (options_.keep_smoother_history) smoother_open(Eigen::Matrix3d::Zero(), false, device_ns);
  }
  Eigen::Matrix<double, 6, 1> dx = Eigen::Matrix<double, 6, 1>::Zero();
  if (kalman_scalar(P_, dx, 2, y, r, relock ? 1e9 : options_.mag_innovation_gate)) {
    apply_correction(dx);
    since_heading_update_s_ = 0.0;
    mag_used_ = true;
  } else {
    ++warnings_.mag_rejected;
  }
}

void OrientationFilter::hard_iron_add(std::int64_t device_ns, const Eigen::Vector3d& m_raw_B) {
  constexpr std::int64_t kDecimation_ns = 100'000'000;  // 10 Hz: neighbouring samples add little
  constexpr std::size_t kCapacity = 1200;              // 120 s of decimated samples
  if (hi_have_add_ && device_ns - hi_last_add_ns_ < kDecimation_ns) return;
  hi_have_add_ = true;
  hi_last_add_ns_ = device_ns;
  const HardIronSample sample{m_raw_B, q_W_B_.conjugate() * Eigen::Vector3d::UnitZ()};
  if (hi_buffer_.size() < kCapacity) {
    hi_buffer_.push_back(sample);
  } else {
    hi_buffer_[hi_head_] = sample;
    hi_head_ = (hi_head_ + 1) % kCapacity;
  }
}

void OrientationFilter::hard_iron_fit(std::int64_t device_ns) {
  constexpr std::int64_t kFitPeriod_ns = 1'000'000'000;
  constexpr std::size_t kMinSamples = 100;
  if (hi_have_fit_ && device_ns - hi_last_fit_ns_ < kFitPeriod_ns) return;
  hi_have_fit_ = true;
  hi_last_fit_ns_ = device_ns;
  const std::size_t n = hi_buffer_.size();
  if (n < kMinSamples) return;
  const double r = hi_set_reference_.total_uT;
  const double sin_dip = std::sin(hi_set_reference_.inclination_rad);
  const double cos_dip = std::cos(hi_set_reference_.inclination_rad);
  const double z0 = -r * sin_dip;  // up component of the field

  // Initial guess, linear: 2 m·b - |b|^2 = |m|^2 - r^2 (|b|^2 as a 4th unknown, rows scaled by
  // 1/2r to µT) and up·b = up·m - z0.
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Vector4d g = Eigen::Vector4d::Zero();
  for (const HardIronSample& s : hi_buffer_) {
    Eigen::Vector4d phi;
    phi << s.m_B / r, -0.5 / r;
    const double y = 0.5 * (s.m_B.squaredNorm() - r * r) / r;
    A.noalias() += phi * phi.transpose();
    g += phi * y;
  }
  // The sphere rows alone are the reference-free sphere fit (centre and radius both free):
  // determined only when the samples spread in 3D, and then a check on the reference.
  const Eigen::Matrix4d A_sphere = A;
  const Eigen::Vector4d g_sphere = g;
  for (const HardIronSample& s : hi_buffer_) {
    Eigen::Vector4d psi;
    psi << s.up_B, 0.0;
    A.noalias() += psi * psi.transpose();
    g += psi * (s.up_B.dot(s.m_B) - z0);
  }
  const Eigen::Vector4d theta = A.ldlt().solve(g);
  if (!theta.allFinite()) return;
  Eigen::Vector3d b = theta.head<3>();

  // Gauss-Newton on the exact residuals, outliers (disturbances) dropped after two iterations.
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  double sigma = 0.1 * r;
  double ss = 0.0, radius_sum = 0.0, radius_sq = 0.0, raw_sum = 0.0, raw_sq = 0.0;
  std::size_t inliers = 0, residuals = 0;
  for (int it = 0; it < 6; ++it) {
    H.setZero();
    Eigen::Vector3d grad = Eigen::Vector3d::Zero();
    ss = 0.0;
    radius_sum = radius_sq = raw_sum = raw_sq = 0.0;
    inliers = residuals = 0;
    const double gate = it < 2 ? 1e9 : 3.0 * std::max(sigma, 0.01 * r);
    for (const HardIronSample& s : hi_buffer_) {
      const Eigen::Vector3d d = s.m_B - b;
      const double dn = d.norm();
      if (!(dn > 1e-6)) continue;
      const double e1 = s.up_B.dot(d) - z0;
      const double e2 = dn - r;
      if (std::abs(e1) > gate || std::abs(e2) > gate) continue;
      const Eigen::Vector3d j2 = -d / dn;
      H.noalias() += s.up_B * s.up_B.transpose() + j2 * j2.transpose();
      grad += -s.up_B * e1 + j2 * e2;
      ss += e1 * e1 + e2 * e2;
      radius_sum += dn;
      radius_sq += dn * dn;
      const double raw = s.m_B.norm();
      raw_sum += raw;
      raw_sq += raw * raw;
      ++inliers;
      residuals += 2;
    }
    if (inliers < kMinSamples) return;
    sigma = std::sqrt(ss / static_cast<double>(residuals - 3));
    const Eigen::Vector3d step = -H.ldlt().solve(grad);
    if (!step.allFinite()) return;
    b += step;
  }
  if (!b.allFinite()) return;

  // Confidence: enough inliers, small residual, strength consistent, and geometry worth at least
  // min_spread of rotation about one axis: a uniform arc of angle 2a gives the sphere residual
  // cos²(dip)·(1/2 - sin 2a / 4a) of information per sample across the arc (the weakest
  // direction; the up residual covers the rotation axis).
  const double a = 0.5 * options_.mag_hard_iron_min_spread_rad;
  const double min_info = cos_dip * cos_dip * (0.5 - std::sin(2.0 * a) / (4.0 * a));
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(H);
  const double lambda_min = eig.eigenvalues()(0);
  // Decimated samples still share slowly varying errors: count them as 1 Hz for σ(b).
  const double sigma_b = sigma * std::sqrt(10.0 / std::max(lambda_min, 1e-12));
  const double ni = static_cast<double>(inliers);
  const double mean_radius = radius_sum / ni;
  const double radius_sd = std::sqrt(std::max(0.0, radius_sq / ni - mean_radius * mean_radius));
  const double raw_mean = raw_sum / ni;
  const double raw_sd = std::sqrt(std::max(0.0, raw_sq / ni - raw_mean * raw_mean));
  const bool confident = inliers * 10 >= n * 7 && lambda_min >= min_info * static_cast<double>(inliers) &&
                         sigma <= options_.mag_hard_iron_max_residual_rel * r &&
                         sigma_b <= options_.mag_hard_iron_max_sigma_uT &&
                         std::abs(mean_radius - r) <= options_.mag_hard_iron_radius_gate_rel * r;
  if (!confident) return;
  hi_estimate_uT_ = b;
  if (!hi_applied_) {
    // Calibrated fields (phones' TYPE_MAGNETIC_FIELD, BROAD) must stay untouched: the offset
    // must be large and make the strength markedly steadier (a true offset leaves noise and
    // soft iron: 0.2-0.3 of the raw spread when walking; the offsets that a nominal reference
    // which does not fit the place "finds" on BROAD leave 0.66 or more of it). When the samples
    // spread in 3D the reference-free sphere fit (centre and radius free) must agree as well.
    constexpr double kMaxSpreadRatio = 0.4;
    if (b.norm() < options_.mag_hard_iron_min_offset_uT || !(radius_sd < kMaxSpreadRatio * raw_sd)) return;
    const Eigen::Matrix3d info_b = A_sphere.topLeftCorner<3, 3>() - A_sphere.topRightCorner<3, 1>() *
                                   A_sphere.bottomLeftCorner<1, 3>() / A_sphere(3, 3);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig_free(info_b);
    constexpr double kFreeInformative = 0.01;  // weakest direction's spread of m/|B| (variance)
    if (eig_free.eigenvalues()(0) >= kFreeInformative * static_cast<double>(n)) {
      const Eigen::Vector4d free = A_sphere.ldlt().solve(g_sphere);
      if (!free.allFinite() || (free.head<3>() - b).norm() > 0.05 * r) return;
    }
    hi_applied_ = true;
    hi_offset_uT_ = b;
    // The strength/dip learned from the offset field are wrong: learn them again, and let the
    // heading move to the corrected field.
    if (options_.mag_learn_reference) {
      reference_.total_uT = hi_set_reference_.total_uT;
      reference_.inclination_rad = hi_set_reference_.inclination_rad;
      reference_final_ = false;
      learn_norm_sum_ = learn_dip_sum_ = 0.0;
      learn_n_ = 0;
      init_ns_ = device_ns;
    }
    candidate_valid_ = false;
    // The heading, and the gyro bias about world up that the filter learned from the offset
    // field's heading errors, are both suspect: widen them so the corrected field sets them anew
    // (the tilt-observed bias components are left alone).
    if (options_.keep_smoother_history) smoother_close();
    P_(2, 2) = std::max(P_(2, 2), 0.3 * 0.3);
    const Eigen::Vector3d up_B = q_W_B_.conjugate() * Eigen::Vector3d::UnitZ();
    const double b2 = options_.initial_bias_sigma_rad_s * options_.initial_bias_sigma_rad_s;
    P_.bottomRightCorner<3, 3>() += b2 * up_B * up_B.transpose();
    if (options_.keep_smoother_history) smoother_open(Eigen::Matrix3d::Zero(), false, device_ns);
    return;
  }
  const double alpha = std::min(1.0, 1e-9 * static_cast<double>(kFitPeriod_ns) / options_.mag_hard_iron_tau_s);
  hi_offset_uT_ += alpha * (b - hi_offset_uT_);
}

void OrientationFilter::apply_correction(const Eigen::Matrix<double, 6, 1>& dx) {
  const Eigen::Quaterniond dq = quat_exp(dx.head<3>());
  q_W_B_ = dq * q_W_B_;
  q_W_B_.normalize();
  accel_lp_W_ = dq * accel_lp_W_;
  bias_ += dx.tail<3>();
  bias_ = bias_.cwiseMax(-options_.max_bias_rad_s).cwiseMin(options_.max_bias_rad_s);
}

void OrientationFilter::guard_covariance() {
  // One reduction instead of 36 tests: the sum is finite only if every element is.
  const double sum = P_.sum() + q_W_B_.coeffs().sum() + bias_.sum();
  if (std::isfinite(sum) && (P_.diagonal().array() > 0.0).all()) return;
  ++warnings_.covariance_repairs;
  if (options_.keep_smoother_history) smoother_close();
  if (!q_W_B_.coeffs().allFinite()) q_W_B_.setIdentity();
  if (!bias_.allFinite()) bias_.setZero();
  P_.setZero();
  P_(0, 0) = P_(1, 1) = 0.05 * 0.05;
  P_(2, 2) = std::numbers::pi * std::numbers::pi;
  const double b2 = options_.initial_bias_sigma_rad_s * options_.initial_bias_sigma_rad_s;
  P_(3, 3) = P_(4, 4) = P_(5, 5) = b2;
  if (options_.keep_smoother_history && initialized_) smoother_open(Eigen::Matrix3d::Zero(), true, t_ns_);
}

Eigen::Matrix3d OrientationFilter::unmodelled_rotation_cov_rad2() const {
  const double b = options_.accel_bias_sigma_m_s2 / options_.gravity_m_s2;
  const double s2 = b * b + options_.accel_misalignment_sigma_rad * options_.accel_misalignment_sigma_rad;
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  c(0, 0) = c(1, 1) = s2;
  if (options_.mode == OrientationMode::marg_9d && heading_initialised_) {
    const double t = std::tan(std::clamp(reference_.inclination_rad, -1.4, 1.4));  // |dip| <= 80°
    c(2, 2) = t * t * s2;
  }
  return c;
}

// ---------------------------------------------------------------------------------------------
// Offline smoother

void OrientationFilter::smoother_close() {
  if (smoother_.empty()) return;
  SmootherEvent& e = smoother_.back();
  e.post.q = q_W_B_;
  e.post.b = bias_;
  e.post.P = P_;
}

void OrientationFilter::smoother_open(const Eigen::Matrix3d& G, bool chain_break, std::int64_t device_ns) {
  SmootherEvent e;
  e.device_ns = device_ns;
  e.chain_break = chain_break;
  e.G = G;
  e.prior = SmootherNominal{q_W_B_, bias_, P_};
  e.post = e.prior;
  e.omega_raw = omega_raw_;
  smoother_.push_back(e);
}

std::vector<OrientationEstimate> OrientationFilter::smooth() const {
  std::vector<OrientationEstimate> out;
  const std::size_t n = smoother_.size();
  if (n == 0 || !initialized_) return out;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  // The filtered state after event k's updates: stored at the next event, the current state
  // for the last one.
  auto filtered = [&](std::size_t k) {
    return k + 1 < n ? smoother_[k].post : SmootherNominal{q_W_B_, bias_, P_};
  };
  std::vector<SmootherNominal> s(n);
  s[n - 1] = filtered(n - 1);
  for (std::size_t k = n - 1; k-- > 0;) {
    const SmootherEvent& next = smoother_[k + 1];
    const SmootherNominal f = filtered(k);
    if (next.chain_break) {
      s[k] = f;
      continue;
    }
    Mat6 F = Mat6::Identity();
    F.topRightCorner<3, 3>() = next.G;
    // C = P_k Fᵀ P_prior⁻¹, computed as (P_prior⁻¹ F P_k)ᵀ with both P symmetric.
    const Eigen::LDLT<Mat6> ldlt(next.prior.P);
    const Mat6 C = ldlt.solve(F * f.P).transpose();
    // Smoothed error of the next event's prior nominal state, mapped back through the gain.
    Vec6 d;
    d.head<3>() = quat_log(s[k + 1].q * next.prior.q.conjugate());
    d.tail<3>() = s[k + 1].b - next.prior.b;
    const Vec6 dk = C * d;
    if (!dk.allFinite()) {
      s[k] = f;
      continue;
    }
    s[k].q = (quat_exp(dk.head<3>()) * f.q).normalized();
    s[k].b = f.b + dk.tail<3>();
    const Mat6 Ps = f.P + C * (s[k + 1].P - next.prior.P) * C.transpose();
    s[k].P = 0.5 * (Ps + Ps.transpose());
  }
  out.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    // Several events at one time (a propagation and an inflation): the last one holds the state.
    if (k + 1 < n && smoother_[k + 1].device_ns == smoother_[k].device_ns) continue;
    OrientationEstimate e;
    e.device_ns = smoother_[k].device_ns;
    e.q_W_B = s[k].q;
    e.gyro_bias_rad_s = s[k].b;
    e.rotation_cov_rad2 = s[k].P.topLeftCorner<3, 3>();
    e.omega_B_rad_s = smoother_[k].omega_raw - s[k].b;
    out.push_back(e);
  }
  return out;
}

std::optional<OrientationEstimate> interpolate_estimate(const std::vector<OrientationEstimate>& states,
                                                        std::int64_t device_ns) {
  if (states.empty() || device_ns < states.front().device_ns || device_ns > states.back().device_ns) return std::nullopt;
  const auto hi = std::lower_bound(states.begin(), states.end(), device_ns,
                                   [](const OrientationEstimate& e, std::int64_t t) { return e.device_ns < t; });
  const OrientationEstimate& b = *hi;
  if (b.device_ns == device_ns || hi == states.begin()) return b;
  const OrientationEstimate& a = *(hi - 1);
  return between(a, b, device_ns);
}

// ---------------------------------------------------------------------------------------------
// Output

OrientationEstimate OrientationFilter::make_estimate() const {
  OrientationEstimate e;
  e.device_ns = t_ns_;
  e.q_W_B = q_W_B_;
  e.gyro_bias_rad_s = bias_;
  e.rotation_cov_rad2 = P_.topLeftCorner<3, 3>();
  e.omega_B_rad_s = omega_raw_ - bias_;
  e.at_rest = at_rest_;
  e.mag_used = mag_used_;
  return e;
}

void OrientationFilter::record_history() {
  if (!initialized_ || history_.empty()) return;
  if (history_size_ > 0) {
    const std::size_t last = (history_head_ + history_.size() - 1) % history_.size();
    if (history_[last].device_ns == t_ns_) {
      history_[last] = make_estimate();
      return;
    }
  }
  history_[history_head_] = make_estimate();
  history_head_ = (history_head_ + 1) % history_.size();
  history_size_ = std::min(history_size_ + 1, history_.size());
}

std::optional<OrientationEstimate> OrientationFilter::current() const {
  if (!initialized_) return std::nullopt;
  return make_estimate();
}

std::optional<OrientationEstimate> OrientationFilter::estimate_at(std::int64_t device_ns) const {
  if (history_size_ == 0) return std::nullopt;
  const std::size_t cap = history_.size();
  const std::size_t first = (history_head_ + cap - history_size_) % cap;
  auto at = [&](std::size_t i) -> const OrientationEstimate& { return history_[(first + i) % cap]; };
  if (device_ns < at(0).device_ns || device_ns > at(history_size_ - 1).device_ns) return std::nullopt;
  // Binary search for the first state at or after device_ns.
  std::size_t lo = 0, hi = history_size_ - 1;
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (at(mid).device_ns < device_ns) lo = mid + 1;
    else hi = mid;
  }
  const OrientationEstimate& b = at(lo);
  if (b.device_ns == device_ns || lo == 0) return b;
  const OrientationEstimate& a = at(lo - 1);
  return between(a, b, device_ns);
}

} // namespace ave::fusion
