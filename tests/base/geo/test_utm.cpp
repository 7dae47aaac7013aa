// UtmProjection against two independent references: PROJ (the shared reference file, and
// gdaltransform for forced zones) and GeographicLib's own GeoConvert tool (which exercises the
// zone and hemisphere handling of our wrapper, not the series behind it).
#include "ave/base/geo/world_frame.hpp"

#include "test_support.hpp"
#include "tool_runner.hpp"

#include <GeographicLib/UTMUPS.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace ave::base::geo {
namespace {

using test::fields;
using test::num;
using test::run_filter;

constexpr double kMmTolerance_m = 1e-3;

// Distance between two nearby geodetic points in metres (local spherical approximation, good to
// a fraction of a percent: enough to express a reverse-projection error in millimetres).
double ground_distance_m(const Geodetic& a, const Geodetic& b) {
  constexpr double kMetresPerDegree = 111'320.0;
  const double dy = (a.lat_deg - b.lat_deg) * kMetresPerDegree;
  double dlon = std::remainder(a.lon_deg - b.lon_deg, 360.0);
  const double dx = dlon * kMetresPerDegree * std::cos(a.lat_deg * std::numbers::pi / 180.0);
  return std::hypot(dx, dy);
}

struct ReferencePoint {
  std::string name;
  Geodetic geo;
  UtmZone zone;
  double easting_m = 0, northing_m = 0;
};

UtmZone zone_from_epsg(int epsg) {
  if (epsg > 32600 && epsg <= 32660) return {epsg - 32600, true};
  if (epsg > 32700 && epsg <= 32760) return {epsg - 32700, false};
  throw std::invalid_argument("not a WGS84 UTM EPSG code: " + std::to_string(epsg));
}
int epsg_from_zone(const UtmZone& z) { return (z.northern ? 32600 : 32700) + z.zone; }

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string f; std::getline(ss, f, ',');) out.push_back(f);
  return out;
}

// Reads the columns by name so that a reordered file still reads right.
std::vector<ReferencePoint> read_reference(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error("empty " + path.string());
  const auto header = split_csv(line);
  const auto col = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw std::runtime_error(path.string() + ": no column " + name);
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t c_name = col("name"), c_lon = col("lon_deg"), c_lat = col("lat_deg"), c_epsg = col("epsg"),
                    c_e = col("easting_m"), c_n = col("northing_m");
  std::vector<ReferencePoint> points;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const auto f = split_csv(line);
    if (f.size() != header.size()) throw std::runtime_error(path.string() + ": bad row " + line);
    ReferencePoint p;
    p.name = f[c_name];
    p.geo = {std::stod(f[c_lat]), std::stod(f[c_lon])};
    p.zone = zone_from_epsg(std::stoi(f[c_epsg]));
    p.easting_m = std::stod(f[c_e]);
    p.northing_m = std::stod(f[c_n]);
    points.push_back(p);
  }
  return points;
}

TEST(UtmProjReference, ForwardAndReverseMatchProjInTheFilesZones) {
  AVE_REQUIRE_SHARED_FILE(csv, "data/geo/utm_reference_points.csv");
  const auto points = read_reference(csv);
  ASSERT_GE(points.size(), 9U);
  double max_forward_m = 0, max_reverse_m = 0;
  for (const auto& p : points) {
    SCOPED_TRACE(p.name);
    // The file's zones are the standard ones (Monaco 32N, Berlin 33N).
    EXPECT_EQ(UtmProjection::standard_zone(p.geo), p.zone);
    const UtmProjection proj(p.zone);
    const auto c = proj.forward(p.geo);
    const double forward_m = std::hypot(c.easting_m - p.easting_m, c.northing_m - p.northing_m);
    EXPECT_LT(forward_m, kMmTolerance_m);
    const double reverse_m = ground_distance_m(proj.reverse(p.easting_m, p.northing_m), p.geo);
    EXPECT_LT(reverse_m, kMmTolerance_m);
    max_forward_m = std::max(max_forward_m, forward_m);
    max_reverse_m = std::max(max_reverse_m, reverse_m);
  }
  std::cout << "UTM vs PROJ file (" << points.size() << " points): max forward error " << max_forward_m * 1e3
            << " mm, max reverse error " << max_reverse_m * 1e3 << " mm\n";
}

