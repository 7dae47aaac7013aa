#include "fusion/sim/sensors.hpp"

#include "ave/base/geo/geoid.hpp"
#include "ave/base/geo/world_frame.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace ave::fusion::sim {

namespace {


void require_non_negative(double value, const char* name) {
  if (!(value >= 0.0) || !std::isfinite(value)) throw std::invalid_argument(std::string(name) + " must be finite and >= 0");
}

double quantize(double x, double step) { return step > 0.0 ? step * std::round(x / step) : x; }

Eigen::Vector3d quantize_saturate(const Eigen::Vector3d& x, double step, double range) {
  Eigen::Vector3d y;
  for (int i = 0; i < 3; ++i) {
    // Saturate first: a sensor's ADC clips at full scale, and full scale is a whole number of LSBs.
    const double clipped = range > 0.0 ? std::clamp(x[i], -range, range) : x[i];
    y[i] = quantize(clipped, step);
  }
  return y;
}

} // namespace

// ---------------------------------------------------------------------------------------------

InertialErrorModel::InertialErrorModel(const Parameters& p, Rng rng) : p_(p), rng_(rng) {
  if (!(p.rate_hz > 0.0) || !std::isfinite(p.rate_hz)) throw std::invalid_argument("inertial sensor rate must be > 0 Hz");
  require_non_negative(p.noise_density, "noise density");
  require_non_negative(p.bias_random_walk, "bias random walk");
  require_non_negative(p.bias_instability, "bias instability");
  require_non_negative(p.turn_on_bias_sigma, "turn-on bias sigma");
  require_non_negative(p.scale_factor_sigma, "scale factor sigma");
  require_non_negative(p.misalignment_sigma, "misalignment sigma");
  require_non_negative(p.quantization, "quantization step");
  require_non_negative(p.saturation, "saturation");
  if (p.bias_instability > 0.0 && !(p.bias_correlation_time_s > 0.0))
    throw std::invalid_argument("bias correlation time must be > 0 s");

  // Fixed draw order (bias, scale, misalignment, initial instability) so the errors of a seed
  // never depend on which of them are enabled.
  errors_.turn_on_bias = p.turn_on_bias_sigma * rng_.normal3();
  const Eigen::Vector3d scale = p.scale_factor_sigma * rng_.normal3();
  Eigen::Matrix3d misalignment = Eigen::Matrix3d::Zero();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      if (r != c) misalignment(r, c) = p.misalignment_sigma * rng_.normal();
  errors_.transform = (Eigen::Matrix3d::Identity() + scale.asDiagonal().toDenseMatrix()) *
                      (Eigen::Matrix3d::Identity() + misalignment);
  // The instability starts in its stationary distribution, as if the sensor had been on a while.
  gauss_markov_ = p.bias_instability * rng_.normal3();
}

Eigen::Vector3d InertialErrorModel::measure(const Eigen::Vector3d& x, double dt_s) {
  if (dt_s > 0.0) {
    random_walk_ += p_.bias_random_walk * std::sqrt(dt_s) * rng_.normal3();
    if (p_.bias_instability > 0.0) {
      // Exact discretisation of a first-order Gauss-Markov process with stationary σ.
      const double phi = std::exp(-dt_s / p_.bias_correlation_time_s);
      gauss_markov_ = phi * gauss_markov_ + p_.bias_instability * std::sqrt(1.0 - phi * phi) * rng_.normal3();
    }
  }
  // White noise of density N sampled at rate f has per-sample σ = N √f.
  const Eigen::Vector3d noise = p_.noise_density * std::sqrt(p_.rate_hz) * rng_.normal3();
  return quantize_saturate(errors_.transform * x + bias() + noise, p_.quantization, p_.saturation);
}

