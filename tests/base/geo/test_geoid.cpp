// Egm96Geoid against PROJ's bilinear interpolation of the same GTX grid (gdaltransform with
// +geoidgrids), against GeoidEval where GeographicLib's EGM96 dataset is installed, and on
// synthetic GTX grids written here (wrap-around, origins, regional grids, malformed files).
#include "ave/base/geo/geoid.hpp"

#include "ave/base/core/error.hpp"

#include "test_support.hpp"
#include "tool_runner.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace ave::base::geo {
namespace {

namespace fs = std::filesystem;
using test::fields;
using test::num;
using test::run_filter;

// Both sides interpolate the same float32 nodes bilinearly, so they agree to rounding; 1 mm is
// far below the grid's own accuracy yet catches any half-cell or wrap-around mistake.
constexpr double kTolerance_m = 1e-3;

bool default_grid_present() { return fs::exists(default_egm96_grid_path()); }

#define REQUIRE_DEFAULT_GRID()                                                                     \
  if (!default_grid_present())                                                                     \
  GTEST_SKIP() << default_egm96_grid_path() << " is absent (Debian package proj-data)"

#define REQUIRE_GDALTRANSFORM()                                                                    \
  if (!ave::test::program_available("gdaltransform"))                                              \
  GTEST_SKIP() << "gdaltransform (gdal-bin) is not installed"

// ---- a GTX writer for synthetic grids --------------------------------------------------------

struct GtxSpec {
  double lat0_deg, lon0_deg, dlat_deg, dlon_deg;
  std::int32_t rows, cols;
};

void put_be(std::vector<unsigned char>& out, std::uint64_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) out.push_back(static_cast<unsigned char>(v >> (8 * i)));
}

std::vector<unsigned char> gtx_bytes(const GtxSpec& s, const std::vector<float>& values) {
  std::vector<unsigned char> out;
  for (double d : {s.lat0_deg, s.lon0_deg, s.dlat_deg, s.dlon_deg}) put_be(out, std::bit_cast<std::uint64_t>(d), 8);
  put_be(out, static_cast<std::uint32_t>(s.rows), 4);
  put_be(out, static_cast<std::uint32_t>(s.cols), 4);
  for (float v : values) put_be(out, std::bit_cast<std::uint32_t>(v), 4);
  return out;
}

