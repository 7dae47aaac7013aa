// Multiplicative (error-state) Kalman filter for attitude and gyro bias; see the header for the
// model. This file holds the core: options, the two input paths, initialisation, gyro
// propagation, the correction and covariance guard, output and history. Each aiding source and
// helper has its own file (orientation_filter_impl.hpp lists them). Design notes (why):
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
#include "fusion/orientation/orientation_filter.hpp"

#include "orientation_filter_impl.hpp"
#include "orientation_math.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/text.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace ave::fusion::orientation {
namespace {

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

void OrientationFilterOptions::visit(base::options::Fields& f) {
  auto positive = [&](const char* key, double& v, std::string_view unit, std::string_view doc) {
    f.add(key, v, {.unit = unit, .min = 0, .doc = doc, .above_min = true});
  };
  auto non_negative = [&](const char* key, double& v, std::string_view unit, std::string_view doc) {
    f.add(key, v, {.unit = unit, .min = 0, .doc = doc});
  };
  f.add_enum("mode", mode, {{OrientationMode::imu_6d, "imu_6d"}, {OrientationMode::marg_9d, "marg_9d"}},
             {.doc = "imu_6d: gyro + accelerometer; marg_9d: + magnetometer heading"});
  positive("gyro_noise_rad_s_sqrt_hz", gyro_noise_rad_s_sqrt_hz, "rad/s/√Hz", "gyro angle random walk");
  non_negative("gyro_rate_noise_sqrt_s", gyro_rate_noise_sqrt_s, "√s", "rate-proportional part of the angle random walk");
  non_negative("gyro_bias_walk_rad_s_sqrt_s", gyro_bias_walk_rad_s_sqrt_s, "rad/s/√s", "gyro bias random walk");
  positive("initial_bias_sigma_rad_s", initial_bias_sigma_rad_s, "rad/s", "prior on each gyro bias axis");
  positive("max_bias_rad_s", max_bias_rad_s, "rad/s", "|bias| per axis is clamped to this");
  positive("gravity_m_s2", gravity_m_s2, "m/s²", "magnitude of g");
  non_negative("accel_lowpass_s", accel_lowpass_s, "s", "time constant of the specific force's low-pass in W");
  positive("accel_tilt_noise_rad_sqrt_s", accel_tilt_noise_rad_sqrt_s, "rad·√s", "tilt measurement density");
  positive("accel_norm_gate_m_s2", accel_norm_gate_m_s2, "m/s²", "| |f| - g | beyond this: accelerometer rejected");
  non_negative("accel_norm_inflation", accel_norm_inflation, "per m/s²", "σ *= 1 + this · | |f| - g |");
  positive("accel_innovation_gate", accel_innovation_gate, "σ", "chi gate on each tilt innovation");
  non_negative("accel_bias_sigma_m_s2", accel_bias_sigma_m_s2, "m/s²", "unmodelled accelerometer zero-g offset (consider)");
  non_negative("accel_misalignment_sigma_rad", accel_misalignment_sigma_rad, "rad", "unmodelled accelerometer misalignment (consider)");
  non_negative("linear_accel_timeout_s", linear_accel_timeout_s, "s", "an a_W estimate further away in time is ignored");
  non_negative("linear_accel_correlation_s", linear_accel_correlation_s, "s", "correlation time of the a_W estimate's error");
  positive("mag_heading_noise_rad_sqrt_s", mag_heading_noise_rad_sqrt_s, "rad·√s", "heading measurement density");
  positive("mag_norm_gate_rel", mag_norm_gate_rel, "", "relative field-strength gate of the disturbance test");
  positive("mag_dip_gate_rad", mag_dip_gate_rad, "rad", "dip gate of the disturbance test");
  positive("mag_innovation_gate", mag_innovation_gate, "σ", "chi gate on each heading innovation");
  non_negative("mag_relock_s", mag_relock_s, "s", "without a heading update this long, the next is accepted");
  non_negative("mag_relock_hold_s", mag_relock_hold_s, "s", "the field must pass the test this long before a relock");
  f.add("mag_learn_reference", mag_learn_reference, {.doc = "learn the reference strength/dip from the data"});
  positive("mag_learn_init_s", mag_learn_init_s, "s", "data that sets the learnt reference");
  positive("mag_learn_tau_s", mag_learn_tau_s, "s", "time constant of the reference's adaptation");
  positive("mag_new_reference_s", mag_new_reference_s, "s", "moving time after which a steady disturbance is the reference");
  non_negative("mag_new_reference_min_rate_rad_s", mag_new_reference_min_rate_rad_s, "rad/s", "rate that counts as moving");
  positive("rest_gyro_rad_s", rest_gyro_rad_s, "rad/s", "max |ω - mean ω| at rest");
  positive("rest_accel_m_s2", rest_accel_m_s2, "m/s²", "max |f - mean f| at rest");
  non_negative("rest_min_s", rest_min_s, "s", "how long the rest thresholds must hold");
  positive("rest_filter_s", rest_filter_s, "s", "time constant of the rest detector's running means");
  positive("rest_bias_noise_rad_s_sqrt_s", rest_bias_noise_rad_s_sqrt_s, "rad/s/√s", "density of the 'mean ω = b_g' update at rest");
  f.add("stuck_max_repeats", stuck_max_repeats, {.min = 2, .doc = "more bit-identical samples in a row: sensor stuck"})
      .add("reorder_window_ns", reorder_window_ns, {.unit = "ns", .min = 0, .doc = "out-of-order tolerance"})
      .add("max_gap_ns", max_gap_ns, {.unit = "ns", .min = 0, .doc = "longer gaps are not integrated", .above_min = true})
      .add("history_capacity", history_capacity, {.doc = "states kept for estimate_at()"})
      .add("keep_smoother_history", keep_smoother_history, {.doc = "offline: keep what smooth() needs"})
      .add("mag_hard_iron_calibration", mag_hard_iron_calibration, {.doc = "estimate the magnetometer's hard iron online"});
  f.add("mag_hard_iron_min_spread_rad", mag_hard_iron_min_spread_rad,
        {.unit = "rad", .min = 0, .max = std::numbers::pi, .doc = "rotation the samples must span", .above_min = true});
  positive("mag_hard_iron_max_residual_rel", mag_hard_iron_max_residual_rel, "", "largest residual RMS / |B| of the fit");
  positive("mag_hard_iron_max_sigma_uT", mag_hard_iron_max_sigma_uT, "µT", "largest σ of the offset");
  non_negative("mag_hard_iron_min_offset_uT", mag_hard_iron_min_offset_uT, "µT", "|offset| deadband before the first application");
  positive("mag_hard_iron_radius_gate_rel", mag_hard_iron_radius_gate_rel, "", "mean |m - b| within this of |B|");
  positive("mag_hard_iron_tau_s", mag_hard_iron_tau_s, "s", "later estimates are blended in this slowly");
}

void OrientationFilterOptions::validate() const {
  if (const std::string problem = base::options::range_problem(*this); !problem.empty())
    throw std::invalid_argument("OrientationFilterOptions: " + problem);
}

std::string OrientationFilterOptions::to_string() const { return base::options::to_text(*this); }

OrientationFilterOptions OrientationFilterOptions::parse(const std::string& text, const std::string& source) {
  auto o = base::options::from_text<OrientationFilterOptions>(text, source);
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw base::core::InputError(source, e.what());
  }
  return o;
}

