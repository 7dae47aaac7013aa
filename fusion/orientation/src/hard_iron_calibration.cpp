// Online magnetometer hard-iron calibration; see hard_iron_calibration.hpp. The filter's side of
// the first application (re-opening heading, bias about up and the reference) is
// OrientationFilter::Impl::hard_iron_applied, in magnetometer_update.cpp.
#include "hard_iron_calibration.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace ave::fusion::orientation::orientation_detail {

void HardIronCalibration::add(std::int64_t device_ns, const Eigen::Vector3d& m_raw_B, const Eigen::Quaterniond& q_W_B) {
  if (have_add_ && device_ns - last_add_ns_ < kDecimation_ns) return;
  have_add_ = true;
  last_add_ns_ = device_ns;
  const Sample sample{m_raw_B, q_W_B.conjugate() * Eigen::Vector3d::UnitZ()};
  if (buffer_.size() < kCapacity) {
    buffer_.push_back(sample);
  } else {
    buffer_[head_] = sample;
    head_ = (head_ + 1) % kCapacity;
  }
}

bool HardIronCalibration::fit(std::int64_t device_ns, const OrientationFilterOptions& o) {
  if (have_fit_ && device_ns - last_fit_ns_ < kFitPeriod_ns) return false;
  have_fit_ = true;
  last_fit_ns_ = device_ns;
  const std::size_t n = buffer_.size();
  if (n < kMinSamples) return false;
  const double r = set_reference_.total_uT;
  const double sin_dip = std::sin(set_reference_.inclination_rad);
  const double cos_dip = std::cos(set_reference_.inclination_rad);
  const double z0 = -r * sin_dip;  // up component of the field

  // Initial guess, linear: 2 m·b - |b|^2 = |m|^2 - r^2 (|b|^2 as a 4th unknown, rows scaled by
  // 1/2r to µT) and up·b = up·m - z0.
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Vector4d g = Eigen::Vector4d::Zero();
  for (const Sample& s : buffer_) {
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
  for (const Sample& s : buffer_) {
    Eigen::Vector4d psi;
    psi << s.up_B, 0.0;
    A.noalias() += psi * psi.transpose();
    g += psi * (s.up_B.dot(s.m_B) - z0);
  }
  const Eigen::Vector4d theta = A.ldlt().solve(g);
  if (!theta.allFinite()) return false;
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
    for (const Sample& s : buffer_) {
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
    if (inliers < kMinSamples) return false;
    sigma = std::sqrt(ss / static_cast<double>(residuals - 3));
    const Eigen::Vector3d step = -H.ldlt().solve(grad);
    if (!step.allFinite()) return false;
    b += step;
  }
  if (!b.allFinite()) return false;

  // Confidence: enough inliers, small residual, strength consistent, and geometry worth at least
  // min_spread of rotation about one axis: a uniform arc of angle 2a gives the sphere residual
  // cos²(dip)·(1/2 - sin 2a / 4a) of information per sample across the arc (the weakest
  // direction; the up residual covers the rotation axis).
  const double a = 0.5 * o.mag_hard_iron_min_spread_rad;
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
                         sigma <= o.mag_hard_iron_max_residual_rel * r &&
                         sigma_b <= o.mag_hard_iron_max_sigma_uT &&
                         std::abs(mean_radius - r) <= o.mag_hard_iron_radius_gate_rel * r;
  if (!confident) return false;
  estimate_uT_ = b;
  if (!applied_) {
    // Calibrated fields (phones' TYPE_MAGNETIC_FIELD, BROAD) must stay untouched: the offset
    // must be large and make the strength markedly steadier (a true offset leaves noise and
    // soft iron: 0.2-0.3 of the raw spread when walking; the offsets that a nominal reference
    // which does not fit the place "finds" on BROAD leave 0.66 or more of it). When the samples
    // spread in 3D the reference-free sphere fit (centre and radius free) must agree as well.
    constexpr double kMaxSpreadRatio = 0.4;
    if (b.norm() < o.mag_hard_iron_min_offset_uT || !(radius_sd < kMaxSpreadRatio * raw_sd)) return false;
    const Eigen::Matrix3d info_b = A_sphere.topLeftCorner<3, 3>() - A_sphere.topRightCorner<3, 1>() *
                                   A_sphere.bottomLeftCorner<1, 3>() / A_sphere(3, 3);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig_free(info_b);
    constexpr double kFreeInformative = 0.01;  // weakest direction's spread of m/|B| (variance)
    if (eig_free.eigenvalues()(0) >= kFreeInformative * static_cast<double>(n)) {
      const Eigen::Vector4d free = A_sphere.ldlt().solve(g_sphere);
      if (!free.allFinite() || (free.head<3>() - b).norm() > 0.05 * r) return false;
    }
    applied_ = true;
    offset_uT_ = b;
    return true;
  }
  const double alpha = std::min(1.0, 1e-9 * static_cast<double>(kFitPeriod_ns) / o.mag_hard_iron_tau_s);
  offset_uT_ += alpha * (b - offset_uT_);
  return false;
}

} // namespace ave::fusion::orientation::orientation_detail
