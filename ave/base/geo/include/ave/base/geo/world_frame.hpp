#pragma once
// WGS84 <-> UTM/UPS with a zone fixed per world, and the world frame W built on it.
// W (CONVENTIONS.md): x = UTM easting - anchor easting, y = UTM northing - anchor northing
// (so y is GRID north, not true north), z = up; metres, double precision.
#include <Eigen/Core>

#include <optional>

namespace ave::base::geo {

struct Geodetic {
  double lat_deg = 0.0;  // WGS84 latitude, degrees, [-90, 90]
  double lon_deg = 0.0;  // WGS84 longitude, degrees, [-180, 180]
};

struct UtmZone {
  int zone = 0;           // 1..60 for UTM; 0 for UPS (polar)
  bool northern = true;   // hemisphere (UTM) or pole (UPS)
  bool operator==(const UtmZone&) const = default;
};

// What forward() gives: grid coordinates, with the grid's convergence and scale at the point.
struct UtmCoordinates {
  double easting_m = 0.0;
  double northing_m = 0.0;
  double convergence_deg = 0.0;  // meridian convergence γ, degrees: bearing of grid north clockwise from true north
  double scale = 1.0;            // point scale factor k (grid distance / ellipsoid distance), dimensionless
};

// What reverse() gives: the geodetic position, with the same convergence and scale as forward()
// gives for it. A Geodetic, so callers that want only the position keep using it as one.
struct GeodeticCoordinates : Geodetic {
  double convergence_deg = 0.0;  // meridian convergence γ, degrees, as in UtmCoordinates
  double scale = 1.0;            // point scale factor k, dimensionless, as in UtmCoordinates
};

// UTM/UPS in one zone, chosen once. Points outside the zone's usual 6° strip are still projected
// in it, so an area straddling a zone boundary stays in one frame: GeographicLib accepts UTM
// eastings in [0, 1000] km (about 500 km either side of the central meridian, e.g. 6° of longitude
// at 43° N) and northings in [-9100, 9600] km (north) or [900, 19600] km (south). A world keeps its
// hemisphere: points across the equator get northings below 0 (northern world) or above 10,000 km.
// UPS (zone 0) worlds accept only points on their own side of the equator.
class UtmProjection {
public:
  // Throws std::invalid_argument when zone.zone is outside [0, 60].
  explicit UtmProjection(UtmZone zone);

  // The standard zone (with the Norway/Svalbard exceptions) for a point.
  static UtmZone standard_zone(const Geodetic& p);

  // Throw std::invalid_argument for latitude outside [-90, 90], non-finite values, or coordinates
  // outside the ranges above.
  UtmCoordinates forward(const Geodetic& p) const;
  // Grid coordinates (metres, this world's hemisphere: see above) to WGS84.
  GeodeticCoordinates reverse(double easting_m, double northing_m) const;
  const UtmZone& zone() const { return zone_; }

private:
  UtmZone zone_;
};

// The local metric frame W of one world, anchored at a point; see the header comment.
class WorldFrame {
public:
  // `forced_zone`: use this zone instead of the anchor's standard zone. Throws
  // std::invalid_argument when the anchor is invalid or cannot be projected in the zone.
  explicit WorldFrame(const Geodetic& anchor, std::optional<UtmZone> forced_zone = std::nullopt);

  Eigen::Vector2d to_local_m(const Geodetic& p) const;          // (x east, y grid north), metres
  Geodetic to_geodetic(const Eigen::Vector2d& local_m) const;

  // The angle to subtract from a true-north bearing to get a grid bearing at p, radians
  // (the meridian convergence γ, positive when grid north is clockwise of true north).
  double grid_convergence_rad(const Geodetic& p) const;

  const Geodetic& anchor() const { return anchor_; }
  const UtmProjection& projection() const { return projection_; }
  double origin_easting_m() const { return origin_easting_m_; }
  double origin_northing_m() const { return origin_northing_m_; }

private:
  Geodetic anchor_;
  UtmProjection projection_;
  double origin_easting_m_ = 0.0;
  double origin_northing_m_ = 0.0;
};

// A position relative to a render origin (the anchor or a tile's origin) in single precision,
// for the GPU. Throws std::out_of_range when the offset exceeds `max_offset_m` (default 100 km),
// where float's 24-bit mantissa would lose more than about 4 mm, or when it is not finite.
Eigen::Vector3f float_offset(const Eigen::Vector3d& p_W_m, const Eigen::Vector3d& origin_W_m,
                             double max_offset_m = 100'000.0);

} // namespace ave::base::geo
