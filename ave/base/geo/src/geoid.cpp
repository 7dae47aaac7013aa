#include "ave/base/geo/geoid.hpp"

#include "ave/base/core/error.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace ave::base::geo {
namespace fs = std::filesystem;

namespace {

constexpr std::size_t kHeaderBytes = 40;
// GTX's documented no-data value; compared with a tolerance because it is stored as float32.
constexpr double kGtxNoData = -88.8888;
// Relative slack on grid extents: headers hold decimal steps such as 0.25 or 1/60 that are not
// exact in binary, so "spans 360 degrees" and "ends at 90" must allow a few ulps.
constexpr double kExtentTolerance = 1e-9;

std::uint64_t read_be(const unsigned char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  return v;
}
double be_double(const unsigned char* p) { return std::bit_cast<double>(read_be(p, 8)); }
std::int32_t be_int32(const unsigned char* p) {
  return std::bit_cast<std::int32_t>(static_cast<std::uint32_t>(read_be(p, 4)));
}
float be_float(const unsigned char* p) {
  return std::bit_cast<float>(static_cast<std::uint32_t>(read_be(p, 4)));
}

bool is_no_data(float v) { return std::abs(static_cast<double>(v) - kGtxNoData) < 1e-3; }

} // namespace

fs::path default_egm96_grid_path() { return "/usr/share/proj/egm96_15.gtx"; }

Egm96Geoid::Egm96Geoid(const fs::path& grid_path) {
  const std::string name = grid_path.string();
  std::error_code ec;
  if (!fs::is_regular_file(grid_path, ec))
    throw base::core::InputError(name, "geoid grid not found or not a regular file");
  const std::uintmax_t file_bytes = fs::file_size(grid_path, ec);
  if (ec) throw base::core::InputError(name, "cannot read the size of the geoid grid: " + ec.message());
  if (file_bytes < kHeaderBytes)
    throw base::core::InputError(name, "not a GTX grid: " + std::to_string(file_bytes) + " bytes, shorter than the 40-byte header");

  std::ifstream in(grid_path, std::ios::binary);
  if (!in) throw base::core::InputError(name, "cannot open the geoid grid");
  unsigned char header[kHeaderBytes];
  if (!in.read(reinterpret_cast<char*>(header), kHeaderBytes))
    throw base::core::InputError(name, "cannot read the GTX header");

  lat0_deg_ = be_double(header);
  lon0_deg_ = be_double(header + 8);
  dlat_deg_ = be_double(header + 16);
  dlon_deg_ = be_double(header + 24);
  const std::int32_t rows = be_int32(header + 32);
  const std::int32_t cols = be_int32(header + 36);

  if (!std::isfinite(lat0_deg_) || !std::isfinite(lon0_deg_) || !std::isfinite(dlat_deg_) || !std::isfinite(dlon_deg_))
    throw base::core::InputError(name, "GTX header holds a non-finite origin or step");
  if (!(dlat_deg_ > 0.0) || !(dlon_deg_ > 0.0))
    throw base::core::InputError(name, "GTX header has non-positive steps (lat " + std::to_string(dlat_deg_) + ", lon " +
                               std::to_string(dlon_deg_) + " degrees)");
  // Bilinear interpolation needs a cell, hence at least 2 nodes each way.
  if (rows < 2 || cols < 2)
    throw base::core::InputError(name, "GTX header announces " + std::to_string(rows) + " x " + std::to_string(cols) +
                               " nodes; at least 2 x 2 are needed");
  const std::uint64_t expected_bytes =
      kHeaderBytes + static_cast<std::uint64_t>(rows) * static_cast<std::uint64_t>(cols) * 4U;
  if (expected_bytes != file_bytes)
    throw base::core::InputError(name, "GTX size mismatch: the header announces " + std::to_string(rows) + " x " +
                               std::to_string(cols) + " nodes (" + std::to_string(expected_bytes) + " bytes), the file has " +
                               std::to_string(file_bytes) + " bytes");
  const double lat_top_deg = lat0_deg_ + (rows - 1) * dlat_deg_;
  if (lat0_deg_ < -90.0 - kExtentTolerance || lat_top_deg > 90.0 + kExtentTolerance)
    throw base::core::InputError(name, "GTX grid spans latitudes " + std::to_string(lat0_deg_) + " to " +
                               std::to_string(lat_top_deg) + ", outside [-90, 90]");
  const double lon_span_deg = cols * dlon_deg_;
  // A global grid either stops one step short of 360 (and wraps) or repeats its first column.
  if ((cols - 1) * dlon_deg_ > 360.0 * (1.0 + kExtentTolerance))
    throw base::core::InputError(name, "GTX grid spans " + std::to_string((cols - 1) * dlon_deg_) + " degrees of longitude, more than 360");
  wraps_lon_ = std::abs(lon_span_deg - 360.0) <= 360.0 * kExtentTolerance;
  rows_ = rows;
  cols_ = cols;

  const std::size_t count = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  std::vector<unsigned char> raw(count * 4U);
  if (!in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size())))
    throw base::core::InputError(name, "GTX grid truncated while reading " + std::to_string(count) + " values");
  n_m_.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    const float v = be_float(raw.data() + 4 * i);
    if (!std::isfinite(v))
      throw base::core::InputError(name, "GTX value " + std::to_string(i) + " (row " + std::to_string(i / cols_) + ", column " +
                                 std::to_string(i % cols_) + ") is not finite");
    n_m_[i] = v;
  }
}