// Each reference point projected in both neighbouring zones (e.g. Berlin, 33N, in 32N), with PROJ
// (gdaltransform) as the reference. Where PROJ's easting leaves GeographicLib's legal range
// [0, 1000] km (e.g. Monaco in 33N), our projection must refuse rather than extrapolate.
TEST(UtmProjReference, ForcedNeighbouringZonesMatchGdaltransform) {
  AVE_REQUIRE_SHARED_FILE(csv, "data/geo/utm_reference_points.csv");
  if (!ave::test::program_available("gdaltransform")) GTEST_SKIP() << "gdaltransform (gdal-bin) is not installed";
  const auto points = read_reference(csv);
  int compared = 0, refused = 0;
  double max_forward_m = 0, max_reverse_m = 0;
  for (int side : {-1, +1}) {
    for (const auto& p : points) {
      const UtmZone forced{p.zone.zone + side, p.zone.northern};
      SCOPED_TRACE(p.name + " in zone " + std::to_string(forced.zone));
      const auto out = run_filter("gdaltransform -s_srs EPSG:4326 -t_srs EPSG:" + std::to_string(epsg_from_zone(forced)),
                                  {num(p.geo.lon_deg) + " " + num(p.geo.lat_deg)});
      ASSERT_EQ(out.size(), 1U);
      const auto f = fields(out[0]);
      ASSERT_GE(f.size(), 2U);
      const double e_ref = std::stod(f[0]), n_ref = std::stod(f[1]);
      const UtmProjection proj(forced);
      if (e_ref < 0.0 || e_ref > 1'000'000.0) {
        EXPECT_THROW(proj.forward(p.geo), std::invalid_argument) << "PROJ easting " << e_ref;
        ++refused;
        continue;
      }
      const auto c = proj.forward(p.geo);
      const double forward_m = std::hypot(c.easting_m - e_ref, c.northing_m - n_ref);
      EXPECT_LT(forward_m, kMmTolerance_m);
      const double reverse_m = ground_distance_m(proj.reverse(e_ref, n_ref), p.geo);
      EXPECT_LT(reverse_m, kMmTolerance_m);
      max_forward_m = std::max(max_forward_m, forward_m);
      max_reverse_m = std::max(max_reverse_m, reverse_m);
      ++compared;
    }
  }
  EXPECT_GT(compared, 0);
  EXPECT_GT(refused, 0);
  std::cout << "UTM forced neighbouring zones vs gdaltransform: " << compared << " compared (max forward "
            << max_forward_m * 1e3 << " mm, max reverse " << max_reverse_m * 1e3 << " mm), " << refused
            << " refused outside [0, 1000] km easting\n";
}

// ---- GeographicLib's GeoConvert -----------------------------------------------------------------

struct GeoConvertUtm {
  UtmZone zone;
  double easting_m = 0, northing_m = 0;
};

// Parses GeoConvert -u output: "32n 372751.123 4843098.236", or "n 2000000 ..." for UPS.
GeoConvertUtm parse_geoconvert_utm(const std::string& line) {
  const auto f = fields(line);
  if (f.size() != 3) throw std::runtime_error("unexpected GeoConvert output: " + line);
  GeoConvertUtm out;
  const std::string& z = f[0];
  const char hemisphere = z.back();
  if (hemisphere != 'n' && hemisphere != 's') throw std::runtime_error("unexpected GeoConvert zone: " + line);
  out.zone = {z.size() > 1 ? std::stoi(z.substr(0, z.size() - 1)) : 0, hemisphere == 'n'};
  out.easting_m = std::stod(f[1]);
  out.northing_m = std::stod(f[2]);
  return out;
}

std::string zone_designator(const UtmZone& z) { return (z.zone > 0 ? std::to_string(z.zone) : "") + (z.northern ? "n" : "s"); }

std::vector<std::string> lat_lon_lines(const std::vector<Geodetic>& points) {
  std::vector<std::string> lines;
  for (const auto& p : points) lines.push_back(num(p.lat_deg) + " " + num(p.lon_deg));
  return lines;
}