void write_file(const fs::path& path, const std::vector<unsigned char>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

// Node values of a smooth, non-separable test surface at (lat, lon), as float32.
float surface(double lat_deg, double lon_deg) {
  const double r = std::numbers::pi / 180.0;
  return static_cast<float>(20.0 + 0.3 * lat_deg + 15.0 * std::cos(lon_deg * r) * std::cos(lat_deg * r) +
                            4.0 * std::sin(2.0 * lon_deg * r));
}

std::vector<float> sample(const GtxSpec& s) {
  std::vector<float> v;
  for (int i = 0; i < s.rows; ++i)
    for (int j = 0; j < s.cols; ++j) v.push_back(surface(s.lat0_deg + i * s.dlat_deg, s.lon0_deg + j * s.dlon_deg));
  return v;
}

// ---- PROJ as the reference ------------------------------------------------------------------

// PROJ's undulation from `grid` at (lat, lon): the height above the geoid of a point at
// ellipsoidal height 0 is -N. The grid is named by absolute path, so PROJ reads the same file.
std::vector<double> proj_undulations_m(const fs::path& grid, const std::vector<std::pair<double, double>>& lat_lon) {
  std::vector<std::string> lines;
  for (const auto& [lat, lon] : lat_lon) lines.push_back(num(lon) + " " + num(lat) + " 0");
  const auto out = run_filter("gdaltransform -s_srs EPSG:4979 -t_srs " +
                                  test::shell_quote("+proj=longlat +datum=WGS84 +geoidgrids=" + grid.string() + " +type=crs"),
                              lines);
  if (out.size() != lat_lon.size()) throw std::runtime_error("gdaltransform returned " + std::to_string(out.size()) + " lines");
  std::vector<double> n;
  for (const auto& line : out) n.push_back(-std::stod(fields(line).at(2)));
  return n;
}

// ---- the EGM96 grid ---------------------------------------------------------------------------

TEST(Egm96Geoid, LoadsTheDebianGrid) {
  REQUIRE_DEFAULT_GRID();
  const Egm96Geoid geoid;
  EXPECT_EQ(geoid.rows(), 721);
  EXPECT_EQ(geoid.cols(), 1440);
  EXPECT_TRUE(geoid.wraps_longitude());
}

TEST(Egm96Geoid, MonacoMatchesProj) {
  REQUIRE_DEFAULT_GRID();
  const Egm96Geoid geoid;
  const double n_m = geoid.undulation_m(43.73, 7.42);
  EXPECT_GT(n_m, 48.0);  // EGM96 at Monaco: about +48.7 m
  EXPECT_LT(n_m, 49.5);
  REQUIRE_GDALTRANSFORM();
  const auto ref = proj_undulations_m(default_egm96_grid_path(), {{43.73, 7.42}, {43.7314, 7.4197}});
  EXPECT_NEAR(n_m, ref[0], kTolerance_m);
  EXPECT_NEAR(geoid.undulation_m(43.7314, 7.4197), ref[1], kTolerance_m);
  std::cout << "EGM96 at Monaco (43.73N 7.42E): ours " << num(n_m) << " m, PROJ " << num(ref[0]) << " m\n";
}

TEST(Egm96Geoid, GlobalSweepMatchesProj) {
  REQUIRE_DEFAULT_GRID();
  REQUIRE_GDALTRANSFORM();
  const Egm96Geoid geoid;
  std::vector<std::pair<double, double>> pts;
  for (double lat = -89.9; lat <= 90.0; lat += 3.37)
    for (double lon = -180.0; lon <= 180.0; lon += 7.91) pts.emplace_back(lat, lon);
  // The seam (179.75°E .. 180°), the poles, exact nodes and longitudes given beyond ±180.
  for (double lat : {-90.0, -45.1, 0.0, 27.93, 90.0})
    for (double lon : {-180.0, -179.99, -179.875, 179.8, 179.875, 179.999, 180.0, 0.0, 0.125}) pts.emplace_back(lat, lon);
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> ulat(-90.0, 90.0), ulon(-180.0, 180.0);
  for (int i = 0; i < 2000; ++i) pts.emplace_back(ulat(rng), ulon(rng));
  const auto ref = proj_undulations_m(default_egm96_grid_path(), pts);
  double max_m = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double n = geoid.undulation_m(pts[i].first, pts[i].second);
    EXPECT_NEAR(n, ref[i], kTolerance_m) << "lat " << pts[i].first << " lon " << pts[i].second;
    max_m = std::max(max_m, std::abs(n - ref[i]));
  }
  std::cout << "EGM96 vs PROJ bilinear (" << pts.size() << " points): max |dN| " << max_m * 1e3 << " mm\n";
}

TEST(Egm96Geoid, HeightConversionsMatchProj) {
  REQUIRE_DEFAULT_GRID();
  const Egm96Geoid geoid;
  const double lat = 43.7314, lon = 7.4197;
  const double h_ell = 100.0;
  const double h_msl = geoid.msl_from_ellipsoid_m(h_ell, lat, lon);
  EXPECT_NEAR(h_msl, h_ell - geoid.undulation_m(lat, lon), 1e-12);
  EXPECT_NEAR(geoid.ellipsoid_from_msl_m(h_msl, lat, lon), h_ell, 1e-12);
  EXPECT_LT(h_msl, h_ell);  // the geoid lies above the ellipsoid in Monaco
  REQUIRE_GDALTRANSFORM();
  const auto out = run_filter("gdaltransform -s_srs EPSG:4979 -t_srs " +
                                  test::shell_quote("+proj=longlat +datum=WGS84 +geoidgrids=" +
                                                    default_egm96_grid_path().string() + " +type=crs"),
                              {num(lon) + " " + num(lat) + " " + num(h_ell), "-70.0 -30.0 2500"});
  ASSERT_EQ(out.size(), 2U);
  EXPECT_NEAR(h_msl, std::stod(fields(out[0]).at(2)), kTolerance_m);
  EXPECT_NEAR(geoid.msl_from_ellipsoid_m(2500.0, -30.0, -70.0), std::stod(fields(out[1]).at(2)), kTolerance_m);
}