GyroSim::GyroSim(const GyroOptions& o, Rng rng)
    : model_({o.rate_hz, o.noise_density_rad_s_sqrt_hz, o.bias_random_walk_rad_s2_sqrt_hz, o.bias_instability_rad_s,
              o.bias_correlation_time_s, o.turn_on_bias_sigma_rad_s, o.scale_factor_sigma, o.misalignment_sigma_rad,
              o.quantization_rad_s, o.saturation_rad_s},
             rng) {}

AccelSim::AccelSim(const AccelOptions& o, Rng rng)
    : model_({o.rate_hz, o.noise_density_m_s2_sqrt_hz, o.bias_random_walk_m_s3_sqrt_hz, o.bias_instability_m_s2,
              o.bias_correlation_time_s, o.turn_on_bias_sigma_m_s2, o.scale_factor_sigma, o.misalignment_sigma_rad,
              o.quantization_m_s2, o.saturation_m_s2},
             rng) {}

// ---------------------------------------------------------------------------------------------

double MagDisturbance::envelope(double t_s) const {
  const double end = start_s + duration_s;
  if (t_s <= start_s || t_s >= end) return 0.0;
  const double ramp = std::min(ramp_s, 0.5 * duration_s);
  if (ramp <= 0.0) return 1.0;
  const double edge = std::min(t_s - start_s, end - t_s);
  if (edge >= ramp) return 1.0;
  // Raised cosine: a magnet brought near and taken away, without a step a filter could spot
  // trivially.
  return 0.5 - 0.5 * std::cos(std::numbers::pi * edge / ramp);
}

MagSim::MagSim(const MagOptions& options, Rng rng, const Eigen::Vector3d& B_W_uT, std::vector<MagDisturbance> disturbances)
    : options_(options), rng_(rng), B_W_uT_(B_W_uT), disturbances_(std::move(disturbances)) {
  if (!(options.rate_hz > 0.0) || !std::isfinite(options.rate_hz)) throw std::invalid_argument("magnetometer rate must be > 0 Hz");
  require_non_negative(options.noise_sigma_uT, "magnetometer noise sigma");
  require_non_negative(options.hard_iron_sigma_uT, "hard iron sigma");
  require_non_negative(options.soft_iron_diagonal_sigma, "soft iron diagonal sigma");
  require_non_negative(options.soft_iron_off_diagonal_sigma, "soft iron off-diagonal sigma");
  require_non_negative(options.quantization_uT, "magnetometer quantization");
  require_non_negative(options.saturation_uT, "magnetometer saturation");
  if (!B_W_uT.allFinite()) throw std::invalid_argument("Earth field is not finite");

  errors_.hard_iron_uT = options.hard_iron_sigma_uT * rng_.normal3();
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 3; ++i) S(i, i) += options.soft_iron_diagonal_sigma * rng_.normal();
  // Soft iron from induced magnetisation is symmetric (it is a susceptibility tensor).
  for (int r = 0; r < 3; ++r)
    for (int c = r + 1; c < 3; ++c) S(r, c) = S(c, r) = options.soft_iron_off_diagonal_sigma * rng_.normal();
  errors_.soft_iron = S;
}

Eigen::Vector3d MagSim::field_W_uT(double t_s) const {
  Eigen::Vector3d b = B_W_uT_;
  for (const auto& d : disturbances_) b += d.envelope(t_s) * d.field_W_uT;
  return b;
}

Eigen::Vector3d MagSim::measure(double t_s, const Eigen::Quaterniond& q_W_B) {
  const Eigen::Vector3d b_B = q_W_B.conjugate() * field_W_uT(t_s);
  const Eigen::Vector3d m = errors_.soft_iron * b_B + errors_.hard_iron_uT + options_.noise_sigma_uT * rng_.normal3();
  return quantize_saturate(m, options_.quantization_uT, options_.saturation_uT);
}

// ---------------------------------------------------------------------------------------------