// Forward, convergence/scale and reverse of `points` in `zone` (standard zones when nullopt), all
// against GeoConvert; returns the largest forward error in metres.
double check_against_geoconvert(const std::vector<Geodetic>& points, std::optional<UtmZone> zone) {
  const std::string zone_arg = zone ? " -z " + zone_designator(*zone) : " -s";
  const auto utm = run_filter("GeoConvert -u -p 6" + zone_arg, lat_lon_lines(points));
  const auto conv = run_filter("GeoConvert -c -p 8" + zone_arg, lat_lon_lines(points));
  EXPECT_EQ(utm.size(), points.size());
  EXPECT_EQ(conv.size(), points.size());
  if (utm.size() != points.size() || conv.size() != points.size()) return INFINITY;

  std::vector<std::string> reverse_input;
  std::vector<GeoConvertUtm> refs;
  double max_forward_m = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto& p = points[i];
    SCOPED_TRACE("lat " + num(p.lat_deg) + " lon " + num(p.lon_deg));
    const auto ref = parse_geoconvert_utm(utm[i]);
    refs.push_back(ref);
    const UtmZone z = zone ? *zone : UtmProjection::standard_zone(p);
    EXPECT_EQ(z, ref.zone) << utm[i];
    const auto c = UtmProjection(z).forward(p);
    const double forward_m = std::hypot(c.easting_m - ref.easting_m, c.northing_m - ref.northing_m);
    EXPECT_LT(forward_m, kMmTolerance_m) << utm[i];
    max_forward_m = std::max(max_forward_m, forward_m);
    const auto cf = fields(conv[i]);
    EXPECT_EQ(cf.size(), 2U) << conv[i];
    if (cf.size() == 2) {
      EXPECT_NEAR(c.convergence_deg, std::stod(cf[0]), 1e-9) << conv[i];
      EXPECT_NEAR(c.scale, std::stod(cf[1]), 1e-12) << conv[i];
    }
    reverse_input.push_back(zone_designator(ref.zone) + " " + num(ref.easting_m) + " " + num(ref.northing_m));
  }
  const auto geo = run_filter("GeoConvert -g -p 9", reverse_input);
  EXPECT_EQ(geo.size(), points.size());
  for (std::size_t i = 0; i < std::min(geo.size(), refs.size()); ++i) {
    const auto f = fields(geo[i]);
    EXPECT_EQ(f.size(), 2U) << geo[i];
    if (f.size() != 2) continue;
    const Geodetic expected{std::stod(f[0]), std::stod(f[1])};
    const Geodetic got = UtmProjection(refs[i].zone).reverse(refs[i].easting_m, refs[i].northing_m);
    EXPECT_LT(ground_distance_m(got, expected), kMmTolerance_m) << reverse_input[i] << " -> " << geo[i];
  }
  return max_forward_m;
}

class GeoConvertTest : public ::testing::Test {
protected:
  void SetUp() override {
    if (!ave::test::program_available("GeoConvert")) GTEST_SKIP() << "GeoConvert (geographiclib-tools) is not installed";
  }
};

TEST_F(GeoConvertTest, StandardZonesSouthernHemisphereHighLatitudesAndPoles) {
  std::vector<Geodetic> points;
  for (double lat = -79.5; lat <= 0.0; lat += 9.7)  // southern hemisphere, all around the globe
    for (double lon = -179.3; lon < 180.0; lon += 23.9) points.push_back({lat, lon});
  for (double lat = 56.1; lat <= 83.9; lat += 1.9)  // Norway (32V) and Svalbard (31X-37X) exceptions
    for (double lon = 0.3; lon <= 42.0; lon += 2.9) points.push_back({lat, lon});
  for (double lat : {84.1, 86.5, 89.99, -80.1, -85.0, -89.99})  // UPS
    for (double lon : {-135.0, 0.0, 45.0, 179.0}) points.push_back({lat, lon});
  points.push_back({0.0, 3.0});        // equator, central meridian
  points.push_back({-33.9, 18.4});     // Cape Town, 34S
  points.push_back({43.7314, 7.4197}); // Monaco, 32N
  const double max_m = check_against_geoconvert(points, std::nullopt);
  std::cout << "UTM/UPS vs GeoConvert, standard zones (" << points.size() << " points): max forward error "
            << max_m * 1e3 << " mm\n";
}

