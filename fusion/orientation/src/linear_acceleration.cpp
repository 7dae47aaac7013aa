// Linear-acceleration input of the accelerometer update; see linear_acceleration.hpp.
#include "linear_acceleration.hpp"

#include <cmath>

namespace ave::fusion::orientation::orientation_detail {

void LinearAcceleration::set(std::int64_t device_ns, const Eigen::Vector3d& a_W_m_s2, double sigma_m_s2) {
  if (!a_W_m_s2.allFinite() || !std::isfinite(sigma_m_s2) || sigma_m_s2 < 0.0) {
    have_ = false;
    return;
  }
  have_ = true;
  have_along_ = false;
  device_ns_ = device_ns;
  a_W_ = a_W_m_s2;
  sigma_ = sigma_m_s2;
}

void LinearAcceleration::set(std::int64_t device_ns, const Eigen::Vector3d& a_W_m_s2, double sigma_m_s2,
                             const Eigen::Vector3d& along_W, double along_sigma_m_s2) {
  set(device_ns, a_W_m_s2, sigma_m_s2);
  if (!have_) return;
  const Eigen::Vector2d u = along_W.head<2>();
  const double n = u.norm();
  if (!u.allFinite() || !(n > 1e-6) || std::isnan(along_sigma_m_s2) || along_sigma_m_s2 < 0.0) return;
  have_along_ = true;
  along_W_ = u / n;
  along_sigma_ = along_sigma_m_s2;
}

LinearAcceleration::Compensation LinearAcceleration::at(std::int64_t device_ns,
                                                        const OrientationFilterOptions& o) const {
  Compensation c;
  if (!have_) return c;
  const double age_s = 1e-9 * static_cast<double>(device_ns - device_ns_);
  if (!(std::abs(age_s) <= o.linear_accel_timeout_s)) return c;
  c.active = true;
  c.a_W_m_s2 = a_W_;
  // A first-order Gauss-Markov error of correlation time τ seen as white noise: (σ/g)·sqrt(2τ).
  const double k = std::sqrt(2.0 * o.linear_accel_correlation_s) / o.gravity_m_s2;
  c.sigma_rad_sqrt_s = sigma_ * k;
  if (have_along_) {
    c.split = true;
    c.along_W = along_W_;
    c.along_sigma_rad_sqrt_s = along_sigma_ * k;
  }
  return c;
}

} // namespace ave::fusion::orientation::orientation_detail
