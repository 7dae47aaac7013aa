// The accelerometer (tilt) update of OrientationFilter: the specific force, less the linear
// acceleration when an estimate is given, is low-passed in W and its direction corrects the tilt
// δθ_W.x/y with two scalar updates (or their along/cross-track components for a vehicle). The
// rest detector takes its accelerometer half here.
#include "orientation_filter_impl.hpp"
#include "orientation_math.hpp"

#include <algorithm>
#include <cmath>

namespace ave::fusion::orientation {

void OrientationFilter::Impl::on_accel(std::int64_t device_ns, const Eigen::Vector3d& f_B) {
  if (!initialized_) {
    initialise(device_ns, f_B);
    return;
  }
  catch_up(device_ns);
  double dt_s = 1e-9 * static_cast<double>(device_ns - last_accel_ns_);
  last_accel_ns_ = device_ns;
  if (!(dt_s > 0.0)) return;
  dt_s = std::min(dt_s, 1e-9 * static_cast<double>(options_.max_gap_ns));

  rest_.add_accel(dt_s, f_B, options_);

  // Linear-acceleration compensation: gravity is f_W - a_W when a current a_W estimate exists.
  Eigen::Vector3d f_W = q_W_B_ * f_B;
  const orientation_detail::LinearAcceleration::Compensation linear = linear_accel_.at(device_ns, options_);
  if (linear.active) f_W -= linear.a_W_m_s2;
  const double linear_sigma_rad_sqrt_s = linear.sigma_rad_sqrt_s;
  const bool split = linear.split;                                       // along/cross-track tilt components (vehicle)
  const double along_sigma_rad_sqrt_s = linear.along_sigma_rad_sqrt_s;  // may be +inf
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
  Vec6 dx = Vec6::Zero();
  if (split) [[unlikely]] {
    // An along-track acceleration error e (direction u) moves the measured tilt (y_x, y_y) =
    // (a.y, -a.x)·scale by (e/g)·(u_y, -u_x) = (e/g)·w: the component along w takes that
    // variance, the one along u (the tilt about the along-track axis) only the cross-track one.
    const Eigen::Vector2d u = linear.along_W;
    const Eigen::Vector2d w(u.y(), -u.x());
    const Eigen::Vector2d y(a.y() * scale, -a.x() * scale);
    const bool ok_u = orientation_detail::kalman_tilt(P_, dx, u, u.dot(y), r, options_.accel_innovation_gate);
    bool ok_w = true;
    if (std::isfinite(along_sigma_rad_sqrt_s)) {
      const double r_w = r + along_sigma_rad_sqrt_s * along_sigma_rad_sqrt_s / dt_s;
      ok_w = orientation_detail::kalman_tilt(P_, dx, w, w.dot(y), r_w, options_.accel_innovation_gate);
    }
    if (!ok_u || !ok_w) ++warnings_.accel_rejected;
  } else {
    const bool ok_x = orientation_detail::kalman_scalar(P_, dx, 0, a.y() * scale, r, options_.accel_innovation_gate);
    const bool ok_y = orientation_detail::kalman_scalar(P_, dx, 1, -a.x() * scale, r, options_.accel_innovation_gate);
    if (!ok_x || !ok_y) ++warnings_.accel_rejected;
  }
  apply_correction(dx);
}

} // namespace ave::fusion::orientation