TEST(Egm96Geoid, MatchesGeoidEvalWhenItsDatasetIsInstalled) {
  REQUIRE_DEFAULT_GRID();
  if (!ave::test::program_available("GeoidEval")) GTEST_SKIP() << "GeoidEval (geographiclib-tools) is not installed";
  // GeoidEval reads its own PGM grids (geographiclib-get-geoids), which Debian does not package.
  const char* env = std::getenv("GEOGRAPHICLIB_GEOID_PATH");
  const fs::path dir = env != nullptr && *env != '\0' ? fs::path(env) : fs::path("/usr/share/GeographicLib/geoids");
  std::string dataset;
  for (const char* name : {"egm96-5", "egm96-15"})
    if (fs::exists(dir / (std::string(name) + ".pgm"))) dataset = name;
  if (dataset.empty())
    GTEST_SKIP() << "no EGM96 dataset for GeoidEval in " << dir << " (egm96-5.pgm / egm96-15.pgm are not packaged by Debian)";
  const Egm96Geoid geoid;
  std::vector<std::string> lines;
  std::vector<std::pair<double, double>> pts;
  for (double lat = -80.0; lat <= 80.0; lat += 10.3)
    for (double lon = -175.0; lon < 180.0; lon += 20.7) {
      pts.emplace_back(lat, lon);
      lines.push_back(num(lat) + " " + num(lon));
    }
  const auto out = run_filter("GeoidEval -n " + dataset, lines);
  ASSERT_EQ(out.size(), pts.size());
  // A different grid (GeographicLib's PGM, quantised to 3 mm) and cubic interpolation: they agree
  // with the 15' bilinear values to decimetres, not millimetres.
  double max_m = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double d = std::abs(geoid.undulation_m(pts[i].first, pts[i].second) - std::stod(fields(out[i]).at(0)));
    EXPECT_LT(d, 1.0) << out[i];
    max_m = std::max(max_m, d);
  }
  std::cout << "EGM96 vs GeoidEval " << dataset << ": max |dN| " << max_m << " m\n";
}

// ---- synthetic grids ----------------------------------------------------------------------

// A global 2° grid written with longitude origin -180 and again with origin 0 (both are used
// in the wild): the same surface must come out the same everywhere, seams included, and both
// must agree with PROJ reading the same files.
TEST(GtxGrid, GlobalGridWrapsWithEitherLongitudeOrigin) {
  ave::test::ScratchDir dir;
  const GtxSpec west{-90.0, -180.0, 2.0, 2.0, 91, 180}, zero{-90.0, 0.0, 2.0, 2.0, 91, 180};
  write_file(dir / "west.gtx", gtx_bytes(west, sample(west)));
  write_file(dir / "zero.gtx", gtx_bytes(zero, sample(zero)));
  const Egm96Geoid g_west(dir / "west.gtx"), g_zero(dir / "zero.gtx");
  EXPECT_TRUE(g_west.wraps_longitude());
  EXPECT_TRUE(g_zero.wraps_longitude());

  // Nodes are returned exactly; a cell centre is the mean of its corners.
  EXPECT_DOUBLE_EQ(g_west.undulation_m(10.0, 20.0), surface(10.0, 20.0));
  EXPECT_DOUBLE_EQ(g_zero.undulation_m(-90.0, 358.0), surface(-90.0, 358.0));
  EXPECT_DOUBLE_EQ(g_west.undulation_m(90.0, -180.0), surface(90.0, -180.0));
  const double centre = (double{surface(10.0, 20.0)} + surface(10.0, 22.0) + surface(12.0, 20.0) + surface(12.0, 22.0)) / 4.0;
  EXPECT_NEAR(g_west.undulation_m(11.0, 21.0), centre, 1e-12);
  // Across the seam: between the last column (178°E in `west`) and the first (-180°).
  const double seam = (double{surface(30.0, 178.0)} + surface(30.0, -180.0)) / 2.0;
  EXPECT_NEAR(g_west.undulation_m(30.0, 179.0), seam, 1e-12);
  EXPECT_NEAR(g_west.undulation_m(30.0, -181.0), seam, 1e-12);
  EXPECT_NEAR(g_zero.undulation_m(30.0, 179.0), seam, 1e-12);
  const double zero_seam = (double{surface(-40.0, 358.0)} + surface(-40.0, 0.0)) / 2.0;
  EXPECT_NEAR(g_zero.undulation_m(-40.0, -1.0), zero_seam, 1e-12);
  EXPECT_NEAR(g_zero.undulation_m(-40.0, 359.0), zero_seam, 1e-12);

  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ulat(-90.0, 90.0), ulon(-540.0, 540.0);
  std::vector<std::pair<double, double>> pts;
  for (int i = 0; i < 500; ++i) {
    const double lat = ulat(rng), lon = ulon(rng);
    EXPECT_NEAR(g_west.undulation_m(lat, lon), g_zero.undulation_m(lat, lon), 1e-9) << lat << " " << lon;
    EXPECT_NEAR(g_west.undulation_m(lat, lon), g_west.undulation_m(lat, lon + 360.0), 1e-9);
    pts.emplace_back(lat, std::remainder(lon, 360.0));
  }
  if (!ave::test::program_available("gdaltransform")) GTEST_SKIP() << "gdaltransform (gdal-bin) is not installed";
  for (const char* name : {"west.gtx", "zero.gtx"}) {
    const Egm96Geoid g(dir / name);
    const auto ref = proj_undulations_m(dir / name, pts);
    double max_m = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      EXPECT_NEAR(g.undulation_m(pts[i].first, pts[i].second), ref[i], 1e-3) << name << " " << pts[i].first << " " << pts[i].second;
      max_m = std::max(max_m, std::abs(g.undulation_m(pts[i].first, pts[i].second) - ref[i]));
    }
    std::cout << "synthetic " << name << " vs PROJ: max |dN| " << max_m * 1e3 << " mm\n";
  }
}

