// Magnetic reference learning and the disturbance test; see magnetic_reference.hpp.
#include "magnetic_reference.hpp"

#include <algorithm>
#include <cmath>

namespace ave::fusion::orientation::orientation_detail {

void MagneticReferenceTracker::set(const MagneticReference& reference, bool learn) {
  reference_ = reference;
  // Without online learning the given strength and dip are final; with it they are replaced by
  // the learned values but the declination (not observable from the data) is kept.
  final_ = !learn;
}

void MagneticReferenceTracker::learn(std::int64_t device_ns, double norm_uT, double dip_rad,
                                     const OrientationFilterOptions& o) {
  if (final_) return;
  learn_norm_sum_ += norm_uT;
  learn_dip_sum_ += dip_rad;
  ++learn_n_;
  if (1e-9 * static_cast<double>(device_ns - learn_start_ns_) >= o.mag_learn_init_s) {
    reference_.total_uT = learn_norm_sum_ / static_cast<double>(learn_n_);
    reference_.inclination_rad = learn_dip_sum_ / static_cast<double>(learn_n_);
    final_ = true;
  }
}

bool MagneticReferenceTracker::undisturbed(double norm_uT, double dip_rad, const OrientationFilterOptions& o) const {
  const double norm_err = std::abs(norm_uT - reference_.total_uT) / reference_.total_uT;
  const double dip_err = std::abs(dip_rad - reference_.inclination_rad);
  return !final_ || (norm_err < o.mag_norm_gate_rel && dip_err < o.mag_dip_gate_rad);
}

void MagneticReferenceTracker::disturbed(double norm_uT, double dip_rad, double dt_s,
                                         const Eigen::Vector3d& omega_B_rad_s, const OrientationFilterOptions& o,
                                         OrientationWarnings& warnings) {
  // A new, consistent field that persists while the device moves becomes the reference.
  const bool near_candidate = candidate_valid_ &&
                              std::abs(norm_uT - candidate_norm_uT_) < o.mag_norm_gate_rel * candidate_norm_uT_ &&
                              std::abs(dip_rad - candidate_dip_rad_) < o.mag_dip_gate_rad;
  if (!near_candidate) {
    candidate_valid_ = true;
    candidate_norm_uT_ = norm_uT;
    candidate_dip_rad_ = dip_rad;
    candidate_time_s_ = 0.0;
    return;
  }
  const double alpha = std::min(1.0, dt_s / 1.0);
  candidate_norm_uT_ += alpha * (norm_uT - candidate_norm_uT_);
  candidate_dip_rad_ += alpha * (dip_rad - candidate_dip_rad_);
  if (omega_B_rad_s.norm() > o.mag_new_reference_min_rate_rad_s) candidate_time_s_ += dt_s;
  if (candidate_time_s_ >= o.mag_new_reference_s) {
    reference_.total_uT = candidate_norm_uT_;
    reference_.inclination_rad = candidate_dip_rad_;
    candidate_valid_ = false;
    ++warnings.mag_reference_changes;
  }
}

void MagneticReferenceTracker::adapt(double norm_uT, double dip_rad, double dt_s, const OrientationFilterOptions& o) {
  candidate_valid_ = false;
  if (o.mag_learn_reference && final_) {
    const double alpha = dt_s / o.mag_learn_tau_s;
    reference_.total_uT += alpha * (norm_uT - reference_.total_uT);
    reference_.inclination_rad += alpha * (dip_rad - reference_.inclination_rad);
  }
}

void MagneticReferenceTracker::relearn(const MagneticReference& set, std::int64_t device_ns) {
  reference_.total_uT = set.total_uT;
  reference_.inclination_rad = set.inclination_rad;
  final_ = false;
  learn_norm_sum_ = learn_dip_sum_ = 0.0;
  learn_n_ = 0;
  learn_start_ns_ = device_ns;
}

void MagneticReferenceTracker::declination_sin_cos(double& sin_d, double& cos_d) {
  if (reference_.declination_rad != cached_declination_rad_) {
    cached_declination_rad_ = reference_.declination_rad;
    sin_declination_ = std::sin(cached_declination_rad_);
    cos_declination_ = std::cos(cached_declination_rad_);
  }
  sin_d = sin_declination_;
  cos_d = cos_declination_;
}

} // namespace ave::fusion::orientation::orientation_detail
