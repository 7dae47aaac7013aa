#pragma once
// Private to ave_fusion_orientation: the input sanity test every sample passes before the filter
// uses it (both paths). It owns, per sensor kind, the last value and how often it repeated
// bit-identically, to drop non-finite samples and the samples of a frozen sensor.
//
// Units: none of its own (compares the sensor's vectors exactly). Thread safety: none; a value
// member of one filter.
#include "reorder_buffer.hpp"

#include "fusion/orientation/orientation_filter.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <limits>

namespace ave::fusion::orientation::orientation_detail {

class SampleScreen {
public:
  // True when the sample may be used. Refusals are counted in `warnings`, except a repeated
  // magnetometer value below `stuck_max_repeats` (slow magnetometers are delivered repeated).
  bool accept(SensorKind kind, const Eigen::Vector3d& v, std::uint32_t stuck_max_repeats,
              OrientationWarnings& warnings);

private:
  struct StuckTracker {
    Eigen::Vector3d last = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    std::uint32_t repeats = 0;
  };
  std::array<StuckTracker, 3> stuck_;  // per SensorKind
};

} // namespace ave::fusion::orientation::orientation_detail
