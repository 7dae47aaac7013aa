#include "fusion/navigation/gnss_world.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace ave::fusion::navigation {

GnssToWorld::GnssToWorld(base::geo::WorldFrame frame, std::shared_ptr<const base::geo::Egm96Geoid> geoid)
    : frame_(std::move(frame)), geoid_(std::move(geoid)) {
  if (!geoid_) throw std::invalid_argument("GnssToWorld: geoid is null");
}

std::optional<PositionFix> GnssToWorld::convert(const base::core::GnssFix& fix, std::int64_t t_ns, std::string* reason) const {
  auto fail = [&](const char* why) -> std::optional<PositionFix> {
    if (reason) *reason = why;
    return std::nullopt;
  };
  if (!std::isfinite(fix.lat_deg) || !std::isfinite(fix.lon_deg) || !std::isfinite(fix.h_ellipsoid_m) ||
      std::abs(fix.lat_deg) > 90.0 || std::abs(fix.lon_deg) > 180.0) {
    return fail("coordinates not finite or out of range");
  }
  if (!(std::isfinite(fix.horizontal_accuracy_m) && fix.horizontal_accuracy_m > 0.0) ||
      !(std::isfinite(fix.vertical_accuracy_m) && fix.vertical_accuracy_m > 0.0)) {
    return fail("accuracy not positive");
  }
  const base::geo::Geodetic g{fix.lat_deg, fix.lon_deg};
  PositionFix out;
  out.t_ns = t_ns;
  double gamma = 0.0;
  try {
    const Eigen::Vector2d xy = frame_.to_local_m(g);
    out.p_W_m = Eigen::Vector3d(xy.x(), xy.y(), geoid_->msl_from_ellipsoid_m(fix.h_ellipsoid_m, fix.lat_deg, fix.lon_deg));
    gamma = frame_.grid_convergence_rad(g);
  } catch (const std::exception&) {
    // invalid_argument (outside the zone's range) or out_of_range (outside the geoid grid)
    return fail("outside the world's projection or the geoid grid");
  }
  const double h2 = fix.horizontal_accuracy_m * fix.horizontal_accuracy_m;
  out.cov_p_m2 = Eigen::Vector3d(h2, h2, fix.vertical_accuracy_m * fix.vertical_accuracy_m).asDiagonal();
  if (fix.velocity_enu_m_s) {
    if (!fix.velocity_enu_m_s->allFinite()) return fail("velocity not finite");
    if (!(std::isfinite(fix.speed_accuracy_m_s) && fix.speed_accuracy_m_s > 0.0)) return fail("speed accuracy not positive");
    // A true-north bearing β is the grid bearing β - γ: in ENU (counter-clockwise angles) a
    // rotation by +γ about up.
    const Eigen::Matrix3d Rz = Eigen::AngleAxisd(gamma, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    out.v_W_m_s = Rz * *fix.velocity_enu_m_s;
    out.cov_v_m2_s2 = Eigen::Matrix3d::Identity() * fix.speed_accuracy_m_s * fix.speed_accuracy_m_s;
  }
  return out;
}

} // namespace ave::fusion::navigation