// An area straddling the 6°E and 12°E boundaries forced into zone 32N, one straddling 12°E forced
// into 33N, and the equator crossed in forced zones of either hemisphere.
TEST_F(GeoConvertTest, ForcedZonesAcrossZoneBoundariesAndTheEquator) {
  struct Case {
    UtmZone zone;
    double lat_min, lat_max, lon_min, lon_max;
  };
  const Case cases[] = {
      {{32, true}, 42.0, 46.0, 4.5, 13.5},   // 31|32|33 straddle in 32N
      {{33, true}, 43.0, 53.0, 10.5, 13.0},  // 32|33 straddle in 33N
      {{31, true}, -2.0, 2.0, 0.5, 5.5},     // southern points in a northern world
      {{31, false}, -2.0, 2.0, 0.5, 5.5},    // northern points in a southern world
      {{56, false}, -40.0, -30.0, 149.0, 156.5},  // off Australia's east, straddling 150E and 156E
  };
  for (const auto& k : cases) {
    SCOPED_TRACE("zone " + zone_designator(k.zone));
    std::vector<Geodetic> points;
    for (int i = 0; i <= 6; ++i)
      for (int j = 0; j <= 8; ++j)
        points.push_back({k.lat_min + (k.lat_max - k.lat_min) * i / 6.0, k.lon_min + (k.lon_max - k.lon_min) * j / 8.0});
    const double max_m = check_against_geoconvert(points, k.zone);
    std::cout << "UTM vs GeoConvert forced " << zone_designator(k.zone) << ": max forward error " << max_m * 1e3
              << " mm\n";
  }
}

TEST(UtmRoundTrip, ForwardThenReverseOverAGridInStandardAndNeighbouringZones) {
  double max_m = 0;
  int count = 0;
  for (double lat = -79.5; lat <= 83.5; lat += 3.7) {
    for (double lon = -179.9; lon < 180.0; lon += 7.3) {
      const Geodetic p{lat, lon};
      const UtmZone standard = UtmProjection::standard_zone(p);
      for (int dz : {-1, 0, 1}) {
        UtmZone z = standard;
        if (z.zone == 0) continue;
        z.zone = (standard.zone - 1 + dz + 60) % 60 + 1;
        const UtmProjection proj(z);
        UtmCoordinates c;
        try {
          c = proj.forward(p);
        } catch (const std::invalid_argument&) {
          // Legal only out of range: a neighbouring zone at low latitude is too far east or west.
          EXPECT_NE(dz, 0) << "standard zone refused lat " << lat << " lon " << lon;
          continue;
        }
        const double err_m = ground_distance_m(proj.reverse(c.easting_m, c.northing_m), p);
        max_m = std::max(max_m, err_m);
        ++count;
      }
    }
  }
  EXPECT_GT(count, 1000);
  EXPECT_LT(max_m, 1e-6);
  std::cout << "UTM round trip (" << count << " projections): max error " << max_m * 1e9 << " nm\n";
}