// ---------------------------------------------------------------------------------------------
// The public class: forwards to Impl (copies deep, so the filter stays a value)

OrientationFilter::OrientationFilter(OrientationFilterOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {}
OrientationFilter::OrientationFilter(const OrientationFilter& other) : impl_(std::make_unique<Impl>(*other.impl_)) {}
OrientationFilter& OrientationFilter::operator=(const OrientationFilter& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
OrientationFilter::OrientationFilter(OrientationFilter&&) noexcept = default;
OrientationFilter& OrientationFilter::operator=(OrientationFilter&&) noexcept = default;
OrientationFilter::~OrientationFilter() = default;

void OrientationFilter::set_magnetic_reference(const MagneticReference& reference) {
  impl_->set_magnetic_reference(reference);
}
void OrientationFilter::add_gyro(const base::core::GyroSample& s) {
  impl_->enqueue(Impl::Kind::gyro, s.t.device_ns, s.omega_B_rad_s);
}
void OrientationFilter::add_accel(const base::core::AccelSample& s) {
  impl_->enqueue(Impl::Kind::accel, s.t.device_ns, s.f_B_m_s2);
}
void OrientationFilter::add_mag(const base::core::MagSample& s) { impl_->enqueue(Impl::Kind::mag, s.t.device_ns, s.m_B_uT); }
void OrientationFilter::flush() { impl_->drain(std::numeric_limits<std::int64_t>::max()); }
void OrientationFilter::update(std::int64_t device_ns, const Eigen::Vector3d& gyro_B_rad_s,
                               const Eigen::Vector3d& accel_B_m_s2, const Eigen::Vector3d* mag_B_uT) {
  impl_->update(device_ns, gyro_B_rad_s, accel_B_m_s2, mag_B_uT);
}
bool OrientationFilter::initialized() const { return impl_->initialized_; }
std::optional<OrientationEstimate> OrientationFilter::current() const {
  if (!impl_->initialized_) return std::nullopt;
  return impl_->make_estimate();
}
std::optional<OrientationEstimate> OrientationFilter::estimate_at(std::int64_t device_ns) const {
  return impl_->estimate_at(device_ns);
}
void OrientationFilter::set_linear_acceleration_W(std::int64_t device_ns, const Eigen::Vector3d& a_W_m_s2,
                                                  double sigma_m_s2) {
  impl_->linear_accel_.set(device_ns, a_W_m_s2, sigma_m_s2);
}
void OrientationFilter::set_linear_acceleration_W(std::int64_t device_ns, const Eigen::Vector3d& a_W_m_s2,
                                                  double sigma_m_s2, const Eigen::Vector3d& along_W,
                                                  double along_sigma_m_s2) {
  impl_->linear_accel_.set(device_ns, a_W_m_s2, sigma_m_s2, along_W, along_sigma_m_s2);
}
std::vector<OrientationEstimate> OrientationFilter::smooth() const { return impl_->smooth(); }
std::size_t OrientationFilter::smoother_events() const { return impl_->smoother_.size(); }
const OrientationWarnings& OrientationFilter::warnings() const { return impl_->warnings_; }
const OrientationFilterOptions& OrientationFilter::options() const { return impl_->options_; }
Eigen::Matrix3d OrientationFilter::unmodelled_rotation_cov_rad2() const {
  return impl_->unmodelled_rotation_cov_rad2();
}
MagneticReference OrientationFilter::magnetic_reference() const { return impl_->mag_reference_.reference(); }
Eigen::Vector3d OrientationFilter::mag_hard_iron_uT() const { return impl_->hard_iron_.offset_uT(); }

// ---------------------------------------------------------------------------------------------
// Impl: construction and the magnetic reference

OrientationFilter::Impl::Impl(OrientationFilterOptions options) : options_(std::move(options)) {
  options_.validate();
  history_.resize(options_.history_capacity);
}

void OrientationFilter::Impl::set_magnetic_reference(const MagneticReference& reference) {
  if (!std::isfinite(reference.total_uT) || reference.total_uT <= 0.0 || !std::isfinite(reference.inclination_rad) ||
      !std::isfinite(reference.declination_rad) || std::abs(reference.inclination_rad) > std::numbers::pi / 2)
    throw std::invalid_argument("magnetic reference: total_uT > 0, |inclination| <= pi/2, finite declination");
  mag_reference_.set(reference, options_.mag_learn_reference);
  hard_iron_.set_reference(reference);
}

// ---------------------------------------------------------------------------------------------
// Input handling (the reorder buffer and the screen are reorder_buffer.cpp, sample_screen.cpp)

bool OrientationFilter::Impl::accept_input(Kind kind, const Eigen::Vector3d& v) {
  return screen_.accept(kind, v, options_.stuck_max_repeats, warnings_);
}

void OrientationFilter::Impl::enqueue(Kind kind, std::int64_t device_ns, const Eigen::Vector3d& v) {
  if (!reorder_.push(kind, device_ns, v, warnings_)) return;
  drain(reorder_.horizon(options_.reorder_window_ns));
}

void OrientationFilter::Impl::drain(std::int64_t up_to_ns) {
  reorder_.drain(up_to_ns, [this](Kind kind, std::int64_t device_ns, const Eigen::Vector3d& v) {
    if (accept_input(kind, v)) {
      process(kind, device_ns, v);
      record_history();  // the synchronous path records once per step instead (update())
    }
  });
}

void OrientationFilter::Impl::update(std::int64_t device_ns, const Eigen::Vector3d& gyro_B_rad_s,
                                     const Eigen::Vector3d& accel_B_m_s2, const Eigen::Vector3d* mag_B_uT) {
  if (!reorder_.advance_to(device_ns)) {
    ++warnings_.late_samples;
    return;
  }
  if (accept_input(Kind::gyro, gyro_B_rad_s)) process(Kind::gyro, device_ns, gyro_B_rad_s);
  if (accept_input(Kind::accel, accel_B_m_s2)) process(Kind::accel, device_ns, accel_B_m_s2);
  if (mag_B_uT != nullptr && options_.mode == OrientationMode::marg_9d && accept_input(Kind::mag, *mag_B_uT))
    process(Kind::mag, device_ns, *mag_B_uT);
  record_history();
}

void OrientationFilter::Impl::process(Kind kind, std::int64_t device_ns, const Eigen::Vector3d& v) {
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
// Initialisation and gyro propagation (the aiding updates have their own files)

void OrientationFilter::Impl::initialise(std::int64_t device_ns, const Eigen::Vector3d& f_B) {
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
  mag_reference_.start_learning(device_ns);
  initialized_ = true;
  if (options_.keep_smoother_history) smoother_open(Eigen::Matrix3d::Zero(), true, device_ns);
}

void OrientationFilter::Impl::propagate(double dt_s, const Eigen::Vector3d& omega_B, std::int64_t to_ns) {
  if (options_.keep_smoother_history) [[unlikely]] smoother_close();
  const Eigen::Matrix3d R = q_W_B_.toRotationMatrix();
  q_W_B_ = q_W_B_ * orientation_detail::quat_exp((omega_B - bias_) * dt_s);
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

void OrientationFilter::Impl::on_gyro(std::int64_t device_ns, const Eigen::Vector3d& omega_B) {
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
    rest_.interrupt();
  } else if (dt_ns > 0) {
    propagate(1e-9 * static_cast<double>(dt_ns), omega_B, device_ns);
  }
  if (dt_ns > 0) t_ns_ = device_ns;
  omega_raw_ = omega_B;
  if (dt_gyro_s > 0.0 && dt_ns <= options_.max_gap_ns) update_rest(dt_gyro_s, omega_B);
}

void OrientationFilter::Impl::catch_up(std::int64_t device_ns) {
  if (device_ns > t_ns_) {
    const std::int64_t dt_ns = device_ns - t_ns_;
    if (dt_ns <= options_.max_gap_ns) propagate(1e-9 * static_cast<double>(dt_ns), omega_raw_, device_ns);
    t_ns_ = device_ns;
  }
}

void OrientationFilter::Impl::apply_correction(const Vec6& dx) {
  const Eigen::Quaterniond dq = orientation_detail::quat_exp(dx.head<3>());
  q_W_B_ = dq * q_W_B_;
  q_W_B_.normalize();
  accel_lp_W_ = dq * accel_lp_W_;
  bias_ += dx.tail<3>();
  bias_ = bias_.cwiseMax(-options_.max_bias_rad_s).cwiseMin(options_.max_bias_rad_s);
}

void OrientationFilter::Impl::guard_covariance() {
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

Eigen::Matrix3d OrientationFilter::Impl::unmodelled_rotation_cov_rad2() const {
  const double b = options_.accel_bias_sigma_m_s2 / options_.gravity_m_s2;
  const double s2 = b * b + options_.accel_misalignment_sigma_rad * options_.accel_misalignment_sigma_rad;
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  c(0, 0) = c(1, 1) = s2;
  if (options_.mode == OrientationMode::marg_9d && heading_initialised_) {
    const double t = std::tan(std::clamp(mag_reference_.reference().inclination_rad, -1.4, 1.4));  // |dip| <= 80°
    c(2, 2) = t * t * s2;
  }
  return c;
}

std::vector<OrientationEstimate> OrientationFilter::Impl::smooth() const {
  if (!initialized_) return {};
  return smoother_.smooth(q_W_B_, bias_, P_);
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

OrientationEstimate OrientationFilter::Impl::make_estimate() const {
  OrientationEstimate e;
  e.device_ns = t_ns_;
  e.q_W_B = q_W_B_;
  e.gyro_bias_rad_s = bias_;
  e.rotation_cov_rad2 = P_.topLeftCorner<3, 3>();
  e.omega_B_rad_s = omega_raw_ - bias_;
  e.at_rest = rest_.at_rest();
  e.mag_used = mag_used_;
  return e;
}

void OrientationFilter::Impl::record_history() {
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

std::optional<OrientationEstimate> OrientationFilter::Impl::estimate_at(std::int64_t device_ns) const {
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

} // namespace ave::fusion::orientation