GnssSim::GnssSim(const GnssOptions& options, Rng rng, const base::geo::WorldFrame& frame, const base::geo::Egm96Geoid& geoid)
    : options_(options), rng_(rng), frame_(&frame), geoid_(&geoid) {
  if (!(options.rate_hz >= 0.1 && options.rate_hz <= 20.0)) throw std::invalid_argument("GNSS rate must be in [0.1, 20] Hz");
  require_non_negative(options.horizontal_white_sigma_m, "GNSS horizontal white sigma");
  require_non_negative(options.vertical_white_sigma_m, "GNSS vertical white sigma");
  require_non_negative(options.horizontal_correlated_sigma_m, "GNSS horizontal correlated sigma");
  require_non_negative(options.vertical_correlated_sigma_m, "GNSS vertical correlated sigma");
  require_non_negative(options.velocity_sigma_m_s, "GNSS velocity sigma");
  if (!(options.correlation_time_s > 0.0)) throw std::invalid_argument("GNSS correlation time must be > 0 s");
  if (!(options.reported_accuracy_scale > 0.0)) throw std::invalid_argument("GNSS reported accuracy scale must be > 0");
  const Eigen::Vector3d sigma(options.horizontal_correlated_sigma_m, options.horizontal_correlated_sigma_m,
                              options.vertical_correlated_sigma_m);
  correlated_m_ = sigma.cwiseProduct(rng_.normal3());  // stationary from the first fix
}

std::optional<base::core::GnssFix> GnssSim::measure(double t_s, const TrajectoryState& truth) {
  const Eigen::Vector3d sigma_c(options_.horizontal_correlated_sigma_m, options_.horizontal_correlated_sigma_m,
                                options_.vertical_correlated_sigma_m);
  if (last_t_s_) {
    const double phi = std::exp(-(t_s - *last_t_s_) / options_.correlation_time_s);
    correlated_m_ = phi * correlated_m_ + std::sqrt(1.0 - phi * phi) * sigma_c.cwiseProduct(rng_.normal3());
  }
  last_t_s_ = t_s;
  const Eigen::Vector3d sigma_w(options_.horizontal_white_sigma_m, options_.horizontal_white_sigma_m,
                                options_.vertical_white_sigma_m);
  // Draw every epoch's noise even in an outage, so an outage never shifts the later fixes' noise.
  const Eigen::Vector3d white = sigma_w.cwiseProduct(rng_.normal3());
  const Eigen::Vector3d vel_noise = options_.velocity_sigma_m_s * rng_.normal3();
  for (const auto& w : options_.outages)
    if (w.contains(t_s)) return std::nullopt;

  // The error is drawn in east/north/up; over a fix's few metres W's grid axes and ENU coincide
  // to the meridian convergence (~1°), well inside the model's own uncertainty.
  const Eigen::Vector3d p = truth.p_W_m + correlated_m_ + white;
  const base::geo::Geodetic g = frame_->to_geodetic(p.head<2>());
  base::core::GnssFix fix;
  fix.lat_deg = g.lat_deg;
  fix.lon_deg = g.lon_deg;
  fix.h_ellipsoid_m = geoid_->ellipsoid_from_msl_m(p.z(), g.lat_deg, g.lon_deg);  // W's z is orthometric
  const double scale = options_.reported_accuracy_scale;
  fix.horizontal_accuracy_m = scale * std::hypot(sigma_w.x(), sigma_c.x());
  fix.vertical_accuracy_m = scale * std::hypot(sigma_w.z(), sigma_c.z());
  if (options_.report_velocity) {
    // W's y is grid north; ENU's is true north, γ clockwise of grid north: v_ENU = Rz(-γ) v_W.
    const double gamma = frame_->grid_convergence_rad(g);
    const Eigen::Vector3d v_enu = Eigen::AngleAxisd(-gamma, Eigen::Vector3d::UnitZ()) * truth.v_W_m_s;
    fix.velocity_enu_m_s = v_enu + vel_noise;
    fix.speed_accuracy_m_s = scale * options_.velocity_sigma_m_s;
  }
  return fix;
}