double Egm96Geoid::undulation_m(double lat_deg, double lon_deg) const {
  if (!std::isfinite(lat_deg) || !std::isfinite(lon_deg) || std::abs(lat_deg) > 90.0)
    throw std::invalid_argument("geoid: latitude " + std::to_string(lat_deg) + " outside [-90, 90] or longitude " +
                                std::to_string(lon_deg) + " not finite");

  // Rows: a tiny slack lets lat = 90 hit the top row of a grid whose last node is 90 up to rounding.
  const double fi = (lat_deg - lat0_deg_) / dlat_deg_;
  if (fi < -kExtentTolerance || fi > (rows_ - 1) * (1.0 + kExtentTolerance))
    throw std::out_of_range("geoid: latitude " + std::to_string(lat_deg) + " outside the grid");
  const int i0 = std::min(std::max(static_cast<int>(std::floor(fi)), 0), rows_ - 2);
  const double t = std::clamp(fi - i0, 0.0, 1.0);

  // Columns: longitudes are taken modulo 360 from the origin, which handles origins of -180 or 0
  // (or anything else) alike.
  double dlon = std::fmod(lon_deg - lon0_deg_, 360.0);
  if (dlon < 0.0) dlon += 360.0;
  double fj = dlon / dlon_deg_;
  int j0 = 0;
  int j1 = 0;
  double s = 0.0;
  if (wraps_lon_) {
    const double fl = std::floor(fj);
    j0 = static_cast<int>(fl) % cols_;  // fj can reach cols_ by rounding just below 360
    j1 = (j0 + 1) % cols_;
    s = fj - fl;
  } else {
    // A regional grid west of its origin reads as almost 360 east of it; also accept a point a
    // rounding error west of the origin.
    if (fj > (cols_ - 1) * (1.0 + kExtentTolerance)) {
      if (360.0 - dlon <= kExtentTolerance * 360.0)
        fj = 0.0;
      else
        throw std::out_of_range("geoid: longitude " + std::to_string(lon_deg) + " outside the grid");
    }
    j0 = std::min(static_cast<int>(std::floor(fj)), cols_ - 2);
    j1 = j0 + 1;
    s = std::clamp(fj - j0, 0.0, 1.0);
  }

  const auto node = [&](int i, int j) { return n_m_[static_cast<std::size_t>(i) * cols_ + j]; };
  const float n00 = node(i0, j0), n01 = node(i0, j1), n10 = node(i0 + 1, j0), n11 = node(i0 + 1, j1);
  if (is_no_data(n00) || is_no_data(n01) || is_no_data(n10) || is_no_data(n11))
    throw std::out_of_range("geoid: no data at latitude " + std::to_string(lat_deg) + ", longitude " +
                            std::to_string(lon_deg));
  const double south = (1.0 - s) * n00 + s * n01;
  const double north = (1.0 - s) * n10 + s * n11;
  return (1.0 - t) * south + t * north;
}

double Egm96Geoid::ellipsoid_from_msl_m(double h_msl_m, double lat_deg, double lon_deg) const {
  if (!std::isfinite(h_msl_m)) throw std::invalid_argument("geoid: height above mean sea level is not finite");
  return h_msl_m + undulation_m(lat_deg, lon_deg);
}

double Egm96Geoid::msl_from_ellipsoid_m(double h_ellipsoid_m, double lat_deg, double lon_deg) const {
  if (!std::isfinite(h_ellipsoid_m)) throw std::invalid_argument("geoid: ellipsoidal height is not finite");
  return h_ellipsoid_m - undulation_m(lat_deg, lon_deg);
}

} // namespace ave::base::geo