TEST(GtxGrid, RegionalGridRefusesPointsOutsideIt) {
  ave::test::ScratchDir dir;
  const GtxSpec s{40.0, 5.0, 0.5, 0.5, 11, 11};  // 40..45 N, 5..10 E
  write_file(dir / "regional.gtx", gtx_bytes(s, sample(s)));
  const Egm96Geoid g(dir / "regional.gtx");
  EXPECT_FALSE(g.wraps_longitude());
  EXPECT_DOUBLE_EQ(g.undulation_m(45.0, 10.0), surface(45.0, 10.0));  // the far corner node
  EXPECT_DOUBLE_EQ(g.undulation_m(40.0, 5.0), surface(40.0, 5.0));
  EXPECT_DOUBLE_EQ(g.undulation_m(40.0, 365.0), surface(40.0, 5.0));
  EXPECT_THROW(g.undulation_m(45.01, 7.0), std::out_of_range);
  EXPECT_THROW(g.undulation_m(39.99, 7.0), std::out_of_range);
  EXPECT_THROW(g.undulation_m(42.0, 10.01), std::out_of_range);
  EXPECT_THROW(g.undulation_m(42.0, 4.99), std::out_of_range);
  EXPECT_THROW(g.undulation_m(42.0, -170.0), std::out_of_range);
}

TEST(GtxGrid, NoDataNodesAreRefusedNearbyOnly) {
  ave::test::ScratchDir dir;
  const GtxSpec s{40.0, 5.0, 1.0, 1.0, 5, 5};
  auto v = sample(s);
  v[2 * 5 + 2] = -88.8888f;  // node (42N, 7E)
  write_file(dir / "holes.gtx", gtx_bytes(s, v));
  const Egm96Geoid g(dir / "holes.gtx");
  EXPECT_THROW(g.undulation_m(42.5, 7.5), std::out_of_range);
  EXPECT_THROW(g.undulation_m(41.5, 6.5), std::out_of_range);
  EXPECT_DOUBLE_EQ(g.undulation_m(40.5, 5.5),
                   (double{surface(40, 5)} + surface(40, 6) + surface(41, 5) + surface(41, 6)) / 4.0);
}

TEST(Egm96Geoid, InvalidPointsThrow) {
  REQUIRE_DEFAULT_GRID();
  const Egm96Geoid geoid;
  EXPECT_NO_THROW(geoid.undulation_m(90.0, 0.0));
  EXPECT_NO_THROW(geoid.undulation_m(-90.0, 1e6));
  EXPECT_THROW(geoid.undulation_m(90.0001, 0.0), std::invalid_argument);
  EXPECT_THROW(geoid.undulation_m(-91.0, 0.0), std::invalid_argument);
  EXPECT_THROW(geoid.undulation_m(NAN, 0.0), std::invalid_argument);
  EXPECT_THROW(geoid.undulation_m(0.0, INFINITY), std::invalid_argument);
  EXPECT_THROW(geoid.ellipsoid_from_msl_m(NAN, 0.0, 0.0), std::invalid_argument);
  EXPECT_THROW(geoid.msl_from_ellipsoid_m(INFINITY, 0.0, 0.0), std::invalid_argument);
}