// ---------------------------------------------------------------------------------------------

CameraTimingSim::CameraTimingSim(const CameraOptions& options, Rng rng) : options_(options), rng_(rng) {
  if (!(options.fps > 0.0 && options.fps <= 1000.0)) throw std::invalid_argument("camera fps must be in (0, 1000]");
  if (!(options.exposure_s > 0.0 && options.exposure_s < 1.0 / options.fps))
    throw std::invalid_argument("camera exposure must be > 0 and shorter than the frame period");
  require_non_negative(options.start_jitter_sigma_s, "camera start jitter");
  require_non_negative(options.timestamp_noise_sigma_s, "camera timestamp noise");
  require_non_negative(options.first_frame_s, "camera first frame time");
}

FrameEvent CameraTimingSim::next() {
  FrameEvent f;
  f.frame_id = next_id_;
  const double nominal = options_.first_frame_s + static_cast<double>(next_id_) / options_.fps;
  // The sensor's frame clock is regular; jitter moves each start about its nominal time. Keep
  // starts increasing even for an absurd jitter.
  double start = nominal + options_.start_jitter_sigma_s * rng_.normal();
  if (start <= last_start_s_) start = last_start_s_ + 1e-6;
  f.true_start_s = std::max(0.0, start);
  f.exposure_s = options_.exposure_s;
  f.stamp_error_s = options_.timestamp_noise_sigma_s * rng_.normal();
  last_start_s_ = f.true_start_s;
  ++next_id_;
  return f;
}

// ---------------------------------------------------------------------------------------------

std::int64_t DeviceClock::device_ns(std::int64_t true_ns) const {
  // Split the drift term so that hours of nanoseconds keep full precision in a double.
  const double drift = static_cast<double>(true_ns) * (drift_ppm_ * 1e-6);
  return epoch_ns_ + true_ns + std::llround(drift);
}

std::int64_t DeviceClock::true_ns(std::int64_t device_ns) const {
  const double elapsed = static_cast<double>(device_ns - epoch_ns_);
  return std::llround(elapsed / (1.0 + drift_ppm_ * 1e-6));
}

DeliverySim::DeliverySim(const DeliveryOptions& options, std::int64_t host_epoch_ns, Rng rng)
    : options_(options), host_epoch_ns_(host_epoch_ns), rng_(rng) {
  require_non_negative(options.latency_s, "delivery latency");
  require_non_negative(options.jitter_mean_s, "delivery jitter");
  require_non_negative(options.burst_rate_hz, "burst rate");
  require_non_negative(options.burst_mean_duration_s, "burst duration");
  last_host_ns_ = host_epoch_ns;
  draw_next_burst(0.0);
}

void DeliverySim::draw_next_burst(double after_s) {
  if (options_.burst_rate_hz <= 0.0) {
    burst_start_s_ = burst_end_s_ = -1.0;
    return;
  }
  burst_start_s_ = after_s + rng_.exponential(1.0 / options_.burst_rate_hz);
  burst_end_s_ = burst_start_s_ + rng_.exponential(options_.burst_mean_duration_s);
}

std::int64_t DeliverySim::host_ns(std::int64_t true_ns) {
  const double t_s = static_cast<double>(true_ns) * 1e-9;
  while (burst_end_s_ >= 0.0 && t_s >= burst_end_s_) draw_next_burst(burst_end_s_);
  double release_s = t_s;
  if (burst_start_s_ >= 0.0 && t_s >= burst_start_s_) release_s = burst_end_s_;  // held until the burst ends
  const double delay_s = options_.latency_s + rng_.exponential(options_.jitter_mean_s);
  const std::int64_t host = host_epoch_ns_ + true_ns + std::llround((release_s - t_s + delay_s) * 1e9);
  last_host_ns_ = std::max(last_host_ns_, host);  // delivery is FIFO
  return last_host_ns_;
}

} // namespace ave::fusion::sim
