#include "ave/base/geo/world_frame.hpp"

#include <GeographicLib/UTMUPS.hpp>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace ave::base::geo {

namespace {
// GeographicLib's range checks are written so that NaNs pass them (and come out as NaN
// coordinates), so non-finite input is rejected here before it reaches the library.
void check_geodetic(const Geodetic& p) {
  if (!(std::abs(p.lat_deg) <= 90.0) || !std::isfinite(p.lon_deg))
    throw std::invalid_argument("latitude " + std::to_string(p.lat_deg) + " outside [-90, 90] or longitude " +
                                std::to_string(p.lon_deg) + " not finite");
}
} // namespace

UtmProjection::UtmProjection(UtmZone zone) : zone_(zone) {
  if (zone.zone < GeographicLib::UTMUPS::MINZONE || zone.zone > GeographicLib::UTMUPS::MAXZONE)
    throw std::invalid_argument("UTM zone out of range [0, 60]: " + std::to_string(zone.zone));
}

UtmZone UtmProjection::standard_zone(const Geodetic& p) {
  check_geodetic(p);
  return UtmZone{GeographicLib::UTMUPS::StandardZone(p.lat_deg, p.lon_deg), p.lat_deg >= 0.0};
}

UtmCoordinates UtmProjection::forward(const Geodetic& p) const {
  check_geodetic(p);
  UtmCoordinates out;
  int zone_out = 0;
  bool northp_out = false;
  try {
    GeographicLib::UTMUPS::Forward(p.lat_deg, p.lon_deg, zone_out, northp_out, out.easting_m, out.northing_m,
                                   out.convergence_deg, out.scale, zone_.zone);
  } catch (const GeographicLib::GeographicErr& e) {
    throw std::invalid_argument(e.what());
  }
  // Forward picks the hemisphere from the latitude; a world keeps its own, so shift the
  // false northing when a point lies across the equator from the anchor.
  if (northp_out != zone_.northern) {
    // UPS has one projection per pole; the other pole's coordinates would be silently wrong.
    if (zone_.zone == GeographicLib::UTMUPS::UPS)
      throw std::invalid_argument("latitude " + std::to_string(p.lat_deg) + " lies across the equator from this UPS world's pole");
    out.northing_m += zone_.northern ? -10'000'000.0 : 10'000'000.0;
  }
  return out;
}

GeodeticCoordinates UtmProjection::reverse(double easting_m, double northing_m) const {
  if (!std::isfinite(easting_m) || !std::isfinite(northing_m))
    throw std::invalid_argument("UTM/UPS coordinates not finite: easting " + std::to_string(easting_m) + ", northing " +
                                std::to_string(northing_m));
  GeodeticCoordinates g;
  try {
    GeographicLib::UTMUPS::Reverse(zone_.zone, zone_.northern, easting_m, northing_m, g.lat_deg, g.lon_deg,
                                   g.convergence_deg, g.scale);
  } catch (const GeographicLib::GeographicErr& e) {
    throw std::invalid_argument(e.what());
  }
  return g;
}

WorldFrame::WorldFrame(const Geodetic& anchor, std::optional<UtmZone> forced_zone)
    : anchor_(anchor), projection_(forced_zone ? *forced_zone : UtmProjection::standard_zone(anchor)) {
  const UtmCoordinates origin = projection_.forward(anchor);
  origin_easting_m_ = origin.easting_m;
  origin_northing_m_ = origin.northing_m;
}

Eigen::Vector2d WorldFrame::to_local_m(const Geodetic& p) const {
  const UtmCoordinates c = projection_.forward(p);
  return {c.easting_m - origin_easting_m_, c.northing_m - origin_northing_m_};
}

Geodetic WorldFrame::to_geodetic(const Eigen::Vector2d& local_m) const {
  return projection_.reverse(local_m.x() + origin_easting_m_, local_m.y() + origin_northing_m_);
}

double WorldFrame::grid_convergence_rad(const Geodetic& p) const {
  constexpr double kDegToRad = std::numbers::pi / 180.0;
  return projection_.forward(p).convergence_deg * kDegToRad;
}

Eigen::Vector3f float_offset(const Eigen::Vector3d& p_W_m, const Eigen::Vector3d& origin_W_m, double max_offset_m) {
  const Eigen::Vector3d d = p_W_m - origin_W_m;
  // allFinite first: Eigen's maxCoeff does not reliably propagate NaN.
  if (!d.allFinite() || !(d.cwiseAbs().maxCoeff() <= max_offset_m))
    throw std::out_of_range("offset from the render origin exceeds the float-safe range");
  return d.cast<float>();
}

} // namespace ave::base::geo