// reverse() gives the convergence and scale that forward() gives for the same point (and both are
// GeographicLib's own values), in standard, neighbouring and across-the-equator zones and in UPS.
TEST(UtmRoundTrip, ReverseReturnsForwardsConvergenceAndScale) {
  struct Case {
    Geodetic p;
    UtmZone zone;
  };
  std::vector<Case> cases;
  for (double lat = -79.5; lat <= 83.5; lat += 7.9) {
    for (double lon = -179.9; lon < 180.0; lon += 13.7) {
      const Geodetic p{lat, lon};
      const UtmZone standard = UtmProjection::standard_zone(p);
      for (int dz : {-1, 0, 1}) cases.push_back({p, {(standard.zone - 1 + dz + 60) % 60 + 1, standard.northern}});
    }
  }
  for (double lat : {-1.5, -0.2, 0.3, 1.8})  // across the equator from the world's hemisphere
    for (bool northern : {true, false}) cases.push_back({{lat, 3.7}, {31, northern}});
  for (double lat : {84.5, 87.0, 89.9}) cases.push_back({{lat, 40.0}, {0, true}});  // UPS
  for (double lat : {-80.5, -86.0, -89.9}) cases.push_back({{lat, -120.0}, {0, false}});

  int count = 0;
  double max_convergence_deg = 0, max_scale = 0;
  for (const auto& k : cases) {
    SCOPED_TRACE("lat " + num(k.p.lat_deg) + " lon " + num(k.p.lon_deg) + " zone " + std::to_string(k.zone.zone) +
                 (k.zone.northern ? "n" : "s"));
    const UtmProjection proj(k.zone);
    UtmCoordinates c;
    try {
      c = proj.forward(k.p);
    } catch (const std::invalid_argument&) {
      continue;  // a neighbouring zone too far east or west at this latitude
    }
    const GeodeticCoordinates r = proj.reverse(c.easting_m, c.northing_m);
    EXPECT_NEAR(r.convergence_deg, c.convergence_deg, 1e-9);
    EXPECT_NEAR(r.scale, c.scale, 1e-12);
    max_convergence_deg = std::max(max_convergence_deg, std::abs(r.convergence_deg - c.convergence_deg));
    max_scale = std::max(max_scale, std::abs(r.scale - c.scale));

    // GeographicLib directly: forward in the zone, and reverse of our (hemisphere-kept) coordinates.
    int zone_out = 0;
    bool northp_out = false;
    double x = 0, y = 0, gamma_f = 0, k_f = 0;
    GeographicLib::UTMUPS::Forward(k.p.lat_deg, k.p.lon_deg, zone_out, northp_out, x, y, gamma_f, k_f, k.zone.zone);
    EXPECT_EQ(c.convergence_deg, gamma_f);
    EXPECT_EQ(c.scale, k_f);
    double lat = 0, lon = 0, gamma_r = 0, k_r = 0;
    GeographicLib::UTMUPS::Reverse(k.zone.zone, k.zone.northern, c.easting_m, c.northing_m, lat, lon, gamma_r, k_r);
    EXPECT_EQ(r.convergence_deg, gamma_r);
    EXPECT_EQ(r.scale, k_r);
    EXPECT_EQ(r.lat_deg, lat);
    EXPECT_EQ(r.lon_deg, lon);
    ++count;
  }
  EXPECT_GT(count, 300);
  std::cout << "UTM reverse convergence/scale (" << count << " points): max |Δγ| " << max_convergence_deg
            << " deg, max |Δk| " << max_scale << " vs forward\n";
}

TEST(UtmErrors, InvalidZonesAndCoordinatesThrow) {
  EXPECT_THROW(UtmProjection(UtmZone{61, true}), std::invalid_argument);
  EXPECT_THROW(UtmProjection(UtmZone{-1, true}), std::invalid_argument);
  const UtmProjection proj(UtmZone{32, true});
  EXPECT_THROW(proj.forward({90.0001, 7.0}), std::invalid_argument);
  EXPECT_THROW(proj.forward({-91.0, 7.0}), std::invalid_argument);
  EXPECT_THROW(proj.forward({NAN, 7.0}), std::invalid_argument);
  EXPECT_THROW(proj.forward({43.0, NAN}), std::invalid_argument);
  EXPECT_THROW(proj.forward({43.0, INFINITY}), std::invalid_argument);
  EXPECT_THROW(proj.forward({43.0, 30.0}), std::invalid_argument);  // 21° from the central meridian
  EXPECT_THROW(UtmProjection::standard_zone({NAN, 0.0}), std::invalid_argument);
  EXPECT_THROW(UtmProjection::standard_zone({95.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(proj.reverse(NAN, 4'800'000.0), std::invalid_argument);
  EXPECT_THROW(proj.reverse(500'000.0, INFINITY), std::invalid_argument);
  EXPECT_THROW(proj.reverse(-200'000.0, 4'800'000.0), std::invalid_argument);
  EXPECT_THROW(proj.reverse(500'000.0, 9'700'000.0), std::invalid_argument);
  // A UPS world holds one pole only.
  const UtmProjection ups_north(UtmZone{0, true});
  EXPECT_NO_THROW(ups_north.forward({87.0, 10.0}));
  EXPECT_THROW(ups_north.forward({-87.0, 10.0}), std::invalid_argument);
}

} // namespace
} // namespace ave::base::geo
