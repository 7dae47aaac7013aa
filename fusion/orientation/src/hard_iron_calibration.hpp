#pragma once
// Private to ave_fusion_orientation: the online magnetometer hard-iron calibration (see
// mag_hard_iron_calibration in orientation_filter.hpp for the method and its gates). It owns the
// set reference field the fit is made against, a ring of decimated samples (raw field and world
// up in body), the fit schedule, and the estimated and the applied offset.
//
// Units: µT (body frame), device nanoseconds. Thread safety: none; a value member of one filter.
#include "fusion/orientation/orientation_filter.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace ave::fusion::orientation::orientation_detail {

class HardIronCalibration {
public:
  // The set (not the learned) reference: the sphere's radius and the vertical component.
  void set_reference(const MagneticReference& reference) {
    set_reference_ = reference;
    have_set_reference_ = true;
  }
  bool has_set_reference() const { return have_set_reference_; }
  const MagneticReference& set_reference() const { return set_reference_; }

  // Keeps the raw field `m_raw_B` (at most 10 Hz) with world up in body from the attitude q_W_B.
  void add(std::int64_t device_ns, const Eigen::Vector3d& m_raw_B, const Eigen::Quaterniond& q_W_B);
  // Refits (at most once a second) and updates the offset when the fit is confident. Returns
  // true when the offset was applied for the first time: the filter's heading, bias about up
  // and learned reference then have to be re-opened (OrientationFilter::Impl::hard_iron_applied).
  bool fit(std::int64_t device_ns, const OrientationFilterOptions& o);

  bool applied() const { return applied_; }
  // m = m_raw - offset; zero until applied.
  const Eigen::Vector3d& offset_uT() const { return offset_uT_; }

private:
  struct Sample {
    Eigen::Vector3d m_B;   // raw field
    Eigen::Vector3d up_B;  // world up in body at the sample
  };
  static constexpr std::int64_t kDecimation_ns = 100'000'000;  // 10 Hz: neighbouring samples add little
  static constexpr std::size_t kCapacity = 1200;                // 120 s of decimated samples
  static constexpr std::int64_t kFitPeriod_ns = 1'000'000'000;
  static constexpr std::size_t kMinSamples = 100;

  bool have_set_reference_ = false;
  MagneticReference set_reference_;
  std::vector<Sample> buffer_;  // ring of decimated samples
  std::size_t head_ = 0;
  std::int64_t last_add_ns_ = 0, last_fit_ns_ = 0;
  bool have_add_ = false, have_fit_ = false;
  bool applied_ = false;
  Eigen::Vector3d estimate_uT_ = Eigen::Vector3d::Zero();  // the last confident fit
  Eigen::Vector3d offset_uT_ = Eigen::Vector3d::Zero();    // applied
};

} // namespace ave::fusion::orientation::orientation_detail
