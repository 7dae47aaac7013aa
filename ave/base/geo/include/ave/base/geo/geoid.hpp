#pragma once
// Orthometric (EGM96, "above mean sea level") <-> ellipsoidal (WGS84, GNSS) heights.
// SRTM and phones' EXIF GPSAltitude are orthometric; GNSS receivers report ellipsoidal heights:
// h_ellipsoid_m = h_msl_m + N, with N the geoid undulation.
#include <filesystem>
#include <vector>

namespace ave::base::geo {

// The EGM96 15' grid that Debian's proj-data ships.
std::filesystem::path default_egm96_grid_path();  // /usr/share/proj/egm96_15.gtx

// A geoid undulation grid in NOAA's GTX format (the format of PROJ's egm96_15.gtx): a 40-byte
// big-endian header (lat origin, lon origin, lat step, lon step in degrees as float64; rows, cols
// as int32), then rows*cols big-endian float32 undulations in metres, row 0 at the southern edge.
// Nodes sit on the grid lines (the origin is a node). A grid spanning 360 degrees of longitude
// wraps; the GTX no-data value -88.8888 marks nodes without data.
class Egm96Geoid {
public:
  // Loads the grid. Throws ave::base::core::InputError naming the file when it is missing, unreadable or
  // malformed: size different from what the header announces, non-positive or non-finite steps,
  // a grid beyond [-90, 90] latitude or wider than 360 degrees, non-finite undulations.
  explicit Egm96Geoid(const std::filesystem::path& grid_path = default_egm96_grid_path());

  // Geoid undulation N at a point, metres (bilinear in the grid); lat_deg [-90, 90], lon_deg any
  // finite value (taken modulo 360).
  // Throws std::invalid_argument when lat_deg is outside [-90, 90] or either value is not finite,
  // std::out_of_range when the point lies outside a regional grid or next to a no-data node.
  double undulation_m(double lat_deg, double lon_deg) const;
  // h_ellipsoid_m = h_msl_m + N; same ranges and exceptions as undulation_m, and
  // std::invalid_argument for a non-finite height.
  double ellipsoid_from_msl_m(double h_msl_m, double lat_deg, double lon_deg) const;
  // h_msl_m = h_ellipsoid_m - N; as ellipsoid_from_msl_m.
  double msl_from_ellipsoid_m(double h_ellipsoid_m, double lat_deg, double lon_deg) const;

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  bool wraps_longitude() const { return wraps_lon_; }

private:
  double lat0_deg_ = 0, lon0_deg_ = 0, dlat_deg_ = 0, dlon_deg_ = 0;
  int rows_ = 0, cols_ = 0;
  bool wraps_lon_ = false;   // cols * dlon == 360: column cols-1 neighbours column 0
  std::vector<float> n_m_;   // row-major, row 0 south
};

} // namespace ave::base::geo