// ---- malformed files ---------------------------------------------------------------------------

void expect_input_error_naming(const fs::path& path, const std::string& why) {
  SCOPED_TRACE(why);
  try {
    const Egm96Geoid g(path);
    ADD_FAILURE() << "loaded " << path << " without error (rows " << g.rows() << ")";
  } catch (const ave::base::core::InputError& e) {
    EXPECT_EQ(e.input(), path.string());
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
}

TEST(GtxErrors, MissingFileOrDirectory) {
  ave::test::ScratchDir dir;
  expect_input_error_naming(dir / "no-such-grid.gtx", "missing");
  expect_input_error_naming(dir.path(), "a directory");
}

TEST(GtxErrors, TruncatedOrPaddedEgm96) {
  REQUIRE_DEFAULT_GRID();
  ave::test::ScratchDir dir;
  std::ifstream in(default_egm96_grid_path(), std::ios::binary);
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1'000'000U);
  write_file(dir / "cut.gtx", std::vector<unsigned char>(bytes.begin(), bytes.begin() + 1'000'000));
  expect_input_error_naming(dir / "cut.gtx", "truncated");
  write_file(dir / "cut1.gtx", std::vector<unsigned char>(bytes.begin(), bytes.end() - 1));
  expect_input_error_naming(dir / "cut1.gtx", "one byte short");
  auto padded = bytes;
  padded.push_back(0);
  write_file(dir / "padded.gtx", padded);
  expect_input_error_naming(dir / "padded.gtx", "one byte long");
  write_file(dir / "header-only.gtx", std::vector<unsigned char>(bytes.begin(), bytes.begin() + 40));
  expect_input_error_naming(dir / "header-only.gtx", "header only");
  write_file(dir / "short.gtx", std::vector<unsigned char>(bytes.begin(), bytes.begin() + 39));
  expect_input_error_naming(dir / "short.gtx", "shorter than a header");
  write_file(dir / "empty.gtx", {});
  expect_input_error_naming(dir / "empty.gtx", "empty");
}

TEST(GtxErrors, GarbageAndBadHeaders) {
  ave::test::ScratchDir dir;
  std::mt19937 rng(99);
  std::vector<unsigned char> garbage(4096);
  for (auto& b : garbage) b = static_cast<unsigned char>(rng());
  write_file(dir / "garbage.gtx", garbage);
  expect_input_error_naming(dir / "garbage.gtx", "random bytes");

  const GtxSpec good{40.0, 5.0, 1.0, 1.0, 3, 3};
  const auto values = sample(good);
  const auto check = [&](const std::string& name, GtxSpec s, const std::vector<float>& v) {
    write_file(dir / name, gtx_bytes(s, v));
    expect_input_error_naming(dir / name, name);
  };
  write_file(dir / "good.gtx", gtx_bytes(good, values));
  EXPECT_NO_THROW(Egm96Geoid(dir / "good.gtx"));
  check("negative-lat-step.gtx", {40.0, 5.0, -1.0, 1.0, 3, 3}, values);
  check("zero-lon-step.gtx", {40.0, 5.0, 1.0, 0.0, 3, 3}, values);
  check("nan-step.gtx", {40.0, 5.0, NAN, 1.0, 3, 3}, values);
  check("nan-origin.gtx", {NAN, 5.0, 1.0, 1.0, 3, 3}, values);
  check("one-row.gtx", {40.0, 5.0, 1.0, 1.0, 1, 9}, values);
  check("negative-rows.gtx", {40.0, 5.0, 1.0, 1.0, -3, -3}, values);
  check("huge-dims.gtx", {40.0, 5.0, 1.0, 1.0, 2'000'000'000, 2'000'000'000}, values);
  check("beyond-pole.gtx", {89.0, 5.0, 1.0, 1.0, 3, 3}, values);
  check("wider-than-globe.gtx", {40.0, 0.0, 1.0, 200.0, 3, 3}, values);
  auto with_nan = values;
  with_nan[4] = NAN;
  check("nan-value.gtx", good, with_nan);
  auto with_inf = values;
  with_inf[8] = -INFINITY;
  check("inf-value.gtx", good, with_inf);
}

} // namespace
} // namespace ave::base::geo
