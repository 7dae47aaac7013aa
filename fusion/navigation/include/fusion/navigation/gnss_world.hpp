#pragma once
// GNSS fixes (WGS84 latitude, longitude, ellipsoidal height; ENU velocity to true north) as
// positions in the world frame W: x, y from the world's UTM grid (WorldFrame), z orthometric
// (EGM96: h_msl = h_ellipsoid - N), velocity rotated from true north to grid north by the
// meridian convergence at the fix.
#include "ave/base/core/sensor_samples.hpp"
#include "fusion/navigation/navigation_filter.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ave/base/geo/world_frame.hpp"

#include <memory>
#include <optional>
#include <string>

namespace ave::fusion::navigation {

class GnssToWorld {
public:
  // Throws std::invalid_argument when `geoid` is null.
  GnssToWorld(base::geo::WorldFrame frame, std::shared_ptr<const base::geo::Egm96Geoid> geoid);

  // The fix in W at `t_ns` (the caller's time base, e.g. the IMU clock). Accuracies are 1-sigma
  // per axis (horizontal_accuracy_m on x and y, vertical on z, speed_accuracy_m_s on each
  // velocity axis). nullopt with `reason` set when the fix is unusable: non-finite or
  // out-of-range coordinates, accuracies <= 0 or non-finite, a point outside the world's zone or
  // the geoid grid, a velocity without a positive accuracy.
  std::optional<PositionFix> convert(const base::core::GnssFix& fix, std::int64_t t_ns, std::string* reason = nullptr) const;

  const base::geo::WorldFrame& frame() const { return frame_; }

private:
  base::geo::WorldFrame frame_;
  std::shared_ptr<const base::geo::Egm96Geoid> geoid_;
};

} // namespace ave::fusion::navigation
