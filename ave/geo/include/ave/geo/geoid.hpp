#pragma once
// Orthometric (EGM96, "above mean sea level") <-> ellipsoidal (WGS84, GNSS) heights.
// SRTM and phones' EXIF GPSAltitude are orthometric; GNSS receivers report ellipsoidal heights:
// h_ellipsoid_m = h_msl_m + N, with N the geoid undulation.
#include <filesystem>
#include <vector>

namespace ave::geo {

// The EGM96 15' grid that Debian's proj-data ships.
std::filesystem::path default_egm96_grid_path();  // /usr/share/proj/egm96_15.gtx

class Egm96Geoid {
public:
  // Loads the grid (GTX). Throws ave::InputError naming the file when it is missing or malformed.
  explicit Egm96Geoid(const std::filesystem::path& grid_path = default_egm96_grid_path());

  // Geoid undulation N at a point, metres (bilinear in the grid); lat_deg [-90, 90], lon_deg any.
  double undulation_m(double lat_deg, double lon_deg) const;
  double ellipsoid_from_msl_m(double h_msl_m, double lat_deg, double lon_deg) const;
  double msl_from_ellipsoid_m(double h_ellipsoid_m, double lat_deg, double lon_deg) const;

private:
  // (the implementation chooses the representation)
  double lat0_deg_ = 0, lon0_deg_ = 0, dlat_deg_ = 0, dlon_deg_ = 0;
  int rows_ = 0, cols_ = 0;
  std::vector<float> n_m_;
};

} // namespace ave::geo
