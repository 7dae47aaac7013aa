#pragma once
// Private to ave_fusion_orientation: the magnetic reference that the magnetometer's disturbance
// test compares each field against. It owns the reference (set, learned from the first
// mag_learn_init_s of data, then adapted slowly while undisturbed), the learning sums, the
// candidate for a new reference (a persistent, consistent disturbance seen while moving) and the
// cached sine/cosine of the declination.
//
// Units: µT, rad (dip positive down, declination east of true north), seconds, device
// nanoseconds. Thread safety: none; a value member of one filter.
#include "fusion/orientation/orientation_filter.hpp"

#include <Eigen/Core>

#include <cstdint>

namespace ave::fusion::orientation::orientation_detail {

class MagneticReferenceTracker {
public:
  // A set reference (validated by the caller); final unless it is to be learned.
  void set(const MagneticReference& reference, bool learn);
  // Learning of the strength/dip starts at this device time (the filter's initialisation).
  void start_learning(std::int64_t device_ns) { learn_start_ns_ = device_ns; }
  // Strength and dip of one world-frame field sample while the reference is not final: averaged
  // until mag_learn_init_s after the start, then final.
  void learn(std::int64_t device_ns, double norm_uT, double dip_rad, const OrientationFilterOptions& o);
  // The disturbance test (passes while the reference is still being learned).
  bool undisturbed(double norm_uT, double dip_rad, const OrientationFilterOptions& o) const;
  // A disturbed sample: tracks it as a candidate; one that persisted for mag_new_reference_s of
  // motion (|ω_B| above mag_new_reference_min_rate_rad_s) becomes the reference (counted).
  void disturbed(double norm_uT, double dip_rad, double dt_s, const Eigen::Vector3d& omega_B_rad_s,
                 const OrientationFilterOptions& o, OrientationWarnings& warnings);
  // An undisturbed sample: drops the candidate and adapts a learned reference (mag_learn_tau_s).
  void adapt(double norm_uT, double dip_rad, double dt_s, const OrientationFilterOptions& o);
  // The hard-iron offset was applied: learn strength and dip again from `set` on, from device_ns.
  void relearn(const MagneticReference& set, std::int64_t device_ns);
  void drop_candidate() { candidate_valid_ = false; }

  const MagneticReference& reference() const { return reference_; }
  // sin and cos of the reference's declination (recomputed only when it changes).
  void declination_sin_cos(double& sin_d, double& cos_d);

private:
  MagneticReference reference_;
  bool final_ = false;  // learned (or set and not learning)
  std::int64_t learn_start_ns_ = 0;
  double learn_norm_sum_ = 0.0, learn_dip_sum_ = 0.0;
  std::uint64_t learn_n_ = 0;
  double candidate_norm_uT_ = 0.0, candidate_dip_rad_ = 0.0, candidate_time_s_ = 0.0;
  bool candidate_valid_ = false;
  double cached_declination_rad_ = 0.0, sin_declination_ = 0.0, cos_declination_ = 1.0;
};

} // namespace ave::fusion::orientation::orientation_detail
