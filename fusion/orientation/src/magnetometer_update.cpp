// The magnetometer (heading) update of OrientationFilter: the hard-iron-corrected field in W is
// tested against the magnetic reference (strength and dip; magnetic_reference.cpp), feeds the
// hard-iron fit (hard_iron_calibration.cpp), and corrects the heading δθ_W.z with one scalar
// update; after a long rejection the heading relocks once the field has been clean for a while.
#include "orientation_filter_impl.hpp"
#include "orientation_math.hpp"

#include <algorithm>
#include <cmath>

namespace ave::fusion::orientation {

void OrientationFilter::Impl::on_mag(std::int64_t device_ns, const Eigen::Vector3d& m_raw_B) {
  if (!initialized_) return;  // heading needs a level reference first
  const Eigen::Vector3d m_B = m_raw_B - hard_iron_.offset_uT();  // hard-iron offset (zero until calibrated)
  catch_up(device_ns);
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
  double sd, cd;
  mag_reference_.declination_sin_cos(sd, cd);
  const double y = std::atan2(cd * m_W.x() - sd * m_W.y(), sd * m_W.x() + cd * m_W.y());

  if (!heading_initialised_) {
    // First usable sample: set the heading directly (the prior is uniform).
    Vec6 dx = Vec6::Zero();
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
  mag_reference_.learn(device_ns, norm, dip, options_);

  const bool undisturbed = mag_reference_.undisturbed(norm, dip, options_);
  // Hard-iron fit: every sample until the calibration is applied (the disturbance test is
  // meaningless on an offset field; the fit rejects outliers itself), then undisturbed ones only.
  if (options_.mag_hard_iron_calibration && hard_iron_.has_set_reference() && (undisturbed || !hard_iron_.applied())) {
    hard_iron_.add(device_ns, m_raw_B, q_W_B_);
    if (hard_iron_.fit(device_ns, options_)) hard_iron_applied(device_ns);
  }

  since_heading_update_s_ += dt_s;
  if (!undisturbed) {
    ++warnings_.mag_rejected;
    mag_pass_s_ = 0.0;
    mag_reference_.disturbed(norm, dip, dt_s, omega_raw_ - bias_, options_, warnings_);
    return;
  }
  mag_reference_.adapt(norm, dip, dt_s, options_);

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
  Vec6 dx = Vec6::Zero();
  if (orientation_detail::kalman_scalar(P_, dx, 2, y, r, relock ? 1e9 : options_.mag_innovation_gate)) {
    apply_correction(dx);
    since_heading_update_s_ = 0.0;
    mag_used_ = true;
  } else {
    ++warnings_.mag_rejected;
  }
}

// The hard-iron offset has just been applied for the first time (hard_iron_calibration.cpp).
void OrientationFilter::Impl::hard_iron_applied(std::int64_t device_ns) {
  // The strength/dip learned from the offset field are wrong: learn them again, and let the
  // heading move to the corrected field.
  if (options_.mag_learn_reference) mag_reference_.relearn(hard_iron_.set_reference(), device_ns);
  mag_reference_.drop_candidate();
  // The heading, and the gyro bias about world up that the filter learned from the offset
  // field's heading errors, are both suspect: widen them so the corrected field sets them anew
  // (the tilt-observed bias components are left alone).
  if (options_.keep_smoother_history) smoother_close();
  P_(2, 2) = std::max(P_(2, 2), 0.3 * 0.3);
  const Eigen::Vector3d up_B = q_W_B_.conjugate() * Eigen::Vector3d::UnitZ();
  const double b2 = options_.initial_bias_sigma_rad_s * options_.initial_bias_sigma_rad_s;
  P_.bottomRightCorner<3, 3>() += b2 * up_B * up_B.transpose();
  if (options_.keep_smoother_history) smoother_open(Eigen::Matrix3d::Zero(), false, device_ns);
}

} // namespace ave::fusion::orientation
